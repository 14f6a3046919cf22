//! The horizon objective (eq. 4 of the paper) as a nonlinear least-squares problem, its exact
//! Jacobian by forward sensitivities, and Levenberg–Marquardt refinement of a model's weights.
//!
//! **Eq. 4.** For starts `s` (every start with `max_lag ≤ s ≤ n − P` of every training run,
//! or a deterministic subsample, see [`StartSelection`]) and horizons `h = 1..P`, let
//! `e(s, h) = ŷ(s + h − 1 | s) − y(s + h − 1)` be the error of the `h`-step iterated
//! prediction started at `s`. Then
//!
//! `J = Σ_s Σ_h e(s, h)² / (N_s · P)`,
//!
//! `N_s` the number of starts (the paper's `N − P − max(n_a, n_b)` for one run). It is
//! nonlinear in the parameters `θ = [bias, w₁, …, w_n]` because predictions are fed back.
//!
//! **Residual scaling.** The residual vector holds every start × horizon error scaled by
//! `sqrt(2 / (N_s · P))`, so the least-squares cost `½ Σ r²` *equals* `J`. For several models
//! iterated jointly (coupled outputs) the parameters are concatenated model after model, the
//! residuals of output `j` carry an extra factor `sqrt(w_j)` and the cost is `Σ_j w_j J_j`;
//! by default `w_j = 1 / var(y_j)` over the training runs (so position and angle errors weigh
//! alike), configurable with [`HorizonConfig::output_weights`].
//!
//! **Run weights** (beyond the paper, [`HorizonConfig::run_weights`]): the errors of run `r`
//! may carry a weight `ρ_r`, giving the weighted mean
//! `J = Σ_r ρ_r Σ_{s ∈ r} Σ_h e(s, h)² / (P · Σ_r ρ_r N_r)` (`N_r` the starts of run `r`);
//! equal weights give eq. 4 exactly. Eq. 4 pools every start, so the runs with the largest
//! errors dominate it; weights that equalise the runs (e.g. the inverse of each run's error
//! under a reference model) make a relative improvement count the same in every run, as
//! per-run metrics such as Theil's coefficient averaged over runs do.
//!
//! **Fixed partners** ([`HorizonObjective::with_partners`]): coupled identification one
//! output at a time iterates the free model jointly with *fixed* partner models. Parameters
//! and Jacobian columns are the free model's only and the residuals are the free output's
//! only, scaled as for a single model (cost = `J` of the free output), but the recursion, and
//! with it the sensitivities, runs through the partners: a partner that reads the free
//! model's predictions has `∂ŷ_partner/∂θ_free ≠ 0`, which feeds back into the free output.
//!
//! **Exact Jacobian.** With `ŷ_m(t) = θ₀ + Σ_i θ_i G_i(φ(t))` the chain rule through the
//! recursion gives, for any parameter `θ`,
//!
//! `∂ŷ_m(t)/∂θ = ∂_direct + Σ_i θ_i Σ_f ∂G_i/∂φ_f · ∂ŷ_{c(f)}(t − d_f)/∂θ`,
//!
//! where `∂_direct` is 1 for `m`'s bias, `G_i(φ(t))` for `m`'s weight `θ_i` and 0 otherwise,
//! and `f` runs over the fed-back regressors `φ_f = ŷ_{c(f)}(t − d_f)` (an output lag that
//! reaches back before the start is measured data and contributes nothing).
//!
//! *How it is computed.* Per step and model, the coefficients `c_f = Σ_i θ_i ∂G_i/∂φ_f` of
//! every fed-back regressor come from one reverse (adjoint) sweep per gene
//! ([`gp_core::eval::Evaluator::eval_add_gradient`], seeded with `θ_i` and adding into
//! `c_f`), so their cost does not grow with the number of fed-back lags; genes that read no
//! prediction at this step get a plain evaluation. The sensitivities are then one fused
//! pass per parameter over the segment, `np · n_f` multiply-adds per start and step, written
//! *scaled* straight into the Jacobian's columns (a diverged row is zeroed there): no
//! sensitivity buffer, no copy, no allocation per segment (each rayon worker reuses its
//! buffers). Every row is computed by the same element-wise operations whatever the
//! segmentation or thread count, so the Jacobian is bitwise reproducible.
//! [`JacobianMode::FiniteDifference`] leaves the Jacobian to `nlls` (the paper's choice).

use nlls::{LeastSquaresProblem, LevenbergMarquardt, RowBlockProblem};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::data::{NarxRun, validate_runs};
use super::error::NarxError;
use super::metrics::variance;
use super::predict::{
    ConstantSites, DEFAULT_BLOCK_LEN, DEFAULT_DIVERGENCE_FACTOR, DivergenceBounds, Recursion,
    Segment, SensOut, StartSelection, Starts, Workspace, split_by_segments,
};
use super::spec::NarxSpec;
use crate::model::Model;

