//! `cargo xtask reproduce`: rebuilds the paper's tables and figures from its built-in plans.
//!
//! For each study (the simulation of §3 and the lab stand of §4, the latter through the stand
//! emulator and the stand adapter) it generates the data set, identifies MGGP models of
//! position and sway with the paper's settings (Tables 2 and 6), fits the ARX baseline
//! (eqs. 13–14) and a degree-3 coupled FROLS baseline (issue 15, `mggp::narx::frols`), scores
//! them 10 and 20 steps ahead on the four test runs, draws Figures 5–18
//! and the Pareto fronts, and writes everything next to the paper's numbers in `REPORT.md`.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use crane_model::paper::Design;
// The façade alone: its signatures' `mggp` types are re-exported with it.
use crane_predictor::export::{self, WeightStyle};
use crane_predictor::{
    ArxOrders, Coupling, CraneModel, FrolsConfig, FrontMember, Identified, IdentifiedPair,
    IdentifySettings, ModelFile, ModelKind, Origin, Output, Predictor, RunWeighting, StepMetrics,
    StoredModel, TerminalConfig, arx_terminals, channel, evaluate, fit_arx, fit_frols_pair,
    identify, identify_pair, narx_run, narx_spec, training_bounds,
};

mod report;
mod run;

/// The steps ahead of Tables 5 and 9.
const STEPS: [usize; 2] = [10, 20];

/// Which study to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Study {
    /// §3: the simulated crane.
    Sim,
    /// §4: the lab stand (emulated, read through the stand adapter).
    Stand,
}

impl Study {
    fn key(self) -> &'static str {
        match self {
            Study::Sim => "sim",
            Study::Stand => "stand",
        }
    }

    fn title(self) -> &'static str {
        match self {
            Study::Sim => "Simulation study (paper §3)",
            Study::Stand => "Lab-stand study on the stand emulator (paper §4)",
        }
    }

    /// The paper's figure numbers: MGGP figures per test case, ARX figures per test case.
    fn figure_numbers(self) -> ([Option<u32>; 4], [Option<u32>; 4]) {
        match self {
            Study::Sim => (
                [Some(5), Some(6), Some(7), Some(8)],
                [Some(9), None, Some(10), None],
            ),
            Study::Stand => (
                [Some(13), Some(14), Some(15), Some(16)],
                [Some(17), None, Some(18), None],
            ),
        }
    }

    /// The paper's table numbers: (MGGP weights, ARX coefficients, statistics).
    fn tables(self) -> (u32, u32, u32) {
        match self {
            Study::Sim => (3, 4, 5),
            Study::Stand => (7, 8, 9),
        }
    }

    /// The ARX orders: eqs. 13–14 (two output lags, two input lags), with the input lags
    /// starting at the terminal set's dead time (1 on the simulation, 5 on the stand).
    fn arx_orders(self) -> ArxOrders {
        let terminals = match self {
            Study::Sim => TerminalConfig::simulation(),
            Study::Stand => TerminalConfig::stand(),
        };
        ArxOrders::paper(terminals.dead_time())
    }
}

/// The `reproduce` command's options.
#[derive(Clone, Debug)]
pub struct Reproduce {
    /// Small budget (CI and a first look).
    pub quick: bool,
    /// Master seed of data and evolution.
    pub seed: u64,
    /// Seed of the data sets when not `seed` (a second training design with the same
    /// evolution seed).
    pub data_seed: Option<u64>,
    /// How the training points are drawn (default: maximin).
    pub design: Design,
    /// Results folder.
    pub out: PathBuf,
    /// Only one study.
    pub only: Option<Study>,
    /// Worker threads (default: all cores).
    pub threads: Option<usize>,
    /// Skip the coupled models (beyond the paper).
    pub no_coupled: bool,
    /// Leave the polished FROLS model out of the final fronts (to measure what it brings).
    pub no_frols_candidate: bool,
    /// How many FROLS hybrids join each final front (default: the preset's).
    pub frols_hybrids: Option<usize>,
    /// How the runs' errors are weighed, for both outputs (default: the settings' default,
    /// position balanced when uncoupled, all else pooled).
    pub run_weighting: Option<RunWeighting>,
}

