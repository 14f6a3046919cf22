//! `narx fit`: one model per output from training (and validation) data, by MGGP, ARX or
//! FROLS, or a median ensemble of them over a grid of lag sets, into a model file.

use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result, bail};
use clap::ValueEnum;
use mggp::narx::frols::TermScore;
use mggp::narx::identify::{IdentifyConfig, Objective, SelectionRule};
use mggp::narx::{NarxRun, NarxSpec};
use narx::cli::{
    ColorChoice, Column, FrolsFlags, MAX_STEPS, TableStyle, check_run_lengths, front_table,
    short_equation, stored_lines, with_default,
};
use narx::export::{self, NarxExport};
use narx::fit::{ArxFit, FrolsFit, MggpFit};
use narx::{NarxModelFile, check_output};

use crate::flags::{build_spec, check_candidates, parse_function, parse_lag_grid};

/// The largest `--ts` (and the smallest is above 0).
const MAX_SAMPLE_TIME: f64 = 1e9;
/// The most FROLS hybrids (`--frols-hybrids`): each costs a polish like a front member's.
const MAX_HYBRIDS: usize = 100;
/// The most Levenberg–Marquardt iterations of the polish (`--polish-iterations`).
const MAX_ITERATIONS: usize = 100_000;

/// The error objective of the evolution.
#[derive(Clone, Copy, ValueEnum)]
pub enum ObjectiveArg {
    /// Mean squared error of the 1..P-step iterated predictions from every start (eq. 4).
    Horizon,
    /// Free-run simulation error: one start per run, iterated to its end.
    FreeRun,
}

impl ObjectiveArg {
    /// The flag's value of an objective.
    fn of(o: Objective) -> ObjectiveArg {
        match o {
            Objective::FreeRun => ObjectiveArg::FreeRun,
            _ => ObjectiveArg::Horizon,
        }
    }

    fn name(self) -> String {
        value_name(self)
    }
}

/// How the model is chosen from the final front (on the validation data when given).
#[derive(Clone, Copy, ValueEnum)]
pub enum ChooseArg {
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

impl ChooseArg {
    /// The flag's value of a selection rule.
    fn of(rule: SelectionRule) -> ChooseArg {
        match rule {
            SelectionRule::ParsimoniousFreeRun => ChooseArg::FreeRun,
            SelectionRule::ParsimoniousHorizonMse => ChooseArg::HorizonMse,
            SelectionRule::LowestValidationError => ChooseArg::Lowest,
            SelectionRule::Knee => ChooseArg::Knee,
            _ => ChooseArg::PStep,
        }
    }

    fn name(self) -> String {
        value_name(self)
    }

    /// The selection rule of the flag's value.
    fn rule(self) -> SelectionRule {
        match self {
            ChooseArg::PStep => SelectionRule::Parsimonious,
            ChooseArg::FreeRun => SelectionRule::ParsimoniousFreeRun,
            ChooseArg::HorizonMse => SelectionRule::ParsimoniousHorizonMse,
            ChooseArg::Lowest => SelectionRule::LowestValidationError,
            ChooseArg::Knee => SelectionRule::Knee,
        }
    }
}

/// A value's name on the command line.
fn value_name(v: impl ValueEnum) -> String {
    v.to_possible_value()
        .map_or_else(String::new, |p| p.get_name().to_string())
}

/// The defaults of every setting a flag of `fit` can change (`IdentifyConfig::default()`,
/// their one home): what the help shows, and what a flag not given and absent from the
/// settings file leaves.
static DEFAULTS: std::sync::LazyLock<IdentifyConfig> =
    std::sync::LazyLock::new(IdentifyConfig::default);

/// What `fit` identifies.
#[derive(Clone, Copy, ValueEnum)]
pub enum Method {
    /// Multi-gene genetic programming.
    Mggp,
    /// A least-squares ARX model with bias, its orders searched up to the lags given: na up to
    /// the largest output lag, nb up to the largest input lag (delay nk: the dead time),
    /// chosen by the free-run error on the validation data (the training data without).
    Arx,
    /// A polynomial NARX model over the same lags and run constants, its terms chosen by
    /// forward orthogonal regression with the error reduction ratio (FROLS).
    Frols,
}

/// A named set of settings under the settings file and the flags.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Preset {
    /// For benchmarks that score the free run (`narx::fit::free_run_preset`): functions
    /// add,sub,mul,aq,sqrt, --objective free-run, --choose free-run under the settings file
    /// and the flags, and --frols-candidate as the flag.
    FreeRun,
}

