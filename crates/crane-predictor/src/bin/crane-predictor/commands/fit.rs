//! `crane-predictor fit`: models of position and/or sway from the training runs of a data
//! set, by the paper's MGGP or a baseline, into a model file (and the ARX baseline beside
//! it with `--arx-out`).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Result, bail};
use clap::ValueEnum;
use crane_model::Run;
use crane_predictor::Output;
use crane_predictor::{CraneFit, FitMethod, arx_model_file, fit_model_file};
use crane_predictor::{IdentifySettings, Progress};
use indicatif::{ProgressBar, ProgressStyle};
use mggp::narx::ArxOrders;
use mggp::narx::frols::StopCriterion;
use narx::cli::{
    ColorChoice, Column, FrolsFlags, MAX_STEPS, TableStyle, check_at_most, check_run_lengths,
    front_table, short_equation, stored_lines,
};
use narx::{check_output, same_file};

/// Which outputs `fit` identifies.
#[derive(Clone, Copy, ValueEnum)]
pub enum Target {
    /// Trolley position x.
    Position,
    /// Sway angle alpha.
    Sway,
    /// Both (a coupled pair is identified together).
    Both,
}

/// How `fit` weighs the training runs' errors in the horizon objective.
#[derive(Clone, Copy, ValueEnum)]
pub enum Weighting {
    /// Each run by the inverse of a reference ARX model's error on it.
    Balanced,
    /// Every start alike: the paper's eq. 4.
    Pooled,
}

/// What `fit` identifies.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Method {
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

/// The preset's settings every flag of `fit` can change (the simulation preset's; the stand's
/// differs only in its terminal set): what the help shows.
static PRESET: std::sync::LazyLock<IdentifySettings> =
    std::sync::LazyLock::new(IdentifySettings::simulation);

/// A flag's help ending in its default: the settings file's, else the preset's.
fn preset_default(help: &str, value: impl std::fmt::Display) -> String {
    format!("{help} (default: the settings', else the preset's {value})")
}

/// The arguments of `crane-predictor fit`.
#[derive(clap::Args)]
pub struct Args {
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
    // The flags from here to `--run-weighting` are layered over the settings file, which is
    // layered over the preset: `None` is "not given". Both presets share these defaults.
    #[arg(long, help = preset_default("Population size", PRESET.identify.mggp.population_size))]
    population: Option<usize>,
    #[arg(long, help = preset_default("Generations", PRESET.identify.mggp.generations))]
    generations: Option<usize>,
    #[arg(long, help = preset_default(
        "Prediction horizon P of the objective and the choice",
        PRESET.horizon(),
    ))]
    horizon: Option<usize>,
    #[arg(long, help = preset_default(
        "Master seed of the evolution (also `cargo xtask reproduce`'s)",
        PRESET.identify.mggp.seed,
    ))]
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
}