impl Reproduce {
    /// Parses `reproduce`'s arguments.
    pub fn parse(args: &[String]) -> Result<Reproduce> {
        let mut r = Reproduce {
            quick: false,
            // The seed of the presets, and so of both command lines.
            seed: IdentifySettings::default().identify.mggp.seed,
            data_seed: None,
            design: Design::Maximin,
            out: PathBuf::from("results"),
            only: None,
            threads: None,
            no_coupled: false,
            no_frols_candidate: false,
            frols_hybrids: None,
            run_weighting: None,
        };
        let mut it = args.iter();
        while let Some(a) = it.next() {
            let mut value = |name: &str| {
                it.next()
                    .cloned()
                    .with_context(|| format!("{name} needs a value"))
            };
            match a.as_str() {
                "--quick" => r.quick = true,
                "--no-coupled" => r.no_coupled = true,
                "--no-frols-candidate" => r.no_frols_candidate = true,
                "--frols-hybrids" => {
                    let v = value("--frols-hybrids")?;
                    r.frols_hybrids = Some(v.parse().with_context(|| {
                        format!("--frols-hybrids {v}: expected a whole number")
                    })?);
                }
                "--seed" => {
                    let v = value("--seed")?;
                    r.seed = v
                        .parse()
                        .with_context(|| format!("--seed {v}: expected a whole number"))?;
                }
                "--data-seed" => {
                    let v = value("--data-seed")?;
                    r.data_seed =
                        Some(v.parse().with_context(|| {
                            format!("--data-seed {v}: expected a whole number")
                        })?);
                }
                "--design" => {
                    r.design = match value("--design")?.as_str() {
                        "maximin" => Design::Maximin,
                        "plain" | "lhs" => Design::Plain,
                        other => bail!("--design {other}: expected `maximin` or `plain`"),
                    }
                }
                "--out" => r.out = PathBuf::from(value("--out")?),
                "--run-weighting" => {
                    r.run_weighting = Some(match value("--run-weighting")?.as_str() {
                        "pooled" => RunWeighting::Pooled,
                        "balanced" => RunWeighting::Balanced,
                        other => bail!("--run-weighting {other}: expected `pooled` or `balanced`"),
                    })
                }
                "--only" => {
                    r.only = Some(match value("--only")?.as_str() {
                        "sim" | "simulation" => Study::Sim,
                        "stand" => Study::Stand,
                        other => bail!("--only {other}: expected `sim` or `stand`"),
                    })
                }
                "--threads" => {
                    let v = value("--threads")?;
                    let n: usize = v
                        .parse()
                        .with_context(|| format!("--threads {v}: expected a whole number"))?;
                    if n == 0 {
                        bail!("--threads 0: expected at least 1");
                    }
                    r.threads = Some(n);
                }
                other => bail!("reproduce: unknown option `{other}`\n\n{}", USAGE),
            }
        }
        Ok(r)
    }
}

/// Usage of the `reproduce` command.
pub const USAGE: &str = "usage: cargo xtask reproduce [--quick] [--seed N] [--data-seed N] [--design maximin|plain] [--out DIR] [--only sim|stand] [--threads N] [--no-coupled] [--no-frols-candidate] [--frols-hybrids N] [--run-weighting pooled|balanced]";

#[cfg(test)]
mod tests {
    use super::report::{at, wins};
    use super::run::{FRESH_SETS, FRESH_SETS_QUICK, fit_frols_baseline};
    use super::*;
    use crane_model::paper::SimulationPlan;
    use crane_model::{DataSet, Run};
    use crane_predictor::narx_runs;
    use mggp::narx::frols::fit_frols;

    /// The wrapped FROLS models are the fitted ones, each under its own output: scored by the
    /// harness's `evaluate` one step ahead on the training runs, they reproduce the selection's
    /// least-squares MSE (the runs have equal lengths, so the mean of the per-run MSEs is the
    /// pooled one).
    #[test]
    fn the_frols_baseline_scores_its_own_least_squares_fit() {
        let data = SimulationPlan {
            samples: 200,
            ..SimulationPlan::default()
        }
        .generate(3)
        .unwrap();
        let train: Vec<Run> = data.train().cloned().collect();
        let settings = IdentifySettings::simulation();
        let fit = fit_frols_baseline(&train, &settings.terminals).unwrap();
        assert_eq!(fit.terminals.coupling, Coupling::Coupled);
        let spec = narx_spec(&fit.terminals).unwrap();
        let runs = narx_runs(&train, &fit.terminals).unwrap();
        let direct = fit_frols(&spec, &runs, &FrolsConfig::default().validate().unwrap()).unwrap();
        let metrics = evaluate(
            &[&fit.models[0], &fit.models[1]],
            &fit.terminals,
            &train,
            &[1],
        )
        .unwrap();
        for (slot, output) in Output::ALL.into_iter().enumerate() {
            assert_eq!(fit.models[slot].output(), output);
            let o = &direct.outputs()[channel(output)];
            assert_eq!(fit.terms[slot], o.terms().len());
            let mse = at(&metrics, output, 1).unwrap().summary.mean.mse;
            let ls = o.ls_mse();
            assert!((mse - ls).abs() <= 1e-9 * ls, "{output}: {mse} vs {ls}");
        }
    }