/// The arguments of `narx fit`.
#[derive(clap::Args)]
pub struct Args {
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
    // The flags from here to `--seed`, `--frols-hybrids` and `--polish-iterations` are layered
    // over the settings file, which is layered over the defaults: `None` is "not given".
    #[arg(long, value_delimiter = ',', value_name = "F,G,...", help = with_default(
        "The function set, comma separated: add, sub, mul, aq, neg, square, sqrt, sin, cos, \
         tanh, exp, log",
        DEFAULTS.functions.iter().map(|f| f.name()).collect::<Vec<_>>().join(","),
    ))]
    functions: Option<Vec<String>>,
    #[arg(long, value_enum, help = with_default(
        "The error objective", ObjectiveArg::of(DEFAULTS.objective).name()))]
    objective: Option<ObjectiveArg>,
    #[arg(long, help = with_default(
        "The prediction horizon P of the horizon objective and of the P-step choice",
        DEFAULTS.horizon.horizon,
    ))]
    horizon: Option<usize>,
    #[arg(long, value_enum, help = with_default(
        "How the model is chosen from the front", ChooseArg::of(DEFAULTS.selection).name()))]
    choose: Option<ChooseArg>,
    #[arg(long, help = with_default(
        "Samples at the start of each run skipped by the free-run RMS",
        DEFAULTS.free_run_skip,
    ))]
    skip: Option<usize>,
    #[arg(long, help = with_default("Individuals per generation", DEFAULTS.mggp.population_size))]
    population: Option<usize>,
    #[arg(long, help = with_default("Generations", DEFAULTS.mggp.generations))]
    generations: Option<usize>,
    #[arg(long, help = with_default("Master seed of the evolution", DEFAULTS.mggp.seed))]
    seed: Option<u64>,
    /// Settings under the settings file and the flags (default: the defaults alone).
    #[arg(long, value_enum)]
    preset: Option<Preset>,
    /// Settings JSON (an `IdentifyConfig`, any subset of its fields), layered over the
    /// defaults (or the --preset); the flags given are layered over it (default: the
    /// defaults alone).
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
    #[arg(long, help = with_default(
        "MGGP with --frols-candidate: this many hybrids, the FROLS terms with the genes of one \
         of the most accurate evolved members, join the final front too",
        DEFAULTS.frols_hybrids,
    ))]
    frols_hybrids: Option<usize>,
    #[arg(long, help = with_default(
        "Levenberg–Marquardt iterations of the final polish (MGGP's front, FROLS with --polish)",
        DEFAULTS.polish_iterations,
    ))]
    polish_iterations: Option<usize>,
    /// Model file to write (checked to be writable before the fit).
    #[arg(long)]
    out: PathBuf,
    /// MGGP: write a figure of each output's final front (error against complexity, each
    /// member's origin, the chosen member ringed) as DIR/front-<output>.svg and .png
    /// (DIR is created if missing).
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
    /// Write DIR/report.md: the data, the settings that differ from the defaults, the front
    /// with origins (MGGP), the chosen equations (text and LaTeX), the scores on the training
    /// and validation data, the residual tests (on the validation data, else the training
    /// data) and the figures it shows, written beside it (DIR is created if missing; not
    /// with --ensemble-lags).
    #[arg(long, value_name = "DIR")]
    report: Option<PathBuf>,
    /// Print the front tables in full: every column, numbers to 5 significant digits, whole
    /// equations (default: fit 100 columns, equations cut with `…`).
    #[arg(long)]
    wide: bool,
    /// Colour the front tables (the chosen model in green).
    #[arg(long, value_enum, default_value = "auto")]
    color: ColorChoice,
}