/// Checks every flag (a baseline refuses the evolution's), layers the settings, checks the
/// outputs against every input, fits ([`fit_model_file`]), prints the fronts and the stored
/// models, and writes the file (and the ARX baseline with `--arx-out`).
pub fn exec(args: Args) -> Result<()> {
    let method = args.method;
    if args.frols.any() && method != Method::Frols {
        bail!(
            "--degree, --max-terms, --criterion, --score, --sqrt-factors and \
             --simulation-window need --method frols"
        );
    }
    if method != Method::Mggp {
        // The evolution's flags: a baseline would silently ignore them.
        let given: Vec<&str> = [
            ("--population", args.population.is_some()),
            ("--generations", args.generations.is_some()),
            ("--horizon", args.horizon.is_some()),
            ("--seed", args.seed.is_some()),
            ("--run-weighting", args.run_weighting.is_some()),
            ("--validation-runs", args.validation_runs != 0),
            ("--arx-out", args.arx_out.is_some()),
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
        Method::Frols => FitMethod::Frols(args.frols.checked_config()?),
    };
    let s = settings(&args)?;
    let mut inputs = vec![("--data", args.data.join(crane_model::MANIFEST))];
    inputs.extend(args.settings.clone().map(|p| ("--settings", p)));
    check_output("--out", &args.out, &as_refs(&inputs))?;
    if let Some(p) = &args.arx_out {
        inputs.push(("--out", args.out.clone()));
        check_output("--arx-out", p, &as_refs(&inputs))?;
    }
    let style = TableStyle {
        wide: args.wide,
        colour: args.color.for_stdout(),
    };
    fit(&args, &s, &fit_method, style)
}

/// The settings of `fit` by the one layering rule of both command lines: the preset, a
/// settings file's fields over it, the flags given over both; every size checked.
fn settings(args: &Args) -> Result<IdentifySettings> {
    let mut s = IdentifySettings::preset(&args.preset)?;
    if let Some(path) = &args.settings {
        s = narx::layer_file(&s, path)?;
    }
    if let Some(v) = args.population {
        s.identify.mggp.population_size = v;
    }
    if let Some(v) = args.generations {
        s.identify.mggp.generations = v;
    }
    if let Some(v) = args.horizon {
        s.identify.horizon.horizon = v;
    }
    if let Some(seed) = args.seed {
        s.identify.mggp.seed = seed;
    }
    if let Some(w) = args.run_weighting {
        s.set_run_weighting(match w {
            Weighting::Balanced => crane_predictor::RunWeighting::Balanced,
            Weighting::Pooled => crane_predictor::RunWeighting::Pooled,
        });
    }
    if args.coupled {
        s.terminals.coupling = crane_predictor::Coupling::Coupled;
    }
    let sizes = [
        (
            "population",
            s.identify.mggp.population_size,
            mggp::MAX_POPULATION,
        ),
        (
            "generations",
            s.identify.mggp.generations,
            mggp::MAX_GENERATIONS,
        ),
        ("horizon", s.identify.horizon.horizon, MAX_STEPS),
    ];
    for (what, value, max) in sizes {
        check_at_most(&format!("--{what} (or the settings' {what})"), value, max)?;
    }
    Ok(s)
}

fn as_refs<'a>(inputs: &'a [(&'static str, PathBuf)]) -> Vec<(&'static str, &'a Path)> {
    inputs.iter().map(|(f, p)| (*f, p.as_path())).collect()
}

/// Reads the data set (its run files are inputs too), splits off the validation runs, fits,
/// prints and writes.
fn fit(
    args: &Args,
    settings: &IdentifySettings,
    method: &FitMethod,
    style: TableStyle,
) -> Result<()> {
    let (data, out, arx_out) = (&args.data, &args.out, args.arx_out.as_deref());
    let set = super::load_set(data)?;
    // The run files are inputs too (a run's file is `<data>/<name>.csv`).
    for entry in &set.entries {
        let file = data.join(format!("{}.csv", entry.run.name));
        for (flag, p) in
            std::iter::once(("--out", out.as_path())).chain(arx_out.map(|p| ("--arx-out", p)))
        {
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
    let validation_runs = args.validation_runs;
    if validation_runs >= train.len() {
        bail!(
            "--validation-runs {validation_runs}: the data set has only {} training runs",
            train.len()
        );
    }
    let (fit_runs, val_runs) = train.split_at(train.len() - validation_runs);
    let outputs: Vec<Output> = match args.output {
        Target::Position => vec![Output::Position],
        Target::Sway => vec![Output::Sway],
        Target::Both => Output::ALL.to_vec(),
    };
    let t = Instant::now();
    let fitted = match method {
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
            fit_mggp(fit_runs, val_runs, &outputs, settings, style)?
        }
        FitMethod::Arx => {
            tracing::info!(runs = fit_runs.len(), coupling = ?settings.terminals.coupling, "fitting ARX");
            fit_model_file(fit_runs, val_runs, &outputs, settings, method, None)?
        }
        FitMethod::Frols(config) => {
            tracing::info!(runs = fit_runs.len(), coupling = ?settings.terminals.coupling, degree = config.degree, "fitting FROLS");
            let fitted = fit_model_file(fit_runs, val_runs, &outputs, settings, method, None)?;
            for m in &fitted.file.models {
                println!(
                    "{} FROLS: {} terms kept of at most {} (degree at most {}, criterion {})",
                    m.model.output(),
                    m.model.genes().len(),
                    config.max_terms,
                    config.degree,
                    criterion_name(config.criterion)
                );
            }
            fitted
        }
    };
    let file = fitted.file;
    tracing::info!(total_s = t.elapsed().as_secs_f64(), "fitting done");
    print!(
        "{}",
        stored_lines(file.models.iter().map(|m| &m.model), style.wide)
    );
    file.save(out)?;
    tracing::info!(out = %out.display(), "model file written");
    if let Some(p) = arx_out {
        // The paper's orders, the input lags from the terminal set's dead time (the stand's
        // input acts after 5 samples).
        let orders = ArxOrders::paper(settings.terminals.dead_time());
        let factor = settings.identify.horizon.divergence_factor;
        arx_model_file(fit_runs, &outputs, orders, factor)?.save(p)?;
        tracing::info!(out = %p.display(), "ARX model file written");
    }
    Ok(())
}

/// `fit --method mggp`: the evolution of `outputs` with a progress bar, then its timings
/// (logged) and front tables.
fn fit_mggp(
    fit_runs: &[Run],
    val_runs: &[Run],
    outputs: &[Output],
    settings: &IdentifySettings,
    style: TableStyle,
) -> Result<CraneFit> {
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
    let fitted = fit_model_file(
        fit_runs,
        val_runs,
        outputs,
        settings,
        &FitMethod::Mggp,
        Some(&mut on_progress),
    );
    bar.finish_and_clear();
    let fitted = fitted?;
    for (output, tm) in &fitted.earlier {
        tracing::info!(
            output = %output,
            evolution_s = tm.evolution.as_secs_f64(),
            polish_s = tm.polish.as_secs_f64(),
            "earlier pass done"
        );
    }
    if let Some(d) = fitted.joint_polish {
        tracing::info!(joint_polish_s = d.as_secs_f64(), "joint polish done");
    }
    for result in &fitted.fronts {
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
        println!("{} front:\n{}", result.output, table(result, style));
    }
    Ok(fitted)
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

/// The front of `r`, one member per row, the chosen one marked `*`
/// ([`narx::cli::front_table`]): complexity, the one-step MSE (by default only without
/// validation runs), horizon MSE, P-step Theil, with validation runs their horizon MSE
/// and P-step Theil, and each member's origin (evolved, FROLS or hybrid).
fn table(r: &crane_predictor::Identified, style: TableStyle) -> String {
    let f = &r.front;
    let validation = f
        .iter()
        .any(|m| m.validation_horizon_mse.is_some() || m.validation_horizon_theil.is_some());
    let mut columns = Vec::new();
    if style.wide {
        columns.extend([
            Column::integers("complexity", 10, f.iter().map(|m| m.complexity)),
            Column::numbers(
                "one-step MSE",
                14,
                5,
                f.iter().map(|m| Some(m.one_step_mse)),
            ),
            Column::numbers("horizon MSE", 14, 5, f.iter().map(|m| Some(m.horizon_mse))),
            Column::numbers(
                "P-step Theil",
                13,
                5,
                f.iter().map(|m| Some(m.horizon_theil)),
            ),
            Column::numbers(
                "validation MSE",
                15,
                5,
                f.iter().map(|m| m.validation_horizon_mse),
            ),
            Column::numbers(
                "validation Theil",
                17,
                5,
                f.iter().map(|m| m.validation_horizon_theil),
            ),
        ]);
    } else {
        columns.push(Column::integers("cplx", 5, f.iter().map(|m| m.complexity)));
        // With validation runs the one-step MSE gives way to the validation scores the
        // choice reads (`--wide` shows both).
        if !validation {
            columns.push(Column::numbers(
                "1-step MSE",
                10,
                3,
                f.iter().map(|m| Some(m.one_step_mse)),
            ));
        }
        columns.push(Column::numbers(
            "horiz. MSE",
            10,
            3,
            f.iter().map(|m| Some(m.horizon_mse)),
        ));
        columns.push(Column::numbers(
            "P Theil",
            10,
            3,
            f.iter().map(|m| Some(m.horizon_theil)),
        ));
        if validation {
            columns.push(Column::numbers(
                "val. MSE",
                10,
                3,
                f.iter().map(|m| m.validation_horizon_mse),
            ));
            columns.push(Column::numbers(
                "val. Theil",
                10,
                3,
                f.iter().map(|m| m.validation_horizon_theil),
            ));
        }
    }
    columns.push(Column::origins(f.iter().map(|m| m.origin)));
    let equations: Vec<String> = f
        .iter()
        .map(|m| {
            if style.wide {
                narx::export::text(&m.model)
            } else {
                short_equation(&m.model)
            }
        })
        .collect();
    front_table(&columns, &equations, r.chosen, style)
}

/// Each run's name and length, for [`check_run_lengths`].
fn run_lengths(runs: &[Run]) -> Vec<(String, usize)> {
    runs.iter().map(|r| (r.name.clone(), r.len())).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crane_predictor::CraneModel;
    use narx::cli::TABLE_WIDTH;
    use narx::export;

    /// A test member: complexity, [one-step MSE, horizon MSE, P-step Theil], the validation
    /// [horizon MSE, P-step Theil], the number of genes and the weights.
    type Member = (usize, [f64; 3], Option<[f64; 2]>, usize, f64);

    /// A front of `members` sway models `alpha(k) = b + w·alpha(k-1) + …` with `genes` genes
    /// and the given scores, the last one chosen.
    fn front(members: &[Member]) -> crane_predictor::Identified {
        use crane_predictor::TerminalConfig;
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
                    crane_predictor::FrontMember {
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
        crane_predictor::Identified {
            output: Output::Sway,
            chosen: front.len() - 1,
            front,
            partner: None,
            generations: 1,
            timings: Default::default(),
            frols_path: Vec::new(),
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
                let text = table(&r, TableStyle { wide: false, colour });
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
                proptest::prop_assert!(text.lines().next().unwrap().contains(" origin"));
                proptest::prop_assert_eq!(text.matches(" evolved ").count(), members.len());
            }
            let wide = table(&r, TableStyle { wide: true, colour: false });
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
