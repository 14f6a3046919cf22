//! The `crane-predictor` command-line tool: simulate or import crane runs, fit prediction
//! models, predict, evaluate and export them.

use std::fmt::Write as _;
use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand, ValueEnum};
use crane_model::{DataSet, Role, Run};
use crane_predictor::Output;
use crane_predictor::export::{self, Language, WeightStyle, check_function_name};
use crane_predictor::identify::{self, IdentifySettings, Progress};
use crane_predictor::model_file::{ModelFile, ModelKind, StoredModel, training_bounds};
use indicatif::{ProgressBar, ProgressStyle};
use mggp::narx::frols::{FrolsConfig, StopCriterion};
use mggp::narx::{ArxConfig, ArxOrders};
use narx::cli::{FrolsFlags, check_run_lengths};
use narx::{check_output, same_file, write_atomic};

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
    /// Log more (default: info; -v: debug, -vv: trace); RUST_LOG overrides.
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

/// What `fit` identifies.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Method {
    /// Multi-gene genetic programming (the paper's method).
    Mggp,
    /// The least-squares ARX baseline (eqs. 13–14): na = nb = 2, nk = the dead time of the
    /// terminal set (1 for the simulation preset, 5 for the stand), no bias; coupled with
    /// --coupled.
    Arx,
    /// The polynomial NARX baseline over the terminal set's lags and run constants, its terms
    /// chosen by forward orthogonal regression with the error reduction ratio (FROLS).
    Frols,
}

impl Method {
    fn name(self) -> &'static str {
        match self {
            Method::Mggp => "mggp",
            Method::Arx => "arx",
            Method::Frols => "frols",
        }
    }
}