/// Checks every flag, then the output against every input (before any file is read), reads
/// the runs, fits, prints the fronts and the stored models, and writes the file.
pub fn exec(args: Args) -> Result<()> {
    // The free-run preset includes the FROLS candidate, as the flag does.
    let frols_candidate = args.frols_candidate || args.preset == Some(Preset::FreeRun);
    if args.preset.is_some() && !matches!(args.method, Method::Mggp) {
        bail!("--preset needs --method mggp (it sets the evolution's settings)");
    }
    let uses_frols = matches!(args.method, Method::Frols) || frols_candidate;
    if args.polish && !matches!(args.method, Method::Frols) {
        bail!("--polish needs --method frols (MGGP's front is always polished)");
    }
    if args.frols_flags.any() && !uses_frols {
        bail!(
            "--degree, --max-terms, --criterion, --score, --sqrt-factors and \
             --simulation-window need --method frols or --frols-candidate"
        );
    }
    if frols_candidate && !matches!(args.method, Method::Mggp) {
        bail!("--frols-candidate needs --method mggp (the candidate joins MGGP's front)");
    }
    if args.plot.is_some()
        && (!matches!(args.method, Method::Mggp) || !args.ensemble_lags.is_empty())
    {
        bail!("--plot needs --method mggp without --ensemble-lags (it draws the one front)");
    }
    if args.report.is_some() && !args.ensemble_lags.is_empty() {
        bail!("--report cannot be used with --ensemble-lags (it reports one fit)");
    }
    let hybrids = args.frols_hybrids.unwrap_or(0);
    if hybrids > 0 && !frols_candidate {
        bail!("--frols-hybrids {hybrids} needs --frols-candidate");
    }
    if hybrids > MAX_HYBRIDS {
        bail!("--frols-hybrids {hybrids}: expected at most {MAX_HYBRIDS}");
    }
    if let Some(n) = args.polish_iterations
        && n > MAX_ITERATIONS
    {
        bail!("--polish-iterations {n}: expected at most {MAX_ITERATIONS}");
    }
    let frols_config = if uses_frols {
        args.frols_flags.checked_config()?
    } else {
        args.frols_flags.config()
    };
    if let Some(t) = args.ts
        && !(t.is_finite() && t > 0.0 && t <= MAX_SAMPLE_TIME)
    {
        bail!("--ts {t:e}: expected a sample time, finite, > 0 and at most {MAX_SAMPLE_TIME:e}");
    }
    let spec = build_spec(
        &args.inputs,
        &args.outputs,
        &args.constants,
        &args.lags,
        &args.delays,
        args.coupled,
    )?;
    if uses_frols {
        check_candidates(&spec, frols_config.degree)?;
    }
    let grid = parse_lag_grid(&args.ensemble_lags)?;
    if let Some(grid) = &grid {
        if matches!(args.method, Method::Arx) {
            bail!(
                "--ensemble-lags needs --method mggp or frols (the ARX fit chooses its orders \
                 itself)"
            );
        }
        grid.specs(&spec).context("--ensemble-lags")?;
    }
    // Every input is known before a file is opened: the output is checked before any of
    // them (the settings too) is read.
    let train = super::parse_data(&args.train)?;
    let validation = super::parse_data(&args.validation)?;
    let mut sources: Vec<(&str, &Path)> = train
        .iter()
        .map(|d| ("--train", d.path.as_path()))
        .chain(
            validation
                .iter()
                .map(|d| ("--validation", d.path.as_path())),
        )
        .collect();
    sources.extend(args.settings.as_deref().map(|p| ("--settings", p)));
    check_output("--out", &args.out, &sources)?;
    let config = settings(&args, &frols_config)?;
    let load = |data: &[narx::DataArg]| -> Result<Vec<NarxRun>> {
        Ok(data
            .iter()
            .map(|a| a.load(&spec))
            .collect::<Result<_, _>>()?)
    };
    let (train, validation) = (load(&train)?, load(&validation)?);
    if matches!(args.method, Method::Mggp) && matches!(config.objective, Objective::Horizon) {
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
    let style = TableStyle {
        wide: args.wide,
        colour: args.color.for_stdout(),
    };
    // The fronts a report shows (MGGP), kept from the fit.
    let fronts = std::cell::RefCell::new(None);
    let fit = |spec: &NarxSpec| -> Result<NarxModelFile> {
        let file = match args.method {
            Method::Mggp => {
                let fit = narx::fit::mggp(
                    spec,
                    &train,
                    &validation,
                    &config,
                    Some(&mut progress(spec)),
                )?;
                print_fronts(spec, &fit, style);
                if args.report.is_some() {
                    *fronts.borrow_mut() = Some(fit.system.clone());
                }
                if let Some(dir) = &args.plot {
                    super::plot_dir(dir)?;
                    for path in narx::plot::front_figures(spec, &fit.system, dir)? {
                        eprintln!("wrote {}", path.display());
                    }
                }
                fit.file
            }
            Method::Arx => {
                let fit =
                    narx::fit::arx(spec, &train, &validation, config.horizon.divergence_factor)?;
                print_arx(&fit);
                fit.file
            }
            Method::Frols => {
                let fit = narx::fit::frols(
                    spec,
                    &train,
                    &frols_config,
                    args.polish.then_some(&config),
                    config.horizon.divergence_factor,
                )?;
                print_frols(spec, &fit);
                fit.file
            }
        };
        print!("{}", stored(&file, style.wide));
        Ok(file)
    };
    let file = match &grid {
        Some(grid) => {
            let members = grid.specs(&spec)?.len();
            let fitted = narx::fit::ensemble(
                &spec,
                grid,
                &train,
                &validation,
                config.free_run_skip,
                |i, member| {
                    let lags: Vec<String> = member
                        .inputs()
                        .iter()
                        .chain(member.outputs())
                        .map(|c| format!("{} {:?}", c.name, c.lags))
                        .collect();
                    println!(
                        "ensemble member {} of {members}: lags {}",
                        i + 1,
                        lags.join(", ")
                    );
                    eprintln!("ensemble member {} of {members}", i + 1);
                    fit(member).with_context(|| format!("ensemble member {}", i + 1))
                },
            )?;
            let skip = config.free_run_skip;
            for (what, scores) in &fitted.scores {
                match scores {
                    Ok(rms) => {
                        for (m, r) in fitted.file.models.iter().zip(rms) {
                            println!(
                                "ensemble of {} members: {what} free-run RMS of {} after {skip} \
                                 samples: {r:.6}",
                                fitted.members,
                                spec.outputs()[m.output].name
                            );
                        }
                    }
                    Err(e) => eprintln!("warning: no {what} free-run RMS of the ensemble: {e}"),
                }
            }
            fitted.file
        }
        None => fit(&spec)?,
    };
    let file = NarxModelFile {
        sample_time: args.ts,
        ..file
    };
    file.save(&args.out)?;
    eprintln!("wrote {}", args.out.display());
    if let Some(dir) = &args.report {
        super::plot_dir(dir)?;
        let used = serde_json::to_value(&config)?;
        let defaults = serde_json::to_value(IdentifyConfig::default())?;
        let mut data = vec![narx::report::ReportData {
            name: "training",
            runs: &train,
        }];
        if !validation.is_empty() {
            data.push(narx::report::ReportData {
                name: "validation",
                runs: &validation,
            });
        }
        let system = fronts.borrow();
        let report = narx::report::Report {
            file: &file,
            system: system.as_ref(),
            data,
            settings: narx::report::settings_diff(&defaults, &used),
            skip: config.free_run_skip,
        };
        for path in narx::report::write_report(&report, dir)? {
            eprintln!("wrote {}", path.display());
        }
    }
    Ok(())
}

/// The identification settings by the one layering rule of both command lines: the
/// defaults, the settings file's fields over them, the flags given over both; then checked.
fn settings(args: &Args, frols: &mggp::narx::frols::FrolsConfig) -> Result<IdentifyConfig> {
    let base = match args.preset {
        Some(Preset::FreeRun) => narx::fit::free_run_preset(),
        None => IdentifyConfig::default(),
    };
    let mut config = match &args.settings {
        Some(path) => narx::layer_file(&base, path)?,
        None => base,
    };
    if let Some(v) = args.population {
        config.mggp.population_size = v;
    }
    if let Some(v) = args.generations {
        config.mggp.generations = v;
    }
    if let Some(v) = args.seed {
        config.mggp.seed = v;
    }
    if let Some(functions) = &args.functions {
        config.functions = functions
            .iter()
            .map(|f| parse_function(f))
            .collect::<Result<_>>()?;
    }
    if let Some(o) = args.objective {
        config.objective = match o {
            ObjectiveArg::Horizon => Objective::Horizon,
            ObjectiveArg::FreeRun => Objective::FreeRun,
        };
    }
    if let Some(h) = args.horizon {
        config.horizon.horizon = h;
    }
    if let Some(c) = args.choose {
        config.selection = c.rule();
    }
    if let Some(skip) = args.skip {
        config.free_run_skip = skip;
    }
    // The preset's FROLS candidate acts as the flag: over the settings file, with the FROLS
    // flags given.
    if args.frols_candidate || args.preset == Some(Preset::FreeRun) {
        config.frols_candidate = Some(frols.clone());
    }
    if let Some(n) = args.frols_hybrids {
        config.frols_hybrids = n;
    }
    if let Some(n) = args.polish_iterations {
        config.polish_iterations = n;
    }
    config.validate()?;
    if config.free_run_skip > MAX_STEPS {
        bail!(
            "--skip {} (or the settings' free_run_skip): expected at most {MAX_STEPS}",
            config.free_run_skip
        );
    }
    Ok(config)
}

/// A progress line on standard error at most every 2 s and after the last generation.
fn progress(spec: &NarxSpec) -> impl FnMut(&mggp::narx::identify::Progress) + '_ {
    let mut last = std::time::Instant::now();
    move |p| {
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
    }
}

