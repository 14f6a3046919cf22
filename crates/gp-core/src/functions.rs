//! Scalar definitions of every function symbol: the single source of truth that the batched
//! evaluator, the derivative pass and the simplifier all follow.
//!
//! Every function here is total on finite inputs (finite in, finite out) except where the
//! result would overflow `f64` by arithmetic alone (e.g. the product of two huge numbers).

/// The analytic quotient's smoothing constant (eq. 10 of the paper; Ni, Drieberg & Rockett
/// 2013, "The use of an analytic quotient operator in genetic programming").
pub const AQ_EPS: f64 = 1e-4;

/// Arguments of [`pexp`] are clamped to at most this, so `exp` cannot overflow on its own
/// (`e^100 ≈ 2.7e43`).
pub const EXP_CLAMP: f64 = 100.0;

/// Smoothing constant of the protected logarithm [`plog`], the same as the analytic quotient's.
pub const LOG_EPS: f64 = 1e-4;

/// Analytic quotient `aq(a, b) = a / sqrt(b² + 1e-4)` (eq. 10).
///
/// It behaves like `a / b` for `|b| ≫ 0.01`, is smooth everywhere, odd in `a` and even in `b`.
///
/// # Examples
/// ```
/// use gp_core::functions::aq;
/// assert!((aq(3.0, 2.0) - 1.5).abs() < 1e-4);
/// assert!((aq(1.0, 0.0) - 100.0).abs() < 1e-12);
/// ```
#[inline(always)]
pub fn aq(a: f64, b: f64) -> f64 {
    a / (b * b + AQ_EPS).sqrt()
}

/// Protected square root `sqrt(|a|)`.
#[inline(always)]
pub fn psqrt(a: f64) -> f64 {
    a.abs().sqrt()
}

/// Protected exponential `exp(min(a, EXP_CLAMP))`.
#[inline(always)]
pub fn pexp(a: f64) -> f64 {
    a.min(EXP_CLAMP).exp()
}

/// Protected (analytic) logarithm `ln(sqrt(a² + LOG_EPS)) = ½·ln(a² + LOG_EPS)`.
///
/// Like the analytic quotient it is smooth and finite everywhere and equals `ln|a|` to within
/// `LOG_EPS / (2a²)` for `|a| ≫ 0.01`.
#[inline(always)]
pub fn plog(a: f64) -> f64 {
    0.5 * (a * a + LOG_EPS).ln()
}
