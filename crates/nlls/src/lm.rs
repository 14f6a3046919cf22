//! Levenberg–Marquardt: the solver's settings, report and workspace, and the iteration
//! with Nielsen's gain-ratio damping update ([`Method::Nielsen`]). The default iteration,
//! Moré's trust region ([`Method::TrustRegion`]), is in `trust.rs`.
//!
//! With [`Method::Nielsen`] each iteration solves the damped Gauss–Newton system
//! `(JᵀJ + λD)·h = −Jᵀr` (eq. 5 of the crane paper with `D = I`; Marquardt's
//! `D = diag(JᵀJ)` by default) as the linear least-squares problem
//! `min ‖[J; √(λD)]·h + [r; 0]‖²`, never forming `JᵀJ` or an inverse: the Householder
//! triangle of `[J r]` once per Jacobian (`R` and `Qᵀr`, [`linalg::Triangle`]), then for each
//! trial λ the small `(k+n) × n` system `[R; √(λD)]·h = [−Qᵀr; 0]` by a second triangle
//! (k = min(m, n)). This is the factorisation of Moré (1978), solved densely because `n` is
//! small. A tall Jacobian (at least 16,384 rows, fewer than 512 columns: the horizon
//! objectives of system identification, a million rows for a coupled pair) is factored by
//! blocks of 4,096 rows of `[J r]`, in parallel, and the block triangles merged in block
//! order (a tall-skinny QR), where one sequential QR of the whole took most of an LM
//! iteration. The kernels have one fixed order of operations, so the iterates are the same
//! bits on every CPU (faer's, used before, picked AVX2 or AVX-512 kernels at run time and
//! rounded differently on each).
//!
//! The damping update is the gain-ratio rule of Nielsen (1999), as given by Madsen, Nielsen &
//! Tingleff (2004, eq. 3.16 and Algorithm 3.16): with the gain ratio
//! `ρ = (F(x) − F(x+h)) / (L(0) − L(h))`, `F = ½‖r‖²` and `L(h) = ½‖r + Jh‖²`,
//! an accepted step (ρ > 0) sets `λ ← λ·max(1/3, 1 − (2ρ − 1)³)`, `ν ← 2`, a rejected one
//! `λ ← λ·ν`, `ν ← 2ν`. The predicted reduction is computed as
//! `L(0) − L(h) = ½‖Rh‖² + λ·hᵀDh` (equal to the definition for the exact step, and free of
//! cancellation).

use std::time::Instant;

use linalg::Triangle;
use rayon::prelude::*;

use crate::fd::{AUTO_PARALLEL_MIN_SECONDS, FdScratch, FiniteDifference, Parallelism};
use crate::problem::check_dimensions;
use crate::stats::{Statistics, statistics_from_jacobian};
use crate::trust::TrustScratch;
use crate::{LeastSquaresProblem, NllsError};

/// Rows per block of the blocked factorisation of a tall Jacobian ([`tall_blocks`]): a block
/// of 40 columns fits a core's cache.
const BLOCK_ROWS: usize = 4096;

/// The number of row blocks a `m × n` Jacobian is factored in, `None` to factor it whole: a
/// Jacobian of at least four blocks' rows and at most `BLOCK_ROWS / 8` columns. Smaller
/// problems (every published test problem) keep the one Householder QR, bit for bit.
fn tall_blocks(m: usize, n: usize) -> Option<usize> {
    (m >= 4 * BLOCK_ROWS && n < BLOCK_ROWS / 8).then_some(m / BLOCK_ROWS)
}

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
    /// cost 1e-12), used by [`LevenbergMarquardt::nielsen_v1`].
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

/// The Levenberg–Marquardt solver: settings, built with `with_*` methods.
///
/// # Examples
///
/// ```
/// use nlls::{FnProblem, LevenbergMarquardt};
/// // Rosenbrock as least squares: r = (10(p1 − p0²), 1 − p0), minimum 0 at (1, 1).
/// let problem = FnProblem::new(2, 2, |p: &[f64], r: &mut [f64]| {
///     r[0] = 10.0 * (p[1] - p[0] * p[0]);
///     r[1] = 1.0 - p[0];
/// });
/// let mut p = [-1.2, 1.0];
/// let report = LevenbergMarquardt::default().minimize(&problem, &mut p)?;
/// assert!(report.termination.converged());
/// assert!((p[0] - 1.0).abs() < 1e-6 && (p[1] - 1.0).abs() < 1e-6);
/// # Ok::<(), nlls::NllsError>(())
/// ```
///
/// # Requirements
///
/// The residuals must be a deterministic function of the parameters, smooth enough for a
/// Gauss–Newton model to be useful near the solution. `P: Sync` because finite-difference
/// columns may run on the rayon pool ([`Parallelism`]).
///
/// # References
///
/// - K. Levenberg (1944), *A method for the solution of certain non-linear problems in least
///   squares*, Q. Appl. Math. 2; D. W. Marquardt (1963), *An algorithm for least-squares
///   estimation of nonlinear parameters*, SIAM J. Appl. Math. 11.
/// - J. J. Moré (1978), *The Levenberg–Marquardt algorithm: implementation and theory*,
///   Lecture Notes in Mathematics 630.
/// - H. B. Nielsen (1999), *Damping parameter in Marquardt's method*, IMM-REP-1999-05, DTU;
///   K. Madsen, H. B. Nielsen, O. Tingleff (2004), *Methods for non-linear least squares
///   problems*, 2nd ed., DTU, §3.2.
#[derive(Clone, Debug)]
pub struct LevenbergMarquardt {
    pub(crate) method: Method,
    pub(crate) max_iterations: usize,
    pub(crate) max_evaluations: usize,
    pub(crate) damping: Damping,
    pub(crate) finite_difference: FiniteDifference,
    parallelism: Parallelism,
    pub(crate) tolerances: Tolerances,
    initial_damping: f64,
    pub(crate) step_bound: f64,
    statistics: bool,
    pub(crate) cost_history: bool,
}