/// How [`HorizonObjective`] provides its Jacobian to `nlls`.
///
/// Written `"exact"` / `"finite_difference"` (the capitalised names are read too).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JacobianMode {
    /// Exact forward sensitivities through the recursion (see the module docs); the default,
    /// being several times faster than finite differences (see `crates/mggp/docs/narx.md`).
    #[default]
    #[serde(alias = "Exact")]
    Exact,
    /// Finite differences computed by the solver (the paper's method).
    #[serde(alias = "FiniteDifference")]
    FiniteDifference,
}

/// Settings of the horizon objective.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HorizonConfig {
    /// The prediction horizon `P` (the paper: 20).
    pub horizon: usize,
    /// Which starts enter the objective.
    pub starts: StartSelection,
    /// Starts evaluated together (speed only; results do not depend on it).
    pub block_len: usize,
    /// Divergence bound, in data ranges (see [`DEFAULT_DIVERGENCE_FACTOR`](super::DEFAULT_DIVERGENCE_FACTOR)).
    pub divergence_factor: f64,
    /// Exact or finite-difference Jacobian.
    pub jacobian: JacobianMode,
    /// Evaluate segments on rayon (results are identical either way).
    pub parallel: bool,
    /// Weights `w_j` of the outputs' MSEs for jointly iterated models, one per model; `None`
    /// gives 1 for a single model and `1 / var(y_j)` for several.
    pub output_weights: Option<Vec<f64>>,
    /// Weights `ρ_r` of the runs' errors, one finite weight > 0 per run (see the module
    /// docs); `None` weighs every start alike (eq. 4).
    #[serde(default)]
    pub run_weights: Option<Vec<f64>>,
}

impl Default for HorizonConfig {
    fn default() -> Self {
        HorizonConfig {
            horizon: 20,
            starts: StartSelection::All,
            block_len: DEFAULT_BLOCK_LEN,
            divergence_factor: DEFAULT_DIVERGENCE_FACTOR,
            jacobian: JacobianMode::Exact,
            parallel: true,
            output_weights: None,
            run_weights: None,
        }
    }
}

/// The horizon objective of eq. 4 over a set of training runs, for fixed gene structures.
///
/// Parameters are `[bias, w₁, …, w_n]` (concatenated over models when iterated jointly; the
/// free model's only when iterated with fixed partners).
///
/// # Examples
/// ```
/// use gp_core::{Symbol, Tree};
/// use mggp::Model;
/// use mggp::narx::{Channel, Coupling, HorizonConfig, HorizonObjective, NarxRun, NarxSpec};
/// let spec = NarxSpec::new(vec![Channel::new("u", [1])], vec![Channel::new("y", [1])],
///                          vec![], Coupling::Uncoupled).unwrap();
/// let u: Vec<f64> = (0..50).map(|k| ((k * 7) % 5) as f64 - 2.0).collect();
/// let mut y = vec![0.0; 50];
/// for k in 1..50 { y[k] = 0.8 * y[k - 1] + 0.3 * u[k - 1]; }
/// let runs = [NarxRun { name: "r".into(), inputs: vec![u], outputs: vec![y], constants: vec![] }];
/// let model = Model::new(vec![Tree::leaf(Symbol::Var(0)), Tree::leaf(Symbol::Var(1))],
///                        0.0, vec![0.3, 0.8]);
/// let config = HorizonConfig { horizon: 5, ..HorizonConfig::default() };
/// let obj = HorizonObjective::new(&spec, &runs, 0, &model, &config).unwrap();
/// assert_eq!(obj.num_starts(), 50 - 1 - 5 + 1);
/// assert!(obj.cost(&model.parameters()) < 1e-25); // the exact model
/// assert!(obj.cost(&[0.0, 0.3, 0.7]) > 1e-6);
/// ```
#[derive(Clone, Debug)]
pub struct HorizonObjective<'a> {
    recursion: Recursion<'a>,
    runs: &'a [NarxRun],
    starts: Starts,
    bounds: Vec<(f64, f64)>,
    /// The slots whose errors are residuals are the first `scored` ones: every model for
    /// [`HorizonObjective::joint`], the free one only for [`HorizonObjective::with_partners`].
    scored: usize,
    /// Residual scale per scored slot: `sqrt(2 w_j / (N_eff P))`, `N_eff = Σ_r ρ_r N_r`
    /// (`N_s` without run weights).
    scales: Vec<f64>,
    /// `sqrt(ρ_r)` per run (all 1 without run weights).
    run_factors: Vec<f64>,
    /// `scales[t] · run_factors[r]`, indexed `[r][t]`: the Jacobian's scales per run.
    run_scales: Vec<Vec<f64>>,
    /// `N_eff · P`, the denominator of the (weighted) MSE.
    denominator: f64,
    config: HorizonConfig,
    initial: Vec<f64>,
}