    #[test]
    fn a_second_design_has_its_own_data_seed_and_design() {
        let args: Vec<String> = ["--seed", "3", "--data-seed", "2", "--design", "plain"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let r = Reproduce::parse(&args).unwrap();
        assert_eq!((r.seed, r.data_seed(), r.design), (3, 2, Design::Plain));
        assert_eq!(Reproduce::parse(&[]).unwrap().data_seed(), 1);
        for bad in [["--design", "sobol"], ["--data-seed", "x"]] {
            let args: Vec<String> = bad.iter().map(|s| s.to_string()).collect();
            assert!(Reproduce::parse(&args).is_err());
        }
        let plain = r.data(Study::Sim).unwrap();
        let maximin = Reproduce::parse(&["--data-seed".into(), "2".into()])
            .unwrap()
            .data(Study::Sim)
            .unwrap();
        let names = |d: &DataSet| -> Vec<(f64, f64)> { d.train().map(|r| (r.l, r.m)).collect() };
        assert_ne!(names(&plain), names(&maximin));
    }

    #[test]
    fn fresh_seeds_are_distinct_deterministic_and_not_the_main_seed() {
        for seed in [0, 1, 7, u64::MAX] {
            let r = Reproduce {
                seed,
                ..Reproduce::parse(&[]).unwrap()
            };
            let seeds = r.fresh_seeds();
            assert_eq!(seeds.len(), FRESH_SETS);
            assert_eq!(seeds, r.fresh_seeds());
            let mut all = seeds.clone();
            all.push(seed);
            all.sort_unstable();
            all.dedup();
            assert_eq!(all.len(), FRESH_SETS + 1, "{seed}: {seeds:?}");
        }
        let quick = Reproduce::parse(&["--quick".to_string()]).unwrap();
        assert_eq!(quick.fresh_seeds().len(), FRESH_SETS_QUICK);
    }

    /// The quick reproduction of the simulation study, coupled pair included: REPORT.md names
    /// the chosen models' origins and sets the evolved-only models beside them and FROLS in
    /// every table, with their gene counts and complexities; the figures say which models
    /// they show, the fronts carry FROLS's path; the model files store the origins.
    #[test]
    fn the_quick_report_shows_the_evolved_only_models_the_origins_and_both_frols_baselines() {
        let out = std::env::temp_dir().join(format!("xtask-reproduce-{}", std::process::id()));
        let args: Vec<String> = ["--quick", "--only", "sim", "--threads", "2", "--out"]
            .iter()
            .map(|s| s.to_string())
            .chain([out.display().to_string()])
            .collect();
        let r = Reproduce::parse(&args).unwrap();
        r.run().unwrap();
        let report = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
        for needle in [
            "| output | model | origin | genes | complexity |",
            "| evolved only, uncoupled | evolved |",
            "| evolved only, coupled | evolved |",
            "| FROLS coupled | FROLS |",
            "| FROLS uncoupled | FROLS |",
            "FROLS 20 | FROLS uncoupled 10 | FROLS uncoupled 20 |",
            " FROLS coupled | ratio | beats ARX | FROLS uncoupled | ratio | beats ARX |",
            "ARX / FROLS uncoupled mean Theil ratio",
            "evolved 10 | evolved 20 | FROLS 10 | FROLS 20 |",
            "| chosen uncoupled | ratio | beats ARX | evolved only, uncoupled | ratio | beats ARX |",
            " evolved only, coupled | ratio | beats ARX |",
            "| chosen uncoupled | ratio | evolved only, uncoupled | ratio | chosen coupled | ratio | evolved only, coupled | ratio | FROLS coupled | ratio |",
            "evolved-only ratio",
            "ARX / evolved-only mean Theil ratio",
            "| complexity | origin | genes |",
            "least-squares weights, not polished",
        ] {
            assert!(report.contains(needle), "REPORT.md lacks `{needle}`");
        }
        assert!(!report.contains("| MGGP 10 |") && !report.contains("MGGP uncoupled"));
        let sim = out.join("sim");
        let file = ModelFile::load(&sim.join("mggp.model.json")).unwrap();
        assert!(file.models.iter().all(|m| m.origin.is_some()));
        let frols = ModelFile::load(&sim.join("frols-coupled.model.json")).unwrap();
        assert!(frols.models.iter().all(|m| m.origin == Some(Origin::Frols)));
        let names: Vec<String> = std::fs::read_dir(sim.join("figures"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        for origin in file.models.iter().map(|m| m.origin.unwrap()) {
            assert!(
                names
                    .iter()
                    .any(|n| n.starts_with("fig05_chosen_") && n.contains(&format!("-{origin}"))),
                "{names:?}"
            );
        }
        let front = std::fs::read_to_string(sim.join("figures").join("front_alpha.svg")).unwrap();
        assert!(front.contains("evolved members") && front.contains("FROLS path"));
        assert!(front.contains("chosen model ("));
        std::fs::remove_dir_all(&out).unwrap();
    }

    #[test]
    fn wins_counts_runs_with_a_lower_theil() {
        let metrics = |theils: &[f64]| {
            let per_run: Vec<crane_predictor::Metrics> = theils
                .iter()
                .map(|&theil| crane_predictor::Metrics {
                    mse: theil,
                    theil,
                    normalized_mse: theil,
                    r_squared: 1.0 - theil,
                    fit_percent: 100.0 * (1.0 - theil),
                })
                .collect();
            vec![StepMetrics {
                steps: 10,
                output: Output::Sway,
                summary: crane_predictor::MetricsSummary::of(&per_run),
                per_run,
            }]
        };
        let model = metrics(&[0.1, 0.5, 0.2]);
        let arx = metrics(&[0.2, 0.4, 0.2]);
        assert_eq!(wins(&model, &arx, Output::Sway, 10), 1);
        assert_eq!(wins(&model, &arx, Output::Sway, 20), 0);
        assert_eq!(wins(&model, &arx, Output::Position, 10), 0);
    }
}