impl Default for LevenbergMarquardt {
    /// [`Method::TrustRegion`] with initial step bound 100, Marquardt scaling,
    /// [`FiniteDifference::Adaptive`] Jacobians, [`Tolerances::default`], 1000 iterations,
    /// 100 000 residual evaluations, no statistics. Up to the finite differences (MINPACK's
    /// `lmdif` uses forward ones throughout) and the tighter tolerances this is MINPACK's
    /// `lmder1`/`lmdif1`.
    fn default() -> Self {
        Self {
            method: Method::TrustRegion,
            max_iterations: 1000,
            max_evaluations: 100_000,
            damping: Damping::Marquardt,
            finite_difference: FiniteDifference::Adaptive,
            parallelism: Parallelism::Auto,
            tolerances: Tolerances::default(),
            initial_damping: 1e-3,
            step_bound: 100.0,
            statistics: false,
            cost_history: false,
        }
    }
}

impl LevenbergMarquardt {
    /// The default solver; same as [`LevenbergMarquardt::default`].
    pub fn new() -> Self {
        Self::default()
    }

    /// The default solver of versions before the trust region: [`Method::Nielsen`], forward
    /// differences, Marquardt damping with τ = 1e-3, [`Tolerances::NIELSEN_V1`], 1000
    /// iterations, 100 000 residual evaluations. For callers whose results must not change:
    /// the iteration is that version's, its least squares now run on `linalg` (the same bits
    /// on every CPU, where faer's differed between AVX2 and AVX-512 machines), and a test
    /// checks seven MGH problems against one recording at every SIMD level (the
    /// differences from the faer-era recording are explained in `tests/it/nielsen_v1.rs`).
    ///
    /// # Examples
    ///
    /// ```
    /// use nlls::{FnProblem, LevenbergMarquardt};
    /// let problem = FnProblem::new(1, 2, |p: &[f64], r: &mut [f64]| {
    ///     r[0] = p[0] - 1.0;
    ///     r[1] = 2.0 * (p[0] - 1.0);
    /// });
    /// let mut p = [3.0];
    /// LevenbergMarquardt::nielsen_v1().with_max_iterations(50).minimize(&problem, &mut p)?;
    /// assert!((p[0] - 1.0).abs() < 1e-9);
    /// # Ok::<(), nlls::NllsError>(())
    /// ```
    pub fn nielsen_v1() -> Self {
        Self {
            method: Method::Nielsen,
            finite_difference: FiniteDifference::Forward,
            tolerances: Tolerances::NIELSEN_V1,
            ..Self::default()
        }
    }

    /// How λ is chosen ([`Method::TrustRegion`] by default).
    #[must_use]
    pub fn with_method(mut self, method: Method) -> Self {
        self.method = method;
        self
    }

    /// The initial trust radius relative to the scaled parameters, MINPACK's `factor`:
    /// `Δ₀ = factor·‖D·x₀‖`, or `factor` when `x₀ = 0` (default 100; MINPACK recommends
    /// 0.1 … 100, smaller is more cautious far from the solution). Used by
    /// [`Method::TrustRegion`] only.
    #[must_use]
    pub fn with_initial_step_bound(mut self, factor: f64) -> Self {
        self.step_bound = factor;
        self
    }

    /// At most this many damped steps (accepted or rejected).
    #[must_use]
    pub fn with_max_iterations(mut self, max_iterations: usize) -> Self {
        self.max_iterations = max_iterations;
        self
    }

    /// At most about this many residual evaluations (checked before each step and each
    /// Jacobian, so a finite-difference Jacobian may overshoot it by `2n`).
    #[must_use]
    pub fn with_max_evaluations(mut self, max_evaluations: usize) -> Self {
        self.max_evaluations = max_evaluations;
        self
    }

    /// The damping matrix ([`Damping::Marquardt`] by default).
    #[must_use]
    pub fn with_damping(mut self, damping: Damping) -> Self {
        self.damping = damping;
        self
    }

