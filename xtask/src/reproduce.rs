//! `cargo xtask reproduce`: rebuilds the paper's tables and figures from its built-in plans.
//!
//! For each study (the simulation of §3 and the lab stand of §4, the latter through the stand
//! emulator and the stand adapter) it generates the data set, identifies MGGP models of
//! position and sway with the paper's settings (Tables 2 and 6), fits the ARX baseline
//! (eqs. 13–14) and a degree-3 coupled FROLS baseline (issue 15, `mggp::narx::frols`), scores
//! them 10 and 20 steps ahead on the four test runs, draws Figures 5–18
//! and the Pareto fronts, and writes everything next to the paper's numbers in `REPORT.md`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use crane_model::paper::{Design, SimulationPlan, StandPlan};
use crane_model::{DataSet, Run};
use crane_predictor::export::{self, WeightStyle};
use crane_predictor::identify::{
    FrontMember, StepMetrics, arx_terminals, evaluate, fit_arx, fit_frols_pair,
};
use crane_predictor::identify::{IdentifiedPair, RunWeighting, identify_pair};
use crane_predictor::model_file::{ModelFile, ModelKind, StoredModel, training_bounds};
use crane_predictor::runs::{channel, narx_run, narx_spec};
use crane_predictor::terminals::Coupling;
use crane_predictor::{CraneModel, Identified, IdentifySettings, Output, TerminalConfig, identify};
use mggp::narx::frols::FrolsConfig;
use mggp::narx::{ArxOrders, Predictor};

