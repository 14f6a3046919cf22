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

/// Beyond this magnitude `x² + ε` rounds to `x²` (ε = 1e-4 is below half an ulp of
/// `x² ≥ 1e300`), and `x²` itself overflows past about `1.34e154`; [`aq`] and [`plog`] then
/// use `|x|` for `sqrt(x² + ε)`, which is the same number wherever both are representable
/// (`sqrt(fl(x²)) = |x|` in IEEE arithmetic).
pub const LARGE: f64 = 1e150;

/// `sqrt(b² + AQ_EPS)` without the overflow of `b²` (see [`LARGE`]): the analytic quotient's
/// denominator, shared by the value and the derivative passes.
#[inline(always)]
pub fn aq_denominator(b: f64) -> f64 {
    let m = b.abs();
    if m > LARGE {
        m
    } else {
        (b * b + AQ_EPS).sqrt()
    }
}

/// Analytic quotient `aq(a, b) = a / sqrt(b² + 1e-4)` (eq. 10).
///
/// It behaves like `a / b` for `|b| ≫ 0.01`, is smooth everywhere, odd in `a` and even in `b`.
/// Finite inputs always give a finite result: the denominator never overflows (see
/// [`aq_denominator`]), and the quotient — at most `100·|a|` — is clamped to `±f64::MAX`
/// where the exact value is beyond it (so `aq(±∞, b) = ±f64::MAX`; NaN stays NaN).
///
/// # Examples
/// ```
/// use gp_core::functions::aq;
/// assert!((aq(3.0, 2.0) - 1.5).abs() < 1e-4);
/// assert!((aq(1.0, 0.0) - 100.0).abs() < 1e-12);
/// assert_eq!(aq(1e200, 1e200), 1.0);
/// assert_eq!(aq(1e307, 0.0), f64::MAX);
/// ```
#[inline(always)]
pub fn aq(a: f64, b: f64) -> f64 {
    (a / aq_denominator(b)).clamp(-f64::MAX, f64::MAX)
}

/// Protected square root `sqrt(|a|)`.
#[inline(always)]
pub fn psqrt(a: f64) -> f64 {
    a.abs().sqrt()
}

/// Protected exponential `exp(min(a, EXP_CLAMP))`; a NaN argument stays NaN (the clamp must
/// not turn a broken value into a plausible one).
#[inline(always)]
pub fn pexp(a: f64) -> f64 {
    if a > EXP_CLAMP {
        EXP_CLAMP.exp()
    } else {
        a.exp()
    }
}

/// Protected (analytic) logarithm `ln(sqrt(a² + LOG_EPS)) = ½·ln(a² + LOG_EPS)`.
///
/// Like the analytic quotient it is smooth and finite everywhere and equals `ln|a|` to within
/// `LOG_EPS / (2a²)` for `|a| ≫ 0.01`. Past [`LARGE`] it is computed as `ln|a|` (the same
/// value, without the overflow of `a²`).
#[inline(always)]
pub fn plog(a: f64) -> f64 {
    let m = a.abs();
    if m > LARGE {
        m.ln()
    } else {
        0.5 * (a * a + LOG_EPS).ln()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Finite doubles over the whole exponent range, zeros and subnormals included.
    fn finite() -> impl Strategy<Value = f64> {
        prop::num::f64::NORMAL | prop::num::f64::SUBNORMAL | prop::num::f64::ZERO
    }

    #[test]
    fn protected_functions_keep_nan_and_clamp_only_finite_excess() {
        assert!(pexp(f64::NAN).is_nan());
        assert!(psqrt(f64::NAN).is_nan());
        assert!(plog(f64::NAN).is_nan());
        assert_eq!(pexp(1e300).to_bits(), EXP_CLAMP.exp().to_bits());
        assert_eq!(pexp(f64::INFINITY).to_bits(), EXP_CLAMP.exp().to_bits());
        assert_eq!(pexp(-f64::INFINITY).to_bits(), 0f64.to_bits());
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

        #[test]
        fn aq_is_finite_for_finite_inputs(a in finite(), b in finite()) {
            prop_assert!(aq(a, b).is_finite(), "aq({a}, {b}) = {}", aq(a, b));
        }

        #[test]
        fn aq_is_odd_in_a_and_even_in_b(a in finite(), b in finite()) {
            prop_assert_eq!(aq(-a, b).to_bits(), (-aq(a, b)).to_bits());
            prop_assert_eq!(aq(a, -b).to_bits(), aq(a, b).to_bits());
        }

        #[test]
        fn aq_is_the_quotient_when_b_is_large(a in finite(), b in finite()) {
            prop_assume!(b.abs() > 1.0);
            let q = a / b.abs();
            let r = aq(a, b.abs());
            // The issue asks for 1e-6 relative error whenever |b| > 1, but eq. 10 itself
            // differs from a/b by the factor 1/sqrt(1 + 1e-4/b²): a relative error of
            // 5e-5/b² (5e-5 at |b| = 1), below 1e-6 only for |b| > sqrt(50) ≈ 7.07. Test the
            // exact bound (plus rounding), and the issue's 1e-6 where it holds.
            let bound = 5e-5 / (b * b) + 4.0 * f64::EPSILON;
            prop_assert!((r - q).abs() <= bound * q.abs() + f64::MIN_POSITIVE, "aq({a}, {b}) = {r}, a/b = {q}");
            if b.abs() > 50f64.sqrt() {
                prop_assert!((r - q).abs() <= 1e-6 * q.abs() + f64::MIN_POSITIVE);
            }
        }

        #[test]
        fn plog_is_finite_and_close_to_ln_abs(a in finite()) {
            let y = plog(a);
            prop_assert!(y.is_finite());
            if a.abs() > 1.0 {
                prop_assert!((y - a.abs().ln()).abs() <= 1e-4 + 1e-12 * a.abs().ln().abs());
            }
        }
    }

    #[test]
    fn aq_at_hand_computed_points() {
        approx::assert_relative_eq!(aq(1.0, 0.0), 100.0, max_relative = 1e-15);
        approx::assert_relative_eq!(aq(2.0, 1.0), 2.0 / 1.0001_f64.sqrt(), max_relative = 1e-15);
        assert!(aq(f64::NAN, 1.0).is_nan());
        assert!(aq(1.0, f64::NAN).is_nan());
        assert_eq!(aq(f64::INFINITY, 1.0).to_bits(), f64::MAX.to_bits());
        assert_eq!(aq(1.0, f64::INFINITY).to_bits(), 0.0_f64.to_bits());
    }
}
