//! The `narx` command-line tool: identify, evaluate, predict and export symbolic NARX models
//! of any system from plain CSV input/output data (see `docs/CLI.md`).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand, ValueEnum};
use crane_predictor::export::{self, NarxExport, WeightStyle};
use crane_predictor::model_file::{ModelKind, write_atomic};
use crane_predictor::narx_file::{NarxModelFile, NarxStoredModel};
use crane_predictor::table::read_columns;
use gp_core::Symbol;
use mggp::narx::frols::{FrolsConfig, StopCriterion, fit_frols};
use mggp::narx::identify::{
    IdentifyConfig, Objective, SelectionRule, free_run_rms, identify_system,
};
use mggp::narx::{
    ArxConfig, ArxGrid, Channel, Coupling, Metrics, NarxRun, NarxSpec, RunConstant, select_arx,
};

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

/// Which prefix of the FROLS selection path is kept.
#[derive(Clone, Copy, ValueEnum)]
enum CriterionArg {
    /// Akaike's information criterion.
    Aic,
    /// The Bayesian information criterion.
    Bic,
    /// The final prediction error.
    Fpe,
    /// The law of iterated logarithm criterion.
    Lilc,
    /// Every term up to `--max-terms`.
    Cap,
}

/// The settings only `--method frols` reads: given with another method they are an error.
#[derive(Clone, Copy, Default)]
struct FrolsArgs {
    degree: Option<usize>,
    max_terms: Option<usize>,
    criterion: Option<CriterionArg>,
    polish: bool,
}

impl FrolsArgs {
    fn any(self) -> bool {
        self.degree.is_some() || self.max_terms.is_some() || self.criterion.is_some() || self.polish
    }

    fn config(self) -> FrolsConfig {
        let d = FrolsConfig::default();
        FrolsConfig {
            degree: self.degree.unwrap_or(d.degree),
            max_terms: self.max_terms.unwrap_or(d.max_terms),
            criterion: match self.criterion.unwrap_or(CriterionArg::Aic) {
                CriterionArg::Aic => StopCriterion::Aic,
                CriterionArg::Bic => StopCriterion::Bic,
                CriterionArg::Fpe => StopCriterion::Fpe,
                CriterionArg::Lilc => StopCriterion::Lilc,
                CriterionArg::Cap => StopCriterion::TermCap,
            },
            ..d
        }
    }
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
        /// FROLS: largest monomial degree of the candidate terms [default: 3].
        #[arg(long)]
        degree: Option<usize>,
        /// FROLS: length of the selection path, the most terms a model keeps [default: 30].
        #[arg(long)]
        max_terms: Option<usize>,
        /// FROLS: which prefix of the selection path is kept [default: aic].
        #[arg(long, value_enum)]
        criterion: Option<CriterionArg>,
        /// FROLS: refine the kept terms' weights by Levenberg–Marquardt on the horizon
        /// objective (P = --horizon; jointly when --coupled).
        #[arg(long)]
        polish: bool,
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
        if n == 0 || n > 1024 {
            bail!("--threads {n}: expected 1..1024 threads");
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
            degree,
            max_terms,
            criterion,
            polish,
            out,
        } => {
            let frols = FrolsArgs {
                degree,
                max_terms,
                criterion,
                polish,
            };
            if frols.any() && !matches!(method, Method::Frols) {
                bail!("--degree, --max-terms, --criterion and --polish need --method frols");
            }
            let frols_config = frols.config();
            if matches!(method, Method::Frols) {
                frols_config.validate()?;
            }
            let spec = build_spec(&inputs, &outputs, &constants, &lags, &delays, coupled)?;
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
            if let Some(path) = &settings {
                config = layer_settings(&config, path)?;
            }
            let settings_path = settings.clone();
            config.validate()?;
            let inputs: Vec<PathBuf> = train
                .iter()
                .chain(&validation)
                .map(|a| data_file(a))
                .chain(settings_path)
                .collect();
            refuse_inputs(&out, &inputs)?;
            check_writable(&out)?;
            let train = load_runs(&spec, &train)?;
            let validation = load_runs(&spec, &validation)?;
            let file = match method {
                Method::Mggp => fit_mggp(&spec, &train, &validation, &config)?,
                Method::Arx => fit_arx(&spec, &train, &validation)?,
                Method::Frols => {
                    fit_frols_file(&spec, &train, &frols_config, polish.then_some(&config))?
                }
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
        } => {
            let file = NarxModelFile::load(&model)?;
            for m in &file.models {
                let view = NarxExport {
                    spec: &file.spec,
                    output: m.output,
                    model: &m.model,
                };
                let function = name.clone().unwrap_or_else(|| {
                    let out: String = file.spec.outputs()[m.output]
                        .name
                        .chars()
                        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
                        .collect();
                    format!("narx_{out}")
                });
                let text = match format.as_str() {
                    "text" => export::text(&view),
                    "latex" => export::latex(&view, WeightStyle::Symbolic),
                    "latex-numeric" => export::latex(&view, WeightStyle::Numeric { digits: 5 }),
                    "c" => export::c(&view, &function)?,
                    "rust" => export::rust(&view, &function)?,
                    "st" => export::structured_text(&view, &function)?,
                    other => bail!(
                        "--format {other}: expected text, latex, latex-numeric, c, rust or st"
                    ),
                };
                println!("{text}");
            }
            Ok(())
        }
    }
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
            "--functions: unknown function `{other}`, expected add, sub, mul, aq, neg, square, \
             sqrt, sin, cos, tanh, exp or log"
        ),
    })
}

