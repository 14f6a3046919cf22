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

use crate::fd::{AUTO_PARALLEL_MIN_SECONDS, FiniteDifference, Parallelism};
use crate::problem::check_dimensions;
use crate::stats::statistics_from_jacobian;
use crate::{LeastSquaresProblem, NllsError};

mod blocked;
mod options;
#[cfg(test)]
mod tests;
mod workspace;

pub use options::*;
pub use workspace::*;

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

    /// How λ is chosen.
    ///
    /// # Examples
    /// ```
    /// use nlls::{LevenbergMarquardt, Method};
    /// assert_eq!(LevenbergMarquardt::nielsen_v1().method(), Method::Nielsen);
    /// ```
    pub fn method(&self) -> Method {
        self.method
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
        let positive = [
            ("initial_damping", self.initial_damping),
            ("initial_step_bound", self.step_bound),
        ];
        for (name, value) in positive {
            if !(value > 0.0 && value.is_finite()) {
                return Err(NllsError::InvalidSetting {
                    name,
                    value,
                    expected: "finite and > 0",
                });
            }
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
        let parallel = match self.parallelism {
            Parallelism::Parallel => true,
            Parallelism::Sequential => false,
            Parallelism::Auto => {
                n >= 2
                    && rayon::current_num_threads() > 1
                    && residual_seconds >= AUTO_PARALLEL_MIN_SECONDS
            }
        };

        let mut run = Run::start(cost, self.cost_history, self.max_iterations);
        let termination = match self.method {
            Method::Nielsen => self.nielsen(&mut Whole(problem), ws, &mut run, parallel),
            Method::TrustRegion => crate::trust::run(self, problem, ws, &mut run, parallel),
        };

        params.copy_from_slice(&ws.x);
        let statistics = if self.statistics {
            // Central differences: the rank decision needs a more accurate Jacobian than
            // the forward one that is good enough for steps. They count as residual
            // evaluations, not as steps.
            let evaluations = ws
                .evaluate_jacobian(problem, FiniteDifference::Central, parallel, 0.0)
                .0;
            run.nfev += evaluations;
            run.fd_evaluations += evaluations;
            run.njev += 1;
            statistics_from_jacobian(&ws.jac, m, n, 2.0 * run.cost).ok()
        } else {
            None
        };
        Ok(run.into_report(termination, cost, statistics))
    }

    /// Nielsen's damping update (the iteration of versions before the trust region:
    /// [`LevenbergMarquardt::nielsen_v1`]).
    fn nielsen(
        &self,
        rows: &mut impl Rows,
        ws: &mut Workspace,
        run: &mut Run,
        parallel: bool,
    ) -> Termination {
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
                let (evaluations, fd) = rows.factor(ws, kind, parallel, floor);
                by_fd = fd;
                nfev += evaluations;
                run.fd_evaluations += evaluations;
                may_retry = by_fd && !retry_jacobian;
                retry_jacobian = false;
                njev += 1;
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
                let cost_new = rows.trial_cost(ws);
                nfev += 1;
                let mut small = false;
                if cost_new.is_finite() {
                    let predicted = ws.predicted_reduction(lambda);
                    let actual = cost - cost_new;
                    small = actual.abs() <= tol.cost * cost && predicted <= tol.cost * cost;
                    if actual > 0.0 && predicted > 0.0 {
                        let rho = actual / predicted;
                        std::mem::swap(&mut ws.x, &mut ws.x_new);
                        rows.accept(ws);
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

/// Where the Nielsen iteration gets its residuals and its factored Jacobian: a whole
/// problem ([`Whole`]: the `m × n` Jacobian and the residual vectors in the workspace) or
/// one by row blocks (`blocked::Blocks`: nothing of size `m` kept).
pub(super) trait Rows {
    /// The Jacobian at `ws.x` (of kind `kind` when by finite differences, steps at least
    /// `floor`), factored: `ws.col_norm`, `ws.rfac` and `ws.g`. Returns the residual
    /// evaluations made and whether finite differences were used.
    fn factor(
        &mut self,
        ws: &mut Workspace,
        kind: FiniteDifference,
        parallel: bool,
        floor: f64,
    ) -> (usize, bool);

    /// The cost `½‖r‖²` at `ws.x_new`, NaN when a residual is not finite.
    fn trial_cost(&mut self, ws: &mut Workspace) -> f64;

    /// The trial point was accepted (`ws.x` now holds it).
    fn accept(&mut self, ws: &mut Workspace);
}

/// A [`LeastSquaresProblem`] as a whole: its Jacobian and residuals live in the workspace.
pub(super) struct Whole<'p, P: ?Sized>(pub(super) &'p P);

impl<P> Rows for Whole<'_, P>
where
    P: LeastSquaresProblem + Sync + ?Sized,
{
    fn factor(
        &mut self,
        ws: &mut Workspace,
        kind: FiniteDifference,
        parallel: bool,
        floor: f64,
    ) -> (usize, bool) {
        let done = ws.evaluate_jacobian(self.0, kind, parallel, floor);
        ws.factor_jacobian();
        done
    }

    fn trial_cost(&mut self, ws: &mut Workspace) -> f64 {
        self.0.residuals(&ws.x_new, &mut ws.r_new);
        if ws.r_new.iter().all(|v| v.is_finite()) {
            half_squared_norm(&ws.r_new)
        } else {
            f64::NAN
        }
    }

    fn accept(&mut self, ws: &mut Workspace) {
        std::mem::swap(&mut ws.r, &mut ws.r_new);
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