use crate::paper::{COLUMNS, PaperTables, mean_std};
use crate::plot::{self, Line, Panel};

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

    /// Runs the studies and writes the results folder.
    pub fn run(&self) -> Result<()> {
        let threads = self.threads.unwrap_or_else(|| {
            std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
        });
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .context("cannot start the worker threads")?;
        pool.install(|| self.run_studies(threads))
    }

    fn run_studies(&self, threads: usize) -> Result<()> {
        let started = Instant::now();
        std::fs::create_dir_all(&self.out)
            .with_context(|| format!("cannot create the results folder {}", self.out.display()))?;
        let paper = PaperTables::load()?;
        let studies: Vec<Study> = match self.only {
            Some(s) => vec![s],
            None => vec![Study::Sim, Study::Stand],
        };
        let mut report = String::new();
        writeln!(report, "# Reproduction of the paper's results\n")?;
        writeln!(
            report,
            "Generated by `cargo xtask reproduce{}` — seed {}, data seed {}, {:?} training design, {} worker thread(s), budget: {}.\n",
            if self.quick { " --quick" } else { "" },
            self.seed,
            self.data_seed(),
            self.design,
            threads,
            if self.quick {
                "**quick** (a small GP budget and short runs: a smoke test, not the paper's budget)"
            } else {
                "the paper's (population 200, 100 generations, 2000-sample runs)"
            }
        )?;
        writeln!(
            report,
            "The paper's numbers come from `fixtures/paper/tables.json` ({}). Its \"NMSE\" (eq. 11) is \
             Theil's inequality coefficient, reported here under that name (`theil`); R² is \
             eq. 12. k-step-ahead prediction follows MATLAB's `predict(sys, data, K)` (see \
             `docs/METHOD.md`). Our data are regenerated from the built-in plans, not the \
             paper's recordings, so the comparison is of the method, not of the numbers to \
             the last digit.\n",
            paper.source
        )?;
        for study in studies {
            let section = self.run_study(study, &paper)?;
            report.push_str(&section);
        }
        writeln!(
            report,
            "\n---\nTotal wall time: {:.1} s.",
            started.elapsed().as_secs_f64()
        )?;
        let path = self.out.join("REPORT.md");
        write_atomic(&path, report.as_bytes())?;
        eprintln!(
            "reproduce: wrote {} ({:.1} s)",
            path.display(),
            started.elapsed().as_secs_f64()
        );
        Ok(())
    }

    fn settings(&self, study: Study) -> IdentifySettings {
        let mut s = match study {
            Study::Sim => IdentifySettings::simulation(),
            Study::Stand => IdentifySettings::stand(),
        };
        s.identify.mggp.seed = self.seed;
        if self.no_frols_candidate {
            s.identify.frols_candidate = None;
            s.identify.frols_hybrids = 0;
        }
        if let Some(n) = self.frols_hybrids {
            s.identify.frols_hybrids = n;
        }
        if let Some(w) = self.run_weighting {
            s.set_run_weighting(w);
        }
        if self.quick {
            s.identify.mggp.population_size = 40;
            s.identify.mggp.generations = 6;
            s.identify.lm_iterations = 4;
            s.identify.polish_iterations = 10;
        }
        s
    }

    /// The seed of the data sets.
    fn data_seed(&self) -> u64 {
        self.data_seed.unwrap_or(self.seed)
    }

    fn data(&self, study: Study) -> Result<DataSet> {
        self.data_with_seed(study, self.data_seed())
    }

    fn data_with_seed(&self, study: Study, seed: u64) -> Result<DataSet> {
        let samples = if self.quick { 500 } else { 2000 };
        let data = match study {
            Study::Sim => SimulationPlan {
                samples,
                design: self.design,
                ..SimulationPlan::default()
            }
            .generate(seed),
            Study::Stand => StandPlan {
                samples,
                design: self.design,
                ..StandPlan::default()
            }
            .generate(seed),
        };
        data.with_context(|| format!("generating the {} data set (seed {seed})", study.key()))
    }

    fn run_study(&self, study: Study, paper: &PaperTables) -> Result<String> {
        let key = study.key();
        let dir = self.out.join(key);
        let fig_dir = dir.join("figures");
        std::fs::create_dir_all(&fig_dir)
            .with_context(|| format!("cannot create {}", fig_dir.display()))?;
        let mut timings: Vec<(String, Duration)> = Vec::new();

        let t = Instant::now();
        let data = self.data(study)?;
        data.save(&dir.join("data"))
            .with_context(|| format!("saving the {key} data set"))?;
        let train: Vec<Run> = data.train().cloned().collect();
        let test: Vec<Run> = data.test().cloned().collect();
        // The tables compare row by row, so the plan's test cases must be the paper's.
        let same_cases = test.len() == paper.test_cases.len()
            && test
                .iter()
                .zip(&paper.test_cases)
                .all(|(r, c)| (r.l - c.l).abs() < 1e-9 && (r.m - c.m).abs() < 1e-9);
        if !same_cases {
            bail!(
                "the {key} plan's test runs {:?} are not the paper's test cases {:?}",
                test.iter().map(|r| (r.l, r.m)).collect::<Vec<_>>(),
                paper
                    .test_cases
                    .iter()
                    .map(|c| (c.l, c.m))
                    .collect::<Vec<_>>()
            );
        }
        stage(
            key,
            "data set",
            &mut timings,
            t,
            &format!("{} train + {} test runs", train.len(), test.len()),
        );

        let settings = self.settings(study);
        let orders = study.arx_orders();
        let arx_config = arx_terminals(orders);
        let mut fits: Vec<OutputFit> = Vec::new();
        for output in Output::ALL {
            let t = Instant::now();
            let label = format!("MGGP {output}");
            let mut progress = progress_line(key, "MGGP");
            let identified = identify(&train, &[], output, &settings, Some(&mut progress))
                .with_context(|| format!("identifying the {key} {output} model"))?;
            stage(
                key,
                &label,
                &mut timings,
                t,
                &format!(
                    "front of {}, chosen complexity {}",
                    identified.front.len(),
                    identified.chosen().complexity
                ),
            );
            let t = Instant::now();
            let arx = fit_arx(&train, output, orders)
                .with_context(|| format!("fitting the {key} {output} ARX model"))?;
            stage(
                key,
                &format!("ARX {output}"),
                &mut timings,
                t,
                "least squares",
            );
            let t = Instant::now();
            let mggp_metrics = evaluate(
                &[&identified.chosen().model],
                &settings.terminals,
                &test,
                &STEPS,
            )?;
            let arx_metrics = evaluate(&[&arx], &arx_config, &test, &STEPS)?;
            stage(
                key,
                &format!("evaluate {output}"),
                &mut timings,
                t,
                "10 and 20 steps ahead",
            );
            fits.push(OutputFit {
                output,
                identified,
                arx,
                mggp_metrics,
                arx_metrics,
            });
        }

        let t = Instant::now();
        let frols = fit_frols_baseline(&train, &settings.terminals)
            .with_context(|| format!("fitting the {key} FROLS models"))?;
        let frols_fit_time = t.elapsed();
        stage(
            key,
            "FROLS coupled (both outputs)",
            &mut timings,
            t,
            &format!(
                "degree {}, AIC over at most {} terms: {} and {} terms kept",
                frols.config.degree, frols.config.max_terms, frols.terms[0], frols.terms[1]
            ),
        );
        let t = Instant::now();
        let frols = FrolsFit {
            metrics: evaluate(
                &[&frols.models[0], &frols.models[1]],
                &frols.terminals,
                &test,
                &STEPS,
            )?,
            fit_time: frols_fit_time,
            ..frols
        };
        stage(
            key,
            "evaluate FROLS",
            &mut timings,
            t,
            "10 and 20 steps ahead",
        );

        let coupled = if self.no_coupled {
            None
        } else {
            let t = Instant::now();
            let mut cs = settings.clone();
            cs.terminals.coupling = Coupling::Coupled;
            let mut progress = progress_line(key, "coupled MGGP");
            let pair = identify_pair(&train, &[], &cs, Some(&mut progress))
                .with_context(|| format!("identifying the {key} coupled models"))?;
            let metrics = evaluate(
                &[&pair.models[0], &pair.models[1]],
                &cs.terminals,
                &test,
                &STEPS,
            )?;
            stage(
                key,
                "coupled MGGP (both outputs)",
                &mut timings,
                t,
                "position, sway with that partner, position again, joint polish",
            );
            Some(CoupledFit {
                settings: cs,
                pair,
                metrics,
            })
        };

        let t = Instant::now();
        let fresh = self.fresh_inputs(
            study,
            &settings,
            &arx_config,
            &fits,
            &frols,
            coupled.as_ref(),
        )?;
        stage(
            key,
            "fresh test inputs",
            &mut timings,
            t,
            &format!(
                "{} runs from {} more data sets",
                fresh.runs,
                fresh.seeds.len()
            ),
        );

        let t = Instant::now();
        self.figures(
            study,
            &fig_dir,
            &test,
            &settings.terminals,
            &arx_config,
            &fits,
        )?;
        stage(key, "figures", &mut timings, t, "SVG + PNG");

        let t = Instant::now();
        self.save_models(&dir, &train, &settings, &arx_config, &fits)?;
        if let Some(c) = &coupled {
            let file = ModelFile {
                kind: ModelKind::Mggp,
                terminal_config: c.settings.terminals.clone(),
                models: c
                    .pair
                    .models
                    .iter()
                    .map(|m| StoredModel {
                        model: m.clone(),
                        metrics: Default::default(),
                    })
                    .collect(),
                settings: serde_json::to_value(&c.settings)?,
                divergence_bounds: Some(training_bounds(&c.settings.terminals, &train)?),
                divergence_factor: c.settings.identify.horizon.divergence_factor,
            };
            file.save(&dir.join("mggp-coupled.model.json"))?;
        }
        let file = ModelFile {
            kind: ModelKind::Frols,
            terminal_config: frols.terminals.clone(),
            models: frols
                .models
                .iter()
                .map(|m| StoredModel {
                    model: m.clone(),
                    metrics: frols
                        .metrics
                        .iter()
                        .filter(|x| x.output == m.output())
                        .map(|x| (format!("test_theil_{}", x.steps), x.summary.mean.theil))
                        .collect(),
                })
                .collect(),
            settings: serde_json::to_value(&frols.config)?,
            divergence_bounds: Some(training_bounds(&frols.terminals, &train)?),
            divergence_factor: settings.identify.horizon.divergence_factor,
        };
        file.save(&dir.join("frols-coupled.model.json"))?;
        stage(key, "model files", &mut timings, t, "JSON");

        let mut text = section(
            study,
            paper,
            &settings,
            &data,
            (&fits, &frols),
            &timings,
            self,
        )?;
        if let Some(c) = &coupled {
            text.push_str(&coupled_section(study, &fits, &frols, c, &fresh)?);
        }
        text.push_str(&fresh_section(&fits, coupled.as_ref(), &fresh)?);
        Ok(text)
    }

    /// The data seeds of the fresh test inputs.
    fn fresh_seeds(&self) -> Vec<u64> {
        let n = if self.quick {
            FRESH_SETS_QUICK
        } else {
            FRESH_SETS
        };
        (1..=n as u64)
            .map(|i| {
                self.data_seed()
                    .wrapping_add(i.wrapping_mul(FRESH_SEED_STRIDE))
            })
            .collect()
    }

    /// Scores the chosen models and the ARX baseline on the test runs of more data sets of
    /// the same plan: the same four test cases, each set with its own input sequence. The
    /// paper's four test runs share one input, so one realisation decides its tables; the
    /// fresh sets show how much of a gap is that realisation.
    fn fresh_inputs(
        &self,
        study: Study,
        settings: &IdentifySettings,
        arx_config: &TerminalConfig,
        fits: &[OutputFit],
        frols: &FrolsFit,
        coupled: Option<&CoupledFit>,
    ) -> Result<FreshEval> {
        let seeds = self.fresh_seeds();
        let mut runs: Vec<Run> = Vec::new();
        for &seed in &seeds {
            runs.extend(self.data_with_seed(study, seed)?.test().cloned());
        }
        let mut eval = FreshEval {
            seeds,
            runs: runs.len(),
            mggp: Vec::new(),
            arx: Vec::new(),
            coupled: Vec::new(),
            frols: evaluate(
                &[&frols.models[0], &frols.models[1]],
                &frols.terminals,
                &runs,
                &STEPS,
            )?,
        };
        for fit in fits {
            eval.mggp.extend(evaluate(
                &[&fit.identified.chosen().model],
                &settings.terminals,
                &runs,
                &STEPS,
            )?);
            eval.arx
                .extend(evaluate(&[&fit.arx], arx_config, &runs, &STEPS)?);
        }
        if let Some(c) = coupled {
            eval.coupled = evaluate(
                &[&c.pair.models[0], &c.pair.models[1]],
                &c.settings.terminals,
                &runs,
                &STEPS,
            )?;
        }
        Ok(eval)
    }

    fn save_models(
        &self,
        dir: &Path,
        train: &[Run],
        settings: &IdentifySettings,
        arx_config: &TerminalConfig,
        fits: &[OutputFit],
    ) -> Result<()> {
        let stored = |model: &CraneModel, metrics: &[StepMetrics]| StoredModel {
            model: model.clone(),
            metrics: metrics
                .iter()
                .map(|m| (format!("test_theil_{}", m.steps), m.summary.mean.theil))
                .collect(),
        };
        let mggp = ModelFile {
            kind: ModelKind::Mggp,
            terminal_config: settings.terminals.clone(),
            models: fits
                .iter()
                .map(|f| stored(&f.identified.chosen().model, &f.mggp_metrics))
                .collect(),
            settings: serde_json::to_value(settings)?,
            divergence_bounds: Some(training_bounds(&settings.terminals, train)?),
            divergence_factor: settings.identify.horizon.divergence_factor,
        };
        mggp.save(&dir.join("mggp.model.json"))?;
        let arx = ModelFile {
            kind: ModelKind::Arx,
            terminal_config: arx_config.clone(),
            models: fits
                .iter()
                .map(|f| stored(&f.arx, &f.arx_metrics))
                .collect(),
            settings: serde_json::Value::Null,
            divergence_bounds: Some(training_bounds(arx_config, train)?),
            divergence_factor: settings.identify.horizon.divergence_factor,
        };
        arx.save(&dir.join("arx.model.json"))?;
        Ok(())
    }

    fn figures(
        &self,
        study: Study,
        dir: &Path,
        test: &[Run],
        mggp_terms: &TerminalConfig,
        arx_terms: &TerminalConfig,
        fits: &[OutputFit],
    ) -> Result<()> {
        let (mggp_figs, arx_figs) = study.figure_numbers();
        for (i, run) in test.iter().enumerate() {
            let case = format!("l{}_m{}", run.l, run.m);
            for (kind, terms, numbers) in [
                ("mggp", mggp_terms, &mggp_figs),
                ("arx", arx_terms, &arx_figs),
            ] {
                let mut series: Vec<[Vec<f64>; 3]> = Vec::new();
                for fit in fits {
                    let model = if kind == "mggp" {
                        &fit.identified.chosen().model
                    } else {
                        &fit.arx
                    };
                    let measured = measured(run, fit.output);
                    let mut lines = [measured.clone(), Vec::new(), Vec::new()];
                    for (j, &k) in STEPS.iter().enumerate() {
                        lines[j + 1] = k_step_series(model, terms, run, k)?;
                    }
                    series.push(lines);
                }
                let panels: Vec<Panel<'_>> = fits
                    .iter()
                    .zip(&series)
                    .map(|(fit, lines)| Panel {
                        title: format!("{} ({})", fit.output, kind.to_uppercase()),
                        y_label: match fit.output {
                            Output::Position => "x [m]",
                            Output::Sway => "α [rad]",
                        },
                        lines: vec![
                            Line {
                                label: "measured",
                                values: &lines[0],
                                colour: 0,
                            },
                            Line {
                                label: "10 steps ahead",
                                values: &lines[1],
                                colour: 1,
                            },
                            Line {
                                label: "20 steps ahead",
                                values: &lines[2],
                                colour: 2,
                            },
                        ],
                    })
                    .collect();
                let stem = match numbers[i] {
                    Some(n) => dir.join(format!("fig{n:02}_{kind}_{case}")),
                    None => dir.join(format!("extra_{kind}_{case}")),
                };
                let title = format!(
                    "{} — {} model, l = {} m, m = {} kg",
                    study.key(),
                    kind.to_uppercase(),
                    run.l,
                    run.m
                );
                plot::time_series(&stem, &title, run.ts, &panels)?;
            }
        }
        for fit in fits {
            let points: Vec<(f64, f64)> = fit
                .identified
                .front
                .iter()
                .map(|m| (m.complexity as f64, m.horizon_mse))
                .collect();
            plot::pareto_front(
                &dir.join(format!("front_{}", fit.output.symbol())),
                &format!("{} {}: Pareto front", study.key(), fit.output),
                &points,
                Some(fit.identified.chosen),
                "horizon MSE (eq. 4, training)",
            )?;
        }
        Ok(())
    }
}