/// Lags `1..5`, `3` (1..3) or `1,2,5`.
fn parse_lags(text: &str) -> Result<Vec<usize>> {
    let bad = || format!("lags `{text}`: expected `A..B`, `N` (1..N) or `A,B,C` with lags >= 1");
    let lags: Vec<usize> = if let Some((a, b)) = text.split_once("..") {
        let a: usize = a.trim().parse().with_context(bad)?;
        let b: usize = b.trim().trim_start_matches('=').parse().with_context(bad)?;
        (a..=b).collect()
    } else if text.contains(',') {
        text.split(',')
            .map(|t| t.trim().parse::<usize>().with_context(bad))
            .collect::<Result<_>>()?
    } else {
        let n: usize = text.trim().parse().with_context(bad)?;
        (1..=n).collect()
    };
    if lags.is_empty() || lags.contains(&0) || lags.len() > 1000 {
        bail!(bad());
    }
    Ok(lags)
}

fn key_value<'a>(arg: &'a str, flag: &str) -> Result<(&'a str, &'a str)> {
    arg.split_once('=')
        .map(|(k, v)| (k.trim(), v.trim()))
        .with_context(|| format!("{flag} `{arg}`: expected NAME=VALUE"))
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
            bail!("--lags {l}: `{name}` is neither an --input nor an --output");
        }
        lag_of.insert(name, parse_lags(value)?);
    }
    for d in delays {
        let (name, value) = key_value(d, "--delay")?;
        if !inputs.iter().any(|c| c == name) {
            bail!("--delay {d}: `{name}` is not an --input");
        }
        let n: usize = value
            .parse()
            .ok()
            .filter(|&n| (1..=10_000).contains(&n))
            .with_context(|| format!("--delay {d}: expected a dead time of 1..10000 samples"))?;
        let l = lag_of.entry(name).or_insert_with(|| (1..=3).collect());
        let first = l.iter().copied().min().unwrap_or(1);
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

/// Parses a DATA argument and reads its run.
fn load_run(spec: &NarxSpec, arg: &str) -> Result<NarxRun> {
    let mut parts = arg.split(',');
    let head = parts.next().unwrap_or_default();
    let (path, rows) = match head.rsplit_once(':') {
        Some((p, r)) if r.contains("..") => {
            let (a, b) = r.split_once("..").unwrap_or_default();
            let parse = |v: &str| {
                v.trim()
                    .parse::<usize>()
                    .with_context(|| format!("data `{arg}`: row range `{r}`, expected A..B"))
            };
            (p, Some(parse(a)?..parse(b)?))
        }
        _ => (head, None),
    };
    let mut column: BTreeMap<String, String> = BTreeMap::new();
    let mut constant: BTreeMap<String, f64> = BTreeMap::new();
    for kv in parts {
        let (k, v) = key_value(kv, "data")?;
        if spec.constants().iter().any(|c| c.name == k) {
            let x: f64 = v
                .parse()
                .ok()
                .filter(|x: &f64| x.is_finite())
                .with_context(|| {
                    format!("data `{arg}`: constant {k} = `{v}`, expected a finite number")
                })?;
            constant.insert(k.to_string(), x);
        } else if spec
            .inputs()
            .iter()
            .chain(spec.outputs())
            .any(|c| c.name == k)
        {
            column.insert(k.to_string(), v.to_string());
        } else {
            bail!("data `{arg}`: `{k}` is no channel or run constant");
        }
    }
    let names: Vec<String> = spec
        .inputs()
        .iter()
        .chain(spec.outputs())
        .map(|c| {
            column
                .get(&c.name)
                .cloned()
                .unwrap_or_else(|| c.name.clone())
        })
        .collect();
    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
    let cols = read_columns(Path::new(path), &refs, rows.clone())?;
    let constants = spec
        .constants()
        .iter()
        .map(|c| {
            constant.get(&c.name).copied().with_context(|| {
                format!(
                    "data `{arg}`: no value of run constant {} (add `,{}=VALUE`)",
                    c.name, c.name
                )
            })
        })
        .collect::<Result<Vec<f64>>>()?;
    let mut values = cols.values.into_iter();
    let inputs: Vec<Vec<f64>> = values.by_ref().take(spec.inputs().len()).collect();
    let outputs: Vec<Vec<f64>> = values.collect();
    let run = NarxRun {
        name: arg.to_string(),
        inputs,
        outputs,
        constants,
    };
    run.validate(spec)?;
    if run.len() <= spec.max_lag() {
        bail!(
            "data `{arg}`: {} samples, not more than the largest lag {}: nothing to fit or score",
            run.len(),
            spec.max_lag()
        );
    }
    Ok(run)
}

fn load_runs(spec: &NarxSpec, args: &[String]) -> Result<Vec<NarxRun>> {
    args.iter().map(|a| load_run(spec, a)).collect()
}

fn layer_settings(config: &IdentifyConfig, path: &Path) -> Result<IdentifyConfig> {
    Ok(crane_predictor::settings::layer_file(config, path)?)
}

/// The file of a DATA argument (`FILE[:A..B][,…]`).
fn data_file(arg: &str) -> PathBuf {
    let head = arg.split(',').next().unwrap_or_default();
    let path = match head.rsplit_once(':') {
        Some((p, r)) if r.contains("..") => p,
        _ => head,
    };
    PathBuf::from(path)
}

/// Refuses an output that is one of the command's inputs (the same file after resolving
/// links), so that an output never destroys an input.
fn refuse_inputs(out: &Path, inputs: &[PathBuf]) -> Result<()> {
    let Ok(target) = out.canonicalize() else {
        return Ok(()); // does not exist yet: it cannot be an input
    };
    for input in inputs {
        if input.canonicalize().is_ok_and(|i| i == target) {
            bail!(
                "--out {}: is one of the command's inputs ({})",
                out.display(),
                input.display()
            );
        }
    }
    Ok(())
}

/// Refuses an output that cannot be written, before a long fit: a folder that does not
/// exist, or an existing path that is not a regular file.
fn check_writable(out: &Path) -> Result<()> {
    if let Ok(meta) = std::fs::symlink_metadata(out)
        && !meta.file_type().is_file()
    {
        bail!("--out {}: exists and is not a regular file", out.display());
    }
    let dir = match out.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        bail!(
            "--out {}: folder {} does not exist",
            out.display(),
            dir.display()
        );
    }
    Ok(())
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
    Ok(NarxModelFile {
        kind: ModelKind::Mggp,
        spec: spec.clone(),
        sample_time: None,
        models,
        settings: serde_json::to_value(config)?,
        seed: Some(config.mggp.seed),
    })
}