    /// The finite-difference formula used when the problem has no analytic Jacobian.
    #[must_use]
    pub fn with_finite_difference(mut self, finite_difference: FiniteDifference) -> Self {
        self.finite_difference = finite_difference;
        self
    }

    /// Whether finite-difference columns run on the rayon pool (results are identical).
    #[must_use]
    pub fn with_parallelism(mut self, parallelism: Parallelism) -> Self {
        self.parallelism = parallelism;
        self
    }

    /// The stopping tolerances.
    #[must_use]
    pub fn with_tolerances(mut self, tolerances: Tolerances) -> Self {
        self.tolerances = tolerances;
        self
    }

    /// The initial damping factor τ of [`Method::Nielsen`]: λ₀ = τ with Marquardt damping,
    /// τ·max diag(JᵀJ) with identity damping (default 1e-3; larger is more cautious far
    /// from the solution). [`Method::TrustRegion`] starts from a radius instead
    /// ([`LevenbergMarquardt::with_initial_step_bound`]).
    #[must_use]
    pub fn with_initial_damping(mut self, tau: f64) -> Self {
        self.initial_damping = tau;
        self
    }

    /// Compute parameter covariance and standard errors at the solution into
    /// [`Report::statistics`] (one extra Jacobian, analytic or by central differences; `None`
    /// when there are no degrees of freedom).
    #[must_use]
    pub fn with_statistics(mut self, statistics: bool) -> Self {
        self.statistics = statistics;
        self
    }

    /// Record the cost at the start and after every iteration into [`Report::cost_history`]
    /// (its capacity is reserved up front, so iterations still do not allocate).
    #[must_use]
    pub fn with_cost_history(mut self, cost_history: bool) -> Self {
        self.cost_history = cost_history;
        self
    }

    fn validate(&self) -> Result<(), NllsError> {
        let t = &self.tolerances;
        let checks = [
            ("tolerances.gradient", t.gradient),
            ("tolerances.step", t.step),
            ("tolerances.cost", t.cost),
            ("tolerances.absolute_cost", t.absolute_cost),
        ];
        for (name, value) in checks {
            if !(value >= 0.0 && value.is_finite()) {
                return Err(NllsError::InvalidSetting {
                    name,
                    value,
                    expected: "finite and >= 0",
                });
            }
        }
        let tau = self.initial_damping;
        if !(tau > 0.0 && tau.is_finite()) {
            return Err(NllsError::InvalidSetting {
                name: "initial_damping",
                value: tau,
                expected: "finite and > 0",
            });
        }
        let factor = self.step_bound;
        if !(factor > 0.0 && factor.is_finite()) {
            return Err(NllsError::InvalidSetting {
                name: "initial_step_bound",
                value: factor,
                expected: "finite and > 0",
            });
        }
        Ok(())
    }

    /// Minimises `½‖r(p)‖²` from `params`, which are updated in place; the result is never
    /// worse than the start. Allocates one [`Workspace`] for the solve.
    ///
    /// # Errors
    ///
    /// [`NllsError`] when the problem is empty, `params.len() != num_params()`, a starting
    /// parameter or residual is not finite, or a setting is out of range. Not converging is
    /// not an error: see [`Report::termination`].
    pub fn minimize<P>(&self, problem: &P, params: &mut [f64]) -> Result<Report, NllsError>
    where
        P: LeastSquaresProblem + Sync + ?Sized,
    {
        let mut ws = Workspace::new(problem.num_residuals(), problem.num_params());
        self.minimize_with_workspace(problem, params, &mut ws)
    }

