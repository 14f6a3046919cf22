//! The horizon objective as the error objective of the MGGP engine (stage 2 of the paper's
//! method): a [`crate::fitness::Fitness`] that scores every candidate by eq. 4 and refines the
//! weights of the most promising ones by Levenberg–Marquardt.
//!
//! **Which candidates get LM.** The paper sends only individuals with a small one-step
//! residual to LM, without a threshold, and refines all of them. LM costs tens of objective
//! evaluations, so [`HorizonFitness`] spends it where it pays. For each generation's batch of
//! new candidates ([`Fitness::evaluate_batch`]):
//! 1. every candidate is scored by the horizon objective at its least-squares weights;
//! 2. of the candidates that pass the [`RefineFilter`] and whose score is finite, the
//!    first [`HorizonFitness::with_refine_limit`] in the [`RefineOrder`] (by default the
//!    lowest one-step MSE, else that score; ties to the earlier) are refined by LM on the
//!    same objective, and score the refined MSE.
//!
//! The choice depends only on the batch (its candidates and their order), never on thread
//! scheduling, so runs stay reproducible. Unchanged individuals are never re-evaluated (the
//! engine reuses their evaluation), so a model is refined at most once.
//!
//! **Partners.** For coupled models (each output's model reads the other outputs' lags) the
//! candidates predict one output while fixed partner models predict the others, iterated
//! jointly ([`HorizonObjective::with_partners`]); only the candidate's weights are refined.

use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use gp_core::Tree;
use nlls::LevenbergMarquardt;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::data::NarxRun;
use super::error::NarxError;
use super::metrics::variance;
use super::objective::{HorizonConfig, HorizonObjective, refine};
use super::predict::DivergenceBounds;
use super::spec::NarxSpec;
use super::tune::tune_constants;
use crate::fitness::{Candidate, Evaluation, Fitness};
use crate::model::Model;

/// Which candidates may get their weights refined by LM.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RefineFilter {
    /// No refinement: the horizon objective at the least-squares weights.
    Never,
    /// Every candidate.
    Always,
    /// Candidates whose one-step least-squares MSE is at most this fraction of the variance
    /// of the training target.
    OneStepNmseBelow(f64),
}

impl Default for RefineFilter {
    /// `OneStepNmseBelow(1e-3)`: on crane data a plain ARX one-step model already reaches
    /// about `1e-6` (position) and `1e-4` (sway), so this keeps the promising candidates.
    fn default() -> Self {
        RefineFilter::OneStepNmseBelow(1e-3)
    }
}

impl RefineFilter {
    /// Whether a candidate with this normalised one-step MSE passes.
    pub fn passes(self, one_step_nmse: f64) -> bool {
        match self {
            RefineFilter::Never => false,
            RefineFilter::Always => true,
            RefineFilter::OneStepNmseBelow(t) => one_step_nmse <= t,
        }
    }

    /// Checks the threshold.
    ///
    /// # Errors
    /// [`NarxError::InvalidConfig`] for a NaN or negative threshold.
    pub fn validate(self) -> Result<(), NarxError> {
        match self {
            RefineFilter::OneStepNmseBelow(t) if t.is_nan() || t < 0.0 => {
                Err(NarxError::InvalidConfig {
                    name: "refine filter threshold",
                    value: t.to_string(),
                    expected: ">= 0",
                })
            }
            _ => Ok(()),
        }
    }
}

impl std::fmt::Display for RefineFilter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RefineFilter::Never => f.write_str("never"),
            RefineFilter::Always => f.write_str("always"),
            RefineFilter::OneStepNmseBelow(t) => write!(f, "one-step MSE ≤ {t} · var(y)"),
        }
    }
}

/// Which candidates of a generation LM refines first (at most the refine limit of them,
/// among those that pass the [`RefineFilter`] and whose objective at their least-squares
/// weights is finite).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RefineOrder {
    /// The lowest objective at the least-squares weights first (ties to the earlier).
    Screened,
    /// The lowest one-step least-squares MSE first (ties to the lower screened objective):
    /// the structures that fit the data best, whatever their weights do when iterated. An
    /// iterated objective at one-step weights hides what LM can make of a structure — the
    /// FROLS model of Cascaded Tanks free-runs at 0.45 V with its least-squares weights and
    /// at 0.13 V once refined —, and the one-step fit is a better guess of it. The default:
    /// on Cascaded Tanks (free-run objective, 40 refinements of 5 iterations per
    /// generation) it lowers the evolved model's median test RMS over seeds 1–10 from
    /// 0.527 V to 0.421 V, where the screened order with the same budget stays at 0.54 V
    /// (`docs/bench-records/2026-12-24-refine-budget.md`).
    #[default]
    OneStep,
}