/// One output's results.
struct OutputFit {
    output: Output,
    identified: Identified,
    arx: CraneModel,
    mggp_metrics: Vec<StepMetrics>,
    arx_metrics: Vec<StepMetrics>,
}

/// A progress callback printing a line at most every 5 s and after the last generation.
fn progress_line<'a>(
    key: &'a str,
    what: &'a str,
) -> impl FnMut(&crane_predictor::identify::Progress) + 'a {
    let mut last = Instant::now();
    move |p| {
        if last.elapsed() > Duration::from_secs(5) || p.generation + 1 == p.generations {
            eprintln!(
                "  [{key}] {what} {}: generation {}/{}, best error {:.3e}, front {}",
                p.output,
                p.generation + 1,
                p.generations,
                p.best_error,
                p.front_size
            );
            last = Instant::now();
        }
    }
}

/// How many more data sets give fresh test inputs (full budget, `--quick`).
const FRESH_SETS: usize = 8;
const FRESH_SETS_QUICK: usize = 2;
/// Fresh set `i` has data seed `seed + i·stride` (the golden ratio of 2⁶⁴: far from the
/// seed and from each other).
const FRESH_SEED_STRIDE: u64 = 0x9E37_79B9_7F4A_7C15;

/// The chosen models and the ARX baseline on the test runs of fresh data sets.
struct FreshEval {
    seeds: Vec<u64>,
    runs: usize,
    mggp: Vec<StepMetrics>,
    arx: Vec<StepMetrics>,
    coupled: Vec<StepMetrics>,
    /// The FROLS coupled baseline.
    frols: Vec<StepMetrics>,
}

