//! The solver's settings and results: damping strategy, method, tolerances, termination and
//! the report of a run.

use crate::stats::Statistics;
#[cfg(doc)]
use crate::{LeastSquaresProblem, LevenbergMarquardt};

/// The damping matrix `D` of the step equation `(JᵀJ + λD)·h = −Jᵀr`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Damping {
    /// Marquardt's scaling `D = diag(JᵀJ)` (the default), which makes the iterates invariant
    /// to a rescaling of the parameters. The diagonal is the running maximum of the squared
    /// column norms over the iterations (Moré 1978), so a column that shrinks does not make
    /// its parameter jump; a column that has been zero throughout gets `D = 1` (its step is
    /// zero anyway).
    #[default]
    Marquardt,
    /// `D = I`, as in eq. 5 of the crane paper: with [`Method::Nielsen`] the initial λ is
    /// `τ·max diag(JᵀJ)` (Madsen, Nielsen & Tingleff 2004, eq. 3.14); with
    /// [`Method::TrustRegion`] the trust region is a ball in the raw parameters (MINPACK's
    /// `mode = 2` with `diag = 1`).
    Identity,
}

/// How the damping λ of the step equation `(JᵀJ + λDᵀD)·h = −Jᵀr` is chosen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Method {
    /// Moré's (1978) trust region, as in MINPACK's `lmder` (the default): each step has
    /// `‖D·h‖ ≤ Δ`, λ is found by a safeguarded Newton iteration on `‖D·h(λ)‖ = Δ`
    /// (λ = 0 when the Gauss–Newton step fits), and the radius Δ follows the ratio of
    /// actual to predicted reduction. The Jacobian is factored once per point with column
    /// pivoting, each trial λ costs `O(n²)` (Givens rotations), not a new factorisation.
    /// On the Moré–Garbow–Hillstrom set it needs the evaluations MINPACK needs; in curved
    /// valleys (Meyer's MGH10) it is orders of magnitude faster than [`Method::Nielsen`]
    /// (measurements in `docs/bench-records/2026-12-17-nlls.md`).
    #[default]
    TrustRegion,
    /// Nielsen's (1999) gain-ratio update of λ with no trust region:
    /// `λ ← λ·max(1/3, 1 − (2ρ − 1)³)` on success, `λ ← λ·ν, ν ← 2ν` on failure, each trial
    /// solved by a QR of `[R; √(λD)]`.
    Nielsen,
}

/// The stopping tolerances. All are relative except [`Tolerances::absolute_cost`].
///
/// Their meaning depends a little on the [`Method`]: with [`Method::TrustRegion`] they are
/// MINPACK's `gtol`, `xtol` (on the trust radius: stop when `Δ ≤ step·‖D·x‖`) and `ftol`
/// (on the relative reduction of `‖r‖²`, actual and predicted).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    /// Stop when the scaled gradient `maxⱼ |Jⱼᵀr| / (‖Jⱼ‖·‖r‖)` (the cosine between the
    /// residual and each Jacobian column, as in MINPACK's `gtol`) is at most this.
    pub gradient: f64,
    /// [`Method::TrustRegion`]: stop when the trust radius is at most `step·‖D·x‖`
    /// (MINPACK's `xtol`, a relative step bound in the scaled parameters).
    /// [`Method::Nielsen`]: stop when every step component satisfies
    /// `|hⱼ| ≤ step·(|pⱼ| + step)` (per-parameter version of Madsen, Nielsen & Tingleff's
    /// `‖h‖ ≤ ε₂(‖x‖ + ε₂)`). Checked after the step is evaluated: a small step that
    /// improves the cost is taken before stopping.
    pub step: f64,
    /// Stop when both the actual and the predicted reduction of the cost are at most
    /// `cost·F(x)` (MINPACK's `ftol`).
    pub cost: f64,
    /// Stop when the cost `½‖r‖²` is at most this (default 0: only an exact zero).
    pub absolute_cost: f64,
}

impl Tolerances {
    /// The defaults of versions before the trust region (gradient 1e-10, step 1e-10,
    /// cost 1e-12), used by [`LevenbergMarquardt::nielsen_v1`](crate::LevenbergMarquardt::nielsen_v1).
    pub const NIELSEN_V1: Self = Self {
        gradient: 1e-10,
        step: 1e-10,
        cost: 1e-12,
        absolute_cost: 0.0,
    };
}