impl<'a> HorizonObjective<'a> {
    /// The objective of one output's model.
    ///
    /// # Errors
    /// As [`HorizonObjective::joint`].
    pub fn new(
        spec: &NarxSpec,
        runs: &'a [NarxRun],
        output: usize,
        model: &'a Model,
        config: &HorizonConfig,
    ) -> Result<HorizonObjective<'a>, NarxError> {
        HorizonObjective::joint(spec, runs, &[(output, model)], config)
    }

    /// The objective of several models iterated jointly (coupled outputs).
    ///
    /// # Errors
    /// A run's validation error; [`NarxError::ModelMismatch`] as for
    /// [`super::Predictor::new`]; [`NarxError::InvalidConfig`] for a bad setting;
    /// [`NarxError::NoData`] when no run is long enough for the lags and the horizon.
    pub fn joint(
        spec: &NarxSpec,
        runs: &'a [NarxRun],
        models: &[(usize, &'a Model)],
        config: &HorizonConfig,
    ) -> Result<HorizonObjective<'a>, NarxError> {
        HorizonObjective::build(spec, runs, models, &[], config)
    }

    /// The objective of `free` iterated jointly with fixed `partners` (their parameters stay as
    /// they are): parameters and Jacobian columns are the free model's only; residuals are the
    /// free model's output only, scaled as for a single model (cost = J of the free output).
    ///
    /// This is coupled identification one output at a time: the partners read the free
    /// model's predictions and feed theirs back into it, so the sensitivities of the free
    /// parameters flow through the partners too (the exact Jacobian includes those paths).
    /// [`HorizonObjective::mse_per_output`] still reports every model, free first, then the
    /// partners in the order given. [`HorizonConfig::output_weights`], if set, must hold one
    /// weight (the free output's).
    ///
    /// # Errors
    /// As [`HorizonObjective::joint`] for the models `free` and `partners` together; also
    /// [`NarxError::InvalidConfig`] when `output_weights` does not hold exactly one weight.
    ///
    /// # Examples
    /// ```
    /// use gp_core::{Symbol, Tree};
    /// use mggp::Model;
    /// use mggp::narx::{refine, Channel, Coupling, HorizonConfig, HorizonObjective, NarxRun, NarxSpec};
    /// use nlls::{LeastSquaresProblem, LevenbergMarquardt, RowBlockProblem};
    /// let spec = NarxSpec::new(vec![Channel::new("u", [1])],
    ///                          vec![Channel::new("x", [1]), Channel::new("a", [1])],
    ///                          vec![], Coupling::Coupled).unwrap();
    /// // x(k) = 0.9 x(k−1) + 0.1 a(k−1) + 0.2 u(k−1),  a(k) = 0.5 a(k−1) − 0.3 x(k−1) + u(k−1)
    /// let n = 60;
    /// let u: Vec<f64> = (0..n).map(|k| ((k * 5) % 7) as f64 / 3.0 - 1.0).collect();
    /// let (mut x, mut a) = (vec![0.0; n], vec![0.0; n]);
    /// for k in 1..n {
    ///     x[k] = 0.9 * x[k - 1] + 0.1 * a[k - 1] + 0.2 * u[k - 1];
    ///     a[k] = 0.5 * a[k - 1] - 0.3 * x[k - 1] + u[k - 1];
    /// }
    /// let runs = [NarxRun { name: "r".into(), inputs: vec![u], outputs: vec![x, a], constants: vec![] }];
    /// // Variables: 0 = u(k-1), 1 = x(k-1), 2 = a(k-1).
    /// let leaf = |v| Tree::leaf(Symbol::Var(v));
    /// let start = Model::new(vec![leaf(1), leaf(2), leaf(0)], 0.0, vec![0.85, 0.12, 0.25]);
    /// let partner = Model::new(vec![leaf(2), leaf(1), leaf(0)], 0.0, vec![0.5, -0.3, 1.0]);
    /// let config = HorizonConfig { horizon: 10, ..HorizonConfig::default() };
    /// let obj = HorizonObjective::with_partners(&spec, &runs, (0, &start), &[(1, &partner)],
    ///                                           &config).unwrap();
    /// assert_eq!(obj.num_params(), 4); // the free model's bias and three weights
    /// let (best, report) = refine(&start, &obj, &LevenbergMarquardt::default()).unwrap();
    /// assert!(report.final_cost < 1e-18);
    /// assert!((best.weights()[0] - 0.9).abs() < 1e-7);
    /// ```
    pub fn with_partners(
        spec: &NarxSpec,
        runs: &'a [NarxRun],
        free: (usize, &'a Model),
        partners: &[(usize, &'a Model)],
        config: &HorizonConfig,
    ) -> Result<HorizonObjective<'a>, NarxError> {
        HorizonObjective::build(spec, runs, &[free], partners, config)
    }

    /// `free` models (parameters varied, residuals) followed by `fixed` ones. With no fixed
    /// model every model is a residual target ([`HorizonObjective::joint`]); with fixed
    /// partners only the (single) free one is.
    fn build(
        spec: &NarxSpec,
        runs: &'a [NarxRun],
        free: &[(usize, &'a Model)],
        fixed: &[(usize, &'a Model)],
        config: &HorizonConfig,
    ) -> Result<HorizonObjective<'a>, NarxError> {
        validate_runs(spec, runs)?;
        if !(config.divergence_factor.is_finite() && config.divergence_factor > 0.0) {
            return Err(NarxError::InvalidConfig {
                name: "divergence_factor",
                value: config.divergence_factor.to_string(),
                expected: "finite and > 0",
            });
        }
        let genes: Vec<_> = free
            .iter()
            .map(|&(o, m)| (o, m.genes(), None))
            .chain(
                fixed
                    .iter()
                    .map(|&(o, m)| (o, m.genes(), Some(m.parameters()))),
            )
            .collect();
        let recursion = Recursion::new(spec, &genes)?;
        // Partners are iterated but not scored: only the free models' errors are residuals.
        let scored = free.len();
        let starts = Starts::new(
            runs,
            recursion.max_lag,
            config.horizon,
            config.starts,
            config.block_len,
        )?;
        let weights = match &config.output_weights {
            Some(w) => {
                if w.len() != scored || w.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
                    return Err(NarxError::InvalidConfig {
                        name: "output_weights",
                        value: format!("{w:?}"),
                        expected: if fixed.is_empty() {
                            "one finite weight > 0 per model"
                        } else {
                            "one finite weight > 0 (the free model's)"
                        },
                    });
                }
                w.clone()
            }
            None if scored == 1 => vec![1.0],
            None => recursion.slots[..scored]
                .iter()
                .map(|s| {
                    let v = variance(
                        runs.iter()
                            .flat_map(|r| r.outputs[s.output].iter().copied()),
                    );
                    if v > 0.0 { 1.0 / v } else { 1.0 }
                })
                .collect(),
        };
        let rho = match &config.run_weights {
            Some(r) => {
                if r.len() != runs.len() || r.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
                    return Err(NarxError::InvalidConfig {
                        name: "run_weights",
                        value: format!("{} weights for {} runs: {r:?}", r.len(), runs.len()),
                        expected: "one finite weight > 0 per run",
                    });
                }
                r.clone()
            }
            None => vec![1.0; runs.len()],
        };
        let mut n_eff = 0.0;
        for seg in starts.segments() {
            n_eff += rho[seg.run] * seg.len as f64;
        }
        let n = n_eff * config.horizon as f64;
        let scales: Vec<f64> = weights.iter().map(|w| (2.0 * w / n).sqrt()).collect();
        let run_factors: Vec<f64> = rho.iter().map(|r| r.sqrt()).collect();
        let run_scales = run_factors
            .iter()
            .map(|f| scales.iter().map(|k| k * f).collect())
            .collect();
        let bounds = recursion.bounds(runs, config.divergence_factor);
        let initial = free.iter().flat_map(|(_, m)| m.parameters()).collect();
        Ok(HorizonObjective {
            recursion,
            runs,
            starts,
            bounds,
            scored,
            scales,
            run_factors,
            run_scales,
            denominator: n,
            config: config.clone(),
            initial,
        })
    }

    /// Judges divergence against `bounds` fixed beforehand (usually
    /// [`DivergenceBounds::from_runs`] over the training runs) instead of the range of this
    /// objective's runs; the configured divergence factor still applies. For scoring runs
    /// other than the training runs (validation, test) on the training runs' range.
    ///
    /// # Errors
    /// [`NarxError::ModelMismatch`] when `bounds` has not one entry per output of the
    /// specification.
    pub fn with_divergence_bounds(
        mut self,
        bounds: &DivergenceBounds,
    ) -> Result<HorizonObjective<'a>, NarxError> {
        bounds.check_outputs(&self.recursion.spec)?;
        self.bounds = self
            .recursion
            .fixed_bounds(bounds, self.config.divergence_factor);
        Ok(self)
    }

    /// Runs `work` on every start segment with its piece of `items` (on rayon when
    /// configured, one [`Worker`] per rayon job), gathered in segment order so results never
    /// depend on the thread count.
    fn map_segments<I, T, F>(&self, items: Vec<I>, work: F) -> Vec<T>
    where
        I: Send,
        T: Send,
        F: Fn(&mut Worker, &Segment, I) -> T + Sync + Send,
    {
        let segments = self.starts.segments();
        debug_assert_eq!(items.len(), segments.len());
        if self.config.parallel {
            segments
                .par_iter()
                .zip(items)
                .map_init(Worker::default, |w, (s, i)| work(w, s, i))
                .collect()
        } else {
            let mut w = Worker::default();
            segments
                .iter()
                .zip(items)
                .map(|(s, i)| work(&mut w, s, i))
                .collect()
        }
    }

    /// Number of parameters (the free models' biases and weights): what both solver traits
    /// the objective implements call `num_params`, without the need to name one.
    pub fn num_params(&self) -> usize {
        self.recursion.num_params
    }

    /// Number of starts `N_s`.
    pub fn num_starts(&self) -> usize {
        self.starts.len()
    }

    /// The starts used.
    pub fn starts(&self) -> &Starts {
        &self.starts
    }

    /// The settings.
    pub fn config(&self) -> &HorizonConfig {
        &self.config
    }

    /// The parameters of the free models the objective was built from, concatenated.
    pub fn initial_parameters(&self) -> &[f64] {
        &self.initial
    }

    /// Node evaluations of one objective evaluation (starts × horizon × total gene nodes), a
    /// throughput measure.
    pub fn node_evaluations(&self) -> usize {
        let nodes: usize = self
            .recursion
            .slots
            .iter()
            .map(|s| s.genes.iter().map(gp_core::Tree::len).sum::<usize>())
            .sum();
        self.starts.len() * self.config.horizon * nodes
    }

    /// The cost `½ Σ r² = J` (eq. 4; `Σ_j w_j J_j` for joint models) at `params`; `+∞` when
    /// any prediction diverges (the worst objective).
    ///
    /// # Panics
    /// If `params.len() != num_params()`.
    #[track_caller]
    pub fn cost(&self, params: &[f64]) -> f64 {
        self.cost_of(&self.sum_squares(params, 0).0)
    }

    /// [`HorizonObjective::cost`] and [`HorizonObjective::case_errors`] from one prediction
    /// pass: the same cost to the bit, the same cases.
    ///
    /// # Panics
    /// If `params.len() != num_params()`.
    #[track_caller]
    pub fn cost_and_cases(&self, params: &[f64], windows: usize) -> (f64, Vec<f64>) {
        let (per, cells) = self.sum_squares(params, windows.max(1));
        (self.cost_of(&per), window_means(cells))
    }

    fn cost_of(&self, per: &[f64]) -> f64 {
        let c: f64 = per
            .iter()
            .zip(&self.scales)
            .map(|(s, k)| 0.5 * k * k * s)
            .sum();
        if c.is_finite() { c } else { f64::INFINITY }
    }

    /// The MSE of eq. 4 of each model's output at `params` (without output weights; the
    /// run-weighted mean with [`HorizonConfig::run_weights`]), for every model iterated (with
    /// partners: the free model first, then the partners); `+∞` where a prediction diverges.
    ///
    /// # Panics
    /// If `params.len() != num_params()`.
    #[track_caller]
    pub fn mse_per_output(&self, params: &[f64]) -> Vec<f64> {
        let n = self.denominator;
        self.sum_squares(params, 0)
            .0
            .into_iter()
            .map(|s| {
                let v = s / n;
                if v.is_finite() { v } else { f64::INFINITY }
            })
            .collect()
    }

    /// The MSE of the free model's predictions (the first model's) that land in each of
    /// `windows` equal windows of time of each run, over every start and horizon of the
    /// objective, indexed `run · windows + window`, without run weights: the cases of
    /// ε-lexicase selection ([`crate::MggpConfig::lexicase`]). `+∞` for a window with a
    /// diverged prediction; 0 for a window no prediction lands in (the same for every
    /// model, so it separates none). `windows = 0` counts as 1.
    ///
    /// # Panics
    /// If `params.len() != num_params()`.
    #[track_caller]
    pub fn case_errors(&self, params: &[f64], windows: usize) -> Vec<f64> {
        window_means(self.sum_squares(params, windows.max(1)).1)
    }

    #[track_caller]
    fn check_params(&self, params: &[f64]) {
        assert_eq!(
            params.len(),
            self.recursion.num_params,
            "{} parameters given, the objective has {}",
            params.len(),
            self.recursion.num_params
        );
    }

    /// Per model: Σ ρ_r e² over every start and horizon (NaN when diverged); and, for
    /// `windows > 0`, the first model's unweighted `(Σ e², count)` in each of `windows`
    /// windows of time of each run, indexed `run · windows + window` (empty for 0).
    fn sum_squares(&self, params: &[f64], windows: usize) -> (Vec<f64>, Vec<(f64, usize)>) {
        self.check_params(params);
        let m = self.recursion.slots.len();
        let p = self.config.horizon;
        let work = |w: &mut Worker, seg: &Segment, (): ()| {
            let run = &self.runs[seg.run];
            let pred = self.predict_segment(w, seg, params, None, None);
            let mut sums = vec![0.0; m];
            let rho = self.run_factors[seg.run] * self.run_factors[seg.run];
            for h in 0..p {
                for (slot, sum) in sums.iter_mut().enumerate() {
                    let y = &run.outputs[self.recursion.slots[slot].output][seg.first + h..];
                    let at = (h * m + slot) * seg.len;
                    *sum += rho
                        * pred[at..at + seg.len]
                            .iter()
                            .zip(y)
                            .map(|(a, b)| (a - b) * (a - b))
                            .sum::<f64>();
                }
            }
            let mut cells = vec![(0.0, 0usize); windows];
            if windows > 0 {
                let n = run.len();
                let y = &run.outputs[self.recursion.slots[0].output];
                for h in 0..p {
                    let at = h * m * seg.len;
                    for (i, &v) in pred[at..at + seg.len].iter().enumerate() {
                        let t = seg.first + h + i;
                        let e = v - y[t];
                        let cell = &mut cells[t * windows / n];
                        cell.0 += e * e;
                        cell.1 += 1;
                    }
                }
            }
            (sums, seg.run, cells)
        };
        let parts = self.map_segments(vec![(); self.starts.segments().len()], work);
        // Summed in segment order: identical at any thread count.
        let mut total = vec![0.0; m];
        let mut cells = vec![(0.0, 0usize); self.runs.len() * windows];
        for (part, run, part_cells) in parts {
            for (t, v) in total.iter_mut().zip(part) {
                *t += v;
            }
            for (cell, (s, c)) in cells[run * windows..].iter_mut().zip(part_cells) {
                cell.0 += s;
                cell.1 += c;
            }
        }
        (total, cells)
    }

    /// The exact Jacobian (column-major, `num_residuals × num_params`), whatever
    /// [`HorizonConfig::jacobian`] says. Rows of diverged predictions are zero.
    ///
    /// Each segment's sensitivities are written straight into its rows of every column, so
    /// nothing is copied and nothing is allocated per segment beyond the workers' buffers.
    ///
    /// # Panics
    /// If `params.len() != num_params()` or `jac.len()` is not `num_residuals · num_params`.
    #[track_caller]
    pub fn exact_jacobian(&self, params: &[f64], jac: &mut [f64]) {
        self.jacobian_columns(params, None, jac);
    }

    /// As [`HorizonObjective::exact_jacobian`], followed by one column per constant of
    /// `sites` (`(gene, node)` of a [`gp_core::Symbol::Const`] of the first scored model's
    /// genes): `∂r/∂c`, exact, from gp-core's forward mode through the recursion
    /// ([`crate::narx::tune_constants`] solves with it).
    ///
    /// # Panics
    /// As [`HorizonObjective::exact_jacobian`], with `jac` of `num_residuals · (num_params +
    /// sites.len())` entries; or if the first model's parameters are not free, or a site is
    /// not a constant node of its gene.
    #[track_caller]
    pub fn exact_jacobian_with_constants(
        &self,
        params: &[f64],
        sites: &[(usize, usize)],
        jac: &mut [f64],
    ) {
        let slot = &self.recursion.slots[0];
        assert!(
            slot.free_offset().is_some(),
            "the first model's parameters are fixed"
        );
        for &(g, node) in sites {
            assert!(
                matches!(
                    slot.genes[g].nodes()[node].symbol(),
                    gp_core::Symbol::Const(_)
                ),
                "node {node} of gene {g} is not a constant"
            );
        }
        let sites = ConstantSites { slot: 0, sites };
        self.jacobian_columns(params, Some(sites), jac);
    }

    /// The exact Jacobian's columns: the free parameters', then one per constant site.
    #[track_caller]
    fn jacobian_columns(
        &self,
        params: &[f64],
        constants: Option<ConstantSites<'_>>,
        jac: &mut [f64],
    ) {
        self.check_params(params);
        let p = self.config.horizon;
        let rows = self.num_residuals();
        let columns = self.recursion.num_params + constants.map_or(0, |c| c.sites.len());
        assert_eq!(
            jac.len(),
            rows * columns,
            "Jacobian buffer has the wrong length"
        );
        let segments = self.starts.segments();
        // Per segment, its rows of every column.
        let mut pieces: Vec<Vec<&mut [f64]>> = (0..segments.len())
            .map(|_| Vec::with_capacity(columns))
            .collect();
        for column in jac.chunks_mut(rows) {
            for (piece, chunk) in
                pieces
                    .iter_mut()
                    .zip(split_by_segments(column, segments, p * self.scored))
            {
                piece.push(chunk);
            }
        }
        let work = |w: &mut Worker, seg: &Segment, mut cols: Vec<&mut [f64]>| {
            self.predict_segment(w, seg, params, Some(&mut cols), constants);
        };
        self.map_segments(pieces, work);
    }
}

/// Per-worker state of the objective: the recursion's buffers and a prediction buffer.
#[derive(Default)]
struct Worker {
    ws: Workspace,
    pred: Vec<f64>,
}

impl Worker {
    /// The recursion's buffers and a prediction buffer of `len` entries.
    fn split(&mut self, len: usize) -> (&mut Workspace, &mut [f64]) {
        if self.pred.len() < len {
            self.pred.resize(len, 0.0);
        }
        (&mut self.ws, &mut self.pred[..len])
    }
}

impl LeastSquaresProblem for HorizonObjective<'_> {
    fn num_params(&self) -> usize {
        self.recursion.num_params
    }

    fn num_residuals(&self) -> usize {
        self.starts.len() * self.config.horizon * self.scored
    }

    /// Residual layout: segment after segment; within a segment of `n` starts, index
    /// `(h·T + j)·n + i` for horizon `h + 1`, scored model `j` of `T` (every model for
    /// [`HorizonObjective::joint`], the free one for [`HorizonObjective::with_partners`]),
    /// start `i`. NaN for a diverged prediction.
    fn residuals(&self, params: &[f64], out: &mut [f64]) {
        self.check_params(params);
        let p = self.config.horizon;
        let chunks = split_by_segments(out, self.starts.segments(), p * self.scored);
        let work = |w: &mut Worker, seg: &Segment, chunk: &mut [f64]| {
            let pred = self.predict_segment(w, seg, params, None, None);
            self.segment_residuals(seg, pred, chunk);
        };
        self.map_segments(chunks, work);
    }

    fn jacobian(&self, params: &[f64], jac: &mut [f64]) -> bool {
        match self.config.jacobian {
            JacobianMode::Exact => {
                self.exact_jacobian(params, jac);
                true
            }
            JacobianMode::FiniteDifference => false,
        }
    }
}

impl HorizonObjective<'_> {
    /// Runs the recursion over segment `seg` in `w`'s buffers and returns every slot's
    /// predictions; with `sens`, the scaled sensitivities go into its columns (one per free
    /// parameter, the segment's rows).
    fn predict_segment<'w>(
        &self,
        w: &'w mut Worker,
        seg: &Segment,
        params: &[f64],
        sens: Option<&mut Vec<&mut [f64]>>,
        constants: Option<ConstantSites<'_>>,
    ) -> &'w [f64] {
        let len = seg.len * self.config.horizon * self.recursion.slots.len();
        let (ws, pred) = w.split(len);
        self.recursion.run_segment(
            ws,
            &self.runs[seg.run],
            *seg,
            self.config.horizon,
            params,
            &self.bounds,
            pred,
            sens.map(|cols| SensOut {
                cols,
                scales: &self.run_scales[seg.run],
                constants,
            }),
        );
        &w.pred[..len]
    }

    /// The scored models' residuals of segment `seg` from its predictions `pred` (every
    /// slot's, as the recursion writes them), in the layout of
    /// [`LeastSquaresProblem::residuals`].
    fn segment_residuals(&self, seg: &Segment, pred: &[f64], chunk: &mut [f64]) {
        let m = self.recursion.slots.len();
        let nt = self.scored;
        let run = &self.runs[seg.run];
        let scales = &self.run_scales[seg.run];
        for h in 0..self.config.horizon {
            for (t, (slot, &k)) in self.recursion.slots.iter().zip(scales).enumerate() {
                let y = &run.outputs[slot.output][seg.first + h..];
                let from = (h * m + t) * seg.len;
                let at = (h * nt + t) * seg.len;
                for ((r, yv), pv) in chunk[at..at + seg.len]
                    .iter_mut()
                    .zip(y)
                    .zip(&pred[from..from + seg.len])
                {
                    *r = k * (pv - yv);
                }
            }
        }
    }
}