/// Work done by a [`HorizonFitness`] so far (times are summed over threads).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct FitnessReport {
    /// Candidates scored.
    pub evaluated: usize,
    /// Candidates refined by LM.
    pub refined: usize,
    /// Thread time spent scoring at least-squares weights.
    pub screening: Duration,
    /// Thread time spent in LM refinement.
    pub refinement: Duration,
}

#[derive(Debug, Default)]
struct Counters {
    evaluated: AtomicUsize,
    refined: AtomicUsize,
    screening_nanos: AtomicU64,
    refinement_nanos: AtomicU64,
}

fn add_time(counter: &AtomicU64, since: Instant) {
    counter.fetch_add(since.elapsed().as_nanos() as u64, Ordering::Relaxed);
}

/// Scores MGGP candidates for output `output` by the horizon objective (eq. 4) over `runs`,
/// refining the weights of the most promising ones (see the module docs).
///
/// The engine's training columns must be [`super::Regressors::build`]`(spec, output, runs)`'s
/// columns, so that the genes' variables are this output's regressors. A candidate whose
/// prediction diverges gets the worst error.
///
/// # Examples
/// ```
/// use gp_core::{Symbol, Tree};
/// use mggp::Model;
/// use mggp::narx::{Channel, Coupling, HorizonConfig, HorizonFitness, NarxRun, NarxSpec};
/// let spec = NarxSpec::new(vec![Channel::new("u", [1])], vec![Channel::new("y", [1])],
///                          vec![], Coupling::Uncoupled).unwrap();
/// let u: Vec<f64> = (0..60).map(|k| ((k * 7) % 5) as f64 - 2.0).collect();
/// let mut y = vec![0.0; 60];
/// for k in 1..60 { y[k] = 0.8 * y[k - 1] + 0.3 * u[k - 1]; }
/// let runs = [NarxRun { name: "r".into(), inputs: vec![u], outputs: vec![y], constants: vec![] }];
/// let fitness = HorizonFitness::new(&spec, &runs, 0, HorizonConfig::default());
/// let slightly_off = Model::new(vec![Tree::leaf(Symbol::Var(0)), Tree::leaf(Symbol::Var(1))],
///                               0.0, vec![0.3, 0.79]);
/// let (error, refined) = fitness.score(&slightly_off, 0.0);
/// assert!(error < 1e-16 && (refined.weights()[1] - 0.8).abs() < 1e-6);
/// ```
#[derive(Debug)]
pub struct HorizonFitness<'a> {
    spec: NarxSpec,
    runs: &'a [NarxRun],
    output: usize,
    partners: Vec<(usize, Model)>,
    config: HorizonConfig,
    lm: LevenbergMarquardt,
    filter: RefineFilter,
    refine_limit: usize,
    /// Bounds fixed beforehand; `None`: from `runs`.
    divergence_bounds: Option<DivergenceBounds>,
    /// Whether a refinement tunes the constants inside the genes too ([`tune_constants`]).
    tune_constants: bool,
    /// Which candidates are refined first.
    refine_order: RefineOrder,
    /// Windows per run of the per-case errors reported for ε-lexicase selection; 0: none.
    case_windows: usize,
    counters: Counters,
}

impl<'a> HorizonFitness<'a> {
    /// A horizon fitness with the pipeline's LM settings (`nlls`'s Nielsen preset) and the
    /// default filter, no partners and no limit
    /// on the refinements per generation.
    pub fn new(spec: &NarxSpec, runs: &'a [NarxRun], output: usize, config: HorizonConfig) -> Self {
        HorizonFitness {
            spec: spec.clone(),
            runs,
            output,
            partners: Vec::new(),
            config,
            lm: super::identify::horizon_solver(),
            filter: RefineFilter::default(),
            refine_limit: usize::MAX,
            divergence_bounds: None,
            tune_constants: false,
            refine_order: RefineOrder::default(),
            case_windows: 0,
            counters: Counters::default(),
        }
    }

    /// Whether a refinement also tunes the numeric constants inside the genes
    /// ([`tune_constants`]: LM over bias, weights and constants) and hands the tuned genes back
    /// to the population; off by default (bias and weights only, [`refine`]).
    pub fn with_constant_tuning(mut self, on: bool) -> Self {
        self.tune_constants = on;
        self
    }

    /// Sets the LM solver settings.
    pub fn with_solver(mut self, lm: LevenbergMarquardt) -> Self {
        self.lm = lm;
        self
    }

    /// Sets the filter rule.
    pub fn with_filter(mut self, filter: RefineFilter) -> Self {
        self.filter = filter;
        self
    }

    /// Refines at most `limit` candidates per generation (`usize::MAX`: all that pass the
    /// filter, the paper's rule; 0: none).
    pub fn with_refine_limit(mut self, limit: usize) -> Self {
        self.refine_limit = limit;
        self
    }

