//! The element-wise kernels every factorisation is built from, each with one fixed order of
//! operations.
//!
//! **The dot product.** `dot(a, b)` keeps [`LANES`] = 8 partial sums: element `i < 8·⌊n/8⌋`
//! goes to sum `i mod 8`, in increasing `i`; the `n mod 8` trailing elements go to sums
//! `0, 1, …` in order; the sums are then added as `((s0 + s4) + (s2 + s6)) + ((s1 + s5) +
//! (s3 + s7))`. Every product is rounded before it is added (no fused multiply–add). This is
//! the order of a vectorised loop at any width (two SSE2 registers of 4 sums, two AVX2
//! registers, or one AVX-512 register hold the same eight sums), so the compiler may run it
//! at any width without changing a bit, and it is several times faster than one running sum.
//! [`crate::tests`] and `tests/it/levels.rs` check it against a plain-index transcription.
//!
//! Everything here is `#[inline(always)]`: a kernel takes the instruction set of the
//! dispatched pass that calls it (see [`crate::simd`]).

/// The number of partial sums of every dot product.
pub const LANES: usize = 8;

/// `((s0 + s4) + (s2 + s6)) + ((s1 + s5) + (s3 + s7))`: the halving tree a vector unit
/// reduces with.
#[inline(always)]
pub(crate) fn reduce(s: [f64; LANES]) -> f64 {
    ((s[0] + s[4]) + (s[2] + s[6])) + ((s[1] + s[5]) + (s[3] + s[7]))
}

/// `Σ aᵢ·bᵢ` in the fixed order of the module docs.
///
/// # Panics
/// If the slices differ in length.
#[inline(always)]
#[track_caller]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len(), "dot: slices of different lengths");
    let mut s = [0.0f64; LANES];
    let (ca, cb) = (a.chunks_exact(LANES), b.chunks_exact(LANES));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for l in 0..LANES {
            s[l] += x[l] * y[l];
        }
    }
    for (l, (x, y)) in ra.iter().zip(rb).enumerate() {
        s[l] += x * y;
    }
    reduce(s)
}

/// `T` dot products `Σ vᵢ·cₜᵢ` in one pass over `v`, each in the fixed order of [`dot`] (the
/// same bits as `T` calls of it; the tile only saves loads of `v` and gives the core `T`
/// independent chains of additions). The length must be a multiple of [`LANES`]: callers pad
/// with zeros (which changes no sum).
///
/// The eight partial sums of each product are `8 / S::F64_LANES` registers of `S` (one
/// AVX-512 register, two AVX2 or SSE2-pairs of four, eight scalars at the baseline), register
/// `k` holding sums `k·L .. (k+1)·L`: explicit registers, because left to itself the
/// compiler vectorises this loop across the `T` products and shuffles.
#[inline(always)]
pub(crate) fn dots<S: pulp::Simd, const T: usize>(
    simd: S,
    v: &[f64],
    cols: [&[f64]; T],
) -> [f64; T] {
    debug_assert!(
        v.len().is_multiple_of(LANES),
        "dots: length not a multiple of LANES"
    );
    let lanes = S::F64_LANES;
    let regs = LANES / lanes;
    let (v, _) = S::as_simd_f64s(v);
    let cols: [&[S::f64s]; T] = std::array::from_fn(|t| &S::as_simd_f64s(cols[t]).0[..v.len()]);
    let zero = simd.splat_f64s(0.0);
    let mut acc = [[zero; LANES]; T];
    for (i, chunk) in v.chunks_exact(regs).enumerate() {
        for (k, &x) in chunk.iter().enumerate() {
            for t in 0..T {
                let y = cols[t][i * regs + k];
                acc[t][k] = simd.add_f64s(acc[t][k], simd.mul_f64s(x, y));
            }
        }
    }
    std::array::from_fn(|t| {
        let sums: &[f64] = pulp::bytemuck::cast_slice(&acc[t][..regs]);
        reduce(sums.try_into().expect("eight partial sums"))
    })
}

/// `dst ← dst − t·v`, element by element.
#[inline(always)]
pub(crate) fn sub_scaled(dst: &mut [f64], t: f64, v: &[f64]) {
    for (d, x) in dst.iter_mut().zip(v) {
        *d -= t * x;
    }
}

/// `dst ← dst·k`, element by element.
#[inline(always)]
pub(crate) fn scale(dst: &mut [f64], k: f64) {
    for d in dst {
        *d *= k;
    }
}

