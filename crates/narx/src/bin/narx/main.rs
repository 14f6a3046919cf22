//! The `narx` command-line tool: identify, evaluate, predict and export symbolic NARX models
//! of any system from plain CSV input/output data (see `docs/CLI.md`).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand, ValueEnum};
use gp_core::Symbol;
use mggp::narx::frols::{FrolsConfig, TermScore, fit_frols};
use mggp::narx::identify::{IdentifyConfig, Objective, SelectionRule, identify_system};
use mggp::narx::{
    ArxConfig, ArxGrid, Channel, Coupling, DEFAULT_DIVERGENCE_FACTOR, DivergenceBounds, LagGrid,
    Metrics, NarxRun, NarxSpec, RunConstant, embed_model, select_arx,
};
use narx::cli::{FrolsFlags, check_run_lengths};
use narx::export::{self, Language, NarxExport, WeightStyle, check_function_name};
use narx::{DataArg, ModelKind, NarxModelFile, NarxStoredModel, check_output, write_atomic};

/// The most worker threads `--threads` starts (results do not depend on the number).
const MAX_THREADS: usize = 1024;
/// The largest `--steps`, and the largest `--skip`: lags plus steps never overflow.
const MAX_STEPS: usize = 10_000_000;
/// The largest lag, and the largest dead time, of `--lags` and `--delay`, in samples.
const MAX_LAG: usize = 10_000;
/// The most lags one channel lists.
const MAX_LAGS_PER_CHANNEL: usize = 1000;
/// The largest FROLS `--max-terms`.
const MAX_TERMS: usize = 10_000;
/// The most FROLS candidate terms per output, `C(regressors + degree, degree)`: each is
/// scored against every row at every step of the selection.
const MAX_CANDIDATES: u128 = 1_000_000;
/// The largest `--ts` (and the smallest is above 0).
const MAX_SAMPLE_TIME: f64 = 1e9;
/// The most FROLS hybrids (`--frols-hybrids`): each costs a polish like a front member's.
const MAX_HYBRIDS: usize = 100;
/// The most Levenberg–Marquardt iterations of the polish (`--polish-iterations`).
const MAX_ITERATIONS: usize = 100_000;

#[derive(Parser)]
#[command(
    name = "narx",
    version,
    about = "Identify symbolic NARX models of any system from CSV input/output data by \
             multi-gene genetic programming",
    long_about = "Identify symbolic NARX models of any system from CSV input/output data by \
                  multi-gene genetic programming.\n\nA data argument (DATA) is \
                  `FILE[:A..B][,NAME=COLUMN|NAME=VALUE ...]`: a CSV file with a header, \
                  optionally only its data rows A..B (0-based, end exclusive), with channel NAME \
                  read from COLUMN (default: the column named like the channel) and run constant \
                  NAME set to VALUE. Example: `--train tanks.csv:0..800,u=uEst,y=yEst`."
)]
struct Cli {
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, global = true)]
    threads: Option<usize>,
    #[command(subcommand)]
    command: Command,
}

/// The error objective of the evolution.
#[derive(Clone, Copy, ValueEnum)]
enum ObjectiveArg {
    /// Mean squared error of the 1..P-step iterated predictions from every start (eq. 4).
    Horizon,
    /// Free-run simulation error: one start per run, iterated to its end.
    FreeRun,
}

/// How the model is chosen from the final front (on the validation data when given).
#[derive(Clone, Copy, ValueEnum)]
enum ChooseArg {
    /// The simplest member within 1 % of the lowest P-step Theil coefficient.
    PStep,
    /// The simplest member within 1 % of the lowest free-run RMS.
    FreeRun,
    /// The simplest member within 2 % of the lowest horizon MSE.
    HorizonMse,
    /// The lowest horizon MSE.
    Lowest,
    /// The knee of the front.
    Knee,
}

/// What `fit` identifies.
#[derive(Clone, Copy, ValueEnum)]
enum Method {
    /// Multi-gene genetic programming.
    Mggp,
    /// A least-squares ARX model with bias, orders na, nb in 1..4 (delay: the dead time)
    /// chosen by the free-run error on the validation data (the training data without).
    Arx,
    /// A polynomial NARX model over the same lags and run constants, its terms chosen by
    /// forward orthogonal regression with the error reduction ratio (FROLS).
    Frols,
}