/// Each output's final front, one member per row, the chosen one marked `*`: complexity,
/// objective, P-step Theil, free-run RMS (training and validation), origin (evolved, FROLS
/// or hybrid) and the equation.
fn print_fronts(spec: &NarxSpec, fit: &MggpFit, style: TableStyle) {
    let (w, d) = if style.wide { (13, 5) } else { (10, 3) };
    for (o, found) in fit.system.outputs.iter().enumerate() {
        let f = &found.front;
        let columns = [
            Column::integers(
                if style.wide { "complexity" } else { "cplx" },
                if style.wide { 10 } else { 5 },
                f.iter().map(|m| m.complexity),
            ),
            Column::numbers("objective", w, d, f.iter().map(|m| Some(m.horizon_mse))),
            Column::numbers("P Theil", w, d, f.iter().map(|m| Some(m.horizon_theil))),
            Column::numbers("free RMS", w, d, f.iter().map(|m| Some(m.free_run_rms))),
            Column::numbers(
                "val. free",
                w,
                d,
                f.iter().map(|m| m.validation_free_run_rms),
            ),
            Column::origins(f.iter().map(|m| m.origin)),
        ];
        let equations: Vec<String> = f
            .iter()
            .map(|m| {
                let view = NarxExport {
                    spec,
                    output: o,
                    model: &m.model,
                };
                if style.wide {
                    export::text(&view)
                } else {
                    short_equation(&view)
                }
            })
            .collect();
        println!("{} front (* chosen):", spec.outputs()[o].name);
        print!("{}", front_table(&columns, &equations, found.chosen, style));
    }
}