    /// As [`LevenbergMarquardt::minimize`], with a caller-owned workspace (resized if it
    /// was made for other dimensions), so repeated solves do not allocate.
    ///
    /// # Errors
    ///
    /// As [`LevenbergMarquardt::minimize`].
    pub fn minimize_with_workspace<P>(
        &self,
        problem: &P,
        params: &mut [f64],
        ws: &mut Workspace,
    ) -> Result<Report, NllsError>
    where
        P: LeastSquaresProblem + Sync + ?Sized,
    {
        self.validate()?;
        let (m, n) = check_dimensions(problem, params)?;
        if ws.m != m || ws.n != n {
            *ws = Workspace::new(m, n);
        }

        ws.x.copy_from_slice(params);
        let clock = Instant::now();
        problem.residuals(&ws.x, &mut ws.r);
        let residual_seconds = clock.elapsed().as_secs_f64();
        let nfev = 1;
        if let Some(index) = ws.r.iter().position(|v| !v.is_finite()) {
            return Err(NllsError::NonFiniteStart {
                index,
                value: ws.r[index],
            });
        }
        let cost = half_squared_norm(&ws.r);
        if !cost.is_finite() {
            // Finite residuals whose squares overflow.
            let index = argmax_abs(&ws.r);
            return Err(NllsError::NonFiniteStart {
                index,
                value: ws.r[index],
            });
        }
        let initial_cost = cost;
        let mut cost_history = Vec::new();
        if self.cost_history {
            cost_history.reserve_exact(self.max_iterations.min(1 << 16) + 1);
            cost_history.push(cost);
        }
        let parallel = match self.parallelism {
            Parallelism::Parallel => true,
            Parallelism::Sequential => false,
            Parallelism::Auto => {
                n >= 2
                    && rayon::current_num_threads() > 1
                    && residual_seconds >= AUTO_PARALLEL_MIN_SECONDS
            }
        };

        let mut run = Run {
            cost,
            nfev,
            fd_evaluations: 0,
            njev: 0,
            iterations: 0,
            damping: 0.0,
            cost_history,
        };
        let termination = match self.method {
            Method::Nielsen => self.nielsen(problem, ws, &mut run, parallel),
            Method::TrustRegion => crate::trust::run(self, problem, ws, &mut run, parallel),
        };
        let Run {
            cost,
            mut nfev,
            fd_evaluations,
            mut njev,
            iterations,
            damping: lambda,
            cost_history,
        } = run;
        let step_evaluations = nfev - fd_evaluations;

        params.copy_from_slice(&ws.x);
        let statistics = if self.statistics {
            // Central differences: the rank decision needs a more accurate Jacobian than
            // the forward one that is good enough for steps.
            nfev += ws
                .evaluate_jacobian(problem, FiniteDifference::Central, parallel, 0.0)
                .0;
            njev += 1;
            statistics_from_jacobian(&ws.jac, m, n, 2.0 * cost).ok()
        } else {
            None
        };
        Ok(Report {
            termination,
            iterations,
            step_evaluations,
            residual_evaluations: nfev,
            jacobian_evaluations: njev,
            initial_cost,
            final_cost: cost,
            damping: lambda,
            statistics,
            cost_history,
        })
    }

