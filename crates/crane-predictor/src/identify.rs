//! The identification pipeline of the paper (§2), composed from `mggp` and `mggp::narx`.
//!
//! 1. **Stage 1**: MGGP (`mggp::run`) evolves gene sets; each candidate's weights come from
//!    one-step least squares (eq. 2, by QR).
//! 2. **Stage 2** ([`HorizonFitness`]): a candidate whose one-step error passes the
//!    [`OneStepFilter`] gets its weights refined by Levenberg–Marquardt on the horizon
//!    objective (eq. 4, `mggp::narx::refine`); every candidate's error objective is its
//!    horizon MSE (with LS weights when it fails the filter). NSGA-II keeps the front of
//!    (horizon MSE, complexity).
//! 3. **Polish**: every member of the final front is refined again on *all* start times
//!    (evolution may use a subsample) and scored on the validation runs.
//! 4. **Choice** ([`SelectionRule`]): by default the member with the lowest horizon MSE on
//!    the validation runs (on the training runs when none are given), ties to the simpler.
//!
//! The ARX baseline ([`fit_arx`]) goes through the same prediction and metrics code
//! ([`evaluate`]).

use std::ops::ControlFlow;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use crane_model::Run;
use mggp::narx::{
    ArxConfig, ArxOrders, HorizonConfig, HorizonObjective, JacobianMode, MetricsSummary, NarxRun,
    NarxSpec, Predictor, Regressors, StartSelection, refine,
};
use mggp::{Candidate, Control, Dataset, Evaluation, Fitness, MggpConfig, Model};
use nlls::LevenbergMarquardt;
use serde::{Deserialize, Serialize};

use crate::error::PredictorError;
use crate::model::CraneModel;
use crate::runs::{channel, narx_runs, narx_spec};
use crate::terminals::{Coupling, Output, TerminalConfig};

/// Which candidates go on to LM refinement (the paper: "functions that have a large one-step
/// ahead residual do not proceed"; it gives no threshold).
///
/// A candidate passes when its one-step least-squares MSE divided by the variance of the
/// target over the training rows is at most `max_normalized_mse`. Being a fixed threshold (not
/// a rank within the population), the rule keeps the fitness a pure function of the
/// candidate, as determinism requires.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OneStepFilter {
    /// Largest normalised one-step MSE (`MSE / var(y)`) that is refined; `0` refines nothing,
    /// `inf` everything.
    pub max_normalized_mse: f64,
}

impl Default for OneStepFilter {
    /// `1e-3`: on the crane runs the plain ARX one-step model of position already reaches
    /// about `1e-6` and of sway about `1e-4`, so this keeps the promising candidates only.
    fn default() -> Self {
        OneStepFilter {
            max_normalized_mse: 1e-3,
        }
    }
}

/// How one model is chosen from the final front.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SelectionRule {
    /// Lowest horizon MSE on the validation runs (training runs when none are given), ties
    /// to the lower complexity.
    #[default]
    LowestValidationError,
    /// The knee of the (training horizon MSE, complexity) front (`pareto::knee_point_2d`).
    Knee,
}

/// Settings of [`identify`]: the paper's Tables 2 and 6 by default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IdentifySettings {
    /// The terminal set (lags, coupling, run constants).
    pub terminals: TerminalConfig,
    /// The GP engine's settings (population, generations, rates, seed).
    pub mggp: MggpConfig,
    /// The prediction horizon `P` of eq. 4 (paper: 20).
    pub horizon: usize,
    /// Which candidates are refined by LM during evolution.
    pub filter: OneStepFilter,
    /// Start times of the horizon objective during evolution (a subsample is much faster; the
    /// final front is polished on all starts).
    pub evolution_starts: StartSelection,
    /// LM iterations per candidate during evolution.
    pub lm_iterations: usize,
    /// LM iterations of the final polish on all starts (0 skips the polish).
    pub polish_iterations: usize,
    /// Exact sensitivities (default) or finite differences (the paper) for LM's Jacobian.
    pub jacobian: JacobianMode,
    /// How the model is chosen from the front.
    pub selection: SelectionRule,
}

impl Default for IdentifySettings {
    fn default() -> Self {
        IdentifySettings::simulation()
    }
}