/// The objective by row blocks, one start segment per block: what
/// [`LevenbergMarquardt::minimize_blocks`] solves without holding the Jacobian
/// ([`refine_joint`] uses it above [`STREAMED_RESIDUALS`]). The blocks in order are the
/// residuals of [`LeastSquaresProblem::residuals`], bit for bit, and their Jacobian rows
/// those of [`HorizonObjective::exact_jacobian`].
impl RowBlockProblem for HorizonObjective<'_> {
    fn num_params(&self) -> usize {
        self.recursion.num_params
    }

    fn num_blocks(&self) -> usize {
        self.starts.segments().len()
    }

    fn block_rows(&self, block: usize) -> usize {
        self.starts.segments()[block].len * self.config.horizon * self.scored
    }

    fn block(
        &self,
        params: &[f64],
        block: usize,
        residuals: &mut [f64],
        jac: Option<&mut [f64]>,
    ) -> bool {
        self.check_params(params);
        let seg = &self.starts.segments()[block];
        let rows = self.block_rows(block);
        let exact = self.config.jacobian == JacobianMode::Exact;
        WORKER.with_borrow_mut(|w| {
            let mut cols = match jac {
                Some(jac) if exact => Some(jac.chunks_mut(rows).collect::<Vec<_>>()),
                _ => None,
            };
            let written = cols.is_some();
            let pred = self.predict_segment(w, seg, params, cols.as_mut(), None);
            self.segment_residuals(seg, pred, residuals);
            written
        })
    }
}