/// The FROLS baseline of one study: a degree-3 polynomial NARX model of each output over the
/// study's regressors, coupled (issue 15), its terms chosen by forward orthogonal regression.
struct FrolsFit {
    config: FrolsConfig,
    /// The study's terminal set, coupled.
    terminals: TerminalConfig,
    /// Position, then sway.
    models: Vec<CraneModel>,
    /// Kept terms of position and sway (the constant included).
    terms: [usize; 2],
    /// On the study's test runs.
    metrics: Vec<StepMetrics>,
    fit_time: Duration,
}

/// Fits the FROLS baseline on the training runs with the default settings (degree 3, AIC
/// over a path of at most 30 terms, constant candidate) over `terminals`' regressors made
/// coupled, and wraps its models as [`CraneModel`]s so the same evaluation code scores it.
fn fit_frols_baseline(train: &[Run], terminals: &TerminalConfig) -> Result<FrolsFit> {
    let mut terminals = terminals.clone();
    terminals.coupling = Coupling::Coupled;
    let config = FrolsConfig::default();
    let models = fit_frols_pair(train, &terminals, &config)?;
    let terms = [0, 1].map(|i| models[i].genes().len() + usize::from(models[i].bias() != 0.0));
    let models = models.to_vec();
    Ok(FrolsFit {
        config,
        terminals,
        models,
        terms,
        metrics: Vec::new(),
        fit_time: Duration::ZERO,
    })
}

/// Of the runs, how many the model predicts better than ARX (lower Theil), `k` steps ahead.
fn wins(model: &[StepMetrics], arx: &[StepMetrics], output: Output, k: usize) -> usize {
    let (Some(model), Some(arx)) = (at(model, output, k), at(arx, output, k)) else {
        return 0;
    };
    model
        .per_run
        .iter()
        .zip(&arx.per_run)
        .filter(|(a, b)| a.theil < b.theil)
        .count()
}

/// The REPORT.md part on the fresh test inputs.
fn fresh_section(
    fits: &[OutputFit],
    coupled: Option<&CoupledFit>,
    fresh: &FreshEval,
) -> Result<String> {
    let mut s = String::new();
    writeln!(s, "\n### Fresh test inputs\n")?;
    writeln!(
        s,
        "The same models, ARX and FROLS baselines on the test runs of {} more data sets of this plan \
         (data seeds `data seed + i·0x9E3779B97F4A7C15`, i = 1..{}): the paper's four test cases, each \
         set driven by its own input sequence, {} runs in all. The four test runs above share one \
         input, so that one realisation decides the tables; these show what a gap is worth. Mean \
         Theil coefficient over the runs, ratio = ARX / model, and in how many runs the model \
         beats ARX:\n",
        fresh.seeds.len(),
        fresh.seeds.len(),
        fresh.runs
    )?;
    write!(
        s,
        "| output | steps | ARX | MGGP uncoupled | ratio | beats ARX |"
    )?;
    if coupled.is_some() {
        write!(s, " MGGP coupled | ratio | beats ARX |")?;
    }
    writeln!(s, " FROLS coupled | ratio | beats ARX |")?;
    writeln!(
        s,
        "|---|---:|---:|---:|---:|---:|{}---:|---:|---:|",
        if coupled.is_some() {
            "---:|---:|---:|"
        } else {
            ""
        }
    )?;
    for fit in fits {
        for k in STEPS {
            let arx = mean_theil(&fresh.arx, fit.output, k);
            let unc = mean_theil(&fresh.mggp, fit.output, k);
            write!(
                s,
                "| {} | {k} | {} | {} | {:.2} | {} of {} |",
                fit.output,
                fmt_num(arx),
                fmt_num(unc),
                arx / unc,
                wins(&fresh.mggp, &fresh.arx, fit.output, k),
                fresh.runs
            )?;
            if coupled.is_some() {
                let cou = mean_theil(&fresh.coupled, fit.output, k);
                write!(
                    s,
                    " {} | {:.2} | {} of {} |",
                    fmt_num(cou),
                    arx / cou,
                    wins(&fresh.coupled, &fresh.arx, fit.output, k),
                    fresh.runs
                )?;
            }
            let fro = mean_theil(&fresh.frols, fit.output, k);
            writeln!(
                s,
                " {} | {:.2} | {} of {} |",
                fmt_num(fro),
                arx / fro,
                wins(&fresh.frols, &fresh.arx, fit.output, k),
                fresh.runs
            )?;
        }
    }
    Ok(s)
}