impl IdentifySettings {
    /// Table 2 (simulation): population 200, 100 generations, P = 20, terminal set
    /// `u(k-1..k-5)`, `y(k-1..k-3)`, `m`, `g`, `1/l`, `ts`; evolution on 10 % of the starts
    /// in segments of 50.
    pub fn simulation() -> IdentifySettings {
        IdentifySettings {
            terminals: TerminalConfig::simulation(),
            mggp: MggpConfig::default(),
            horizon: 20,
            filter: OneStepFilter::default(),
            evolution_starts: StartSelection::Subsample {
                segment_len: 50,
                fraction: 0.1,
                seed: 0,
            },
            lm_iterations: 10,
            polish_iterations: 50,
            jacobian: JacobianMode::Exact,
            selection: SelectionRule::default(),
        }
    }

    /// Table 6 (lab stand): as [`IdentifySettings::simulation`] with `u(k-5..k-9)`.
    pub fn stand() -> IdentifySettings {
        IdentifySettings {
            terminals: TerminalConfig::stand(),
            ..IdentifySettings::simulation()
        }
    }

    /// A named preset: `simulation` or `stand`.
    ///
    /// # Errors
    /// [`PredictorError::InvalidSettings`] for another name.
    pub fn preset(name: &str) -> Result<IdentifySettings, PredictorError> {
        match name {
            "simulation" | "sim" => Ok(IdentifySettings::simulation()),
            "stand" => Ok(IdentifySettings::stand()),
            other => Err(PredictorError::InvalidSettings {
                reason: format!("unknown preset `{other}`, expected `simulation` or `stand`"),
            }),
        }
    }

    /// Checks the settings.
    ///
    /// # Errors
    /// [`PredictorError::InvalidSettings`] naming the field, or the engine's config error.
    pub fn validate(&self) -> Result<(), PredictorError> {
        self.terminals.validate()?;
        self.mggp.validate()?;
        if self.horizon == 0 {
            return Err(PredictorError::InvalidSettings {
                reason: "horizon is 0, expected at least 1".into(),
            });
        }
        if self.filter.max_normalized_mse.is_nan() || self.filter.max_normalized_mse < 0.0 {
            return Err(PredictorError::InvalidSettings {
                reason: format!(
                    "filter.max_normalized_mse is {}, expected >= 0",
                    self.filter.max_normalized_mse
                ),
            });
        }
        if self.terminals.coupling == Coupling::Coupled {
            return Err(PredictorError::InvalidSettings {
                reason: "coupled identification is not implemented by `identify` yet; use the uncoupled terminal set (the paper's setting)".into(),
            });
        }
        Ok(())
    }

    fn horizon_config(&self, starts: StartSelection) -> HorizonConfig {
        HorizonConfig {
            horizon: self.horizon,
            starts,
            jacobian: self.jacobian,
            ..HorizonConfig::default()
        }
    }
}

/// Counters and timers the fitness updates from every worker thread.
#[derive(Debug, Default)]
struct FitnessStats {
    evaluated: AtomicUsize,
    refined: AtomicUsize,
    /// Summed over threads.
    horizon_nanos: AtomicU64,
    lm_nanos: AtomicU64,
}

/// Stage 2 as an `mggp::Fitness`: the horizon MSE (eq. 4), after LM refinement for
/// candidates that pass the [`OneStepFilter`].
pub struct HorizonFitness<'a> {
    spec: &'a NarxSpec,
    runs: &'a [NarxRun],
    output: usize,
    config: HorizonConfig,
    lm: LevenbergMarquardt,
    filter: OneStepFilter,
    target_variance: f64,
    stats: FitnessStats,
}

impl<'a> HorizonFitness<'a> {
    /// The fitness of models of output channel `output` on `runs`.
    pub fn new(
        spec: &'a NarxSpec,
        runs: &'a [NarxRun],
        output: usize,
        config: HorizonConfig,
        lm: LevenbergMarquardt,
        filter: OneStepFilter,
        target_variance: f64,
    ) -> HorizonFitness<'a> {
        HorizonFitness {
            spec,
            runs,
            output,
            config,
            lm,
            filter,
            target_variance,
            stats: FitnessStats::default(),
        }
    }
}