thread_local! {
    /// Each thread's buffers for [`RowBlockProblem::block`], which the solver calls one
    /// block at a time.
    static WORKER: std::cell::RefCell<Worker> = std::cell::RefCell::default();
}

/// Objectives with more residuals than this never store their Jacobian: [`refine_joint`]
/// solves them by row blocks ([`LevenbergMarquardt::minimize_blocks`], with the Nielsen
/// iteration, the pipeline's; Moré's trust region keeps the whole one), in the memory of a
/// few start segments (a record of 10⁵ samples at `P = 20` has 2·10⁶ residuals, whose
/// Jacobian of 7 parameters would take 112 MB per solve in flight). Up to it — every crane
/// data set of the paper's size, up to a coupled pair's joint polish of 960,000 residuals —
/// the whole Jacobian keeps the solve of [`LevenbergMarquardt::minimize`], bit for bit as
/// before.
pub const STREAMED_RESIDUALS: usize = 1 << 20;

/// What [`refine`] did.
#[derive(Clone, Debug)]
pub struct RefineReport {
    /// The objective's cost (eq. 4) at the starting parameters (`+∞` if they diverge).
    pub initial_cost: f64,
    /// The cost at the returned parameters, never above `initial_cost`.
    pub final_cost: f64,
    /// The solver's report; `None` when the start diverged and LM was not run.
    pub lm: Option<nlls::Report>,
}