/// The coupled pair of one study (beyond the paper).
struct CoupledFit {
    settings: IdentifySettings,
    pair: IdentifiedPair,
    metrics: Vec<StepMetrics>,
}

/// The metrics of `output` at `steps` ahead, if evaluated.
fn at(metrics: &[StepMetrics], output: Output, steps: usize) -> Option<&StepMetrics> {
    metrics
        .iter()
        .find(|m| m.output == output && m.steps == steps)
}

fn mean_theil(metrics: &[StepMetrics], output: Output, steps: usize) -> f64 {
    at(metrics, output, steps).map_or(f64::NAN, |m| m.summary.mean.theil)
}

/// The accuracy targets of issue #7 on the simulation plan: `(setting, output, steps,
/// required ARX/MGGP ratio of the mean Theil)`.
const TARGETS: [(&str, Output, usize, f64); 8] = [
    ("uncoupled", Output::Position, 10, 1.0),
    ("uncoupled", Output::Position, 20, 1.0),
    ("uncoupled", Output::Sway, 10, 4.0),
    ("uncoupled", Output::Sway, 20, 4.0),
    ("coupled", Output::Position, 10, 6.0),
    ("coupled", Output::Position, 20, 3.0),
    ("coupled", Output::Sway, 10, 30.0),
    ("coupled", Output::Sway, 20, 45.0),
];

/// What joins the final fronts besides the evolved members, for the settings line.
fn candidates_phrase(c: &mggp::narx::identify::IdentifyConfig) -> String {
    match &c.frols_candidate {
        None => "no FROLS candidate in the final fronts".into(),
        Some(f) => format!(
            "the polished degree-{} FROLS model and {} hybrid(s) of its terms with evolved \
             genes in the final fronts (`docs/METHOD.md` §3, items 5 and 6)",
            f.degree, c.frols_hybrids
        ),
    }
}

/// The REPORT.md part on the coupled models and, for the simulation, the accuracy targets.
fn coupled_section(
    study: Study,
    fits: &[OutputFit],
    frols: &FrolsFit,
    c: &CoupledFit,
    fresh: &FreshEval,
) -> Result<String> {
    let mut s = String::new();
    writeln!(s, "\n### Beyond the paper: coupled models\n")?;
    writeln!(
        s,
        "Both models see the lags of both outputs (`u(k-{}..)`, `x` and `alpha` lags {:?}) and are \
         iterated jointly, each feeding its prediction back into the other. Position is \
         identified first with the linear least-squares sway model as its partner, only to \
         serve as sway's partner; then sway, scored with that position model; then position \
         again, scored with sway's evolved choice (the chosen sway model unless the FROLS \
         model or a hybrid is chosen: their 30-odd genes make that evolution about 50 % slower); \
         then both chosen models are refined jointly on the horizon objective. Same budget and seed as above; at most {} genes per evolved \
         model (the FROLS candidate and its hybrids have more).\n",
        c.settings
            .terminals
            .input_lags
            .first()
            .copied()
            .unwrap_or(0),
        c.settings.terminals.output_lags,
        c.settings.identify.mggp.max_genes
    )?;
    for (id, m) in [&c.pair.position, &c.pair.sway].iter().zip(&c.pair.models) {
        let tm = &id.timings;
        writeln!(
            s,
            "**{}** — {} genes, complexity {} (evolution {:.1} s, polish {:.1} s, LM thread time \
             {:.1} s, screening thread time {:.1} s, {} scored, {} reused, {} refined):\n\n```text\n{}\n```\n",
            id.output,
            m.genes().len(),
            m.complexity(),
            tm.evolution.as_secs_f64(),
            tm.polish.as_secs_f64(),
            tm.lm_thread_time.as_secs_f64(),
            tm.horizon_thread_time.as_secs_f64(),
            tm.candidates,
            tm.reused,
            tm.refined,
            export::text(m)
        )?;
    }
    writeln!(
        s,
        "Joint refinement: {:.1} s.\n",
        c.pair.joint_polish.as_secs_f64()
    )?;
    writeln!(
        s,
        "Mean Theil coefficient over the test runs (ratio = ARX / model; higher is better):\n\n\
         | output | steps | ARX | MGGP uncoupled | ratio | MGGP coupled | ratio | FROLS coupled | ratio |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|"
    )?;
    for fit in fits {
        for k in STEPS {
            let arx = mean_theil(&fit.arx_metrics, fit.output, k);
            let unc = mean_theil(&fit.mggp_metrics, fit.output, k);
            let cou = mean_theil(&c.metrics, fit.output, k);
            let fro = mean_theil(&frols.metrics, fit.output, k);
            writeln!(
                s,
                "| {} | {k} | {} | {} | {:.2} | {} | {:.2} | {} | {:.2} |",
                fit.output,
                fmt_num(arx),
                fmt_num(unc),
                arx / unc,
                fmt_num(cou),
                arx / cou,
                fmt_num(fro),
                arx / fro
            )?;
        }
    }
    if study == Study::Sim {
        writeln!(
            s,
            "\n**Accuracy targets** (issue #7; ratio = ARX / model of the mean Theil; the FROLS \
             columns are the degree-3 coupled polynomial NARX above, the classical baseline the \
             targets were set against, measured here on the same runs):\n\n\
             | setting | output | steps | required ratio | measured ratio | met | on fresh inputs | FROLS ratio | FROLS on fresh inputs |\n|---|---|---:|---:|---:|---|---:|---:|---:|"
        )?;
        for (setting, output, k, need) in TARGETS {
            let Some(fit) = fits.iter().find(|f| f.output == output) else {
                continue;
            };
            let arx = mean_theil(&fit.arx_metrics, output, k);
            let ours = if setting == "coupled" {
                mean_theil(&c.metrics, output, k)
            } else {
                mean_theil(&fit.mggp_metrics, output, k)
            };
            let ratio = arx / ours;
            let fresh_ratio = mean_theil(&fresh.arx, output, k)
                / if setting == "coupled" {
                    mean_theil(&fresh.coupled, output, k)
                } else {
                    mean_theil(&fresh.mggp, output, k)
                };
            let frols_ratio = arx / mean_theil(&frols.metrics, output, k);
            let frols_fresh =
                mean_theil(&fresh.arx, output, k) / mean_theil(&fresh.frols, output, k);
            writeln!(
                s,
                "| {setting} | {output} | {k} | ≥ {need} | {ratio:.2} | {} | {fresh_ratio:.2} | \
                 {frols_ratio:.2} | {frols_fresh:.2} |",
                if ratio >= need { "yes" } else { "no" }
            )?;
        }
    }
    Ok(s)
}