impl Fitness for HorizonFitness<'_> {
    fn evaluate(&self, c: &Candidate<'_>) -> Evaluation {
        self.stats.evaluated.fetch_add(1, Ordering::Relaxed);
        let model = Model::new(c.genes.to_vec(), c.fit.bias, c.fit.weights.clone());
        let t0 = Instant::now();
        let Ok(objective) =
            HorizonObjective::new(self.spec, self.runs, self.output, &model, &self.config)
        else {
            return Evaluation::from_fit(c.fit, f64::INFINITY);
        };
        let passes = c.fit.mse <= self.filter.max_normalized_mse * self.target_variance;
        if passes {
            self.stats.refined.fetch_add(1, Ordering::Relaxed);
            let result = refine(&model, &objective, &self.lm);
            self.stats
                .lm_nanos
                .fetch_add(t0.elapsed().as_nanos() as u64, Ordering::Relaxed);
            match result {
                Ok((m, report)) => Evaluation {
                    error: report.final_cost,
                    bias: m.bias(),
                    weights: m.weights().to_vec(),
                },
                Err(_) => Evaluation::from_fit(c.fit, f64::INFINITY),
            }
        } else {
            let cost = objective.cost(&model.parameters());
            self.stats
                .horizon_nanos
                .fetch_add(t0.elapsed().as_nanos() as u64, Ordering::Relaxed);
            Evaluation::from_fit(c.fit, cost)
        }
    }
}

/// One member of the final front.
#[derive(Clone, Debug)]
pub struct FrontMember {
    /// The model (weights after the final polish).
    pub model: CraneModel,
    /// Total node count.
    pub complexity: usize,
    /// One-step MSE on the training runs.
    pub one_step_mse: f64,
    /// Horizon MSE (eq. 4) on all starts of the training runs.
    pub horizon_mse: f64,
    /// Horizon MSE on the validation runs, if any were given.
    pub validation_horizon_mse: Option<f64>,
}

/// Where the time of [`identify`] went. Fitness times are summed over worker threads.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Timings {
    /// Wall time of the evolution (stages 1 and 2).
    pub evolution: Duration,
    /// Wall time of the final polish and scoring of the front.
    pub polish: Duration,
    /// Thread time in LM refinement during evolution.
    pub lm_thread_time: Duration,
    /// Thread time in horizon-objective evaluations of unrefined candidates.
    pub horizon_thread_time: Duration,
    /// Candidates evaluated.
    pub candidates: usize,
    /// Candidates refined by LM.
    pub refined: usize,
}

/// The result of [`identify`].
#[derive(Clone, Debug)]
pub struct Identified {
    /// The output identified.
    pub output: Output,
    /// The final front, by increasing complexity.
    pub front: Vec<FrontMember>,
    /// Index in `front` of the chosen model.
    pub chosen: usize,
    /// Generations run.
    pub generations: usize,
    /// Where the time went.
    pub timings: Timings,
}

impl Identified {
    /// The chosen member.
    pub fn chosen(&self) -> &FrontMember {
        &self.front[self.chosen]
    }
}

/// Progress of [`identify`], reported after every generation.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// Generation just finished (0 is the initial population).
    pub generation: usize,
    /// Generations to run.
    pub generations: usize,
    /// Lowest error objective (horizon MSE) in the population.
    pub best_error: f64,
    /// Size of the current first front.
    pub front_size: usize,
}

fn variance(y: &[f64]) -> f64 {
    let n = y.len() as f64;
    let mean = y.iter().sum::<f64>() / n;
    y.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n
}