/// When `fit` colours its front table.
#[derive(Clone, Copy, ValueEnum)]
enum ColorChoice {
    /// When standard output is a terminal and `NO_COLOR` is unset or empty.
    Auto,
    /// Always (also into a file or a pipe, and whatever `NO_COLOR` says).
    Always,
    /// Never.
    Never,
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
        /// The plan.
        #[arg(long, value_enum, default_value = "simulation")]
        plan: Plan,
        /// Samples per run (default: the plan's 2000).
        #[arg(long)]
        samples: Option<usize>,
        /// Seed of the plan's excitation signals.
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
    /// Convert a plain CSV with a header (columns t,u,x,alpha by default) into a run file.
    Import {
        /// The CSV file: a header row, then one sample per row (extra columns ignored).
        #[arg(long)]
        csv: PathBuf,
        /// Rope length in m (a plain CSV does not hold it).
        #[arg(long)]
        l: f64,
        /// Payload mass in kg (a plain CSV does not hold it).
        #[arg(long)]
        m: f64,
        /// Sample time in s (default: read from the time column, whose steps must all be
        /// within --ts-tolerance of their median).
        #[arg(long, conflicts_with_all = ["t_column", "ts_tolerance"])]
        ts: Option<f64>,
        /// Relative tolerance of each time step around the median step; below 0.5.
        #[arg(long, default_value_t = crane_predictor::import::DEFAULT_TS_TOLERANCE)]
        ts_tolerance: f64,
        /// Column of the time stamps in s.
        #[arg(long, default_value = "t")]
        t_column: String,
        /// Column of the input (force command).
        #[arg(long, default_value = "u")]
        u_column: String,
        /// Column of the trolley position in m.
        #[arg(long, default_value = "x")]
        x_column: String,
        /// Column of the sway angle in rad.
        #[arg(long, default_value = "alpha")]
        alpha_column: String,
        /// Run name (default: the file stem of --out).
        #[arg(long)]
        name: Option<String>,
        /// Output run file (never the input).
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
        /// (the file then always holds both models). Default: uncoupled.
        #[arg(long)]
        coupled: bool,
        /// MGGP, or a baseline over the terminal set's lags: the least-squares ARX or the
        /// FROLS polynomial NARX (the flags of the evolution then are an error).
        #[arg(long, value_enum, default_value = "mggp")]
        method: Method,
        #[command(flatten)]
        frols: FrolsFlags,
        /// Settings preset: `simulation` (Table 2) or `stand` (Table 6).
        #[arg(long, default_value = "simulation")]
        preset: String,
        /// Settings JSON (an `IdentifySettings`, any subset of its fields), layered over the
        /// preset: the fields it gives replace the preset's, the rest stay (default: the preset
        /// alone).
        #[arg(long)]
        settings: Option<PathBuf>,
        /// Population size (default: the settings', else the preset's 200).
        #[arg(long)]
        population: Option<usize>,
        /// Generations (default: the settings', else the preset's 100).
        #[arg(long)]
        generations: Option<usize>,
        /// Prediction horizon P of the objective and the choice (default: the settings', else
        /// the preset's 20).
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
        /// write it here (default: no ARX).
        #[arg(long)]
        arx_out: Option<PathBuf>,
        /// Print the front tables in full: every column, numbers to 5 significant digits, whole
        /// equations (default: fit 100 columns, equations cut with `…`).
        #[arg(long)]
        wide: bool,
        /// Colour the front tables (the chosen model in green).
        #[arg(long, value_enum, default_value = "auto")]
        color: ColorChoice,
    },
    /// Write the k-step-ahead prediction of a run as CSV.
    Predict {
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
    },
    /// The k-step-ahead metrics table on the test runs of a data set.
    Evaluate {
        /// Model files: one (a single model or a pair stored together), or several with one
        /// model of each output (e.g. an uncoupled position and sway model, fitted apart, or
        /// files of different lags), every model scored on the samples all of them predict.
        #[arg(long, required = true)]
        model: Vec<PathBuf>,
        /// Data set directory.
        #[arg(long)]
        data: PathBuf,
        /// Which runs: `test` or `train`.
        #[arg(long, default_value = "test")]
        role: String,
        /// Steps ahead, comma separated.
        #[arg(long, value_delimiter = ',', default_value = "10,20")]
        steps: Vec<usize>,
    },
    /// Export a model as equations or code.
    Export {
        /// The model file.
        #[arg(long)]
        model: PathBuf,
        /// What to write.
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
        Command::Import {
            csv,
            l,
            m,
            ts,
            ts_tolerance,
            t_column,
            u_column,
            x_column,
            alpha_column,
            name,
            out,
        } => {
            let sample_time = match ts {
                Some(ts) => {
                    check_positive("--ts", ts, "sample time in s")?;
                    crane_predictor::import::SampleTime::Fixed(ts)
                }
                None => {
                    let max = crane_predictor::import::MAX_TS_TOLERANCE;
                    if !(0.0..max).contains(&ts_tolerance) {
                        bail!(
                            "--ts-tolerance {ts_tolerance:e}: expected a relative tolerance in                              [0, {max})"
                        );
                    }
                    crane_predictor::import::SampleTime::Column {
                        name: t_column,
                        tolerance: ts_tolerance,
                    }
                }
            };
            check_positive("--l", l, "rope length in m")?;
            check_positive("--m", m, "payload mass in kg")?;
            let from_stem = name.is_none();
            let name = match name {
                Some(n) => n,
                None => out
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .with_context(|| {
                        format!(
                            "--out {}: no file stem to name the run; pass --name",
                            out.display()
                        )
                    })?,
            };
            let settings = crane_predictor::import::CsvImport {
                name,
                l,
                m,
                sample_time,
                u: u_column,
                x: x_column,
                alpha: alpha_column,
            };
            import_run(&csv, &settings, &out, from_stem)
        }
        Command::Fit {
            data,
            output,
            coupled,
            method,
            frols,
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
            wide,
            color,
        } => {
            if frols.any() && method != Method::Frols {
                bail!(
                    "--degree, --max-terms, --criterion, --score, --sqrt-factors and \
                     --simulation-window need --method frols"
                );
            }
            if method != Method::Mggp {
                // The evolution's flags: a baseline would silently ignore them.
                let given: Vec<&str> = [
                    ("--population", population.is_some()),
                    ("--generations", generations.is_some()),
                    ("--horizon", horizon.is_some()),
                    ("--seed", seed.is_some()),
                    ("--run-weighting", run_weighting.is_some()),
                    ("--validation-runs", validation_runs != 0),
                    ("--arx-out", arx_out.is_some()),
                ]
                .into_iter()
                .filter_map(|(flag, given)| given.then_some(flag))
                .collect();
                if let Some((last, rest)) = given.split_last() {
                    let (flags, verb, pronoun) = if rest.is_empty() {
                        (last.to_string(), "needs", "it")
                    } else {
                        (format!("{} and {last}", rest.join(", ")), "need", "them")
                    };
                    bail!(
                        "{flags} {verb} --method mggp; --method {} does not use {pronoun}",
                        method.name()
                    );
                }
            }
            let fit_method = match method {
                Method::Mggp => FitMethod::Mggp,
                Method::Arx => FitMethod::Arx,
                Method::Frols => {
                    let c = frols.config();
                    c.validate()
                        .map_err(crane_predictor::PredictorError::from)?;
                    FitMethod::Frols(c)
                }
            };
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
            let table = TableStyle {
                wide,
                colour: use_colour(
                    color,
                    std::io::stdout().is_terminal(),
                    std::env::var_os("NO_COLOR"),
                ),
            };
            fit(
                &data,
                output,
                &s,
                &fit_method,
                validation_runs,
                &out,
                arx_out.as_deref(),
                table,
            )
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
        if let Some(v) = value {
            check_positive(flag, v, what)?;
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

/// A run constant or sample time given as `flag`: finite, > 0 and at most
/// [`crane_model::MAX_MAGNITUDE`], as a run file requires.
fn check_positive(flag: &str, v: f64, what: &str) -> Result<()> {
    if !(v.is_finite() && v > 0.0 && v <= crane_model::MAX_MAGNITUDE) {
        bail!(
            "{flag} {v:e}: expected a {what}, finite, > 0 and at most {:e}",
            crane_model::MAX_MAGNITUDE
        );
    }
    Ok(())
}

/// `import`: the plain CSV `csv` as a run file `out`, never over the input; `from_stem`: the
/// run is named after `out` (a bad name then says so).
fn import_run(
    csv: &Path,
    settings: &crane_predictor::import::CsvImport,
    out: &Path,
    from_stem: bool,
) -> Result<()> {
    check_output("--out", out, &[("--csv", csv)])?;
    let run = crane_predictor::import::import_csv(csv, settings).map_err(|e| {
        let bad_name = matches!(
            &e,
            crane_predictor::PredictorError::Crane(crane_model::Error::Invalid { what, .. })
                if what == "run name"
        );
        let e = anyhow::Error::new(e);
        if bad_name && from_stem {
            e.context(format!(
                "the run is named after --out {}; pass --name",
                out.display()
            ))
        } else {
            e
        }
    })?;
    run.save(out)?;
    tracing::info!(samples = run.len(), ts = run.ts, out = %out.display(), "run written");
    Ok(())
}

fn load_set(dir: &Path) -> Result<DataSet> {
    DataSet::load(dir).with_context(|| format!("reading data set {}", dir.display()))
}

/// What `fit` identifies, with the settings only that method reads.
enum FitMethod {
    /// MGGP (the settings' evolution).
    Mggp,
    /// The ARX baseline with the paper's orders and the terminal set's dead time.
    Arx,
    /// The FROLS polynomial NARX baseline.
    Frols(FrolsConfig),
}

// The command line's fit: one argument per flag group.
#[allow(clippy::too_many_arguments)]
fn fit(
    data: &Path,
    target: Target,
    settings: &IdentifySettings,
    method: &FitMethod,
    validation_runs: usize,
    out: &Path,
    arx_out: Option<&Path>,
    table: TableStyle,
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
    let outputs: Vec<Output> = match target {
        Target::Position => vec![Output::Position],
        Target::Sway => vec![Output::Sway],
        Target::Both => Output::ALL.to_vec(),
    };
    let t = Instant::now();
    let file = match method {
        FitMethod::Mggp => {
            check_run_lengths(
                &[
                    ("training", run_lengths(fit_runs)),
                    ("validation", run_lengths(val_runs)),
                ],
                settings.terminals.max_lag(),
                settings.horizon(),
                "are not used",
            )?;
            fit_mggp(fit_runs, val_runs, &outputs, settings, table)?
        }
        FitMethod::Arx => {
            let config = ArxConfig {
                orders: ArxOrders::paper(settings.terminals.dead_time()),
                coupling: settings.terminals.coupling,
                ..ArxConfig::paper()
            };
            tracing::info!(runs = fit_runs.len(), coupling = ?config.coupling, "fitting ARX");
            let pair = identify::fit_arx_pair(fit_runs, &config)?;
            ModelFile {
                kind: ModelKind::Arx,
                terminal_config: identify::arx_terminal_config(&config),
                models: baseline_models(pair, &outputs, config.coupling),
                settings: serde_json::to_value(config)?,
                seed: None,
                divergence_bounds: None,
            }
        }
        FitMethod::Frols(config) => {
            let terminals = &settings.terminals;
            tracing::info!(runs = fit_runs.len(), coupling = ?terminals.coupling, degree = config.degree, "fitting FROLS");
            let pair = identify::fit_frols_pair(fit_runs, terminals, config)?;
            let models = baseline_models(pair, &outputs, terminals.coupling);
            for m in &models {
                println!(
                    "{} FROLS: {} terms kept of at most {} (degree at most {}, criterion {})",
                    m.model.output(),
                    m.model.genes().len(),
                    config.max_terms,
                    config.degree,
                    criterion_name(config.criterion)
                );
            }
            ModelFile {
                kind: ModelKind::Frols,
                terminal_config: terminals.clone(),
                models,
                settings: serde_json::json!({ "frols": config }),
                seed: None,
                divergence_bounds: None,
            }
        }
    };
    // The training runs' range: `predict` and `evaluate` judge divergence against it.
    let file = ModelFile {
        divergence_bounds: Some(training_bounds(&file.terminal_config, fit_runs)?),
        ..file
    };
    tracing::info!(total_s = t.elapsed().as_secs_f64(), "fitting done");
    print!("{}", stored_models(&file.models, table.wide));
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
        let terminal_config = identify::arx_terminals(orders);
        let file = ModelFile {
            kind: ModelKind::Arx,
            divergence_bounds: Some(training_bounds(&terminal_config, fit_runs)?),
            terminal_config,
            models,
            settings: serde_json::to_value(orders)?,
            seed: None,
        };
        file.save(p)?;
        tracing::info!(out = %p.display(), "ARX model file written");
    }
    Ok(())
}

/// The `--criterion` value of a stop criterion.
fn criterion_name(c: StopCriterion) -> String {
    match c {
        StopCriterion::Aic => "aic".into(),
        StopCriterion::Bic => "bic".into(),
        StopCriterion::Fpe => "fpe".into(),
        StopCriterion::Lilc => "lilc".into(),
        StopCriterion::TermCap => "cap".into(),
        other => format!("{other:?}"),
    }
}

/// The models of a baseline pair (position, sway) a file stores: both when coupled (each
/// needs the other to predict), else those of `outputs`.
fn baseline_models(
    pair: [crane_predictor::CraneModel; 2],
    outputs: &[Output],
    coupling: crane_predictor::terminals::Coupling,
) -> Vec<StoredModel> {
    let coupled = coupling == crane_predictor::terminals::Coupling::Coupled;
    pair.into_iter()
        .filter(|m| coupled || outputs.contains(&m.output()))
        .map(|model| StoredModel {
            metrics: [("terms".to_string(), model.genes().len() as f64)].into(),
            model,
        })
        .collect()
}

/// The lines `fit` prints for the models it stores, one each: `stored `, then the equation
/// as [`export::text`] writes it (`wide`: what the file holds, weights in full) or, by
/// default, with 3 significant digits and cut to [`TABLE_WIDTH`] columns.
fn stored_models(models: &[StoredModel], wide: bool) -> String {
    let mut s = String::new();
    for m in models {
        let line = if wide {
            format!("stored {}", export::text(&m.model))
        } else {
            cut(&format!("stored {}", short_equation(&m.model)), TABLE_WIDTH)
        };
        let _ = writeln!(s, "{line}");
    }
    s
}

/// `fit --method mggp`: the evolution of `outputs` (a coupled pair together), its front
/// tables, and the file of the models to store: the chosen ones, after the joint polish of a
/// coupled pair, with a coupled single model's partner.
fn fit_mggp(
    fit_runs: &[Run],
    val_runs: &[Run],
    outputs: &[Output],
    settings: &IdentifySettings,
    table: TableStyle,
) -> Result<ModelFile> {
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
    // The identified fronts, and the models to store (with a coupled model's partner).
    let (results, stored): (Vec<identify::Identified>, Vec<crane_predictor::CraneModel>) =
        if outputs.len() == 2 {
            let pair =
                identify::identify_pair(fit_runs, val_runs, settings, Some(&mut on_progress))?;
            for (output, tm) in &pair.earlier {
                tracing::info!(
                    output = %output,
                    evolution_s = tm.evolution.as_secs_f64(),
                    polish_s = tm.polish.as_secs_f64(),
                    "earlier pass done"
                );
            }
            tracing::info!(
                joint_polish_s = pair.joint_polish.as_secs_f64(),
                "joint polish done"
            );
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
        println!("{} front:\n{}", result.output, front_table(result, table));
    }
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
    Ok(ModelFile {
        kind: ModelKind::Mggp,
        terminal_config: settings.terminals.clone(),
        models,
        settings: serde_json::to_value(settings)?,
        seed: Some(settings.identify.mggp.seed),
        // Set by `fit`, as for every method.
        divergence_bounds: None,
    })
}

/// The settings of `fit`: the preset, with a settings file's fields layered over it, and the
/// evolution seed 1 unless the file gives one.
fn fit_settings(preset: &str, file: Option<&Path>) -> Result<IdentifySettings> {
    let mut s = IdentifySettings::preset(preset)?;
    s.identify.mggp.seed = 1;
    let Some(path) = file else {
        return Ok(s);
    };
    Ok(narx::layer_file(&s, path)?)
}

/// How `fit` prints its front tables.
#[derive(Clone, Copy)]
struct TableStyle {
    /// Every column, 5 significant digits, whole equations.
    wide: bool,
    /// ANSI colours: the header bold, the chosen row green.
    colour: bool,
}

/// The width the default front table fits: a terminal of 100 columns.
const TABLE_WIDTH: usize = 100;

/// Whether to colour: `--color always` / `never`, else only onto a terminal and only when
/// `NO_COLOR` is unset or empty (<https://no-color.org>: any non-empty value turns colour
/// off).
fn use_colour(choice: ColorChoice, terminal: bool, no_color: Option<std::ffi::OsString>) -> bool {
    match choice {
        ColorChoice::Always => true,
        ColorChoice::Never => false,
        ColorChoice::Auto => terminal && no_color.is_none_or(|v| v.is_empty()),
    }
}

/// `text` cut to at most `width` characters, the cut marked with `…`.
fn cut(text: &str, width: usize) -> String {
    if text.chars().count() <= width {
        return text.to_string();
    }
    let mut out: String = text.chars().take(width.saturating_sub(1)).collect();
    out.push('…');
    out
}

/// `model` as [`export::text`] writes it, with the weights to 3 significant digits (the
/// default front table's equations: `export --format text` gives them in full).
fn short_equation(model: &crane_predictor::CraneModel) -> String {
    let ps = model.primitive_set();
    let mut s = format!("{}(k) = {:.2e}", model.output().symbol(), model.bias());
    for (g, w) in model.genes().iter().zip(model.weights()) {
        let body = gp_core::text::to_infix(g, &ps);
        // A sum or difference needs parentheses after its weight.
        let body = if matches!(
            g.root().symbol(),
            gp_core::Symbol::Add | gp_core::Symbol::Sub
        ) {
            format!("({body})")
        } else {
            body
        };
        let sign = if w.is_sign_negative() { '-' } else { '+' };
        let _ = write!(s, " {sign} {:.2e}*{body}", w.abs());
    }
    s
}

/// The front of `r`, one member per row, the chosen one marked `*`. By default it fits
/// [`TABLE_WIDTH`] columns: numbers to 3 significant digits, the validation columns instead of
/// the one-step MSE when there are validation runs, equations cut; `wide` prints everything
/// in full.
fn front_table(r: &identify::Identified, style: TableStyle) -> String {
    let (bold, green, reset) = if style.colour {
        ("\x1b[1m", "\x1b[32m", "\x1b[0m")
    } else {
        ("", "", "")
    };
    let or_dash =
        |v: Option<f64>, digits: usize| v.map_or("-".to_string(), |v| format!("{v:.digits$e}"));
    let mut s = String::new();
    if style.wide {
        let _ = writeln!(
            s,
            "{bold}   # complexity   one-step MSE    horizon MSE  P-step Theil  validation MSE  \
             validation Theil  equation{reset}"
        );
        for (i, m) in r.front.iter().enumerate() {
            let (mark, on, off) = if i == r.chosen {
                ('*', green, reset)
            } else {
                (' ', "", "")
            };
            let _ = writeln!(
                s,
                "{on}{mark}{i:>3} {:>10} {:>14.4e} {:>14.4e} {:>13.4e} {:>15} {:>17}  {}{off}",
                m.complexity,
                m.one_step_mse,
                m.horizon_mse,
                m.horizon_theil,
                or_dash(m.validation_horizon_mse, 4),
                or_dash(m.validation_horizon_theil, 4),
                export::text(&m.model)
            );
        }
        return s;
    }
    let validation = r
        .front
        .iter()
        .any(|m| m.validation_horizon_mse.is_some() || m.validation_horizon_theil.is_some());
    // With validation runs the one-step MSE gives way to the validation scores the choice
    // reads (`--wide` shows both).
    let mut header = String::from("   #  cplx");
    if !validation {
        header += " 1-step MSE";
    }
    header += " horiz. MSE    P Theil";
    if validation {
        header += "   val. MSE val. Theil";
    }
    header += "  equation";
    let _ = writeln!(s, "{bold}{header}{reset}");
    for (i, m) in r.front.iter().enumerate() {
        let (mark, on, off) = if i == r.chosen {
            ('*', green, reset)
        } else {
            (' ', "", "")
        };
        let mut row = format!("{mark}{i:>3} {:>5}", m.complexity);
        if !validation {
            let _ = write!(row, " {:>10.2e}", m.one_step_mse);
        }
        let _ = write!(row, " {:>10.2e} {:>10.2e}", m.horizon_mse, m.horizon_theil);
        if validation {
            let _ = write!(
                row,
                " {:>10} {:>10}",
                or_dash(m.validation_horizon_mse, 2),
                or_dash(m.validation_horizon_theil, 2)
            );
        }
        // What is left of the width (less if a complexity or an index outgrew its column).
        let width = TABLE_WIDTH.saturating_sub(row.chars().count() + 2);
        let _ = writeln!(
            s,
            "{on}{row}  {}{off}",
            cut(&short_equation(&m.model), width)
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

/// Says on standard error which model files have no divergence bounds (version-1 files),
/// so their predictions are judged against the range of each run predicted.
fn note_without_bounds(files: &[ModelFile], paths: &[PathBuf]) {
    for (file, path) in files.iter().zip(paths) {
        if file.divergence_bounds.is_none() {
            eprintln!(
                "note: {} has no divergence bounds (a format-version-1 file): a prediction is \
                 judged against {} times the range of the run it predicts, not of the training \
                 runs; fit again to store them",
                path.display(),
                mggp::narx::DEFAULT_DIVERGENCE_FACTOR
            );
        }
    }
}

/// One predicted output of `predict`: its model, and its series on the run as the model's
/// file maps it (`nrun`).
struct PredictedColumn<'a> {
    model: &'a crane_predictor::CraneModel,
    nrun: &'a mggp::narx::NarxRun,
    series: &'a mggp::narx::PredictedSeries,
    slot: usize,
}

impl PredictedColumn<'_> {
    /// The measured and the predicted value at time `k` (within the series).
    fn at(&self, k: usize) -> (f64, f64) {
        let i = k - self.series.first;
        (
            self.series.measured(self.nrun, self.slot)[i],
            self.series.values[self.slot][i],
        )
    }
}

/// Refuses a second model of an output over all the files (`paths` in the same order): two
/// sway models side by side would be two columns, or two rows, of the same name.
fn one_model_per_output(files: &[ModelFile], paths: &[PathBuf]) -> Result<()> {
    let mut seen: Vec<(Output, &Path)> = Vec::new();
    for (file, path) in files.iter().zip(paths) {
        for m in &file.models {
            let output = m.model.output();
            if let Some((_, first)) = seen.iter().find(|(o, _)| *o == output) {
                bail!(
                    "--model {}: a second {output} model (the first is in {}); give one model \
                     of each output",
                    path.display(),
                    first.display()
                );
            }
            seen.push((output, path));
        }
    }
    Ok(())
}

/// The `steps`-ahead prediction of `run` by each file on its own, with the run as that
/// file's terminal set maps it. A pair stored together (coupled or not) is iterated jointly
/// as it was fitted; models from different files are uncoupled (a coupled model's file holds
/// its partner too, so another file cannot add a model of either output). A file's
/// divergence bounds (the training range), when it has them, judge its predictions
/// ([`ModelFile::predictor`]); a version-1 file's are judged against the run's own range.
fn predict_files(
    files: &[ModelFile],
    run: &Run,
    steps: usize,
) -> Result<Vec<(mggp::narx::NarxRun, mggp::narx::PredictedSeries)>> {
    let mut predicted = Vec::with_capacity(files.len());
    for file in files {
        let nrun = crane_predictor::runs::narx_run(run, &file.terminal_config)?;
        let predictor = file.predictor()?;
        let series = predictor
            .k_step(&nrun, steps)
            .map_err(crane_predictor::PredictorError::from)?;
        predicted.push((nrun, series));
    }
    Ok(predicted)
}

/// The columns of `predicted` (one per model, in file order) and the times every one of
/// them predicts, `first..end` (files with different lags start at different times).
fn common_columns<'a>(
    files: &'a [ModelFile],
    predicted: &'a [(mggp::narx::NarxRun, mggp::narx::PredictedSeries)],
) -> (Vec<PredictedColumn<'a>>, std::ops::Range<usize>) {
    let columns: Vec<PredictedColumn> = files
        .iter()
        .zip(predicted)
        .flat_map(|(file, (nrun, series))| {
            file.models
                .iter()
                .enumerate()
                .map(move |(slot, m)| PredictedColumn {
                    model: &m.model,
                    nrun,
                    series,
                    slot,
                })
        })
        .collect();
    let first = columns.iter().map(|c| c.series.first).max().unwrap_or(0);
    let end = columns
        .iter()
        .map(|c| c.series.first + c.series.len())
        .min()
        .unwrap_or(0);
    (columns, first..end.max(first))
}

fn predict(model_paths: &[PathBuf], run_path: &Path, steps: usize, out: &Path) -> Result<()> {
    check_steps("--steps", steps)?;
    let mut inputs: Vec<(&str, &Path)> = model_paths
        .iter()
        .map(|p| ("--model", p.as_path()))
        .collect();
    inputs.push(("--run", run_path));
    check_output("--out", out, &inputs)?;
    let files: Vec<ModelFile> = model_paths
        .iter()
        .map(|p| load_model(p))
        .collect::<Result<_>>()?;
    one_model_per_output(&files, model_paths)?;
    let run = Run::load(run_path)?;
    let predicted = predict_files(&files, &run, steps)?;
    let (mut columns, rows) = common_columns(&files, &predicted);
    columns.sort_by_key(|c| c.model.output().index());
    let (first, end) = (rows.start, rows.end);
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["k".to_string()];
    for c in &columns {
        let symbol = c.model.output().symbol();
        header.push(format!("{symbol}_measured"));
        header.push(format!("{symbol}_predicted_{steps}"));
    }
    w.write_record(&header)?;
    for k in first..end {
        let mut rec = vec![k.to_string()];
        for c in &columns {
            let (measured, value) = c.at(k);
            rec.push(format!("{measured}"));
            rec.push(format!("{value}"));
        }
        w.write_record(&rec)?;
    }
    let bytes = w.into_inner().context("writing CSV")?;
    write_atomic(out, &bytes)?;
    // A diverged prediction is NaN in the file; say so rather than leave it to be found.
    for c in &columns {
        let values: Vec<f64> = (first..end).map(|k| c.at(k).1).collect();
        let diverged = values.iter().filter(|v| !v.is_finite()).count();
        if let Some(at) = values.iter().position(|v| !v.is_finite()) {
            eprintln!(
                "warning: {}: the {steps}-step prediction of the {} diverged at {diverged} of {} \
                 samples (first at k = {}); they are NaN in {}",
                run_path.display(),
                c.model.output(),
                values.len(),
                first + at,
                out.display()
            );
        }
    }
    // After the work: an error is the only line of a failed command.
    note_without_bounds(&files, model_paths);
    tracing::info!(rows = end.saturating_sub(first), out = %out.display(), "prediction written");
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
    one_model_per_output(&files, model_paths)?;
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
    let lags: Vec<usize> = files.iter().map(|f| f.terminal_config.max_lag()).collect();
    if lags.iter().any(|&l| l != lags[0]) {
        eprintln!(
            "note: the model files' lags differ (largest lag per file: {}): every model is scored on \
             the samples all of them predict",
            lags.iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let table = common_metrics(&files, &runs, steps)?;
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
    note_without_bounds(&files, model_paths);
    Ok(())
}

/// One row of `evaluate`'s table: the `steps`-ahead metrics of one model on every run.
struct EvaluatedRow {
    steps: usize,
    output: Output,
    per_run: Vec<mggp::narx::Metrics>,
    summary: mggp::narx::MetricsSummary,
}

/// The k-step metrics of every model of `files` (in file order) on `runs` for each `k` in
/// `steps`, each file predicted on its own as `predict` does, every model scored on the
/// samples all of them predict: models of the same lags on their whole series (as
/// [`identify::evaluate`]), a model of shorter lags on the later start of the others.
fn common_metrics(files: &[ModelFile], runs: &[Run], steps: &[usize]) -> Result<Vec<EvaluatedRow>> {
    let models = files.iter().map(|f| f.models.len()).sum::<usize>();
    let mut rows = Vec::new();
    for &k in steps {
        let mut per_model = vec![Vec::with_capacity(runs.len()); models];
        for run in runs {
            let predicted = predict_files(files, run, k)?;
            let (columns, times) = common_columns(files, &predicted);
            if times.is_empty() {
                bail!(
                    "run {} ({} samples): no sample that every model predicts {k} steps ahead",
                    run.name,
                    run.len()
                );
            }
            for (column, out) in columns.iter().zip(&mut per_model) {
                let (measured, predicted): (Vec<f64>, Vec<f64>) =
                    times.clone().map(|i| column.at(i)).unzip();
                out.push(mggp::narx::Metrics::of(&measured, &predicted));
            }
        }
        let outputs = files
            .iter()
            .flat_map(|f| f.models.iter().map(|m| m.model.output()));
        for (output, per_run) in outputs.zip(per_model) {
            rows.push(EvaluatedRow {
                steps: k,
                output,
                summary: mggp::narx::MetricsSummary::of(&per_run),
                per_run,
            });
        }
    }
    Ok(rows)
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
    let name = name.unwrap_or_else(|| crane_predictor::default_function_name(m));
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

/// Each run's name and length, for [`check_run_lengths`].
fn run_lengths(runs: &[Run]) -> Vec<(String, usize)> {
    runs.iter().map(|r| (r.name.clone(), r.len())).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_only_on_a_terminal_without_no_color() {
        use std::ffi::OsString;
        for (choice, terminal, no_color, want) in [
            (ColorChoice::Auto, true, None, true),
            (ColorChoice::Auto, false, None, false),
            (ColorChoice::Auto, true, Some(""), true),
            (ColorChoice::Auto, true, Some("1"), false),
            (ColorChoice::Auto, true, Some("false"), false),
            (ColorChoice::Always, false, Some("1"), true),
            (ColorChoice::Never, true, None, false),
        ] {
            let env = no_color.map(OsString::from);
            assert_eq!(
                use_colour(choice, terminal, env),
                want,
                "{terminal} {no_color:?}"
            );
        }
    }

    #[test]
    fn cut_marks_the_cut_and_counts_characters() {
        assert_eq!(cut("abc", 3), "abc");
        assert_eq!(cut("abcd", 3), "ab…");
        assert_eq!(cut("ααα", 3), "ααα");
        assert_eq!(cut("αααα", 2), "α…");
    }

    /// A test member: complexity, [one-step MSE, horizon MSE, P-step Theil], the validation
    /// [horizon MSE, P-step Theil], the number of genes and the weights.
    type Member = (usize, [f64; 3], Option<[f64; 2]>, usize, f64);

    /// A front of `members` sway models `alpha(k) = b + w·alpha(k-1) + …` with `genes` genes
    /// and the given scores, the last one chosen.
    fn front(members: &[Member]) -> identify::Identified {
        use crane_predictor::{CraneModel, Output, TerminalConfig};
        use gp_core::{Symbol, Tree};
        let config = TerminalConfig::simulation();
        let terminals = config.terminals(Output::Sway);
        let front = members
            .iter()
            .map(
                |&(complexity, [one, horizon, theil], validation, genes, w)| {
                    let gene =
                        Tree::from_postfix(&[Symbol::Var(5), Symbol::Var(0), Symbol::Add]).unwrap();
                    let model = CraneModel::new(
                        Output::Sway,
                        terminals.clone(),
                        vec![gene; genes],
                        w,
                        vec![w; genes],
                    )
                    .unwrap();
                    identify::FrontMember {
                        model,
                        complexity,
                        one_step_mse: one,
                        horizon_mse: horizon,
                        validation_horizon_mse: validation.map(|v| v[0]),
                        horizon_theil: theil,
                        validation_horizon_theil: validation.map(|v| v[1]),
                        free_run_rms: horizon,
                        validation_free_run_rms: None,
                        origin: Default::default(),
                    }
                },
            )
            .collect::<Vec<_>>();
        identify::Identified {
            output: Output::Sway,
            chosen: front.len() - 1,
            front,
            partner: None,
            generations: 1,
            timings: Default::default(),
        }
    }

    /// Without the escape sequences of [`front_table`]'s colours.
    fn plain(text: &str) -> String {
        ["\x1b[1m", "\x1b[32m", "\x1b[0m"]
            .iter()
            .fold(text.to_string(), |t, e| t.replace(e, ""))
    }

    fn score() -> impl proptest::strategy::Strategy<Value = f64> {
        use proptest::prelude::*;
        prop_oneof![
            0.0..10.0f64,
            1e-300..1e-200f64,
            1e200..f64::MAX,
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(0.0),
        ]
    }

    proptest::proptest! {
        /// Any front, any scores (NaN, infinity, extreme magnitudes), any equation length and
        /// a complexity up to the engine's limits: the default table fits 100 columns, one
        /// row per member with the chosen one marked, colour only adds escape sequences, and
        /// the wide table has the full equation.
        #[test]
        fn the_default_front_table_fits_100_columns(
            members in proptest::collection::vec(
                (
                    0usize..100_000_000,
                    [score(), score(), score()],
                    proptest::option::of([score(), score()]),
                    1usize..12,
                    -1e6..1e6f64,
                ),
                1..12,
            ),
        ) {
            let r = front(&members);
            for colour in [false, true] {
                let text = front_table(&r, TableStyle { wide: false, colour });
                let text = if colour {
                    proptest::prop_assert!(text.contains("\x1b[32m*"));
                    plain(&text)
                } else {
                    proptest::prop_assert!(!text.contains('\x1b'));
                    text
                };
                proptest::prop_assert_eq!(text.lines().count(), members.len() + 1);
                for line in text.lines() {
                    proptest::prop_assert!(line.chars().count() <= TABLE_WIDTH, "{}", line);
                }
                proptest::prop_assert_eq!(text.lines().filter(|l| l.starts_with('*')).count(), 1);
                let validation = members.iter().any(|m| m.2.is_some());
                proptest::prop_assert_eq!(text.contains("val. Theil"), validation);
                proptest::prop_assert_eq!(text.contains("1-step MSE"), !validation);
            }
            let wide = front_table(&r, TableStyle { wide: true, colour: false });
            for (line, m) in wide.lines().skip(1).zip(&r.front) {
                proptest::prop_assert!(line.ends_with(&export::text(&m.model)), "{}", line);
            }
        }
    }

    #[test]
    fn short_equations_round_the_weights() {
        let r = front(&[(3, [1.0; 3], None, 2, -0.000123456)]);
        assert_eq!(
            short_equation(&r.front[0].model),
            "alpha(k) = -1.23e-4 - 1.23e-4*(alpha(k-1) + u(k-1)) - 1.23e-4*(alpha(k-1) + u(k-1))"
        );
    }
}