    /// Nielsen's damping update (the iteration of versions before the trust region:
    /// [`LevenbergMarquardt::nielsen_v1`]).
    fn nielsen<P>(
        &self,
        problem: &P,
        ws: &mut Workspace,
        run: &mut Run,
        parallel: bool,
    ) -> Termination
    where
        P: LeastSquaresProblem + Sync + ?Sized,
    {
        let tol = self.tolerances;
        let mut cost = run.cost;
        let mut nfev = run.nfev;
        let mut cost_history = std::mem::take(&mut run.cost_history);
        let mut njev = 0;
        let mut iterations = 0;
        let mut lambda = 0.0;
        let mut nu = 2.0;
        let mut need_jacobian = true;
        let mut first = true;
        // Adaptive: forward differences until a stopping rule holds, then central ones.
        let adaptive = self.finite_difference == FiniteDifference::Adaptive;
        let mut fd_kind = match self.finite_difference {
            FiniteDifference::Adaptive => FiniteDifference::Forward,
            kind => kind,
        };
        let mut by_fd = false;
        // Whether the current Jacobian is by relative-step finite differences (so a stall
        // may be its fault), and whether the next one is the stall retry.
        let mut may_retry = false;
        let mut retry_jacobian = false;
        ws.diag.fill(0.0);

        let termination = loop {
            if cost <= tol.absolute_cost {
                break Termination::ZeroCost;
            }
            if need_jacobian {
                if iterations >= self.max_iterations {
                    break Termination::MaxIterations;
                }
                if nfev >= self.max_evaluations {
                    break Termination::MaxEvaluations;
                }
                let floor = if retry_jacobian {
                    ws.x.iter().fold(0.0f64, |a, x| a.max(x.abs())).max(1.0)
                } else {
                    0.0
                };
                let kind = if retry_jacobian {
                    FiniteDifference::Central
                } else {
                    fd_kind
                };
                let (evaluations, fd) = ws.evaluate_jacobian(problem, kind, parallel, floor);
                by_fd = fd;
                nfev += evaluations;
                run.fd_evaluations += evaluations;
                may_retry = by_fd && !retry_jacobian;
                retry_jacobian = false;
                njev += 1;
                ws.factor_jacobian();
                let r_norm = (2.0 * cost).sqrt();
                let mut scaled_gradient = 0.0f64;
                for (g, &c) in ws.g.iter().zip(&ws.col_norm) {
                    if c > 0.0 {
                        scaled_gradient = scaled_gradient.max(g.abs() / (c * r_norm));
                    }
                }
                if scaled_gradient <= tol.gradient {
                    if adaptive && by_fd && fd_kind == FiniteDifference::Forward {
                        fd_kind = FiniteDifference::Central;
                        continue;
                    }
                    break Termination::Gradient;
                }
                for (d, &c) in ws.diag.iter_mut().zip(&ws.col_norm) {
                    *d = match self.damping {
                        Damping::Marquardt => d.max(c * c),
                        Damping::Identity => 1.0,
                    };
                }
                if first {
                    first = false;
                    let tau = self.initial_damping;
                    lambda = match self.damping {
                        Damping::Marquardt => tau,
                        Damping::Identity => {
                            let max = ws.col_norm.iter().fold(0.0f64, |a, &c| a.max(c * c));
                            if max > 0.0 { tau * max } else { tau }
                        }
                    };
                }
                need_jacobian = false;
            }
            if iterations >= self.max_iterations {
                break Termination::MaxIterations;
            }
            if nfev >= self.max_evaluations {
                break Termination::MaxEvaluations;
            }
            iterations += 1;
            let step_ok = ws.solve_step(lambda);
            let step_small = step_ok
                && ws
                    .h
                    .iter()
                    .zip(&ws.x)
                    .all(|(h, x)| h.abs() <= tol.step * (x.abs() + tol.step));
            let mut accepted = false;
            let mut stop = None;
            let mut retry = false;
            let mut switch = false;
            if step_ok {
                for ((xn, &x), &h) in ws.x_new.iter_mut().zip(&ws.x).zip(&ws.h) {
                    *xn = x + h;
                }
                problem.residuals(&ws.x_new, &mut ws.r_new);
                nfev += 1;
                let cost_new = if ws.r_new.iter().all(|v| v.is_finite()) {
                    half_squared_norm(&ws.r_new)
                } else {
                    f64::NAN
                };
                let mut small = false;
                if cost_new.is_finite() {
                    let predicted = ws.predicted_reduction(lambda);
                    let actual = cost - cost_new;
                    small = actual.abs() <= tol.cost * cost && predicted <= tol.cost * cost;
                    if actual > 0.0 && predicted > 0.0 {
                        let rho = actual / predicted;
                        std::mem::swap(&mut ws.x, &mut ws.x_new);
                        std::mem::swap(&mut ws.r, &mut ws.r_new);
                        cost = cost_new;
                        lambda *= (1.0f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3));
                        // Keep λ positive: λ = 0 with a rank-deficient J is singular.
                        lambda = lambda.max(f64::MIN_POSITIVE);
                        nu = 2.0;
                        need_jacobian = true;
                        accepted = true;
                    }
                }
                // The small last step is taken before stopping (so a zero-residual problem
                // ends at its zero, not one step short of it).
                if small || step_small {
                    if !accepted && may_retry {
                        // A stalled finite-difference model. A parameter that is tiny next
                        // to the terms it is added to (Watson's x₀ → 0) gets a relative step
                        // that rounding swallows, its column is wrong and the solve sticks.
                        // Retry this point once with central differences whose steps are
                        // relative to max(|pⱼ|, ‖p‖∞, 1), and a fresh damping, before
                        // giving up; later Jacobians use the configured steps again.
                        retry = true;
                    } else if adaptive && by_fd && fd_kind == FiniteDifference::Forward {
                        // Near the solution: central differences from here on, with a
                        // fresh damping.
                        fd_kind = FiniteDifference::Central;
                        switch = true;
                    } else {
                        stop = Some(if small {
                            Termination::Cost
                        } else {
                            Termination::Step
                        });
                    }
                }
            }
            if self.cost_history {
                cost_history.push(cost);
            }
            if let Some(termination) = stop {
                break termination;
            }
            if switch {
                need_jacobian = true;
                first = true;
                nu = 2.0;
            } else if retry {
                need_jacobian = true;
                retry_jacobian = true;
                first = true;
                nu = 2.0;
            } else if !accepted {
                lambda *= nu;
                nu *= 2.0;
                if lambda.is_nan() || lambda > MAX_DAMPING {
                    break Termination::DampingLimit;
                }
            }
        };

        run.cost = cost;
        run.nfev = nfev;
        run.njev = njev;
        run.iterations = iterations;
        run.damping = lambda;
        run.cost_history = cost_history;
        termination
    }
}

/// `½·Σ vᵢ²`.
pub(crate) fn half_squared_norm(v: &[f64]) -> f64 {
    0.5 * v.iter().map(|x| x * x).sum::<f64>()
}

fn argmax_abs(v: &[f64]) -> usize {
    let mut best = 0;
    for (i, x) in v.iter().enumerate() {
        if x.abs() > v[best].abs() {
            best = i;
        }
    }
    best
}

/// Every buffer one solve needs, allocated once: reuse it across solves of the same
/// dimensions with [`LevenbergMarquardt::minimize_with_workspace`].
pub struct Workspace {
    pub(crate) m: usize,
    pub(crate) n: usize,
    k: usize,
    pub(crate) x: Vec<f64>,
    pub(crate) x_new: Vec<f64>,
    pub(crate) r: Vec<f64>,
    pub(crate) r_new: Vec<f64>,
    /// The Jacobian.
    pub(crate) jac: Vec<f64>,
    /// (Nielsen) the triangle of `[J r]`, `(n+1) × (n+1)` column-major: `R` in the first `n`
    /// columns, `Qᵀr` in the last.
    rfac: Vec<f64>,
    /// The triangle the Jacobian is accumulated in (reused, so factoring allocates nothing).
    triangle: Triangle,
    /// The damped step's triangle `[R, −Qᵀr; √(λD), 0]`, its start `[R, −Qᵀr]` and the
    /// rows `[√(λD), 0]` (`n + 1` columns of `n` rows).
    damped: Triangle,
    damped_start: Vec<f64>,
    damping_rows: Vec<f64>,
    g: Vec<f64>,
    col_norm: Vec<f64>,
    /// The scaling: `diag(JᵀJ)` (Nielsen) or the column norms (trust region).
    pub(crate) diag: Vec<f64>,
    h: Vec<f64>,
    fd: FdScratch,
    pub(crate) trust: TrustScratch,
}