// Parsed once per process: the size of the largest variant does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
enum Command {
    /// Identify one model per output from training (and validation) data.
    Fit {
        /// Input channel names (repeat for several inputs).
        #[arg(long = "input", required = true)]
        inputs: Vec<String>,
        /// Output channel names (repeat for several outputs).
        #[arg(long = "output", required = true)]
        outputs: Vec<String>,
        /// Run constant names (each DATA argument gives its value as NAME=VALUE).
        #[arg(long = "constant")]
        constants: Vec<String>,
        /// Training data (repeat for several runs).
        #[arg(long = "train", required = true, value_name = "DATA")]
        train: Vec<String>,
        /// Validation data: only scores the final front for the choice.
        #[arg(long = "validation", value_name = "DATA")]
        validation: Vec<String>,
        /// Lags of a channel, `NAME=1..5`, `NAME=3` (meaning 1..3) or `NAME=1,2,5`
        /// (default: 1..3 for every channel).
        #[arg(long = "lags", value_name = "NAME=LAGS")]
        lags: Vec<String>,
        /// Dead time of an input in samples, `NAME=N`: its lags are shifted to start at N.
        #[arg(long = "delay", value_name = "NAME=N")]
        delays: Vec<String>,
        /// A median ensemble over a grid of lag sets: channel NAME keeps the first A, A+1, …,
        /// B of its lags (`NAME=A..B`, or `NAME=N`); one model is identified at every
        /// combination (same method, settings and seed) and the file predicts with the
        /// per-sample median of their predictions. Repeat for several channels
        /// (default: no ensemble).
        #[arg(long = "ensemble-lags", value_name = "NAME=A..B")]
        ensemble_lags: Vec<String>,
        /// Sample time of the data (recorded in the model file).
        #[arg(long)]
        ts: Option<f64>,
        /// Every output's model sees every output's lags; models are predicted jointly.
        #[arg(long)]
        coupled: bool,
        /// The function set, comma separated: add, sub, mul, aq, neg, square, sqrt, sin, cos,
        /// tanh, exp, log.
        #[arg(long, value_delimiter = ',', default_value = "add,sub,mul,aq")]
        functions: Vec<String>,
        /// The error objective.
        #[arg(long, value_enum, default_value = "horizon")]
        objective: ObjectiveArg,
        /// The prediction horizon P of the horizon objective and of the P-step choice.
        #[arg(long, default_value_t = 20)]
        horizon: usize,
        /// How the model is chosen from the front.
        #[arg(long, value_enum, default_value = "p-step")]
        choose: ChooseArg,
        /// Samples at the start of each run skipped by the free-run RMS.
        #[arg(long, default_value_t = 0)]
        skip: usize,
        /// Individuals per generation.
        #[arg(long, default_value_t = 200)]
        population: usize,
        /// Generations.
        #[arg(long, default_value_t = 100)]
        generations: usize,
        /// Master seed of the evolution.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Settings JSON (an `IdentifyConfig`, any subset of its fields), layered over the
        /// settings the flags give.
        #[arg(long)]
        settings: Option<PathBuf>,
        /// MGGP, a least-squares ARX or a FROLS polynomial NARX over the same lags.
        #[arg(long, value_enum, default_value = "mggp")]
        method: Method,
        #[command(flatten)]
        frols_flags: FrolsFlags,
        /// FROLS: refine the kept terms' weights by Levenberg–Marquardt on the objective
        /// (`--objective`: P = --horizon, or the free run; jointly when --coupled).
        #[arg(long)]
        polish: bool,
        /// MGGP: the FROLS model over the same regressors (`--degree`, `--max-terms`,
        /// `--criterion`), polished like the front, joins the final front as a candidate.
        #[arg(long)]
        frols_candidate: bool,
        /// MGGP with --frols-candidate: this many hybrids, the FROLS terms with the genes of
        /// one of the most accurate evolved members, join the final front too.
        #[arg(long, default_value_t = 0)]
        frols_hybrids: usize,
        /// Levenberg–Marquardt iterations of the final polish (MGGP's front, FROLS with
        /// --polish) [default: 50].
        #[arg(long)]
        polish_iterations: Option<usize>,
        /// Model file to write (checked to be writable before the fit).
        #[arg(long)]
        out: PathBuf,
    },
    /// Metrics of a model on data: k-step-ahead and free-run (simulation).
    Evaluate {
        /// Model file.
        #[arg(long)]
        model: PathBuf,
        /// Data to score (repeat for several runs).
        #[arg(long = "data", required = true, value_name = "DATA")]
        data: Vec<String>,
        /// Steps ahead, comma separated; `free` is the free run.
        #[arg(long, value_delimiter = ',', default_value = "1,10,free")]
        steps: Vec<String>,
        /// Samples at the start of each run left out of the scores (an initialisation window).
        #[arg(long, default_value_t = 0)]
        skip: usize,
    },
    /// Write the k-step-ahead (or free-run) prediction of data as CSV.
    Predict {
        /// Model file.
        #[arg(long)]
        model: PathBuf,
        /// The data to predict.
        #[arg(long, value_name = "DATA")]
        data: String,
        /// Steps ahead, or `free` for the free run.
        #[arg(long, default_value = "free")]
        steps: String,
        /// CSV file to write.
        #[arg(long)]
        out: PathBuf,
    },
    /// Print a model's equations, or its one-step function as C, Rust or Structured Text.
    Export {
        /// Model file.
        #[arg(long)]
        model: PathBuf,
        /// `text`, `latex` (θ symbols and a weights table), `latex-numeric`, `c`, `rust` or
        /// `st` (IEC 61131-3 Structured Text).
        #[arg(long, default_value = "text")]
        format: String,
        /// Function name of generated code (default: `narx_` and the output name, as an identifier).
        #[arg(long)]
        name: Option<String>,
    },
}