impl Default for Tolerances {
    /// `gradient` 0, `step` 1e-8, `cost` 1e-14, `absolute_cost` 0: MINPACK's `gtol = 0`
    /// and `xtol ≈ √ε`, with `ftol` a million times tighter than MINPACK's `√ε`, which
    /// stops Nelson- and ENSO-type fits with the residual sum of squares right to 11
    /// digits but the parameters to only 3–6. Measured (docs/bench-records/
    /// 2026-12-17-nlls.md): with these the 27 NIST StRD problems reach ≥ 6 certified
    /// digits on 26 of 27 from the first start and 27 of 27 from the second, at a median
    /// 1.31× MINPACK's function evaluations on the MGH set; `ftol = 1e-12` saves 4 % of the
    /// NIST evaluations but loses ENSO (5.1 digits), `ftol = 1e-15` gains no digit, and
    /// `xtol = ftol = 1e-15` costs 1.56× MINPACK.
    fn default() -> Self {
        Self {
            gradient: 0.0,
            step: 1e-8,
            cost: 1e-14,
            absolute_cost: 0.0,
        }
    }
}

/// Why the solver stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Termination {
    /// The cost reached [`Tolerances::absolute_cost`] (an exact fit when it is 0), or with
    /// [`Method::TrustRegion`] `ε³` times the starting cost (an exact fit to rounding).
    ZeroCost,
    /// The scaled gradient fell below [`Tolerances::gradient`] (or to machine precision).
    Gradient,
    /// The step became small relative to the parameters ([`Tolerances::step`]).
    Step,
    /// The relative cost reduction fell below [`Tolerances::cost`].
    Cost,
    /// The iteration budget (damped steps tried) ran out.
    MaxIterations,
    /// The residual-evaluation budget ran out.
    MaxEvaluations,
    /// The damping grew past [`MAX_DAMPING`] ([`Method::Nielsen`]) or the trust radius fell
    /// to zero ([`Method::TrustRegion`]) without finding a better point.
    DampingLimit,
}

impl Termination {
    /// True for the tolerance-based stops (a converged solve), false for budgets and the
    /// damping limit.
    pub fn converged(self) -> bool {
        matches!(
            self,
            Self::ZeroCost | Self::Gradient | Self::Step | Self::Cost
        )
    }
}

/// Damping beyond this (relative to `D`) means no step of any length helps: the solver
/// stops with [`Termination::DampingLimit`].
pub const MAX_DAMPING: f64 = 1e200;

/// The counters and state an iteration updates (shared by both methods).
pub(crate) struct Run {
    /// Cost `½‖r‖²` at the current point.
    pub cost: f64,
    pub nfev: usize,
    /// The share of `nfev` spent on finite differences.
    pub fd_evaluations: usize,
    pub njev: usize,
    pub iterations: usize,
    /// The final λ.
    pub damping: f64,
    pub cost_history: Vec<f64>,
}

impl Run {
    /// A run at the start point of cost `cost`, after its one residual evaluation; with
    /// `history`, room for the costs of `max_iterations` iterations.
    pub(crate) fn start(cost: f64, history: bool, max_iterations: usize) -> Run {
        let mut cost_history = Vec::new();
        if history {
            cost_history.reserve_exact(max_iterations.min(1 << 16) + 1);
            cost_history.push(cost);
        }
        Run {
            cost,
            nfev: 1,
            fd_evaluations: 0,
            njev: 0,
            iterations: 0,
            damping: 0.0,
            cost_history,
        }
    }

    /// The report of the finished run.
    pub(crate) fn into_report(
        self,
        termination: Termination,
        initial_cost: f64,
        statistics: Option<Statistics>,
    ) -> Report {
        Report {
            termination,
            iterations: self.iterations,
            step_evaluations: self.nfev - self.fd_evaluations,
            residual_evaluations: self.nfev,
            jacobian_evaluations: self.njev,
            initial_cost,
            final_cost: self.cost,
            damping: self.damping,
            statistics,
            cost_history: self.cost_history,
        }
    }
}

/// What a solve did.
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct Report {
    /// Which stopping rule ended the solve.
    pub termination: Termination,
    /// Damped steps solved (accepted and rejected).
    pub iterations: usize,
    /// Calls of [`LeastSquaresProblem::residuals`], finite differences included.
    pub residual_evaluations: usize,
    /// Calls of [`LeastSquaresProblem::residuals`] at the start and at trial points, that
    /// is without the finite differences (MINPACK's `nfev` for `lmder`, which takes
    /// analytic Jacobians).
    pub step_evaluations: usize,
    /// Jacobians formed (analytic or by finite differences).
    pub jacobian_evaluations: usize,
    /// Cost `½‖r‖²` at the start.
    pub initial_cost: f64,
    /// Cost at the returned parameters, never above `initial_cost`.
    pub final_cost: f64,
    /// The damping λ when the solver stopped.
    pub damping: f64,
    /// Covariance and standard errors at the solution, when asked for with
    /// [`LevenbergMarquardt::with_statistics`].
    pub statistics: Option<Statistics>,
    /// The cost at the start and after each iteration (the cost of the current point, so
    /// unchanged by a rejected step), when asked for with
    /// [`LevenbergMarquardt::with_cost_history`]; empty otherwise.
    pub cost_history: Vec<f64>,
}
