//! `crane-predictor predict`: one CSV of the k-step-ahead prediction of a run by one or more
//! model files.

use std::path::PathBuf;

use anyhow::Result;
use crane_model::Run;
use crane_predictor::Output;
use narx::cli::check_steps;
use narx::{check_output, write_atomic};

/// The arguments of `crane-predictor predict`.
#[derive(clap::Args)]
pub struct Args {
    /// Model files: one (a single model, or a pair stored together), or several with one
    /// model of each output (e.g. an uncoupled position and sway model), predicted side
    /// by side.
    #[arg(long, required = true)]
    model: Vec<PathBuf>,
    /// A run file (CSV).
    #[arg(long)]
    run: PathBuf,
    /// Steps ahead.
    #[arg(long, default_value_t = 10)]
    steps: usize,
    /// Output CSV: `k`, then the measured and predicted series of each output.
    #[arg(long)]
    out: PathBuf,
}

/// Checks the flags and the output before reading, predicts the run with every file
/// ([`crane_predictor::predict_files`]) and writes the CSV; a diverged prediction is
/// `NaN` in the file and said on standard error.
pub fn exec(args: Args) -> Result<()> {
    let steps = args.steps;
    check_steps("--steps", steps)?;
    let mut inputs: Vec<(&str, &std::path::Path)> = args
        .model
        .iter()
        .map(|p| ("--model", p.as_path()))
        .collect();
    inputs.push(("--run", &args.run));
    check_output("--out", &args.out, &inputs)?;
    let files = super::load_models(&args.model)?;
    let run = Run::load(&args.run)?;
    let prediction = crane_predictor::predict_files(&files, &run, steps)?;
    write_atomic(&args.out, &prediction.csv)?;
    // A diverged prediction is NaN in the file; say so rather than leave it to be found.
    for d in &prediction.diverged {
        eprintln!(
            "warning: {}: the {steps}-step prediction of the {} diverged at {} of {} samples \
             (first at k = {}); they are NaN in {}",
            args.run.display(),
            Output::from_index(d.output),
            d.samples,
            d.of,
            d.first,
            args.out.display()
        );
    }
    // After the work: an error is the only line of a failed command.
    super::note_without_bounds(&files, &args.model);
    tracing::info!(out = %args.out.display(), "prediction written");
    Ok(())
}