/// The ARX model with bias whose orders (`na, nb ∈ 1..=4`, the delay from the
/// specification's dead time) give the lowest free-run error on the validation runs (the
/// training runs when none are given), coupled when the specification is.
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
    Ok(NarxModelFile {
        kind: ModelKind::Arx,
        spec: arx_spec,
        sample_time: None,
        models,
        settings: serde_json::to_value(choice.config)?,
        seed: None,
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
        println!("    # term                         ERR        ESR after");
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
            let (polished, reports) = fit.polish(train, &config.horizon, &lm)?;
            for r in &reports {
                println!(
                    "polish: horizon cost {:.4e} -> {:.4e}",
                    r.initial_cost, r.final_cost
                );
            }
            polish_cost = reports.iter().map(|r| r.final_cost).collect();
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
        settings: serde_json::json!({
            "frols": frols,
            "polish": polish.map(|c| serde_json::json!({
                "horizon": c.horizon,
                "polish_iterations": c.polish_iterations,
            })),
        }),
        seed: None,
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
    let file = NarxModelFile::load(model)?;
    let runs = load_runs(&file.spec, data)?;
    let predictor = file.predictor()?;
    println!(
        "steps   output        RMS          NRMSE        FIT %      Theil        R²   diverged"
    );
    for step in steps {
        let free = step.trim() == "free";
        let k: usize = if free {
            0
        } else {
            step.trim()
                .parse()
                .ok()
                .filter(|&k| (1..=1_000_000).contains(&k))
                .with_context(|| format!("--steps {step}: expected 1..1000000 or `free`"))?
        };
        for (slot, m) in file.models.iter().enumerate() {
            let (mut y, mut yhat, mut diverged) = (Vec::new(), Vec::new(), 0usize);
            for run in &runs {
                let series = if free {
                    predictor.simulate(run)?
                } else {
                    predictor.k_step(run, k)?
                };
                let measured = series.measured(run, slot);
                let from = skip.saturating_sub(series.first).min(measured.len());
                for (a, b) in measured[from..].iter().zip(&series.values[slot][from..]) {
                    if b.is_finite() {
                        y.push(*a);
                        yhat.push(*b);
                    } else {
                        diverged += 1;
                    }
                }
            }
            let name = &file.spec.outputs()[m.output].name;
            if y.is_empty() {
                println!(
                    "{step:>5}   {name:<10} no finite prediction ({diverged} diverged samples)"
                );
                continue;
            }
            let metrics = Metrics::of(&y, &yhat);
            println!(
                "{step:>5}   {name:<10} {:>11.4e} {:>12.4e} {:>9.2} {:>12.4e} {:>9.4} {diverged:>8}",
                metrics.mse.sqrt(),
                metrics.normalized_mse.sqrt(),
                metrics.fit_percent,
                metrics.theil,
                metrics.r_squared,
            );
        }
    }
    if steps.iter().any(|s| s.trim() == "free") {
        let rms = free_run_rms(&predictor, &runs, skip)?;
        for (m, r) in file.models.iter().zip(rms) {
            println!(
                "free-run RMS of {} after {skip} samples: {r:.6}",
                file.spec.outputs()[m.output].name
            );
        }
    }
    Ok(())
}

fn predict(model: &Path, data: &str, steps: &str, out: &Path) -> Result<()> {
    let file = NarxModelFile::load(model)?;
    let run = load_run(&file.spec, data)?;
    refuse_inputs(out, &[model.to_path_buf(), data_file(data)])?;
    check_writable(out)?;
    let predictor = file.predictor()?;
    let series = if steps == "free" {
        predictor.simulate(&run)?
    } else {
        let k: usize = steps
            .parse()
            .ok()
            .filter(|&k| (1..=1_000_000).contains(&k))
            .with_context(|| format!("--steps {steps}: expected 1..1000000 or `free`"))?;
        predictor.k_step(&run, k)?
    };
    let mut s = String::from("k");
    for m in &file.models {
        let name = &file.spec.outputs()[m.output].name;
        let _ = write!(s, ",{name},{name}_predicted");
    }
    s.push('\n');
    let mut diverged = 0;
    for i in 0..series.len() {
        let _ = write!(s, "{}", series.first + i);
        for (slot, m) in file.models.iter().enumerate() {
            let p = series.values[slot][i];
            if !p.is_finite() {
                diverged += 1;
            }
            let _ = write!(s, ",{},{}", run.outputs[m.output][series.first + i], p);
        }
        s.push('\n');
    }
    write_atomic(out, s.as_bytes())?;
    if diverged > 0 {
        eprintln!("warning: {diverged} predicted samples diverged (written as NaN)");
    }
    eprintln!("wrote {}", out.display());
    Ok(())
}