/// Refines the bias and weights of `model` by Levenberg–Marquardt on `objective`, starting
/// from the model's parameters (usually the one-step least-squares weights). The result is
/// never worse than the start: a start whose iterated prediction diverges is returned
/// unchanged.
///
/// # Errors
/// [`NarxError::ModelMismatch`] when the objective was built for other genes;
/// [`NarxError::Solver`] when `nlls` rejects the problem or settings.
///
/// # Examples
/// ```
/// use gp_core::{Symbol, Tree};
/// use mggp::Model;
/// use mggp::narx::{refine, Channel, Coupling, HorizonConfig, HorizonObjective, NarxRun, NarxSpec};
/// use nlls::LevenbergMarquardt;
/// let spec = NarxSpec::new(vec![Channel::new("u", [1])], vec![Channel::new("y", [1])],
///                          vec![], Coupling::Uncoupled).unwrap();
/// let u: Vec<f64> = (0..80).map(|k| ((k * 7) % 5) as f64 - 2.0).collect();
/// let mut y = vec![0.0; 80];
/// for k in 1..80 { y[k] = 0.8 * y[k - 1] + 0.3 * u[k - 1]; }
/// let runs = [NarxRun { name: "r".into(), inputs: vec![u], outputs: vec![y], constants: vec![] }];
/// let start = Model::new(vec![Tree::leaf(Symbol::Var(0)), Tree::leaf(Symbol::Var(1))],
///                        0.05, vec![0.25, 0.7]);
/// let config = HorizonConfig { horizon: 10, ..HorizonConfig::default() };
/// let obj = HorizonObjective::new(&spec, &runs, 0, &start, &config).unwrap();
/// let (best, report) = refine(&start, &obj, &LevenbergMarquardt::default()).unwrap();
/// assert!(report.final_cost < 1e-16 && report.final_cost <= report.initial_cost);
/// assert!((best.weights()[1] - 0.8).abs() < 1e-6);
/// ```
pub fn refine(
    model: &Model,
    objective: &HorizonObjective<'_>,
    lm: &LevenbergMarquardt,
) -> Result<(Model, RefineReport), NarxError> {
    let (mut models, report) = refine_joint(std::slice::from_ref(model), objective, lm)?;
    Ok((models.remove(0), report))
}