    /// Which candidates of a batch are refined first (see [`RefineOrder`]).
    pub fn with_refine_order(mut self, order: RefineOrder) -> Self {
        self.refine_order = order;
        self
    }

    /// Reports per-case errors with every finite evaluation
    /// ([`crate::fitness::Evaluation::cases`], for ε-lexicase selection): the error of the
    /// final weights in each of `windows` windows of time of each run
    /// ([`HorizonObjective::case_errors`]). 0 (the default): no cases.
    pub fn with_cases(mut self, windows: usize) -> Self {
        self.case_windows = windows;
        self
    }

    /// Fixed models of the other outputs, iterated jointly with every candidate (coupled
    /// identification).
    pub fn with_partners(mut self, partners: Vec<(usize, Model)>) -> Self {
        self.partners = partners;
        self
    }

    /// Judges divergence against `bounds` fixed beforehand instead of the range of its runs
    /// (see [`HorizonObjective::with_divergence_bounds`]): how the runs other than the
    /// training runs are scored on the training runs' range. Bounds that do not fit the
    /// specification make every objective fail, so every score `+∞`.
    pub fn with_divergence_bounds(mut self, bounds: DivergenceBounds) -> Self {
        self.divergence_bounds = Some(bounds);
        self
    }

    /// The work done so far.
    pub fn report(&self) -> FitnessReport {
        let c = &self.counters;
        FitnessReport {
            evaluated: c.evaluated.load(Ordering::Relaxed),
            refined: c.refined.load(Ordering::Relaxed),
            screening: Duration::from_nanos(c.screening_nanos.load(Ordering::Relaxed)),
            refinement: Duration::from_nanos(c.refinement_nanos.load(Ordering::Relaxed)),
        }
    }

    /// The objective of `model` (with the partners, if any, and the fixed divergence bounds,
    /// if set).
    ///
    /// # Errors
    /// As [`HorizonObjective::with_partners`] and
    /// [`HorizonObjective::with_divergence_bounds`].
    pub fn objective<'m>(&'m self, model: &'m Model) -> Result<HorizonObjective<'m>, NarxError> {
        let objective = self.objective_with_own_bounds(model)?;
        match &self.divergence_bounds {
            Some(b) => objective.with_divergence_bounds(b),
            None => Ok(objective),
        }
    }

    fn objective_with_own_bounds<'m>(
        &'m self,
        model: &'m Model,
    ) -> Result<HorizonObjective<'m>, NarxError> {
        if self.partners.is_empty() {
            HorizonObjective::new(&self.spec, self.runs, self.output, model, &self.config)
        } else {
            let partners: Vec<(usize, &Model)> =
                self.partners.iter().map(|(o, m)| (*o, m)).collect();
            HorizonObjective::with_partners(
                &self.spec,
                self.runs,
                (self.output, model),
                &partners,
                &self.config,
            )
        }
    }

    /// The horizon MSE at the model's own weights; `+∞` when it diverges or no objective can
    /// be built.
    pub fn screen(&self, model: &Model) -> f64 {
        let t0 = Instant::now();
        let cost = self
            .objective(model)
            .map_or(f64::INFINITY, |o| o.cost(&model.parameters()));
        add_time(&self.counters.screening_nanos, t0);
        cost
    }

    /// [`HorizonFitness::screen`] and, with cases on, the per-case errors of the same
    /// prediction pass (empty when cases are off or the model diverges).
    fn screen_with_cases(&self, model: &Model) -> (f64, Vec<f64>) {
        if self.case_windows == 0 {
            return (self.screen(model), Vec::new());
        }
        let t0 = Instant::now();
        let out = self
            .objective(model)
            .map_or((f64::INFINITY, Vec::new()), |o| {
                o.cost_and_cases(&model.parameters(), self.case_windows)
            });
        add_time(&self.counters.screening_nanos, t0);
        match out {
            (c, cases) if c.is_finite() => (c, cases),
            (c, _) => (c, Vec::new()),
        }
    }

    /// `ev` with its per-case errors, when cases are on and its error is finite.
    fn with_case_errors(&self, mut ev: Evaluation, genes: &[Tree]) -> Evaluation {
        if self.case_windows > 0 && ev.error.is_finite() {
            let genes = ev.genes.clone().unwrap_or_else(|| genes.to_vec());
            let m = Model::new(genes, ev.bias, ev.weights.clone());
            let t0 = Instant::now();
            ev.cases = self
                .objective(&m)
                .map(|o| o.case_errors(&m.parameters(), self.case_windows))
                .unwrap_or_default();
            add_time(&self.counters.screening_nanos, t0);
        }
        ev
    }

    /// LM refinement from the model's weights: `(error, refined model)`, `None` when no
    /// objective can be built or the solver rejects it.
    fn refine(&self, model: &Model) -> Option<(f64, Model)> {
        let t0 = Instant::now();
        self.counters.refined.fetch_add(1, Ordering::Relaxed);
        let out = if self.tune_constants && model.inner_constants().iter().len() > 0 {
            tune_constants(self, model, &self.lm)
                .ok()
                .map(|(m, r)| (r.final_cost, m))
        } else {
            self.objective(model)
                .ok()
                .and_then(|o| refine(model, &o, &self.lm).ok())
                .map(|(m, r)| (r.final_cost, m))
        };
        add_time(&self.counters.refinement_nanos, t0);
        out
    }

    /// Scores (and, when it passes the filter, refines) one model: `(error, model)`; the
    /// error is `+∞` when the model's prediction diverges or the objective cannot be built.
    pub fn score(&self, model: &Model, one_step_nmse: f64) -> (f64, Model) {
        if self.filter.passes(one_step_nmse)
            && self.refine_limit > 0
            && let Some(r) = self.refine(model)
        {
            return r;
        }
        (self.screen(model), model.clone())
    }
}

