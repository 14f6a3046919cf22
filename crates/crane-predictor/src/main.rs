//! The `crane-predictor` command-line tool: simulate or import crane runs, fit prediction
//! models, predict, evaluate and export them.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand, ValueEnum};
use crane_model::{DataSet, Role, Run};
use crane_predictor::export::{self, Language, WeightStyle, check_function_name};
use crane_predictor::identify::{self, IdentifySettings, Progress};
use crane_predictor::model_file::{ModelFile, ModelKind, StoredModel, write_atomic};
use crane_predictor::paths::{check_output, same_file};
use crane_predictor::{Output, TerminalConfig};
use indicatif::{ProgressBar, ProgressStyle};
use mggp::narx::ArxOrders;

#[derive(Parser)]
#[command(
    name = "crane-predictor",
    version,
    about = "Identify overhead-crane prediction models by multi-gene genetic programming"
)]
struct Cli {
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, global = true)]
    threads: Option<usize>,
    /// Log more (-v: debug, -vv: trace); RUST_LOG overrides.
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    verbose: u8,
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum Plan {
    /// The paper's simulation plan (12 training, 4 test runs).
    Simulation,
    /// The emulated lab stand plan.
    Stand,
}

/// Which outputs `fit` identifies.
#[derive(Clone, Copy, ValueEnum)]
enum Target {
    /// Trolley position x.
    Position,
    /// Sway angle alpha.
    Sway,
    /// Both (a coupled pair is identified together).
    Both,
}

/// How `fit` weighs the training runs' errors in the horizon objective.
#[derive(Clone, Copy, ValueEnum)]
enum Weighting {
    /// Each run by the inverse of a reference ARX model's error on it.
    Balanced,
    /// Every start alike: the paper's eq. 4.
    Pooled,
}