/// Identifies a model of `output` from training runs (paper §2; see the module docs).
///
/// `validation` runs only score the final front for the choice; they may be empty.
///
/// # Errors
/// Invalid settings, runs that do not fit the terminal set, or errors of the engine.
pub fn identify(
    train: &[Run],
    validation: &[Run],
    output: Output,
    settings: &IdentifySettings,
    mut progress: Option<&mut dyn FnMut(&Progress)>,
) -> Result<Identified, PredictorError> {
    settings.validate()?;
    let checked = settings.mggp.validate()?;
    let spec = narx_spec(&settings.terminals)?;
    let runs = narx_runs(train, &settings.terminals)?;
    let val_runs = narx_runs(validation, &settings.terminals)?;
    let ch = channel(output);
    let regressors = Regressors::build(&spec, ch, &runs)?;
    let ps = spec.regressors(ch).primitive_set();
    let columns = regressors.column_refs();
    let target_variance = variance(regressors.target());
    let lm = LevenbergMarquardt::default().with_max_iterations(settings.lm_iterations.max(1));
    let fitness = HorizonFitness::new(
        &spec,
        &runs,
        ch,
        settings.horizon_config(settings.evolution_starts),
        lm,
        settings.filter,
        target_variance,
    );
    let generations = settings.mggp.generations;
    let t0 = Instant::now();
    let mut observer = |s: &mggp::GenerationStats<'_>| {
        if let Some(p) = progress.as_mut() {
            p(&Progress {
                generation: s.generation,
                generations,
                best_error: s.best_error,
                front_size: s.front.len(),
            });
        }
        ControlFlow::Continue(())
    };
    let result = mggp::run(
        &checked,
        &ps,
        Dataset {
            columns: &columns,
            target: regressors.target(),
        },
        &fitness,
        Control {
            cancel: None,
            observer: Some(&mut observer),
        },
    )?;
    let evolution = t0.elapsed();

    // Polish and score the front on all starts.
    let t1 = Instant::now();
    let all = settings.horizon_config(StartSelection::All);
    let polish_lm =
        LevenbergMarquardt::default().with_max_iterations(settings.polish_iterations.max(1));
    let terminals = settings.terminals.terminals(output);
    let mut front = Vec::with_capacity(result.front.len());
    for member in &result.front {
        let mut model = member.model.clone();
        let objective = HorizonObjective::new(&spec, &runs, ch, &model, &all)?;
        let horizon_mse = if settings.polish_iterations > 0 {
            let (m, report) = refine(&model, &objective, &polish_lm)?;
            model = m;
            report.final_cost
        } else {
            objective.cost(&model.parameters())
        };
        let one_step = model.predict(&columns);
        let one_step_mse = mggp::narx::metrics::mse(regressors.target(), &one_step);
        let validation_horizon_mse = if val_runs.is_empty() {
            None
        } else {
            let v = HorizonObjective::new(&spec, &val_runs, ch, &model, &all)?;
            Some(v.cost(&model.parameters()))
        };
        front.push(FrontMember {
            complexity: model.complexity(),
            model: CraneModel::from_model(output, terminals.clone(), model)?,
            one_step_mse,
            horizon_mse,
            validation_horizon_mse,
        });
    }
    front.sort_by(|a, b| {
        a.complexity
            .cmp(&b.complexity)
            .then(a.horizon_mse.total_cmp(&b.horizon_mse))
    });
    if front.is_empty() {
        return Err(PredictorError::InvalidData {
            reason: "the evolution produced no model".into(),
        });
    }
    let chosen = choose(&front, settings.selection);
    let polish = t1.elapsed();
    let stats = &fitness.stats;
    Ok(Identified {
        output,
        front,
        chosen,
        generations: result.generations,
        timings: Timings {
            evolution,
            polish,
            lm_thread_time: Duration::from_nanos(stats.lm_nanos.load(Ordering::Relaxed)),
            horizon_thread_time: Duration::from_nanos(stats.horizon_nanos.load(Ordering::Relaxed)),
            candidates: stats.evaluated.load(Ordering::Relaxed),
            refined: stats.refined.load(Ordering::Relaxed),
        },
    })
}

/// Applies a [`SelectionRule`] to a front (non-finite errors never win while a finite one
/// exists).
pub fn choose(front: &[FrontMember], rule: SelectionRule) -> usize {
    let key = |m: &FrontMember| {
        let e = match rule {
            SelectionRule::LowestValidationError => {
                m.validation_horizon_mse.unwrap_or(m.horizon_mse)
            }
            SelectionRule::Knee => m.horizon_mse,
        };
        if e.is_finite() { e } else { f64::INFINITY }
    };
    let lowest = || {
        (0..front.len())
            .min_by(|&a, &b| {
                key(&front[a])
                    .total_cmp(&key(&front[b]))
                    .then(front[a].complexity.cmp(&front[b].complexity))
            })
            .unwrap_or(0)
    };
    match rule {
        SelectionRule::LowestValidationError => lowest(),
        SelectionRule::Knee => {
            let finite: Vec<usize> = (0..front.len())
                .filter(|&i| key(&front[i]).is_finite())
                .collect();
            let points: Vec<[f64; 2]> = finite
                .iter()
                .map(|&i| [front[i].horizon_mse, front[i].complexity as f64])
                .collect();
            match pareto::knee_point_2d(&points) {
                Some(k) => finite[k],
                None => lowest(),
            }
        }
    }
}