/// Usage of the `reproduce` command.
pub const USAGE: &str = "usage: cargo xtask reproduce [--quick] [--seed N] [--data-seed N] [--design maximin|plain] [--out DIR] [--only sim|stand] [--threads N] [--no-coupled] [--no-frols-candidate] [--frols-hybrids N] [--run-weighting pooled|balanced]";

fn stage(study: &str, name: &str, timings: &mut Vec<(String, Duration)>, t: Instant, what: &str) {
    let d = t.elapsed();
    eprintln!("[{study}] {name}: {what} ({:.2} s)", d.as_secs_f64());
    timings.push((name.to_string(), d));
}

fn measured(run: &Run, output: Output) -> Vec<f64> {
    match output {
        Output::Position => run.x.clone(),
        Output::Sway => run.alpha.clone(),
    }
}

/// The k-step-ahead series of one model on a run, aligned with the run's samples (NaN where
/// there is not enough history).
fn k_step_series(
    model: &CraneModel,
    terms: &TerminalConfig,
    run: &Run,
    k: usize,
) -> Result<Vec<f64>> {
    let spec = narx_spec(terms)?;
    let nrun = narx_run(run, terms)?;
    let predictor = Predictor::single(&spec, channel(model.output()), model.model())?;
    let series = predictor.k_step(&nrun, k)?;
    let mut out = vec![f64::NAN; run.x.len()];
    for (i, v) in series.values[0].iter().enumerate() {
        out[series.first + i] = *v;
    }
    Ok(out)
}

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename, so a
/// reader never sees half a report.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    crane_model::write_atomic(path, bytes).with_context(|| format!("writing {}", path.display()))
}

fn fmt_num(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e4).contains(&a) {
        format!("{v:.4e}")
    } else {
        format!("{v:.4}")
    }
}

fn metric(m: &mggp::narx::Metrics, name: &str) -> f64 {
    if name == "theil" {
        m.theil
    } else {
        m.r_squared
    }
}