/// The candidate's one-step MSE over `target_variance`, the variance of its target.
fn one_step_nmse(c: &Candidate<'_>, target_variance: f64) -> f64 {
    if target_variance > 0.0 {
        c.fit.mse / target_variance
    } else {
        f64::INFINITY
    }
}

fn model_of(c: &Candidate<'_>) -> Model {
    Model::new(c.genes.to_vec(), c.fit.bias, c.fit.weights.clone())
}

/// The evaluation of `m`, a refinement of candidate genes `genes`: `m`'s genes go back to
/// the population when the refinement changed them (tuned constants).
fn evaluation(error: f64, m: &Model, genes: &[Tree]) -> Evaluation {
    let changed =
        m.genes().len() != genes.len() || m.genes().iter().zip(genes).any(|(a, b)| !a.same_as(b));
    Evaluation {
        genes: changed.then(|| m.genes().to_vec()),
        ..Evaluation::new(error, m.bias(), m.weights().to_vec())
    }
}

impl Fitness for HorizonFitness<'_> {
    fn evaluate(&self, c: &Candidate<'_>) -> Evaluation {
        self.counters.evaluated.fetch_add(1, Ordering::Relaxed);
        let (error, m) = self.score(
            &model_of(c),
            one_step_nmse(c, variance(c.target.iter().copied())),
        );
        self.with_case_errors(evaluation(error, &m, c.genes), c.genes)
    }

    fn evaluate_batch(&self, candidates: &[Candidate<'_>]) -> Vec<Evaluation> {
        self.counters
            .evaluated
            .fetch_add(candidates.len(), Ordering::Relaxed);
        let models: Vec<Model> = candidates.iter().map(model_of).collect();
        let (screened, mut cases): (Vec<f64>, Vec<Vec<f64>>) =
            models.par_iter().map(|m| self.screen_with_cases(m)).unzip();
        // The engine gives every candidate the same target: its variance is computed once.
        let shared = candidates
            .first()
            .map(|c| (c.target, variance(c.target.iter().copied())));
        let target_variance = |c: &Candidate<'_>| match shared {
            Some((t, v)) if std::ptr::eq(t, c.target) => v,
            _ => variance(c.target.iter().copied()),
        };
        let mut order: Vec<usize> = (0..candidates.len())
            .filter(|&i| {
                let c = &candidates[i];
                screened[i].is_finite() && self.filter.passes(one_step_nmse(c, target_variance(c)))
            })
            .collect();
        order.sort_by(|&a, &b| screened[a].total_cmp(&screened[b]).then(a.cmp(&b)));
        if self.refine_order == RefineOrder::OneStep {
            // Stable order: ties in one-step MSE keep the screened order.
            order.sort_by(|&a, &b| candidates[a].fit.mse.total_cmp(&candidates[b].fit.mse));
        }
        order.truncate(self.refine_limit);
        // A refined candidate gets the cases of its new weights.
        let refined: Vec<Option<Evaluation>> = order
            .par_iter()
            .map(|&i| {
                let genes = candidates[i].genes;
                self.refine(&models[i])
                    .map(|(e, m)| self.with_case_errors(evaluation(e, &m, genes), genes))
            })
            .collect();
        let mut out: Vec<Evaluation> = models
            .iter()
            .zip(&screened)
            .zip(candidates)
            .zip(cases.iter_mut())
            .map(|(((m, &e), c), cases)| Evaluation {
                cases: std::mem::take(cases),
                ..evaluation(e, m, c.genes)
            })
            .collect();
        for (&i, r) in order.iter().zip(refined) {
            // A failed refinement keeps the least-squares evaluation.
            if let Some(ev) = r {
                out[i] = ev;
            }
        }
        out
    }
}