impl std::fmt::Debug for Workspace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Workspace")
            .field("m", &self.m)
            .field("n", &self.n)
            .finish_non_exhaustive()
    }
}

impl Workspace {
    /// Buffers for problems of `num_residuals` residuals and `num_params` parameters
    /// (about `(4m + 3n)·n + 5m` numbers).
    pub fn new(num_residuals: usize, num_params: usize) -> Self {
        let (m, n) = (num_residuals, num_params);
        let k = m.min(n);
        let w = n + 1;
        Self {
            m,
            n,
            k,
            x: vec![0.0; n],
            x_new: vec![0.0; n],
            r: vec![0.0; m],
            r_new: vec![0.0; m],
            jac: vec![0.0; m * n],
            rfac: vec![0.0; w * w],
            triangle: Triangle::new(w),
            damped: Triangle::new(w),
            damped_start: vec![0.0; w * w],
            damping_rows: vec![0.0; w * n],
            g: vec![0.0; n],
            col_norm: vec![0.0; n],
            diag: vec![0.0; n],
            h: vec![0.0; n],
            fd: FdScratch::new(m, n, FiniteDifference::Central),
            trust: TrustScratch::new(m, n),
        }
    }

    /// The Jacobian at `x` into `jac`: analytic when the problem provides a finite one,
    /// otherwise by finite differences around `(x, r)`. Returns the residual evaluations
    /// made and whether finite differences were used.
    pub(crate) fn evaluate_jacobian<P>(
        &mut self,
        problem: &P,
        kind: FiniteDifference,
        parallel: bool,
        floor: f64,
    ) -> (usize, bool)
    where
        P: LeastSquaresProblem + Sync + ?Sized,
    {
        if problem.jacobian(&self.x, &mut self.jac) && self.jac.iter().all(|v| v.is_finite()) {
            return (0, false);
        }
        (
            self.fd.jacobian(
                problem,
                &self.x,
                &self.r,
                kind,
                parallel,
                floor,
                &mut self.jac,
            ),
            true,
        )
    }

    /// Column norms, the triangle of `[J r]` (`R` and `Qᵀr`) and the gradient
    /// `g = Jᵀr = Rᵀ(Qᵀr)`.
    fn factor_jacobian(&mut self) {
        self.factor_jacobian_by(tall_blocks(self.m, self.n));
    }

    /// [`Self::factor_jacobian`] by `blocks` row blocks, or whole.
    fn factor_jacobian_by(&mut self, blocks: Option<usize>) {
        let (m, n, k) = (self.m, self.n, self.k);
        for (c, col) in self.col_norm.iter_mut().zip(self.jac.chunks_exact(m)) {
            *c = linalg::dot(col, col).sqrt();
        }
        let (jac, r) = (&self.jac, &self.r);
        let column = |c: usize| {
            if c < n {
                &jac[c * m..(c + 1) * m]
            } else {
                &r[..]
            }
        };
        match blocks {
            Some(blocks) => factor_by_blocks(m, n + 1, column, blocks, &mut self.rfac),
            None => {
                self.triangle.clear();
                self.triangle.push_rows_by(m, column);
                self.rfac.copy_from_slice(self.triangle.finish());
            }
        }
        let w = n + 1;
        for (j, g) in self.g.iter_mut().enumerate() {
            let rows = (j + 1).min(k);
            *g = (0..rows)
                .map(|i| self.rfac[j * w + i] * self.rfac[n * w + i])
                .sum();
        }
    }

    /// Solves `[R; √(λD)]·h = [−Qᵀr; 0]` in the least-squares sense into `h`, by the
    /// triangle of `[R, −Qᵀr]` with the rows `[√(λD), 0]` merged in. Returns false if the
    /// step is not finite (the caller treats it as rejected).
    fn solve_step(&mut self, lambda: f64) -> bool {
        let (n, k) = (self.n, self.k);
        let w = n + 1;
        // [R, −Qᵀr] with R's rows beyond k (m < n) zero.
        let start = &mut self.damped_start;
        start.fill(0.0);
        for j in 0..n {
            let rows = (j + 1).min(k);
            start[j * w..j * w + rows].copy_from_slice(&self.rfac[j * w..j * w + rows]);
        }
        for i in 0..k {
            start[n * w + i] = -self.rfac[n * w + i];
        }
        self.damped.set_upper(start);
        // The n rows [√(λ dⱼ) eⱼ, 0], column by column.
        let rows = &mut self.damping_rows;
        rows.fill(0.0);
        for j in 0..n {
            let d = if self.diag[j] > 0.0 {
                self.diag[j]
            } else {
                1.0
            };
            rows[j * n + j] = (lambda * d).sqrt();
        }
        let rows = &self.damping_rows;
        self.damped.push_rows_by(n, |c| &rows[c * n..(c + 1) * n]);
        let r = self.damped.finish();
        self.h.copy_from_slice(&r[n * w..n * w + n]);
        linalg::solve_upper(r, w, n, &mut self.h);
        self.h.iter().all(|v| v.is_finite())
    }