fn main() {
    let cli = Cli::parse();
    if let Err(e) = run(cli) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn run(cli: Cli) -> Result<()> {
    if let Some(n) = cli.threads {
        // Rayon starts every thread up front: 2^64 - 1 of them would never finish starting.
        if n == 0 || n > MAX_THREADS {
            bail!("--threads {n}: expected 1..{MAX_THREADS} threads");
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("setting up the thread pool")?;
    }
    match cli.command {
        Command::Fit {
            inputs,
            outputs,
            constants,
            train,
            validation,
            lags,
            delays,
            ensemble_lags,
            ts,
            coupled,
            functions,
            objective,
            horizon,
            choose,
            skip,
            population,
            generations,
            seed,
            settings,
            method,
            frols_flags,
            polish,
            frols_candidate,
            frols_hybrids,
            polish_iterations,
            out,
        } => {
            let uses_frols = matches!(method, Method::Frols) || frols_candidate;
            if polish && !matches!(method, Method::Frols) {
                bail!("--polish needs --method frols (MGGP's front is always polished)");
            }
            if frols_flags.any() && !uses_frols {
                bail!(
                    "--degree, --max-terms, --criterion, --score, --sqrt-factors and \
                     --simulation-window need --method frols or --frols-candidate"
                );
            }
            if frols_candidate && !matches!(method, Method::Mggp) {
                bail!("--frols-candidate needs --method mggp (the candidate joins MGGP's front)");
            }
            if frols_hybrids > 0 && !frols_candidate {
                bail!("--frols-hybrids {frols_hybrids} needs --frols-candidate");
            }
            if frols_hybrids > MAX_HYBRIDS {
                bail!("--frols-hybrids {frols_hybrids}: expected at most {MAX_HYBRIDS}");
            }
            if let Some(n) = polish_iterations
                && n > MAX_ITERATIONS
            {
                bail!("--polish-iterations {n}: expected at most {MAX_ITERATIONS}");
            }
            let frols_config = frols_flags.config();
            if uses_frols {
                frols_config.validate()?;
                if frols_config.max_terms > MAX_TERMS {
                    bail!(
                        "--max-terms {}: expected at most {MAX_TERMS}",
                        frols_config.max_terms
                    );
                }
            }
            if let Some(t) = ts
                && !(t.is_finite() && t > 0.0 && t <= MAX_SAMPLE_TIME)
            {
                bail!(
                    "--ts {t:e}: expected a sample time, finite, > 0 and at most \
                     {MAX_SAMPLE_TIME:e}"
                );
            }
            let spec = build_spec(&inputs, &outputs, &constants, &lags, &delays, coupled)?;
            if uses_frols {
                check_candidates(&spec, frols_config.degree)?;
            }
            let grid = parse_lag_grid(&ensemble_lags)?;
            let member_specs = match &grid {
                Some(grid) => {
                    if matches!(method, Method::Arx) {
                        bail!(
                            "--ensemble-lags needs --method mggp or frols (the ARX fit chooses \
                             its orders itself)"
                        );
                    }
                    Some(grid.specs(&spec).context("--ensemble-lags")?)
                }
                None => None,
            };
            // Every input is known before a file is opened: the output is checked before any
            // of them (the settings too) is read.
            let train = parse_data(&train)?;
            let validation = parse_data(&validation)?;
            let mut sources: Vec<(&str, &Path)> = train
                .iter()
                .map(|d| ("--train", d.path.as_path()))
                .chain(
                    validation
                        .iter()
                        .map(|d| ("--validation", d.path.as_path())),
                )
                .collect();
            sources.extend(settings.as_deref().map(|p| ("--settings", p)));
            check_output("--out", &out, &sources)?;
            let mut config = IdentifyConfig::default();
            config.mggp.population_size = population;
            config.mggp.generations = generations;
            config.mggp.seed = seed;
            config.functions = functions
                .iter()
                .map(|f| parse_function(f))
                .collect::<Result<_>>()?;
            config.objective = match objective {
                ObjectiveArg::Horizon => Objective::Horizon,
                ObjectiveArg::FreeRun => Objective::FreeRun,
            };
            config.horizon.horizon = horizon;
            config.selection = match choose {
                ChooseArg::PStep => SelectionRule::Parsimonious,
                ChooseArg::FreeRun => SelectionRule::ParsimoniousFreeRun,
                ChooseArg::HorizonMse => SelectionRule::ParsimoniousHorizonMse,
                ChooseArg::Lowest => SelectionRule::LowestValidationError,
                ChooseArg::Knee => SelectionRule::Knee,
            };
            config.free_run_skip = skip;
            if frols_candidate {
                config.frols_candidate = Some(frols_config.clone());
                config.frols_hybrids = frols_hybrids;
            }
            if let Some(n) = polish_iterations {
                config.polish_iterations = n;
            }
            if let Some(path) = &settings {
                config = layer_settings(&config, path)?;
            }
            config.validate()?;
            if config.free_run_skip > MAX_STEPS {
                bail!(
                    "--skip {} (or the settings' free_run_skip): expected at most {MAX_STEPS}",
                    config.free_run_skip
                );
            }
            let train = load_runs(&spec, &train)?;
            let validation = load_runs(&spec, &validation)?;
            if matches!(method, Method::Mggp) && matches!(config.objective, Objective::Horizon) {
                check_run_lengths(
                    &[
                        ("training", run_lengths(&train)),
                        ("validation", run_lengths(&validation)),
                    ],
                    spec.max_lag(),
                    config.horizon.horizon,
                    "give no start of the objective",
                )?;
            }
            let fit = |spec: &NarxSpec| match method {
                Method::Mggp => fit_mggp(spec, &train, &validation, &config),
                Method::Arx => fit_arx(spec, &train, &validation),
                Method::Frols => {
                    fit_frols_file(spec, &train, &frols_config, polish.then_some(&config))
                }
            };
            let file = match (&grid, member_specs) {
                (Some(grid), Some(members)) => fit_ensemble(
                    &spec,
                    grid,
                    &members,
                    &train,
                    &validation,
                    config.free_run_skip,
                    fit,
                )?,
                _ => fit(&spec)?,
            };
            let file = NarxModelFile {
                sample_time: ts,
                ..file
            };
            file.save(&out)?;
            eprintln!("wrote {}", out.display());
            Ok(())
        }
        Command::Evaluate {
            model,
            data,
            steps,
            skip,
        } => evaluate(&model, &data, &steps, skip),
        Command::Predict {
            model,
            data,
            steps,
            out,
        } => predict(&model, &data, &steps, &out),
        Command::Export {
            model,
            format,
            name,
        } => export_model(&model, &format, name.as_deref()),
    }
}

/// Prints every model of a file as `format`; the format and a function name are checked
/// before the file is read.
fn export_model(model: &Path, format: &str, name: Option<&str>) -> Result<()> {
    let language = match format {
        "text" | "latex" | "latex-numeric" => None,
        "c" => Some(Language::C),
        "rust" => Some(Language::Rust),
        "st" => Some(Language::StructuredText),
        other => bail!(
            "--format {}: expected text, latex, latex-numeric, c, rust or st",
            short(other)
        ),
    };
    if let (Some(name), Some(language)) = (name, language) {
        check_function_name(name, language).context("--name")?;
    }
    let file = load_model(model)?;
    let count = file.members.len() + 1;
    // A line of text as a comment of the format (plain for `text`).
    let comment = |text: String| match language {
        None if format == "text" => text,
        None => format!("% {text}"),
        Some(Language::C) => format!("/* {text} */"),
        Some(Language::Rust) => format!("// {text}"),
        Some(Language::StructuredText) => format!("(* {text} *)"),
    };
    if file.is_ensemble() {
        println!(
            "{}",
            comment(format!(
                "median ensemble of {count} members: the prediction is the per-sample median \
                 of the members' predictions, each member iterated on its own output"
            ))
        );
    }
    for (index, m) in file
        .all_members()
        .enumerate()
        .flat_map(|(i, ms)| ms.iter().map(move |m| (i, m)))
    {
        if file.is_ensemble() {
            println!("{}", comment(format!("member {} of {count}:", index + 1)));
        }
        let view = NarxExport {
            spec: &file.spec,
            output: m.output,
            model: &m.model,
        };
        let function = name.map_or_else(
            || {
                let out: String = file.spec.outputs()[m.output]
                    .name
                    .chars()
                    .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
                    .collect();
                format!("narx_{out}")
            },
            str::to_string,
        );
        // Each member's code is its own function: `NAME_1`, `NAME_2`, ...
        let function = if file.is_ensemble() {
            format!("{function}_{}", index + 1)
        } else {
            function
        };
        // A generator's error (a terminal whose identifier would not compile) names the
        // file and the model.
        let code = |r: Result<String, narx::Error>| {
            r.with_context(|| {
                format!(
                    "{}: the model of {}",
                    model.display(),
                    file.spec.outputs()[m.output].name
                )
            })
        };
        let text = match language {
            None if format == "text" => export::text(&view),
            None if format == "latex" => export::latex(&view, WeightStyle::Symbolic),
            None => export::latex(&view, WeightStyle::Numeric { digits: 5 }),
            Some(Language::C) => code(export::c(&view, &function))?,
            Some(Language::Rust) => code(export::rust(&view, &function))?,
            Some(Language::StructuredText) => code(export::structured_text(&view, &function))?,
        };
        println!("{text}");
    }
    Ok(())
}

fn parse_function(name: &str) -> Result<Symbol> {
    Ok(match name.trim() {
        "add" => Symbol::Add,
        "sub" => Symbol::Sub,
        "mul" => Symbol::Mul,
        "aq" => Symbol::Aq,
        "neg" => Symbol::Neg,
        "square" => Symbol::Square,
        "sqrt" => Symbol::Sqrt,
        "sin" => Symbol::Sin,
        "cos" => Symbol::Cos,
        "tanh" => Symbol::Tanh,
        "exp" => Symbol::Exp,
        "log" => Symbol::Log,
        other => bail!(
            "--functions: unknown function `{}`, expected add, sub, mul, aq, neg, square, sqrt, \
             sin, cos, tanh, exp or log",
            short(other)
        ),
    })
}

/// Lags `1..5`, `3` (1..3) or `1,2,5`: each in `1..=MAX_LAG`, at most
/// `MAX_LAGS_PER_CHANNEL` of them (checked before any list is built).
fn parse_lags(text: &str) -> Result<Vec<usize>> {
    let shown = short(text);
    let bad = || {
        format!(
            "lags `{shown}`: expected `A..B`, `N` (1..N) or `A,B,C` with lags 1..={MAX_LAG}, at \
             most {MAX_LAGS_PER_CHANNEL} of them"
        )
    };
    let lag = |t: &str| -> Result<usize> {
        t.trim()
            .parse::<usize>()
            .ok()
            .filter(|l| (1..=MAX_LAG).contains(l))
            .with_context(bad)
    };
    let lags: Vec<usize> = if let Some((a, b)) = text.split_once("..") {
        let (a, b) = (lag(a)?, lag(b.trim().trim_start_matches('='))?);
        if a > b || b - a >= MAX_LAGS_PER_CHANNEL {
            bail!(bad());
        }
        (a..=b).collect()
    } else if text.contains(',') {
        let parts: Vec<&str> = text.split(',').collect();
        if parts.len() > MAX_LAGS_PER_CHANNEL {
            bail!(bad());
        }
        parts.into_iter().map(lag).collect::<Result<_>>()?
    } else {
        let n = lag(text)?;
        if n > MAX_LAGS_PER_CHANNEL {
            bail!(bad());
        }
        (1..=n).collect()
    };
    Ok(lags)
}

/// At most 40 characters of a flag's text, for an error message.
fn short(text: &str) -> String {
    let mut s: String = text.chars().take(40).collect();
    if text.chars().nth(40).is_some() {
        s.push('…');
    }
    s
}

fn key_value<'a>(arg: &'a str, flag: &str) -> Result<(&'a str, &'a str)> {
    arg.split_once('=')
        .map(|(k, v)| (k.trim(), v.trim()))
        .with_context(|| {
            let shown: String = arg.chars().take(60).collect();
            format!("{flag} `{shown}`: expected NAME=VALUE")
        })
}

fn build_spec(
    inputs: &[String],
    outputs: &[String],
    constants: &[String],
    lags: &[String],
    delays: &[String],
    coupled: bool,
) -> Result<NarxSpec> {
    let mut lag_of: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for l in lags {
        let (name, value) = key_value(l, "--lags")?;
        if !inputs.iter().chain(outputs).any(|c| c == name) {
            bail!(
                "--lags {}: `{}` is neither an --input nor an --output",
                short(l),
                short(name)
            );
        }
        lag_of.insert(name, parse_lags(value)?);
    }
    for d in delays {
        let (name, value) = key_value(d, "--delay")?;
        if !inputs.iter().any(|c| c == name) {
            bail!("--delay {}: `{}` is not an --input", short(d), short(name));
        }
        let n: usize = value
            .parse()
            .ok()
            .filter(|&n| (1..=MAX_LAG).contains(&n))
            .with_context(|| {
                format!(
                    "--delay {}: expected a dead time of 1..={MAX_LAG} samples",
                    short(d)
                )
            })?;
        let l = lag_of.entry(name).or_insert_with(|| (1..=3).collect());
        let first = l.iter().copied().min().unwrap_or(1);
        // Lags and dead time are at most MAX_LAG each: the shifted lags stay below 2·MAX_LAG.
        for v in l.iter_mut() {
            *v = *v - first + n;
        }
    }
    let channel = |n: &String| {
        Channel::new(
            n.clone(),
            lag_of
                .get(n.as_str())
                .cloned()
                .unwrap_or_else(|| (1..=3).collect()),
        )
    };
    Ok(NarxSpec::new(
        inputs.iter().map(channel).collect(),
        outputs.iter().map(channel).collect(),
        constants
            .iter()
            .map(|c| RunConstant::new(c.clone()))
            .collect(),
        if coupled {
            Coupling::Coupled
        } else {
            Coupling::Uncoupled
        },
    )?)
}

/// Refuses a FROLS degree whose candidate set, `C(r + degree, degree)` monomials over an
/// output's `r` regressors (with the constant), exceeds [`MAX_CANDIDATES`].
fn check_candidates(spec: &NarxSpec, degree: usize) -> Result<()> {
    for o in 0..spec.outputs().len() {
        let r = spec.regressors(o).len() as u128;
        // C(r + i, i) = C(r + i - 1, i - 1) · (r + i) / i, exact at every step.
        let mut count: Option<u128> = Some(1);
        for i in 1..=degree as u128 {
            count = count
                .and_then(|c| c.checked_mul(r + i))
                .map(|c| c / i)
                .filter(|&c| c <= MAX_CANDIDATES);
        }
        if count.is_none() {
            bail!(
                "--degree {degree}: the {} regressors of output {} give more than \
                 {MAX_CANDIDATES} candidate terms; lower the degree or the lags",
                r,
                spec.outputs()[o].name
            );
        }
    }
    Ok(())
}

/// Reads a model file; every error names it (those about a field or the version carry no
/// path of their own).
fn load_model(path: &Path) -> Result<NarxModelFile> {
    use narx::Error as E;
    NarxModelFile::load(path).map_err(|e| match e {
        E::Io { .. } | E::ModelJson { .. } => e.into(),
        other => anyhow::Error::new(other).context(path.display().to_string()),
    })
}

/// Says on standard error that a model file has no divergence bounds (a version-1 file),
/// so its predictions are judged against the range of each run predicted.
fn note_without_bounds(path: &Path, file: &NarxModelFile) {
    if file.divergence_bounds.is_none() {
        eprintln!(
            "note: {} has no divergence bounds (a format-version-1 file): a prediction is \
             judged against {DEFAULT_DIVERGENCE_FACTOR} times the range of the run it predicts, \
             not of the training runs; fit again to store them",
            path.display()
        );
    }
}

/// Parses DATA arguments (no file is opened).
fn parse_data(args: &[String]) -> Result<Vec<DataArg>> {
    Ok(args
        .iter()
        .map(|a| DataArg::parse(a))
        .collect::<Result<_, _>>()?)
}

fn load_runs(spec: &NarxSpec, args: &[DataArg]) -> Result<Vec<NarxRun>> {
    Ok(args
        .iter()
        .map(|a| a.load(spec))
        .collect::<Result<_, _>>()?)
}

fn layer_settings(config: &IdentifyConfig, path: &Path) -> Result<IdentifyConfig> {
    Ok(narx::layer_file(config, path)?)
}

/// Each run's name (quoted) and length, for [`check_run_lengths`].
fn run_lengths(runs: &[NarxRun]) -> Vec<(String, usize)> {
    runs.iter()
        .map(|r| (format!("`{}`", r.name), r.len()))
        .collect()
}

/// `--steps`: `free` (the free run, `None`) or a number of steps ahead in `1..=MAX_STEPS`.
fn parse_steps(text: &str) -> Result<Option<usize>> {
    let t = text.trim();
    if t == "free" {
        return Ok(None);
    }
    let shown = short(t);
    t.parse::<usize>()
        .ok()
        .filter(|k| (1..=MAX_STEPS).contains(k))
        .map(Some)
        .with_context(|| format!("--steps {shown}: expected 1..={MAX_STEPS} steps ahead or `free`"))
}

/// `--skip` of evaluate: at most [`MAX_STEPS`].
fn check_skip(skip: usize) -> Result<()> {
    if skip > MAX_STEPS {
        bail!("--skip {skip}: expected at most {MAX_STEPS} samples");
    }
    Ok(())
}

/// Refuses a fitted model whose objective is not finite: it predicts nothing useful, and
/// nothing is written.
fn check_finite_objective(output: &str, what: &str, values: &[(&str, f64)]) -> Result<()> {
    if let Some((name, v)) = values.iter().find(|(_, v)| !v.is_finite()) {
        bail!(
            "the {what} model of {output} has a non-finite {name} ({v}): the training data do \
             not give a usable model; nothing was written"
        );
    }
    Ok(())
}

/// `--ensemble-lags` as a grid (`None` when not given).
fn parse_lag_grid(args: &[String]) -> Result<Option<LagGrid>> {
    if args.is_empty() {
        return Ok(None);
    }
    let counts = args
        .iter()
        .map(|arg| {
            let (name, range) = key_value(arg, "--ensemble-lags")?;
            let number = |t: &str| {
                t.trim().parse::<usize>().with_context(|| {
                    format!(
                        "--ensemble-lags {}: `{}` is not a lag count",
                        short(arg),
                        short(t)
                    )
                })
            };
            let (a, b) = match range.split_once("..") {
                Some((a, b)) => (number(a)?, number(b.trim_start_matches('='))?),
                None => {
                    let n = number(range)?;
                    (n, n)
                }
            };
            Ok((name.to_string(), a..=b))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(Some(LagGrid::new(counts)))
}

/// Fits one model file per member specification with `fit`, embeds every member's models in
/// `spec` and returns the median ensemble (the first member's file for everything but the
/// models, with the grid recorded in its settings).
fn fit_ensemble(
    spec: &NarxSpec,
    grid: &LagGrid,
    members: &[NarxSpec],
    train: &[NarxRun],
    validation: &[NarxRun],
    skip: usize,
    fit: impl Fn(&NarxSpec) -> Result<NarxModelFile>,
) -> Result<NarxModelFile> {
    // The first member's file gives everything but the models.
    let mut first = None;
    let mut fitted = Vec::with_capacity(members.len());
    for (i, member) in members.iter().enumerate() {
        let lags: Vec<String> = member
            .inputs()
            .iter()
            .chain(member.outputs())
            .map(|c| format!("{} {:?}", c.name, c.lags))
            .collect();
        println!(
            "ensemble member {} of {}: lags {}",
            i + 1,
            members.len(),
            lags.join(", ")
        );
        eprintln!("ensemble member {} of {}", i + 1, members.len());
        let file = fit(member).with_context(|| format!("ensemble member {}", i + 1))?;
        fitted.push(
            file.models
                .iter()
                .map(|m| {
                    Ok(NarxStoredModel {
                        model: embed_model(member, spec, m.output, &m.model)?,
                        ..m.clone()
                    })
                })
                .collect::<Result<Vec<_>>>()?,
        );
        first.get_or_insert(file);
    }
    let first = first.context("an ensemble needs a member")?;
    let mut fitted = fitted.into_iter();
    let models = fitted.next().context("an ensemble needs a member")?;
    let mut settings = first.settings.clone();
    if let serde_json::Value::Object(map) = &mut settings {
        map.insert(
            "ensemble_lags".into(),
            grid.counts()
                .iter()
                .map(|(name, r)| serde_json::json!({"channel": name, "from": r.start(), "to": r.end()}))
                .collect(),
        );
    }
    let file = NarxModelFile {
        spec: spec.clone(),
        models,
        members: fitted.collect(),
        settings,
        divergence_bounds: Some(DivergenceBounds::from_runs(spec, train)?),
        ..first
    };
    let ensemble = file.ensemble()?;
    for (what, runs) in [("training", train), ("validation", validation)] {
        if runs.is_empty() {
            continue;
        }
        // A score the fits did not need never costs the fitted members.
        match ensemble.free_run_rms(runs, skip) {
            Ok(rms) => {
                for (m, r) in file.models.iter().zip(rms) {
                    println!(
                        "ensemble of {} members: {what} free-run RMS of {} after {skip} \
                         samples: {r:.6}",
                        members.len(),
                        spec.outputs()[m.output].name
                    );
                }
            }
            Err(e) => eprintln!("warning: no {what} free-run RMS of the ensemble: {e}"),
        }
    }
    Ok(file)
}

fn fit_mggp(
    spec: &NarxSpec,
    train: &[NarxRun],
    validation: &[NarxRun],
    config: &IdentifyConfig,
) -> Result<NarxModelFile> {
    let mut last = std::time::Instant::now();
    let mut progress = |p: &mggp::narx::identify::Progress| {
        if last.elapsed().as_secs_f64() > 2.0 || p.generation + 1 == p.generations {
            last = std::time::Instant::now();
            eprintln!(
                "{}: generation {}/{}, lowest error {:.4e}, front {}",
                spec.outputs()[p.output].name,
                p.generation,
                p.generations,
                p.best_error,
                p.front_size
            );
        }
    };
    let system = identify_system(spec, train, validation, config, &[], Some(&mut progress))?;
    let mut models = Vec::new();
    for (o, (found, model)) in system.outputs.iter().zip(&system.models).enumerate() {
        let ps = spec.regressors(o).primitive_set();
        println!("{} front (* chosen):", spec.outputs()[o].name);
        println!("{}", front_table(found, &ps));
        let c = found.chosen();
        check_finite_objective(
            &spec.outputs()[o].name,
            "chosen",
            &[
                ("one-step MSE", c.one_step_mse),
                ("objective", c.horizon_mse),
            ],
        )?;
        let mut metrics = BTreeMap::new();
        metrics.insert("horizon_mse".into(), c.horizon_mse);
        metrics.insert("horizon_theil".into(), c.horizon_theil);
        metrics.insert("free_run_rms".into(), c.free_run_rms);
        if let Some(v) = c.validation_free_run_rms {
            metrics.insert("validation_free_run_rms".into(), v);
        }
        models.push(NarxStoredModel {
            output: o,
            model: model.clone(),
            metrics,
        });
    }
    print_stored(spec, &models);
    // Every output was identified on the same training runs, so every output's bounds are
    // those of `DivergenceBounds::from_runs(spec, train)`.
    let divergence_bounds = match system.outputs.first() {
        Some(found) => found.divergence_bounds.clone(),
        None => DivergenceBounds::from_runs(spec, train)?,
    };
    Ok(NarxModelFile {
        kind: ModelKind::Mggp,
        spec: spec.clone(),
        sample_time: None,
        models,
        members: vec![],
        settings: serde_json::to_value(config)?,
        seed: Some(config.mggp.seed),
        divergence_bounds: Some(divergence_bounds),
    })
}

/// Prints the models a fit stores, one equation each.
fn print_stored(spec: &NarxSpec, models: &[NarxStoredModel]) {
    for m in models {
        let ps = spec.regressors(m.output).primitive_set();
        println!(
            "stored {}(k) = {}",
            spec.outputs()[m.output].name,
            m.model.to_infix(&ps)
        );
    }
}

/// The ARX model with bias whose orders (`na, nb ∈ 1..=4`, the delay from the
/// specification's dead time) give the lowest free-run error on the validation runs (the
/// training runs when none are given), coupled when the specification is.
fn fit_arx(spec: &NarxSpec, train: &[NarxRun], validation: &[NarxRun]) -> Result<NarxModelFile> {
    let template = ArxConfig {
        coupling: spec.coupling(),
        bias: true,
        ..ArxConfig::paper()
    };
    let score_on = if validation.is_empty() {
        train
    } else {
        validation
    };
    let choice = select_arx(
        spec,
        train,
        score_on,
        &ArxGrid::around(spec.dead_time()),
        &template,
    )?;
    let o = choice.config.orders;
    if let Some((_, score)) = choice.scores.iter().find(|(orders, _)| *orders == o) {
        let outputs: Vec<&str> = spec.outputs().iter().map(|c| c.name.as_str()).collect();
        check_finite_objective(&outputs.join(", "), "ARX", &[("free-run NRMSE", *score)])?;
    }
    println!(
        "ARX orders na = {}, nb = {}, nk = {} (free-run NRMSE per candidate:)",
        o.na, o.nb, o.nk
    );
    for (orders, score) in &choice.scores {
        println!(
            "  na {} nb {} nk {}: {score:.4e}",
            orders.na, orders.nb, orders.nk
        );
    }
    let arx_spec = choice.model.spec().clone();
    let models = choice
        .model
        .models()
        .iter()
        .enumerate()
        .map(|(output, model)| NarxStoredModel {
            output,
            model: model.clone(),
            metrics: BTreeMap::new(),
        })
        .collect();
    let divergence_bounds = DivergenceBounds::from_runs(&arx_spec, train)?;
    Ok(NarxModelFile {
        kind: ModelKind::Arx,
        spec: arx_spec,
        sample_time: None,
        models,
        members: vec![],
        settings: serde_json::to_value(choice.config)?,
        seed: None,
        divergence_bounds: Some(divergence_bounds),
    })
}

/// A FROLS model over the specification's regressors; with `polish` its weights refined on
/// that configuration's horizon objective by the pipeline's polish solver.
fn fit_frols_file(
    spec: &NarxSpec,
    train: &[NarxRun],
    frols: &FrolsConfig,
    polish: Option<&IdentifyConfig>,
) -> Result<NarxModelFile> {
    let checked = frols.validate()?;
    let fit = fit_frols(spec, train, &checked)?;
    for o in fit.outputs() {
        check_finite_objective(
            &spec.outputs()[o.output()].name,
            "FROLS",
            &[("one-step MSE", o.ls_mse())],
        )?;
        let names = spec.regressors(o.output()).names().to_vec();
        println!(
            "{}: {} of {} candidate terms kept ({} rows, {} dependent), one-step MSE {:.4e}",
            spec.outputs()[o.output()].name,
            o.terms().len(),
            o.candidates(),
            o.rows(),
            o.dependent(),
            o.ls_mse()
        );
        // With the simulation-error score both columns are of the free run (module docs of
        // `mggp::narx::frols`).
        match fit.config().score {
            TermScore::OneStepErr => {
                println!("    # term                         ERR        ESR after")
            }
            TermScore::SimulationError => {
                println!("    # term                         free ΔESR  free ESR after")
            }
        }
        for (i, step) in o.terms().iter().enumerate() {
            println!(
                "  {:>3} {:<28} {:>10.4e} {:>10.4e}",
                i + 1,
                step.term.name(&names),
                step.err,
                step.esr
            );
        }
    }
    let mut polish_cost: Vec<f64> = Vec::new();
    let fit = match polish {
        None => fit,
        Some(config) => {
            let lm = nlls::LevenbergMarquardt::nielsen_v1()
                .with_max_iterations(config.polish_iterations.max(1));
            let objective = config.objective_on(spec, train, config.horizon.starts, None);
            let (polished, reports) = fit.polish(train, &objective, &lm)?;
            for r in &reports {
                println!(
                    "polish: horizon cost {:.4e} -> {:.4e}",
                    r.initial_cost, r.final_cost
                );
            }
            polish_cost = reports.iter().map(|r| r.final_cost).collect();
            if let Some(c) = polish_cost.iter().find(|c| !c.is_finite()) {
                bail!(
                    "the polished FROLS model has a non-finite horizon cost ({c}); nothing \
                     was written"
                );
            }
            polished
        }
    };
    let models: Vec<NarxStoredModel> = fit
        .outputs()
        .iter()
        .map(|o| {
            let mut metrics = BTreeMap::new();
            metrics.insert("one_step_mse".into(), o.ls_mse());
            metrics.insert("terms".into(), o.terms().len() as f64);
            metrics.insert("candidates".into(), o.candidates() as f64);
            // Coupled: one joint report for all outputs; uncoupled: one per output.
            let cost = polish_cost.get(o.output()).or(polish_cost.first()).copied();
            if let Some(c) = cost {
                metrics.insert("polished_horizon_cost".into(), c);
            }
            NarxStoredModel {
                output: o.output(),
                model: o.model().clone(),
                metrics,
            }
        })
        .collect();
    print_stored(spec, &models);
    Ok(NarxModelFile {
        kind: ModelKind::Frols,
        spec: spec.clone(),
        sample_time: None,
        models,
        members: vec![],
        settings: serde_json::json!({
            "frols": frols,
            "polish": polish.map(|c| serde_json::json!({
                "objective": c.objective,
                "horizon": c.horizon,
                "polish_iterations": c.polish_iterations,
            })),
        }),
        seed: None,
        divergence_bounds: Some(DivergenceBounds::from_runs(spec, train)?),
    })
}

fn front_table(found: &mggp::narx::identify::Identified, ps: &gp_core::PrimitiveSet) -> String {
    let mut s = String::from(
        "    # nodes   objective    P-step Theil  free-run RMS  val. free-run  equation\n",
    );
    for (i, m) in found.front.iter().enumerate() {
        let mark = if i == found.chosen { '*' } else { ' ' };
        let eq: String = m.model.to_infix(ps).chars().take(70).collect();
        let _ = writeln!(
            s,
            "{mark}{i:>3} {:>6} {:>11.4e} {:>14.4e} {:>13.4e} {:>14}  {eq}",
            m.complexity,
            m.horizon_mse,
            m.horizon_theil,
            m.free_run_rms,
            m.validation_free_run_rms
                .map_or("-".into(), |v| format!("{v:.4e}")),
        );
    }
    s
}

fn evaluate(model: &Path, data: &[String], steps: &[String], skip: usize) -> Result<()> {
    // Every flag is checked before a file is read.
    let steps: Vec<(String, Option<usize>)> = steps
        .iter()
        .map(|s| Ok((s.trim().to_string(), parse_steps(s)?)))
        .collect::<Result<_>>()?;
    check_skip(skip)?;
    let data = parse_data(data)?;
    let file = load_model(model)?;
    let runs = load_runs(&file.spec, &data)?;
    // A single model is an ensemble of one, predicted exactly as alone.
    let predictor = file.ensemble()?;
    // The table is printed whole once every row is computed: an error prints no part of it.
    let mut table = String::from(
        "steps   output        RMS          NRMSE        FIT %      Theil        R²   diverged\n",
    );
    for (step, k) in &steps {
        // Every output of a run comes from one prediction (of every member of an ensemble).
        let predicted = runs
            .iter()
            .map(|run| match k {
                None => predictor.simulate(run),
                Some(k) => predictor.k_step(run, *k),
            })
            .collect::<Result<Vec<_>, _>>()?;
        for (slot, m) in file.models.iter().enumerate() {
            let (mut y, mut yhat, mut diverged) = (Vec::new(), Vec::new(), 0usize);
            // (run, diverged samples, first diverged k) of each run that diverged.
            let mut diverged_runs: Vec<(&str, usize, usize)> = Vec::new();
            for (run, series) in runs.iter().zip(&predicted) {
                let measured = series.measured(run, slot);
                let from = skip.saturating_sub(series.first).min(measured.len());
                let (mut n, mut first) = (0usize, None);
                for (i, (a, b)) in measured[from..]
                    .iter()
                    .zip(&series.values[slot][from..])
                    .enumerate()
                {
                    if b.is_finite() {
                        y.push(*a);
                        yhat.push(*b);
                    } else {
                        n += 1;
                        first.get_or_insert(series.first + from + i);
                    }
                }
                if let Some(first) = first {
                    diverged += n;
                    diverged_runs.push((run.name.as_str(), n, first));
                }
            }
            let name = &file.spec.outputs()[m.output].name;
            if !diverged_runs.is_empty() {
                const SHOWN: usize = 5;
                let mut listed = diverged_runs
                    .iter()
                    .take(SHOWN)
                    .map(|(r, n, first)| format!("`{r}` ({n} samples, first at k = {first})"))
                    .collect::<Vec<_>>()
                    .join(", ");
                if diverged_runs.len() > SHOWN {
                    listed += &format!(" and {} more", diverged_runs.len() - SHOWN);
                }
                let what = k.map_or("free-run".to_string(), |k| format!("{k}-step"));
                eprintln!(
                    "warning: the {what} prediction of {name} diverged (NaN or infinite) \
                     on {} of {} runs, left out of the scores: {listed}",
                    diverged_runs.len(),
                    runs.len()
                );
            }
            if y.is_empty() {
                let _ = writeln!(
                    table,
                    "{step:>5}   {name:<10} no finite prediction ({diverged} diverged samples)"
                );
                continue;
            }
            let metrics = Metrics::of(&y, &yhat);
            let _ = writeln!(
                table,
                "{step:>5}   {name:<10} {:>11.4e} {:>12.4e} {:>9.2} {:>12.4e} {:>9.4} {diverged:>8}",
                metrics.mse.sqrt(),
                metrics.normalized_mse.sqrt(),
                metrics.fit_percent,
                metrics.theil,
                metrics.r_squared,
            );
        }
    }
    if steps.iter().any(|(_, k)| k.is_none()) {
        let rms = predictor.free_run_rms(&runs, skip)?;
        for (m, r) in file.models.iter().zip(rms) {
            let _ = writeln!(
                table,
                "free-run RMS of {} after {skip} samples: {r:.6}",
                file.spec.outputs()[m.output].name
            );
        }
    }
    print!("{table}");
    // After the table: an error is the only line of a failed command.
    note_without_bounds(model, &file);
    Ok(())
}

fn predict(model: &Path, data: &str, steps: &str, out: &Path) -> Result<()> {
    // Every flag, and the output against the inputs, before a file is read.
    let k = parse_steps(steps)?;
    let data = DataArg::parse(data)?;
    check_output(
        "--out",
        out,
        &[("--model", model), ("--data", data.path.as_path())],
    )?;
    let file = load_model(model)?;
    let run = data.load(&file.spec)?;
    let predictor = file.ensemble()?;
    let series = match k {
        None => predictor.simulate(&run)?,
        Some(k) => predictor.k_step(&run, k)?,
    };
    // Through the CSV writer: a channel name with a `,` or a quote is quoted, not split.
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["k".to_string()];
    for m in &file.models {
        let name = &file.spec.outputs()[m.output].name;
        header.push(name.clone());
        header.push(format!("{name}_predicted"));
    }
    w.write_record(&header)?;
    for i in 0..series.len() {
        let mut record = vec![(series.first + i).to_string()];
        for (slot, m) in file.models.iter().enumerate() {
            record.push(run.outputs[m.output][series.first + i].to_string());
            record.push(series.values[slot][i].to_string());
        }
        w.write_record(&record)?;
    }
    let s = w.into_inner().context("writing the prediction CSV")?;
    write_atomic(out, &s)?;
    // A diverged prediction is NaN in the file; say so rather than leave it to be found.
    let what = k.map_or("free-run".to_string(), |k| format!("{k}-step"));
    for (slot, m) in file.models.iter().enumerate() {
        let values = &series.values[slot];
        if let Some(first) = values.iter().position(|v| !v.is_finite()) {
            eprintln!(
                "warning: {}: the {what} prediction of {} diverged at {} of {} samples (first \
                 at k = {}); they are NaN or inf in {}",
                run.name,
                file.spec.outputs()[m.output].name,
                values.iter().filter(|v| !v.is_finite()).count(),
                values.len(),
                series.first + first,
                out.display()
            );
        }
    }
    note_without_bounds(model, &file);
    eprintln!("wrote {}", out.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lags_parse_and_are_bounded() {
        assert_eq!(parse_lags("1..3").unwrap(), [1, 2, 3]);
        assert_eq!(parse_lags("2..=4").unwrap(), [2, 3, 4]);
        assert_eq!(parse_lags("3").unwrap(), [1, 2, 3]);
        assert_eq!(parse_lags(" 1, 2 ,5").unwrap(), [1, 2, 5]);
        assert_eq!(parse_lags("9991..10000").unwrap().len(), 10);
        for bad in [
            "",
            "0",
            "0..2",
            "3..1",
            "1..10001",
            "1..1001",
            "1001",
            "1,,2",
            "x",
            "-1",
            "1..2..3",
            "18446744073709551615",
            "1..18446744073709551615",
        ] {
            assert!(parse_lags(bad).is_err(), "{bad:?}");
        }
        let many = (1..=1001)
            .map(|l| l.to_string())
            .collect::<Vec<_>>()
            .join(",");
        assert!(parse_lags(&many).is_err());
    }

    #[test]
    fn steps_parse_and_are_bounded() {
        assert_eq!(parse_steps("free").unwrap(), None);
        assert_eq!(parse_steps(" 10 ").unwrap(), Some(10));
        assert_eq!(parse_steps("10000000").unwrap(), Some(MAX_STEPS));
        for bad in ["0", "10000001", "", "1.5", "-1", "Free", "1e3"] {
            let e = parse_steps(bad).unwrap_err().to_string();
            assert!(
                e.contains("expected 1..=10000000 steps ahead or `free`"),
                "{e}"
            );
        }
    }

    /// The candidate count against a brute-force count of the monomials.
    #[test]
    fn candidate_counts_are_binomials() {
        let spec = |lags: usize| {
            NarxSpec::new(
                vec![Channel::new("u", 1..=lags)],
                vec![Channel::new("y", [1])],
                vec![],
                Coupling::Uncoupled,
            )
            .unwrap()
        };
        // u(k-1..k-9) and y(k-1): 10 regressors; C(10 + 5, 5) = 3003 with the constant.
        assert_eq!(
            mggp::narx::frols::candidate_monomials(10, 5, true).len(),
            3003
        );
        assert!(check_candidates(&spec(9), 5).is_ok());
        // 303 regressors at degree 3: C(306, 3) = 4 728 720 > 10^6.
        let e = check_candidates(&spec(302), 3).unwrap_err().to_string();
        assert!(
            e.contains("the 303 regressors of output y give more than 1000000"),
            "{e}"
        );
        // C(102, 2) = 5151 is fine; degree 8 over 65 535 regressors overflows no integer.
        assert!(check_candidates(&spec(100), 2).is_ok());
        assert!(check_candidates(&spec(10_000), 8).is_err());
    }

    #[test]
    fn non_finite_objectives_are_refused() {
        assert!(check_finite_objective("y", "chosen", &[("a", 1.0), ("b", 0.0)]).is_ok());
        for v in [f64::NAN, f64::INFINITY] {
            let e = check_finite_objective("y", "chosen", &[("a", 1.0), ("objective", v)])
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("the chosen model of y has a non-finite objective"),
                "{e}"
            );
            assert!(e.contains("nothing was written"), "{e}");
        }
    }

    proptest::proptest! {
        /// Any text: lags within the documented limits, or an error quoting it short.
        #[test]
        fn any_lag_text_is_bounded(text in "\\PC{0,60}|[0-9]{1,25}(\\.\\.=?[0-9]{1,25})?") {
            match parse_lags(&text) {
                Ok(l) => {
                    proptest::prop_assert!(!l.is_empty() && l.len() <= MAX_LAGS_PER_CHANNEL);
                    proptest::prop_assert!(l.iter().all(|v| (1..=MAX_LAG).contains(v)));
                }
                Err(e) => proptest::prop_assert!(e.to_string().len() < 300),
            }
        }
    }
}