/// The Euclidean norm of `[x0, v…]` for a Householder reflector, `None` when `v` is exactly
/// zero (the reflector is the identity, whatever `x0`).
///
/// The plain `√(x0² + v·v)` is used when both sums are normal numbers; otherwise (underflow,
/// overflow, or a zero `v·v` that may be an underflow) the norm is computed on values divided
/// by the largest magnitude, as LAPACK's `dnrm2` does. NaN propagates.
#[inline(always)]
pub(crate) fn reflector_norm(x0: f64, v: &[f64]) -> Option<f64> {
    let sq = dot(v, v);
    if sq.is_nan() {
        return Some(f64::NAN);
    }
    let total = x0 * x0 + sq;
    if sq.is_normal() && total.is_normal() {
        return Some(total.sqrt());
    }
    let tail = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    if tail == 0.0 {
        return None;
    }
    let big = tail.max(x0.abs());
    let mut s = [0.0f64; LANES];
    let c = v.chunks_exact(LANES);
    let rest = c.remainder();
    for x in c {
        for l in 0..LANES {
            let q = x[l] / big;
            s[l] += q * q;
        }
    }
    for (l, x) in rest.iter().enumerate() {
        let q = x / big;
        s[l] += q * q;
    }
    let q0 = x0 / big;
    Some(big * (q0 * q0 + reduce(s)).sqrt())
}

/// A Householder reflector `H = I − τ·[1; v]·[1; v]ᵀ` with `H·[x0; x] = [α; 0]`: `v` is
/// overwritten with the reflector's tail `x / (x0 − α)`, and `(α, τ)` returned, `α =
/// −sign(x0)·‖[x0; x]‖` (so `x0 − α` never cancels) and `τ = (α − x0)/α`; `None` when `x` is
/// zero (`H = I`). LAPACK's `dlarfg` without its rescaling loop (the tail is multiplied by
/// `1/(x0 − α)`, or divided by `x0 − α` when that reciprocal overflows).
#[inline(always)]
pub(crate) fn reflector(x0: f64, v: &mut [f64]) -> Option<(f64, f64)> {
    let norm = reflector_norm(x0, v)?;
    let alpha = -norm.copysign(x0);
    let tau = (alpha - x0) / alpha;
    let d = x0 - alpha;
    let k = 1.0 / d;
    if k.is_finite() {
        scale(v, k);
    } else {
        // A subnormal `d`: its reciprocal overflows, the quotients do not.
        for x in v.iter_mut() {
            *x /= d;
        }
    }
    Some((alpha, tau))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The documented order, written out with indices.
    fn dot_by_index(a: &[f64], b: &[f64]) -> f64 {
        let n = a.len();
        let full = n / LANES * LANES;
        let mut s = [0.0f64; LANES];
        for i in 0..full {
            s[i % LANES] += a[i] * b[i];
        }
        for i in full..n {
            s[i - full] += a[i] * b[i];
        }
        ((s[0] + s[4]) + (s[2] + s[6])) + ((s[1] + s[5]) + (s[3] + s[7]))
    }

    #[test]
    fn dot_and_dots_follow_the_documented_order() {
        for n in 0..40 {
            let a: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin() * 1e3).collect();
            let b: Vec<f64> = (0..n).map(|i| (i as f64 * 1.3).cos() / 7.0).collect();
            let c: Vec<f64> = (0..n).map(|i| 1.0 / (i as f64 + 0.5)).collect();
            let want = dot_by_index(&a, &b);
            assert_eq!(dot(&a, &b).to_bits(), want.to_bits(), "n = {n}");
            if n % LANES == 0 {
                let [x, y] = dots(pulp::Scalar::new(), &a, [&b, &c]);
                assert_eq!(x.to_bits(), want.to_bits());
                assert_eq!(y.to_bits(), dot_by_index(&a, &c).to_bits());
            }
        }
    }

    #[test]
    fn reflectors_map_onto_the_first_axis() {
        for (x0, x) in [
            (3.0, vec![4.0]),
            (-1.0, vec![2.0, -2.0]),
            (0.0, vec![1e-200, 1e-200]),
            (1e200, vec![1e200, 1e200, 1e200]),
            (0.0, vec![5e-324]),
        ] {
            let mut v = x.clone();
            let (alpha, tau) = reflector(x0, &mut v).unwrap();
            let all: Vec<f64> = std::iter::once(x0).chain(x.iter().copied()).collect();
            let big = all.iter().fold(0.0f64, |a, t| a.max(t.abs()));
            let norm = big
                * all
                    .iter()
                    .map(|t| (t / big) * (t / big))
                    .sum::<f64>()
                    .sqrt();
            approx::assert_relative_eq!(alpha.abs(), norm, max_relative = 1e-14);
            // H·[x0; x] = [α; 0]: s = x0 + v·x, first entry x0 − τs, tail x − τs·v.
            let s = x0 + v.iter().zip(&x).map(|(a, b)| a * b).sum::<f64>();
            approx::assert_relative_eq!(x0 - tau * s, alpha, max_relative = 1e-14);
            for (xi, vi) in x.iter().zip(&v) {
                assert!((xi - tau * s * vi).abs() <= 1e-14 * alpha.abs());
            }
        }
        let mut zero = vec![0.0, -0.0];
        assert_eq!(reflector(2.0, &mut zero), None);
        let mut nan = vec![1.0, f64::NAN];
        assert!(reflector(1.0, &mut nan).unwrap().0.is_nan());
    }
}
