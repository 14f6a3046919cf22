//! # nlls
//!
//! Nonlinear least squares: Levenberg–Marquardt with finite-difference Jacobians; the same
//! bits on every CPU.
//!
//! A problem is `m` residuals `r(p)` of `n` parameters, given by a type implementing
//! [`LeastSquaresProblem`] or by a closure wrapped in [`FnProblem`]; the solver minimises
//! the cost `½‖r(p)‖²` from a starting point, in place.
//!
//! - [`LevenbergMarquardt`]: the solver. By default Moré's (1978) trust-region iteration
//!   as in MINPACK's `lmder` ([`Method::TrustRegion`]: column-pivoted QR of `J`, the λ
//!   search for a step of the trust radius, the radius following actual over predicted
//!   reduction); Nielsen's gain-ratio damping update is kept as [`Method::Nielsen`] and the
//!   previous default as [`LevenbergMarquardt::nielsen_v1`]. Marquardt's diagonal scaling
//!   ([`Damping`]), MINPACK's stopping rules ([`Tolerances`]: `ftol`, `xtol`, `gtol`) and a
//!   [`Report`] saying which one stopped it. With the defaults the 27 NIST StRD certified
//!   problems reach ≥ 6 correct digits on 26/27 (first start) and 27/27 (second start).
//! - [`finite_difference_jacobian`]: forward or central differences with steps relative to
//!   each parameter ([`forward_step`], [`central_step`]), columns optionally on rayon; the
//!   solver's default [`FiniteDifference::Adaptive`] uses forward ones far from the solution
//!   and central ones near it.
//! - [`statistics`]: parameter covariance and standard errors, rank deficiency reported.
//!
//! ```
//! use nlls::{FnProblem, LevenbergMarquardt};
//! // Fit y = a·exp(−b·t) to noiseless data from a = 2, b = 0.5.
//! let t: Vec<f64> = (0..20).map(|i| i as f64 * 0.25).collect();
//! let y: Vec<f64> = t.iter().map(|t| 2.0 * (-0.5 * t).exp()).collect();
//! let problem = FnProblem::new(2, t.len(), |p: &[f64], r: &mut [f64]| {
//!     for ((r, t), y) in r.iter_mut().zip(&t).zip(&y) {
//!         *r = p[0] * (-p[1] * t).exp() - y;
//!     }
//! });
//! let mut p = [1.0, 1.0];
//! let report = LevenbergMarquardt::default().minimize(&problem, &mut p)?;
//! assert!(report.final_cost < 1e-20);
//! assert!((p[0] - 2.0).abs() < 1e-8 && (p[1] - 0.5).abs() < 1e-8);
//! # Ok::<(), nlls::NllsError>(())
//! ```
//!
//! Linear algebra runs sequentially on `linalg`'s kernels (one fixed order of operations,
//! so the iterates are the same bits at every SIMD level): callers parallelise above the
//! solver (many solves at once); finite-difference columns and the row blocks of a tall
//! Jacobian may use rayon, with the same bits at any thread count.
#![deny(missing_docs)]

mod error;
mod fd;
mod lm;
mod lmpar;
mod problem;
mod stats;
mod trust;

pub use error::NllsError;
pub use fd::{
    AUTO_PARALLEL_MIN_SECONDS, FiniteDifference, Parallelism, central_step,
    finite_difference_jacobian, forward_step,
};
pub use lm::{
    Damping, LevenbergMarquardt, MAX_DAMPING, Method, Report, Termination, Tolerances, Workspace,
};
pub use problem::{FnProblem, LeastSquaresProblem, RowBlockProblem};
pub use stats::{RANK_TOLERANCE, Statistics, statistics, statistics_from_jacobian};

/// The README's examples, compiled and run as doctests.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