/// The REPORT.md section of one study.
fn section(
    study: Study,
    paper: &PaperTables,
    settings: &IdentifySettings,
    data: &DataSet,
    (fits, frols): (&[OutputFit], &FrolsFit),
    timings: &[(String, Duration)],
    opts: &Reproduce,
) -> Result<String> {
    let mut s = String::new();
    let p = paper.study(study.key());
    let (t_weights, t_arx, t_stats) = study.tables();
    writeln!(s, "\n## {}\n", study.title())?;
    writeln!(
        s,
        "Data set `{}`: {} training and {} test runs of {} samples (ts = {} s), saved in `{}/data/`. \
         Test cases (l, m): {}.\n",
        data.name,
        data.train().count(),
        data.test().count(),
        data.train().next().map_or(0, |r| r.x.len()),
        data.train().next().map_or(f64::NAN, |r| r.ts),
        study.key(),
        data.test()
            .map(|r| format!("({} m, {} kg)", r.l, r.m))
            .collect::<Vec<_>>()
            .join(", ")
    )?;
    let t = &settings.terminals;
    writeln!(
        s,
        "Settings: population {}, {} generations, max {} genes, tournament {}, high-level \
         crossover {}, mutation {}, horizon P = {}, input lags {:?}, output lags {:?}, \
         {:?}, LM iterations {} during evolution (for at most {} candidates per generation, \
         filter: {}) and {} in the final polish, Jacobian {:?}, run weighting {:?}, choice \
         rule {:?} (`docs/METHOD.md` §3), {}, seed {}.\n",
        settings.identify.mggp.population_size,
        settings.identify.mggp.generations,
        settings.identify.mggp.max_genes,
        settings.identify.mggp.tournament_size,
        settings.identify.mggp.high_level_crossover,
        settings.identify.mggp.mutation,
        settings.horizon(),
        t.input_lags,
        t.output_lags,
        t.coupling,
        settings.identify.lm_iterations,
        settings.identify.refine_per_generation,
        settings.identify.filter,
        settings.identify.polish_iterations,
        settings.identify.horizon.jacobian,
        settings.identify.run_weighting,
        settings.identify.selection,
        candidates_phrase(&settings.identify),
        opts.seed
    )?;

    writeln!(s, "### Time per stage\n\n| stage | seconds |\n|---|---:|")?;
    for (name, d) in timings {
        writeln!(s, "| {name} | {:.2} |", d.as_secs_f64())?;
    }
    writeln!(
        s,
        "\nWhere the time of each MGGP fit went (wall seconds; the fitness phase holds the \
         horizon-objective scoring and the LM refinements, whose thread times are summed over \
         the worker threads):\n\n\
         | output | evolution | one-step (genes + LS) | fitness | ↳ scoring thread time | ↳ LM thread time | selection | variation | polish | scored | reused | refined |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    )?;
    for fit in fits {
        let tm = &fit.identified.timings;
        let p = &tm.phases;
        writeln!(
            s,
            "| {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {} | {} | {} |",
            fit.output,
            tm.evolution.as_secs_f64(),
            p.one_step.as_secs_f64(),
            p.fitness.as_secs_f64(),
            tm.horizon_thread_time.as_secs_f64(),
            tm.lm_thread_time.as_secs_f64(),
            p.selection.as_secs_f64(),
            p.variation.as_secs_f64(),
            tm.polish.as_secs_f64(),
            tm.candidates,
            tm.reused,
            tm.refined
        )?;
    }
    writeln!(s)?;

    let eq_numbers = match study {
        Study::Sim => (15, 16),
        Study::Stand => (17, 18),
    };
    writeln!(
        s,
        "\n### Chosen equations (paper: eqs. {} and {}) and weights (Table {t_weights})\n",
        eq_numbers.0, eq_numbers.1
    )?;
    for fit in fits {
        let chosen = fit.identified.chosen();
        let (paper_eq, paper_w) = match fit.output {
            Output::Position => (&p.equations.x, &p.mggp_weights.x),
            Output::Sway => (&p.equations.alpha, &p.mggp_weights.alpha),
        };
        writeln!(
            s,
            "**{}** — complexity {}, training one-step MSE {}, training horizon MSE {}.\n",
            fit.output,
            chosen.complexity,
            fmt_num(chosen.one_step_mse),
            fmt_num(chosen.horizon_mse)
        )?;
        writeln!(s, "```text\n{}\n```\n", export::text(&chosen.model))?;
        writeln!(
            s,
            "```latex\n{}\n```\n",
            export::latex(&chosen.model, WeightStyle::Symbolic)
        )?;
        writeln!(s, "| weight | ours | paper |\n|---|---:|---:|")?;
        writeln!(s, "| θ0 (bias) | {} | — |", fmt_num(chosen.model.bias()))?;
        let n = chosen.model.weights().len().max(paper_w.len());
        for i in 0..n {
            let ours = chosen
                .model
                .weights()
                .get(i)
                .map_or("—".into(), |w| fmt_num(*w));
            let theirs = paper_w.get(i).map_or("—".into(), |w| fmt_num(*w));
            writeln!(s, "| θ{} | {ours} | {theirs} |", i + 1)?;
        }
        writeln!(
            s,
            "\nThe paper's equation: `{paper_eq}`. The structures differ (each run of GP finds its own), so the weights are listed side by side, not differenced.\n"
        )?;
        front_table(&mut s, &fit.identified.front, fit.identified.chosen)?;
    }

    writeln!(s, "\n### ARX coefficients (Table {t_arx})\n")?;
    writeln!(
        s,
        "| output | coefficient | ours | paper | difference |\n|---|---|---:|---:|---:|"
    )?;
    for fit in fits {
        let pa = match fit.output {
            Output::Position => &p.arx.x,
            Output::Sway => &p.arx.alpha,
        };
        // Genes are single terminals in order: input lags, then output lags.
        let theirs = [pa.b1, pa.b2, pa.a1, pa.a2];
        let names = ["b1", "b2", "a1", "a2"];
        let weights = fit.arx.weights();
        for (i, name) in names.iter().enumerate() {
            let ours = weights.get(i).copied().unwrap_or(f64::NAN);
            writeln!(
                s,
                "| {} | {name} | {} | {} | {} |",
                fit.output,
                fmt_num(ours),
                fmt_num(theirs[i]),
                fmt_num(ours - theirs[i])
            )?;
        }
        if fit.arx.bias() != 0.0 {
            writeln!(
                s,
                "| {} | bias | {} | — | — |",
                fit.output,
                fmt_num(fit.arx.bias())
            )?;
        }
    }
    writeln!(
        s,
        "\nOur ARX terms: {}.\n",
        fits.iter()
            .map(|f| format!("`{}`", export::text(&f.arx)))
            .collect::<Vec<_>>()
            .join("; ")
    )?;

    writeln!(
        s,
        "\n### Prediction statistics on the test runs (Table {t_stats})\n"
    )?;
    writeln!(
        s,
        "Each cell: ours / paper (Δ = ours − paper). The FROLS columns are ours only (the \
         paper has no such baseline): a degree-3 polynomial NARX model of each output over the \
         coupled regressors of these settings (`u`, `x` and `alpha` lags and the run \
         constants), its terms chosen by forward orthogonal regression with the error \
         reduction ratio and AIC over a path of at most {} terms ({} and {} kept, fitted in \
         {:.2} s on the training runs), least-squares weights, both outputs iterated jointly \
         (`mggp::narx::frols`).\n",
        frols.config.max_terms,
        frols.terms[0],
        frols.terms[1],
        frols.fit_time.as_secs_f64()
    )?;
    for fit in fits {
        let stats = match fit.output {
            Output::Position => &p.statistics.x,
            Output::Sway => &p.statistics.alpha,
        };
        for (metric_name, paper_cols) in [("theil", &stats.nmse), ("R²", &stats.r2)] {
            writeln!(
                s,
                "**{} — {}**\n\n| case | MGGP 10 | ARX 10 | MGGP 20 | ARX 20 | FROLS 10 | FROLS 20 |\n|---|---|---|---|---|---|---|",
                fit.output,
                if metric_name == "theil" {
                    "Theil (the paper's NMSE)"
                } else {
                    "R²"
                }
            )?;
            let ours_col = |col: &str| -> &StepMetrics {
                let (metrics, k) = match col {
                    "mggp_10" => (&fit.mggp_metrics, 10),
                    "arx_10" => (&fit.arx_metrics, 10),
                    "mggp_20" => (&fit.mggp_metrics, 20),
                    _ => (&fit.arx_metrics, 20),
                };
                metrics
                    .iter()
                    .find(|m| m.steps == k)
                    .expect("both steps evaluated")
            };
            let frols_col =
                |k: usize| at(&frols.metrics, fit.output, k).expect("both steps evaluated");
            let ncases = data.test().count();
            let mut ours_all: Vec<Vec<f64>> = vec![Vec::new(); COLUMNS.len()];
            let mut frols_all: Vec<Vec<f64>> = vec![Vec::new(); STEPS.len()];
            for (i, run) in data.test().enumerate() {
                let mut row = format!("| l = {} m, m = {} kg |", run.l, run.m);
                for (c, col) in COLUMNS.iter().enumerate() {
                    let ours = metric(&ours_col(col).per_run[i], metric_name);
                    ours_all[c].push(ours);
                    let theirs = paper_cols[*col].get(i).copied().unwrap_or(f64::NAN);
                    write!(
                        row,
                        " {} / {} (Δ {}) |",
                        fmt_num(ours),
                        fmt_num(theirs),
                        fmt_num(ours - theirs)
                    )?;
                }
                for (c, &k) in STEPS.iter().enumerate() {
                    let v = metric(&frols_col(k).per_run[i], metric_name);
                    frols_all[c].push(v);
                    write!(row, " {} |", fmt_num(v))?;
                }
                writeln!(s, "{row}")?;
            }
            let mut row = String::from("| mean ± std |");
            for (c, col) in COLUMNS.iter().enumerate() {
                let (m, sd) = mean_std(&ours_all[c]);
                let (pm, psd) = mean_std(&paper_cols[*col][..ncases.min(paper_cols[*col].len())]);
                write!(
                    row,
                    " {} ± {} / {} ± {} |",
                    fmt_num(m),
                    fmt_num(sd),
                    fmt_num(pm),
                    fmt_num(psd)
                )?;
            }
            for v in &frols_all {
                let (m, sd) = mean_std(v);
                write!(row, " {} ± {} |", fmt_num(m), fmt_num(sd))?;
            }
            writeln!(s, "{row}\n")?;
        }
        // The ratio the paper's headline rests on: how much better than ARX.
        let ratio = |k: usize| {
            let ours = fit
                .mggp_metrics
                .iter()
                .find(|m| m.steps == k)
                .map(|m| m.summary.mean.theil);
            let arx = fit
                .arx_metrics
                .iter()
                .find(|m| m.steps == k)
                .map(|m| m.summary.mean.theil);
            match (ours, arx) {
                (Some(o), Some(a)) if o > 0.0 => a / o,
                _ => f64::NAN,
            }
        };
        let paper_ratio = |k: &str| {
            let (m, _) = mean_std(&stats.nmse[&format!("mggp_{k}")]);
            let (a, _) = mean_std(&stats.nmse[&format!("arx_{k}")]);
            a / m
        };
        writeln!(
            s,
            "ARX / MGGP mean Theil ratio for {}: ours {:.2} (10 steps), {:.2} (20 steps); paper {:.2}, {:.2}.\n",
            fit.output,
            ratio(10),
            ratio(20),
            paper_ratio("10"),
            paper_ratio("20")
        )?;
        let frols_ratio = |k: usize| {
            mean_theil(&fit.arx_metrics, fit.output, k) / mean_theil(&frols.metrics, fit.output, k)
        };
        writeln!(
            s,
            "ARX / FROLS mean Theil ratio for {}: {:.2} (10 steps), {:.2} (20 steps).\n",
            fit.output,
            frols_ratio(10),
            frols_ratio(20)
        )?;
    }
    writeln!(
        s,
        "### Figures\n\nIn `{0}/figures/`: `figNN_mggp_*` and `figNN_arx_*` are the paper's Figures {1} \
         (10- and 20-step-ahead predictions against the measured position and sway of each \
         test case; `extra_*` are the cases the paper shows for MGGP only), and `front_x`, \
         `front_alpha` the Pareto fronts (chosen model circled). Each as SVG and PNG.\n",
        study.key(),
        match study {
            Study::Sim => "5–10",
            Study::Stand => "13–18",
        }
    )?;
    Ok(s)
}

fn front_table(s: &mut String, front: &[FrontMember], chosen: usize) -> Result<()> {
    writeln!(
        s,
        "<details><summary>Final Pareto front ({} models)</summary>\n",
        front.len()
    )?;
    writeln!(
        s,
        "| complexity | one-step MSE | horizon MSE | P-step Theil | equation |\n|---:|---:|---:|---:|---|"
    )?;
    for (i, m) in front.iter().enumerate() {
        writeln!(
            s,
            "| {}{} | {} | {} | {} | `{}` |",
            m.complexity,
            if i == chosen { " (chosen)" } else { "" },
            fmt_num(m.one_step_mse),
            fmt_num(m.horizon_mse),
            fmt_num(m.horizon_theil),
            export::text(&m.model).replace('|', "\\|")
        )?;
    }
    writeln!(s, "\n</details>\n")?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crane_predictor::runs::narx_runs;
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

    #[test]
    fn wins_counts_runs_with_a_lower_theil() {
        let metrics = |theils: &[f64]| {
            let per_run: Vec<mggp::narx::Metrics> = theils
                .iter()
                .map(|&theil| mggp::narx::Metrics {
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
                summary: mggp::narx::MetricsSummary::of(&per_run),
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