    /// `L(0) − L(h) = ½‖Rh‖² + λ·hᵀDh` for the step in `h`.
    fn predicted_reduction(&self, lambda: f64) -> f64 {
        let (n, k) = (self.n, self.k);
        let w = n + 1;
        let mut rh_sq = 0.0;
        for i in 0..k {
            let mut s = 0.0;
            for j in i..n {
                s += self.rfac[j * w + i] * self.h[j];
            }
            rh_sq += s * s;
        }
        let mut dh = 0.0;
        for (d, h) in self.diag.iter().zip(&self.h) {
            let d = if *d > 0.0 { *d } else { 1.0 };
            dh += d * h * h;
        }
        0.5 * rh_sq + lambda * dh
    }
}

/// The triangle of the tall `m × w` matrix whose column `c` is `column(c)` (`[J r]`) by
/// `blocks` blocks of rows (a tall-skinny QR): each block's triangle on its own (in
/// parallel), then merged in block order into `out` (`w × w`). The blocks depend on the row
/// count alone, so the result is the same at any thread count; the kernels run at the calling
/// thread's [`linalg::simd_level`] (the same bits at every level).
fn factor_by_blocks<'c>(
    m: usize,
    w: usize,
    column: impl Fn(usize) -> &'c [f64] + Sync,
    blocks: usize,
    out: &mut [f64],
) {
    let level = linalg::simd_level();
    // Block `b` is rows `b·m/blocks .. (b+1)·m/blocks`.
    let bounds = |b: usize| (b * m / blocks, (b + 1) * m / blocks);
    let mut parts: Vec<Triangle> = (0..blocks)
        .into_par_iter()
        .map(|b| {
            let (lo, hi) = bounds(b);
            let mut t = linalg::with_simd_level(level, || Triangle::new(w));
            t.push_rows_by(hi - lo, |c| &column(c)[lo..hi]);
            t.finish();
            t
        })
        .collect();
    let (first, rest) = parts.split_first_mut().expect("at least one block");
    for t in rest {
        first.merge(t);
    }
    out.copy_from_slice(first.finish());
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tall `m × n` Jacobian and residual of a fixed pseudo-random stream, some columns
    /// nearly dependent (as genes of one model often are).
    fn tall(m: usize, n: usize) -> Workspace {
        let mut ws = Workspace::new(m, n);
        let mut s = 7u64;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for j in 0..n {
            for i in 0..m {
                ws.jac[j * m + i] = if j == 1 {
                    ws.jac[i] + 1e-6 * next()
                } else {
                    next() * (j + 1) as f64
                };
            }
        }
        for v in &mut ws.r {
            *v = next();
        }
        ws
    }

    /// The blocked factorisation against brute force: `RᵀR = JᵀJ`, `g = Jᵀr` and
    /// `Rᵀ(Qᵀr) = Jᵀr`, to rounding.
    #[test]
    fn blocked_factorisation_agrees_with_the_normal_equations() {
        let (m, n) = (4 * BLOCK_ROWS + 123, 6);
        assert!(tall_blocks(m, n).is_some());
        let mut ws = tall(m, n);
        let (jac, r) = (ws.jac.clone(), ws.r.clone());
        ws.factor_jacobian();
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        for a in 0..n {
            let ja = &jac[a * m..(a + 1) * m];
            let jtr = dot(ja, &r);
            assert!(
                (ws.g[a] - jtr).abs() <= 1e-9 * jtr.abs().max(1.0),
                "{a}: {} {jtr}",
                ws.g[a]
            );
            assert!((ws.col_norm[a] - dot(ja, ja).sqrt()).abs() <= 1e-12 * ws.col_norm[a]);
            for b in 0..n {
                let jtj = dot(ja, &jac[b * m..(b + 1) * m]);
                let w = n + 1;
                let rtr: f64 = (0..=a.min(b))
                    .map(|i| ws.rfac[a * w + i] * ws.rfac[b * w + i])
                    .sum();
                assert!(
                    (rtr - jtj).abs() <= 1e-10 * jtj.abs().max(1.0),
                    "{a},{b}: {rtr} {jtj}"
                );
            }
        }
        // ‖Qᵀr‖ ≤ ‖r‖: the projection of r on J's columns.
        let qtr = &ws.rfac[n * (n + 1)..n * (n + 1) + n];
        assert!(dot(qtr, qtr) <= dot(&r, &r));
    }

    /// The Gauss–Newton step from the blocked factors solves the linear least-squares problem
    /// as the whole QR does.
    #[test]
    fn blocked_and_whole_factorisations_give_the_same_step() {
        let (m, n) = (4 * BLOCK_ROWS + 5, 4);
        let mut blocked = tall(m, n);
        blocked.factor_jacobian();
        assert!(blocked.solve_step(1e-3));
        let mut whole = tall(m, n);
        whole.factor_jacobian_by(None);
        whole.diag.copy_from_slice(&blocked.diag);
        assert!(whole.solve_step(1e-3));
        for (a, b) in blocked.h.iter().zip(&whole.h) {
            assert!((a - b).abs() <= 1e-9 * b.abs().max(1e-12), "{a} vs {b}");
        }
        assert!(
            (blocked.predicted_reduction(1e-3) - whole.predicted_reduction(1e-3)).abs()
                <= 1e-9 * whole.predicted_reduction(1e-3)
        );
    }

    /// The factors, the gradient and the damped step are the same bits at every SIMD level,
    /// for the blocked (parallel) factorisation and the whole one, at 1 and 3 threads.
    #[test]
    fn factors_and_steps_are_the_same_bits_at_every_level() {
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<u64>>();
        let run = |level: linalg::SimdLevel, m: usize, blocked: bool| {
            let mut ws = linalg::with_simd_level(level, || tall(m, 6));
            ws.factor_jacobian_by(blocked.then(|| tall_blocks(m, 6).expect("tall")));
            for (d, c) in ws.diag.iter_mut().zip(&ws.col_norm) {
                *d = c * c;
            }
            assert!(ws.solve_step(0.25));
            [bits(&ws.rfac), bits(&ws.g), bits(&ws.h)]
        };
        for (m, blocked) in [(300, false), (4 * BLOCK_ROWS + 77, true)] {
            let want = run(linalg::SimdLevel::Baseline, m, blocked);
            for threads in [1, 3] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                for level in linalg::SimdLevel::supported() {
                    assert!(
                        pool.install(|| run(level, m, blocked)) == want,
                        "m = {m}, {level}, {threads} threads"
                    );
                }
            }
        }
    }

    /// The damped step solves `(JᵀJ + λD)·h = −Jᵀr` (Gaussian elimination on the normal
    /// equations as the independent reference, fine for this well-conditioned Jacobian).
    #[test]
    #[allow(clippy::needless_range_loop)] // textbook index form, kept obviously correct
    fn the_damped_step_solves_the_normal_equations() {
        let (m, n) = (300, 5);
        let mut ws = tall(m, n);
        for j in 0..m {
            ws.jac[m + j] = ws.jac[j] + 0.3 * ws.jac[2 * m + j]; // no near-dependence
        }
        ws.factor_jacobian();
        for (d, c) in ws.diag.iter_mut().zip(&ws.col_norm) {
            *d = c * c;
        }
        let lambda = 0.7;
        assert!(ws.solve_step(lambda));
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let col = |j: usize| &ws.jac[j * m..(j + 1) * m];
        let mut a: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                let mut row: Vec<f64> = (0..n).map(|j| dot(col(i), col(j))).collect();
                row[i] += lambda * ws.diag[i];
                row.push(-dot(col(i), &ws.r));
                row
            })
            .collect();
        for k in 0..n {
            for i in k + 1..n {
                let f = a[i][k] / a[k][k];
                for j in k..=n {
                    a[i][j] -= f * a[k][j];
                }
            }
        }
        let mut h = vec![0.0; n];
        for k in (0..n).rev() {
            let s: f64 = (k + 1..n).map(|j| a[k][j] * h[j]).sum();
            h[k] = (a[k][n] - s) / a[k][k];
        }
        for (ours, want) in ws.h.iter().zip(&h) {
            assert!(
                (ours - want).abs() <= 1e-10 * want.abs().max(1e-3),
                "{ours} vs {want}"
            );
        }
        // L(0) − L(h) = ½‖Rh‖² + λ·hᵀDh from the factors equals its definition
        // ½‖r‖² − ½‖r + Jh‖² for the exact damped step.
        let jh_r: Vec<f64> = (0..m)
            .map(|i| ws.r[i] + (0..n).map(|j| ws.jac[j * m + i] * ws.h[j]).sum::<f64>())
            .collect();
        let definition = 0.5 * dot(&ws.r, &ws.r) - 0.5 * dot(&jh_r, &jh_r);
        let factored = ws.predicted_reduction(lambda);
        assert!(
            (factored - definition).abs() <= 1e-9 * factored,
            "{factored} vs {definition}"
        );
    }

    #[test]
    fn only_tall_narrow_jacobians_are_blocked() {
        assert_eq!(tall_blocks(4 * BLOCK_ROWS - 1, 10), None);
        assert_eq!(tall_blocks(4 * BLOCK_ROWS, BLOCK_ROWS / 8), None);
        assert_eq!(tall_blocks(10 * BLOCK_ROWS + 3, 40), Some(10));
    }
}