/// The ARX baseline (eqs. 13–14) of `output` by least squares, with orders `na`, `nb` and
/// delay `nk` (the paper: 2, 2, 1, no bias), uncoupled; the model's terminals are the ARX
/// terminal set ([`arx_terminals`]).
///
/// # Errors
/// Runs that do not fit, or errors of the least-squares fit.
pub fn fit_arx(
    train: &[Run],
    output: Output,
    orders: ArxOrders,
) -> Result<CraneModel, PredictorError> {
    let terminals = arx_terminals(orders);
    let spec = narx_spec(&terminals)?;
    let runs = narx_runs(train, &terminals)?;
    let config = ArxConfig {
        orders,
        ..ArxConfig::paper()
    };
    let arx = mggp::narx::fit_arx(&spec, &runs, &config)?;
    let model = arx.models()[channel(output)].clone();
    CraneModel::from_model(output, terminals.terminals(output), model)
}

/// The terminal set of an ARX model: `u(k-nk … k-nk-nb+1)`, `y(k-1 … k-na)`, run constants.
pub fn arx_terminals(orders: ArxOrders) -> TerminalConfig {
    TerminalConfig {
        input_lags: (orders.nk..orders.nk + orders.nb).collect(),
        output_lags: (1..=orders.na).collect(),
        coupling: Coupling::Uncoupled,
        run_constants: true,
    }
}

/// k-step-ahead metrics of one output.
#[derive(Clone, Debug, Serialize)]
pub struct StepMetrics {
    /// Steps ahead.
    pub steps: usize,
    /// The output.
    pub output: Output,
    /// Metrics per run, in run order.
    pub per_run: Vec<mggp::narx::Metrics>,
    /// Mean and standard deviation over runs.
    pub summary: MetricsSummary,
}

/// The k-step-ahead prediction metrics of models (one per output; two are iterated jointly,
/// as coupled models must be) on `runs`, for every `k` in `steps`. MGGP and ARX models go
/// through this same code.
///
/// # Errors
/// Models that do not form a predictor (e.g. a coupled model without its partner), runs that
/// do not fit or are too short.
pub fn evaluate(
    models: &[&CraneModel],
    terminals: &TerminalConfig,
    runs: &[Run],
    steps: &[usize],
) -> Result<Vec<StepMetrics>, PredictorError> {
    let spec = narx_spec(terminals)?;
    let nruns = narx_runs(runs, terminals)?;
    for m in models {
        if m.terminals() != terminals.terminals(m.output()).as_slice() {
            return Err(PredictorError::InvalidData {
                reason: format!(
                    "the {} model's terminals differ from the terminal set",
                    m.output()
                ),
            });
        }
    }
    let pairs: Vec<(usize, &Model)> = models
        .iter()
        .map(|m| (channel(m.output()), m.model()))
        .collect();
    let predictor = Predictor::new(&spec, &pairs)?;
    let mut out = Vec::new();
    for &k in steps {
        let mut per_slot: Vec<Vec<mggp::narx::Metrics>> = vec![Vec::new(); models.len()];
        for run in &nruns {
            let series = predictor.k_step(run, k)?;
            for (slot, per) in per_slot.iter_mut().enumerate() {
                per.push(mggp::narx::Metrics::of(
                    series.measured(run, slot),
                    &series.values[slot],
                ));
            }
        }
        for (slot, per_run) in per_slot.into_iter().enumerate() {
            out.push(StepMetrics {
                steps: k,
                output: models[slot].output(),
                summary: MetricsSummary::of(&per_run),
                per_run,
            });
        }
    }
    Ok(out)
}
