//! Identify any system from a CSV file with the library: read the columns, describe the
//! system, fit a symbolic NARX model by MGGP, score it on held-out data, save the model file.
//!
//! The data are the measured Cascaded Tanks benchmark kept in `fixtures/` (input `uEst`,
//! output `yEst` for estimation; `uVal`, `yVal` for the test):
//!
//! ```text
//! cargo run --release -p narx --example identify_csv
//! cargo run --release -p narx --example identify_csv -- my.csv u y out.json
//! ```
//!
//! The arguments, all optional: a CSV file with a header, the input and the output column
//! (the estimation columns; with the default file the test columns are `uVal`, `yVal`), and
//! the model file to write. The `narx` command line does the same with more options
//! (`docs/CLI.md`); this is what it runs, in a few dozen lines.

use std::path::PathBuf;

use mggp::narx::identify::{IdentifyConfig, Objective, SelectionRule};
use mggp::narx::{Channel, Coupling, NarxSpec};
use narx::DataArg;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let fixture = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/cascaded-tanks/dataBenchmark.csv"
    );
    let file = args.first().map_or(fixture, String::as_str);
    let (u, y) = match (args.get(1), args.get(2)) {
        (Some(u), Some(y)) => (u.as_str(), y.as_str()),
        _ => ("uEst", "yEst"),
    };
    let out = PathBuf::from(args.get(3).map_or("tanks.model.json", String::as_str));

    // The system: one input `u` with lags 1..5, one output `y` with lags 1..2.
    let spec = NarxSpec::new(
        vec![Channel::new("u", 1..=5)],
        vec![Channel::new("y", 1..=2)],
        vec![],
        Coupling::Uncoupled,
    )?;
    // One run per data argument, the columns renamed to the channels; rows 768.. of the
    // estimation record choose the model.
    let run = |text: String| -> Result<_, narx::Error> { DataArg::parse(&text)?.load(&spec) };
    let train = vec![run(format!("{file},u={u},y={y}"))?];
    let validation = vec![run(format!("{file}:768..1024,u={u},y={y}"))?];

    // The pipeline's defaults, with what this benchmark is scored on: the free run.
    let mut config = IdentifyConfig {
        objective: Objective::FreeRun,
        selection: SelectionRule::ParsimoniousFreeRun,
        functions: [
            gp_core::PrimitiveSet::PAPER_FUNCTIONS.as_slice(),
            &[gp_core::Symbol::Sqrt],
        ]
        .concat(),
        ..IdentifyConfig::default()
    };
    // A small budget for a first look (the defaults: 200 × 100).
    config.mggp.population_size = 60;
    config.mggp.generations = 15;
    let mut progress = |p: &mggp::narx::identify::Progress| {
        if p.generation + 1 == p.generations {
            eprintln!(
                "evolved {} generations, lowest error {:.4e}",
                p.generations, p.best_error
            );
        }
    };
    let fit = narx::fit::mggp(&spec, &train, &validation, &config, Some(&mut progress))?;

    let model = &fit.file.models[0].model;
    let ps = spec.regressors(0).primitive_set();
    println!("y(k) = {}", model.to_infix(&ps));

    // The free run of the test record after 50 samples of initialisation.
    if file == fixture {
        let test = vec![run(format!("{file},u=uVal,y=yVal"))?];
        let scores = narx::evaluate(&fit.file, &test, &[None], 50)?;
        if let Some(rms) = scores.free_run_rms {
            println!("test free-run RMS after 50 samples: {:.4} V", rms[0]);
        }
    }
    fit.file.save(&out)?;
    println!("wrote {}", out.display());
    Ok(())
}