#[derive(Clone, Copy, ValueEnum)]
enum Format {
    /// LaTeX equation with θ symbols and a weights table.
    Latex,
    /// LaTeX equation with the numeric weights (5 significant digits).
    LatexNumeric,
    /// Plain text equation.
    Text,
    /// A C99 function.
    C,
    /// A Rust function.
    Rust,
    /// An IEC 61131-3 Structured Text function block.
    St,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a paper plan into a data set directory.
    Simulate {
        #[arg(long, value_enum, default_value = "simulation")]
        plan: Plan,
        /// Samples per run (default: the plan's 2000).
        #[arg(long)]
        samples: Option<usize>,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Output directory (written with a manifest).
        #[arg(long)]
        out: PathBuf,
    },
    /// Convert a raw stand (PLC/encoder) log into a run file.
    StandImport {
        /// The log file.
        #[arg(long)]
        log: PathBuf,
        /// Stand configuration JSON (default: the lab stand's).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Run name.
        #[arg(long)]
        name: String,
        /// Rope length in m (default: the log's `l` metadata).
        #[arg(long)]
        l: Option<f64>,
        /// Payload mass in kg (default: the log's `m` metadata).
        #[arg(long)]
        m: Option<f64>,
        /// Output run file.
        #[arg(long)]
        out: PathBuf,
    },
    /// Fit models on the training runs of a data set.
    Fit {
        /// Data set directory (its `train` runs are used).
        #[arg(long)]
        data: PathBuf,
        /// The output(s) to model.
        #[arg(long, value_enum)]
        output: Target,
        /// Coupled models: each sees the lags of both outputs and they are predicted jointly
        /// (the file then always holds both models).
        #[arg(long)]
        coupled: bool,
        /// Settings preset: `simulation` (Table 2) or `stand` (Table 6).
        #[arg(long, default_value = "simulation")]
        preset: String,
        /// Settings JSON (an `IdentifySettings`, any subset of its fields), layered over the
        /// preset: the fields it gives replace the preset's, the rest stay.
        #[arg(long)]
        settings: Option<PathBuf>,
        #[arg(long)]
        population: Option<usize>,
        #[arg(long)]
        generations: Option<usize>,
        #[arg(long)]
        horizon: Option<usize>,
        /// Master seed of the evolution (default: the settings file's, else 1, the seed
        /// `cargo xtask reproduce` uses).
        #[arg(long)]
        seed: Option<u64>,
        /// How the runs' errors are weighed, for both outputs (overrides the preset and the
        /// settings file; by default position is balanced when uncoupled, all else pooled).
        #[arg(long, value_enum)]
        run_weighting: Option<Weighting>,
        /// Hold out this many training runs (the last ones) as validation for the choice.
        #[arg(long, default_value_t = 0)]
        validation_runs: usize,
        /// Model file to write.
        #[arg(long)]
        out: PathBuf,
        /// Also fit the ARX baseline (na = nb = 2, nk = the dead time of the terminal set:
        /// 1 for the simulation preset, 5 for the stand; uncoupled) of the same output(s) and
        /// write it here.
        #[arg(long)]
        arx_out: Option<PathBuf>,
    },
    /// Write the k-step-ahead prediction of a run as CSV.
    Predict {
        #[arg(long)]
        model: PathBuf,
        /// A run file (CSV).
        #[arg(long)]
        run: PathBuf,
        #[arg(long, default_value_t = 10)]
        steps: usize,
        #[arg(long)]
        out: PathBuf,
    },
    /// The k-step-ahead metrics table on the test runs of a data set.
    Evaluate {
        /// Model files (two for a coupled pair).
        #[arg(long, required = true)]
        model: Vec<PathBuf>,
        /// Data set directory.
        #[arg(long)]
        data: PathBuf,
        /// Which runs: `test` (default) or `train`.
        #[arg(long, default_value = "test")]
        role: String,
        /// Steps ahead, comma separated.
        #[arg(long, value_delimiter = ',', default_value = "10,20")]
        steps: Vec<usize>,
    },
    /// Export a model as equations or code.
    Export {
        #[arg(long)]
        model: PathBuf,
        #[arg(long, value_enum)]
        format: Format,
        /// Which model of the file (default: the first).
        #[arg(long)]
        output: Option<Output>,
        /// Function name (default: crane_position / crane_sway).
        #[arg(long)]
        name: Option<String>,
        /// Output file (default: standard output).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

fn main() {
    let cli = Cli::parse();
    let level = match cli.verbose {
        0 => "info",
        1 => "debug",
        _ => "trace",
    };
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(level));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .init();
    if let Err(e) = run(cli) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn run(cli: Cli) -> Result<()> {
    if let Some(n) = cli.threads {
        if n == 0 {
            bail!("--threads 0: expected at least 1 thread");
        }
        // Rayon starts every thread up front: 2^64 - 1 of them would never finish starting.
        check_at_most("--threads", n, MAX_THREADS)?;
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("setting up the thread pool")?;
    }
    match cli.command {
        Command::Simulate {
            plan,
            samples,
            seed,
            out,
        } => simulate(plan, samples, seed, &out),
        Command::StandImport {
            log,
            config,
            name,
            l,
            m,
            out,
        } => stand_import(&log, config.as_deref(), &name, l, m, &out),
        Command::Fit {
            data,
            output,
            coupled,
            preset,
            settings,
            population,
            generations,
            horizon,
            seed,
            run_weighting,
            validation_runs,
            out,
            arx_out,
        } => {
            let mut s = fit_settings(&preset, settings.as_deref())?;
            if let Some(v) = population {
                s.identify.mggp.population_size = v;
            }
            if let Some(v) = generations {
                s.identify.mggp.generations = v;
            }
            if let Some(v) = horizon {
                s.identify.horizon.horizon = v;
            }
            if let Some(seed) = seed {
                s.identify.mggp.seed = seed;
            }
            if let Some(w) = run_weighting {
                s.set_run_weighting(match w {
                    Weighting::Balanced => identify::RunWeighting::Balanced,
                    Weighting::Pooled => identify::RunWeighting::Pooled,
                });
            }
            if coupled {
                s.terminals.coupling = crane_predictor::terminals::Coupling::Coupled;
            }
            let sizes = [
                (
                    "population",
                    s.identify.mggp.population_size,
                    MAX_POPULATION,
                ),
                ("generations", s.identify.mggp.generations, MAX_GENERATIONS),
                ("horizon", s.identify.horizon.horizon, MAX_STEPS),
            ];
            for (what, value, max) in sizes {
                check_at_most(&format!("--{what} (or the settings' {what})"), value, max)?;
            }
            let mut inputs = vec![("--data", data.join(crane_model::MANIFEST))];
            inputs.extend(settings.clone().map(|p| ("--settings", p)));
            check_output("--out", &out, &as_refs(&inputs))?;
            if let Some(p) = &arx_out {
                inputs.push(("--out", out.clone()));
                check_output("--arx-out", p, &as_refs(&inputs))?;
            }
            fit(&data, output, &s, validation_runs, &out, arx_out.as_deref())
        }
        Command::Predict {
            model,
            run,
            steps,
            out,
        } => predict(&model, &run, steps, &out),
        Command::Evaluate {
            model,
            data,
            role,
            steps,
        } => evaluate(&model, &data, &role, &steps),
        Command::Export {
            model,
            format,
            output,
            name,
            out,
        } => export_model(&model, format, output, name, out.as_deref()),
    }
}

fn simulate(plan: Plan, samples: Option<usize>, seed: u64, out: &Path) -> Result<()> {
    if let Some(n) = samples {
        check_at_most("--samples", n, crane_model::MAX_SAMPLES)?;
    }
    let t = Instant::now();
    let set = match plan {
        Plan::Simulation => {
            let mut p = crane_model::paper::SimulationPlan::default();
            if let Some(n) = samples {
                p.samples = n;
            }
            p.generate(seed)?
        }
        Plan::Stand => {
            let mut p = crane_model::paper::StandPlan::default();
            if let Some(n) = samples {
                p.samples = n;
            }
            p.generate(seed)?
        }
    };
    set.save(out)
        .with_context(|| format!("writing data set {}", out.display()))?;
    tracing::info!(runs = set.entries.len(), dir = %out.display(), secs = t.elapsed().as_secs_f64(), "data set written");
    Ok(())
}

fn stand_import(
    log: &Path,
    config: Option<&Path>,
    name: &str,
    l: Option<f64>,
    m: Option<f64>,
    out: &Path,
) -> Result<()> {
    for (flag, value, what) in [
        ("--l", l, "rope length in m"),
        ("--m", m, "payload mass in kg"),
    ] {
        if let Some(v) = value
            && !(v.is_finite() && v > 0.0 && v <= crane_model::MAX_MAGNITUDE)
        {
            bail!(
                "{flag} {v:e}: expected a {what}, finite, > 0 and at most {:e}",
                crane_model::MAX_MAGNITUDE
            );
        }
    }
    let mut inputs = vec![("--log", log)];
    inputs.extend(config.map(|c| ("--config", c)));
    check_output("--out", out, &inputs)?;
    let cfg = match config {
        Some(p) => crane_model::stand::StandConfig::load(p)?,
        None => crane_model::stand::StandConfig::default(),
    };
    let parsed = crane_model::stand::read_log(log, &cfg)?;
    // A flag replaces the log's value; without it the log's value must be a plain number
    // (`# l: 0.9 m` is an error naming the line, not "no rope length").
    let l = match l {
        Some(v) => Some(v),
        None => parsed.meta_number("l", "metres")?,
    };
    let m = match m {
        Some(v) => Some(v),
        None => parsed.meta_number("m", "kilograms")?,
    };
    let l = l.with_context(|| {
        format!(
            "{}: no rope length: pass --l or add a `# l: ...` line",
            log.display()
        )
    })?;
    let m = m.with_context(|| {
        format!(
            "{}: no payload mass: pass --m or add a `# m: ...` line",
            log.display()
        )
    })?;
    let repairs = parsed.repairs.len();
    for r in parsed.repairs.iter().take(MAX_REPAIRS_SHOWN) {
        eprintln!("warning: {}: {r}", log.display());
    }
    if repairs > MAX_REPAIRS_SHOWN {
        eprintln!(
            "warning: {}: {} more samples repaired ({repairs} in all)",
            log.display(),
            repairs - MAX_REPAIRS_SHOWN
        );
    }
    let run = parsed.into_run(name, l, m)?;
    run.save(out)?;
    tracing::info!(samples = run.len(), repairs, out = %out.display(), "run written");
    Ok(())
}

fn load_set(dir: &Path) -> Result<DataSet> {
    DataSet::load(dir).with_context(|| format!("reading data set {}", dir.display()))
}

fn fit(
    data: &Path,
    target: Target,
    settings: &IdentifySettings,
    validation_runs: usize,
    out: &Path,
    arx_out: Option<&Path>,
) -> Result<()> {
    let set = load_set(data)?;
    // The run files are inputs too (a run's file is `<data>/<name>.csv`).
    for entry in &set.entries {
        let file = data.join(format!("{}.csv", entry.run.name));
        for (flag, p) in std::iter::once(("--out", out)).chain(arx_out.map(|p| ("--arx-out", p))) {
            if same_file(p, &file) {
                bail!(
                    "{flag} {}: the same file as the data set's run {}; refusing to write over it",
                    p.display(),
                    file.display()
                );
            }
        }
    }
    let train: Vec<Run> = set.train().cloned().collect();
    if train.is_empty() {
        bail!("{}: the data set has no training runs", data.display());
    }
    if validation_runs >= train.len() {
        bail!(
            "--validation-runs {validation_runs}: the data set has only {} training runs",
            train.len()
        );
    }
    let (fit_runs, val_runs) = train.split_at(train.len() - validation_runs);
    check_run_lengths(fit_runs, val_runs, settings)?;
    tracing::info!(runs = fit_runs.len(), validation = val_runs.len(), population = settings.identify.mggp.population_size, generations = settings.identify.mggp.generations, coupling = ?settings.terminals.coupling, "fitting");
    let bar = ProgressBar::new(settings.identify.mggp.generations as u64);
    bar.set_style(
        ProgressStyle::with_template("{prefix:>8} {bar:30} gen {pos}/{len}  {msg}  ETA {eta}")
            .expect("a valid template"),
    );
    let mut on_progress = |p: &Progress| {
        if p.generation == 0 {
            bar.reset();
            bar.set_prefix(p.output.to_string());
        }
        bar.set_position(p.generation as u64);
        bar.set_message(format!(
            "best horizon MSE {:.4e}, front {}",
            p.best_error, p.front_size
        ));
    };
    let t = Instant::now();
    let outputs: Vec<Output> = match target {
        Target::Position => vec![Output::Position],
        Target::Sway => vec![Output::Sway],
        Target::Both => Output::ALL.to_vec(),
    };
    // The identified fronts, and the models to store (with a coupled model's partner).
    let (results, stored): (Vec<identify::Identified>, Vec<crane_predictor::CraneModel>) =
        if outputs.len() == 2 {
            let pair =
                identify::identify_pair(fit_runs, val_runs, settings, Some(&mut on_progress))?;
            let models = pair.models.to_vec();
            (vec![pair.position, pair.sway], models)
        } else {
            let r = identify::identify(
                fit_runs,
                val_runs,
                outputs[0],
                settings,
                Some(&mut on_progress),
            )?;
            let mut models = vec![r.chosen().model.clone()];
            models.extend(r.partner.clone());
            (vec![r], models)
        };
    bar.finish_and_clear();
    // A model whose objective is not finite predicts nothing useful: write nothing.
    for r in &results {
        let chosen = r.chosen();
        if !(chosen.one_step_mse.is_finite() && chosen.horizon_mse.is_finite()) {
            bail!(
                "the chosen {} model has a non-finite objective (one-step MSE {}, horizon MSE \
                 {}): the training data do not give a usable model; nothing was written",
                r.output,
                chosen.one_step_mse,
                chosen.horizon_mse
            );
        }
    }
    for result in &results {
        let tm = &result.timings;
        tracing::info!(
            output = %result.output,
            evolution_s = tm.evolution.as_secs_f64(),
            one_step_s = tm.phases.one_step.as_secs_f64(),
            fitness_s = tm.phases.fitness.as_secs_f64(),
            selection_s = tm.phases.selection.as_secs_f64(),
            polish_s = tm.polish.as_secs_f64(),
            lm_thread_s = tm.lm_thread_time.as_secs_f64(),
            horizon_thread_s = tm.horizon_thread_time.as_secs_f64(),
            candidates = tm.candidates,
            reused = tm.reused,
            refined = tm.refined,
            "fit done"
        );
        println!("{} front:\n{}", result.output, front_table(result));
    }
    tracing::info!(total_s = t.elapsed().as_secs_f64(), "fitting done");
    let models = stored
        .into_iter()
        .map(|model| {
            let mut metrics = std::collections::BTreeMap::new();
            if let Some(r) = results.iter().find(|r| r.output == model.output()) {
                let chosen = r.chosen();
                metrics.insert("one_step_mse".to_string(), chosen.one_step_mse);
                metrics.insert("horizon_mse".to_string(), chosen.horizon_mse);
                metrics.insert("horizon_theil".to_string(), chosen.horizon_theil);
                if let Some(v) = chosen.validation_horizon_mse {
                    metrics.insert("validation_horizon_mse".to_string(), v);
                }
                if let Some(v) = chosen.validation_horizon_theil {
                    metrics.insert("validation_horizon_theil".to_string(), v);
                }
            }
            StoredModel { model, metrics }
        })
        .collect();
    let file = ModelFile {
        kind: ModelKind::Mggp,
        terminal_config: settings.terminals.clone(),
        models,
        settings: serde_json::to_value(settings)?,
        seed: Some(settings.identify.mggp.seed),
    };
    file.save(out)?;
    tracing::info!(out = %out.display(), "model file written");
    if let Some(p) = arx_out {
        // The paper's orders, the input lags from the terminal set's dead time (the stand's
        // input acts after 5 samples).
        let orders = ArxOrders::paper(settings.terminals.dead_time());
        let models = outputs
            .iter()
            .map(|&o| {
                Ok(StoredModel {
                    model: identify::fit_arx(fit_runs, o, orders)?,
                    metrics: Default::default(),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let file = ModelFile {
            kind: ModelKind::Arx,
            terminal_config: identify::arx_terminals(orders),
            models,
            settings: serde_json::to_value(orders)?,
            seed: None,
        };
        file.save(p)?;
        tracing::info!(out = %p.display(), "ARX model file written");
    }
    Ok(())
}

/// The settings of `fit`: the preset, with a settings file's fields layered over it, and the
/// evolution seed 1 unless the file gives one.
fn fit_settings(preset: &str, file: Option<&Path>) -> Result<IdentifySettings> {
    let mut s = IdentifySettings::preset(preset)?;
    s.identify.mggp.seed = 1;
    let Some(path) = file else {
        return Ok(s);
    };
    Ok(crane_predictor::settings::layer_file(&s, path)?)
}

fn front_table(r: &identify::Identified) -> String {
    let mut s = String::from(
        "   # complexity   one-step MSE    horizon MSE  P-step Theil  validation MSE  validation Theil  equation\n",
    );
    for (i, m) in r.front.iter().enumerate() {
        let mark = if i == r.chosen { '*' } else { ' ' };
        let or_dash = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.4e}"));
        let _ = writeln!(
            s,
            "{mark}{i:>3} {:>10} {:>14.4e} {:>14.4e} {:>13.4e} {:>15} {:>17}  {}",
            m.complexity,
            m.one_step_mse,
            m.horizon_mse,
            m.horizon_theil,
            or_dash(m.validation_horizon_mse),
            or_dash(m.validation_horizon_theil),
            export::text(&m.model)
        );
    }
    s
}

/// Reads a model file; every error names it (those about a field or the version carry no
/// path of their own).
fn load_model(path: &Path) -> Result<ModelFile> {
    use crane_predictor::PredictorError as E;
    ModelFile::load(path).map_err(|e| match e {
        E::Io { .. } | E::ModelJson { .. } => e.into(),
        other => anyhow::Error::new(other).context(path.display().to_string()),
    })
}

fn predict(model: &Path, run_path: &Path, steps: usize, out: &Path) -> Result<()> {
    check_steps("--steps", steps)?;
    check_output("--out", out, &[("--model", model), ("--run", run_path)])?;
    let file = load_model(model)?;
    let run = Run::load(run_path)?;
    let models: Vec<&crane_predictor::CraneModel> = file.models.iter().map(|m| &m.model).collect();
    let spec = crane_predictor::runs::narx_spec(&file.terminal_config)?;
    let nrun = crane_predictor::runs::narx_run(&run, &file.terminal_config)?;
    let pairs: Vec<(usize, &mggp::Model)> = models
        .iter()
        .map(|m| (m.output().index(), m.model()))
        .collect();
    let predictor =
        mggp::narx::Predictor::new(&spec, &pairs).map_err(crane_predictor::PredictorError::from)?;
    let series = predictor
        .k_step(&nrun, steps)
        .map_err(crane_predictor::PredictorError::from)?;
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["k".to_string()];
    for m in &models {
        header.push(format!("{}_measured", m.output().symbol()));
        header.push(format!("{}_predicted_{steps}", m.output().symbol()));
    }
    w.write_record(&header)?;
    for i in 0..series.len() {
        let mut rec = vec![(series.first + i).to_string()];
        for slot in 0..models.len() {
            rec.push(format!("{}", series.measured(&nrun, slot)[i]));
            rec.push(format!("{}", series.values[slot][i]));
        }
        w.write_record(&rec)?;
    }
    let bytes = w.into_inner().context("writing CSV")?;
    write_atomic(out, &bytes)?;
    // A diverged prediction is NaN in the file; say so rather than leave it to be found.
    for (slot, m) in models.iter().enumerate() {
        let values = &series.values[slot];
        let diverged = values.iter().filter(|v| !v.is_finite()).count();
        if let Some(first) = values.iter().position(|v| !v.is_finite()) {
            eprintln!(
                "warning: {}: the {steps}-step prediction of the {} diverged at {diverged} of {} \
                 samples (first at k = {}); they are NaN in {}",
                run_path.display(),
                m.output(),
                values.len(),
                series.first + first,
                out.display()
            );
        }
    }
    tracing::info!(rows = series.len(), out = %out.display(), "prediction written");
    Ok(())
}

fn evaluate(model_paths: &[PathBuf], data: &Path, role: &str, steps: &[usize]) -> Result<()> {
    for &k in steps {
        check_steps("--steps", k)?;
    }
    let files: Vec<ModelFile> = model_paths
        .iter()
        .map(|p| load_model(p))
        .collect::<Result<_>>()?;
    let config: TerminalConfig = files[0].terminal_config.clone();
    if files.iter().any(|f| f.terminal_config != config) {
        bail!("the model files use different terminal sets; evaluate them separately");
    }
    let models: Vec<&crane_predictor::CraneModel> = files
        .iter()
        .flat_map(|f| f.models.iter().map(|m| &m.model))
        .collect();
    let set = load_set(data)?;
    let role = match role {
        "test" => Role::Test,
        "train" => Role::Train,
        other => bail!("--role {other}: expected `test` or `train`"),
    };
    let runs: Vec<Run> = set.with_role(role).cloned().collect();
    if runs.is_empty() {
        bail!("{}: no runs with that role", data.display());
    }
    let table = identify::evaluate(&models, &config, &runs, steps)?;
    println!(
        "output    steps   Theil (NMSE)          normalised MSE        R²                    FIT %           diverged"
    );
    for row in &table {
        let (m, s) = (&row.summary.mean, &row.summary.std);
        // A run whose prediction diverged has NaN metrics (mggp::narx::Metrics), so the
        // row's means are NaN: count and name those runs.
        let diverged: Vec<&str> = row
            .per_run
            .iter()
            .zip(&runs)
            .filter(|(metrics, _)| metrics.mse.is_nan() || metrics.theil.is_nan())
            .map(|(_, run)| run.name.as_str())
            .collect();
        if !diverged.is_empty() {
            eprintln!(
                "warning: the {}-step prediction of the {} diverged (NaN) on {} of {} runs: {}",
                row.steps,
                row.output,
                diverged.len(),
                runs.len(),
                diverged.join(", ")
            );
        }
        println!(
            "{:<9} {:>5}   {:.4e} ± {:.1e}   {:.4e} ± {:.1e}   {:.6} ± {:.1e}   {:.3} ± {:.2}   {}/{}",
            row.output.to_string(),
            row.steps,
            m.theil,
            s.theil,
            m.normalized_mse,
            s.normalized_mse,
            m.r_squared,
            s.r_squared,
            m.fit_percent,
            s.fit_percent,
            diverged.len(),
            runs.len()
        );
    }
    Ok(())
}

fn export_model(
    model: &Path,
    format: Format,
    output: Option<Output>,
    name: Option<String>,
    out: Option<&Path>,
) -> Result<()> {
    if let Some(p) = out {
        check_output("--out", p, &[("--model", model)])?;
    }
    let language = match format {
        Format::C => Some(Language::C),
        Format::Rust => Some(Language::Rust),
        Format::St => Some(Language::StructuredText),
        Format::Latex | Format::LatexNumeric | Format::Text => None,
    };
    if let (Some(name), Some(language)) = (&name, language) {
        check_function_name(name, language)?;
    }
    let file = load_model(model)?;
    let m = match output {
        Some(o) => file.model(o).with_context(|| {
            format!(
                "{}: no {o} model in the file (it has {:?})",
                model.display(),
                file.outputs()
            )
        })?,
        None => &file.models[0].model,
    };
    let name = name.unwrap_or_else(|| export::default_name(m));
    let text = match format {
        Format::Latex => export::latex(m, WeightStyle::Symbolic),
        Format::LatexNumeric => export::latex(m, WeightStyle::Numeric { digits: 5 }),
        Format::Text => export::text(m) + "\n",
        Format::C => export::c(m, &name)?,
        Format::Rust => export::rust(m, &name)?,
        Format::St => export::structured_text(m, &name)?,
    };
    match out {
        Some(p) => write_atomic(p, text.as_bytes())?,
        None => print!("{text}"),
    }
    Ok(())
}

/// The largest `--steps` and `--horizon`: no run is longer ([`crane_model::MAX_SAMPLES`]),
/// so lags plus steps never overflow.
const MAX_STEPS: usize = crane_model::MAX_SAMPLES;
/// The most worker threads `--threads` starts (results do not depend on the number).
const MAX_THREADS: usize = 1024;
/// The largest population `fit` accepts (the paper's Tables 2 and 6 use a few hundred).
const MAX_POPULATION: usize = 1_000_000;
/// The largest number of generations `fit` accepts.
const MAX_GENERATIONS: usize = 1_000_000;
/// How many repairs `stand-import` lists one by one (the rest are counted).
const MAX_REPAIRS_SHOWN: usize = 20;

/// `value` of `flag` is at most `max`, a documented limit.
fn check_at_most(flag: &str, value: usize, max: usize) -> Result<()> {
    if value > max {
        bail!("{flag} {value}: expected at most {max}");
    }
    Ok(())
}

/// A number of steps ahead: 1 to [`MAX_STEPS`].
fn check_steps(flag: &str, steps: usize) -> Result<()> {
    if steps == 0 {
        bail!("{flag} 0: expected at least 1 step ahead");
    }
    check_at_most(flag, steps, MAX_STEPS)
}

fn as_refs<'a>(inputs: &'a [(&'static str, PathBuf)]) -> Vec<(&'static str, &'a Path)> {
    inputs.iter().map(|(f, p)| (*f, p.as_path())).collect()
}

/// Names the training and validation runs too short for the lags and the horizon (they give
/// no start of the horizon objective): a warning for each, and an error when no training
/// run, or no validation run, is left.
fn check_run_lengths(
    fit_runs: &[Run],
    val_runs: &[Run],
    settings: &IdentifySettings,
) -> Result<()> {
    let lags = settings.terminals.max_lag();
    let horizon = settings.horizon();
    let needed = lags.saturating_add(horizon);
    for (what, runs) in [("training", fit_runs), ("validation", val_runs)] {
        let short: Vec<&Run> = runs.iter().filter(|r| r.len() < needed).collect();
        if short.is_empty() {
            continue;
        }
        // At most a few names: a message stays short whatever the data set.
        const SHOWN: usize = 5;
        let mut names = short
            .iter()
            .take(SHOWN)
            .map(|r| format!("{} ({} samples)", r.name, r.len()))
            .collect::<Vec<_>>()
            .join(", ");
        if short.len() > SHOWN {
            names += &format!(" and {} more", short.len() - SHOWN);
        }
        if short.len() == runs.len() {
            bail!(
                "every {what} run is too short for lags up to {lags} and a horizon of \
                 {horizon} (at least {needed} samples needed): {names}"
            );
        }
        eprintln!(
            "warning: {} {what} run(s) too short for lags up to {lags} and a horizon of \
             {horizon} (at least {needed} samples) are not used: {names}",
            short.len()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_file_resolves_links_and_new_paths() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.json");
        std::fs::write(&a, "x").unwrap();
        let sub = dir.path().join("sub");
        std::fs::create_dir(&sub).unwrap();
        assert!(same_file(&a, &sub.join("../a.json")));
        assert!(!same_file(&a, &dir.path().join("b.json")));
        let new = dir.path().join("new.json");
        assert!(same_file(&new, &sub.join("../new.json")));
        #[cfg(unix)]
        {
            let hard = dir.path().join("hard.json");
            std::fs::hard_link(&a, &hard).unwrap();
            assert!(same_file(&a, &hard));
            let soft = dir.path().join("soft.json");
            std::os::unix::fs::symlink(&a, &soft).unwrap();
            assert!(same_file(&soft, &a));
        }
    }
}