/// The chosen ARX orders and every candidate's score.
fn print_arx(fit: &ArxFit) {
    let o = fit.choice.config.orders;
    println!(
        "ARX orders na = {}, nb = {}, nk = {} (free-run NRMSE per candidate:)",
        o.na, o.nb, o.nk
    );
    for (orders, score) in &fit.choice.scores {
        println!(
            "  na {} nb {} nk {}: {score:.4e}",
            orders.na, orders.nb, orders.nk
        );
    }
}

/// Each output's selection path (the terms kept, their error reduction) and the polish.
fn print_frols(spec: &NarxSpec, fit: &FrolsFit) {
    for o in fit.selection.outputs() {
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
        match fit.selection.config().score {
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
    for r in &fit.polish {
        println!(
            "polish: horizon cost {:.4e} -> {:.4e}",
            r.initial_cost, r.final_cost
        );
    }
}

/// The `stored y(k) = …` lines of the models a file holds (of its first member).
fn stored(file: &NarxModelFile, wide: bool) -> String {
    let views: Vec<NarxExport> = file
        .models
        .iter()
        .map(|m| NarxExport {
            spec: &file.spec,
            output: m.output,
            model: &m.model,
        })
        .collect();
    stored_lines(&views, wide)
}

/// Each run's name (quoted) and length, for [`check_run_lengths`].
fn run_lengths(runs: &[NarxRun]) -> Vec<(String, usize)> {
    runs.iter()
        .map(|r| (format!("`{}`", r.name), r.len()))
        .collect()
}