/// As [`refine`] for models iterated jointly ([`HorizonObjective::joint`]), in the objective's
/// order. For [`HorizonObjective::with_partners`] `models` is the free model alone (the
/// partners stay fixed and are not returned).
///
/// # Errors
/// As [`refine`].
pub fn refine_joint(
    models: &[Model],
    objective: &HorizonObjective<'_>,
    lm: &LevenbergMarquardt,
) -> Result<(Vec<Model>, RefineReport), NarxError> {
    let slots: Vec<_> = objective
        .recursion
        .slots
        .iter()
        .filter(|s| s.free_offset().is_some())
        .collect();
    let same = models.len() == slots.len()
        && models.iter().zip(&slots).all(|(m, s)| {
            m.genes().len() == s.genes.len()
                && m.genes().iter().zip(s.genes).all(|(a, b)| a.same_as(b))
        });
    if !same {
        return Err(NarxError::ModelMismatch {
            reason: "the objective was built for other genes than the models to refine".into(),
        });
    }
    let start: Vec<f64> = models.iter().flat_map(Model::parameters).collect();
    let initial_cost = objective.cost(&start);
    if !initial_cost.is_finite() {
        return Ok((
            models.to_vec(),
            RefineReport {
                initial_cost,
                final_cost: initial_cost,
                lm: None,
            },
        ));
    }
    let mut params = start.clone();
    // Moré's trust region needs the Jacobian's columns: it always gets the whole one.
    let report =
        if objective.num_residuals() > STREAMED_RESIDUALS && lm.method() == nlls::Method::Nielsen {
            lm.minimize_blocks(objective, &mut params)
        } else {
            lm.minimize(objective, &mut params)
        }
        .map_err(|e| NarxError::Solver(e.to_string()))?;
    let mut final_cost = objective.cost(&params);
    if final_cost.is_nan() || final_cost > initial_cost {
        params = start;
        final_cost = initial_cost;
    }
    let mut out = models.to_vec();
    for (m, s) in out.iter_mut().zip(slots) {
        let p = s.parameters(&params);
        m.set_parameters(p[0], &p[1..]);
    }
    Ok((
        out,
        RefineReport {
            initial_cost,
            final_cost,
            lm: Some(report),
        },
    ))
}

/// The mean of each window's `(Σ e², count)`: `+∞` where it is not finite, 0 where no
/// prediction landed.
fn window_means(cells: Vec<(f64, usize)>) -> Vec<f64> {
    cells
        .into_iter()
        .map(|(s, c)| match c {
            0 => 0.0,
            _ if (s / c as f64).is_finite() => s / c as f64,
            _ => f64::INFINITY,
        })
        .collect()
}
