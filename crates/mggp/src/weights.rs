//! Least-squares weights of a multi-gene model (eq. 2 of the paper): corrected semi-normal
//! equations when well conditioned, Householder QR on `faer` otherwise.
//!
//! The model is `ŷ = θ0 + Σ θi·Gi` (eq. 1). The bias column is removed by centring: with
//! `x̃i = (Gi − mean(Gi)) / si` (`si` the norm of the centred column) and `ỹ = y − mean(y)`,
//! the weights of the centred, unit-norm problem `min ‖X̃β − ỹ‖` give `θi = βi / si` and
//! `θ0 = mean(y) − Σ θi·mean(Gi)`, the same minimiser as the problem with an explicit column
//! of ones, but better conditioned and with rank decisions independent of column scale.
//!
//! Two solvers, one answer. The fast path forms the Gram matrix `X̃ᵀX̃` of the unit columns
//! (one matrix product), factors it by Cholesky and solves the *corrected* semi-normal
//! equations: two residual corrections bring the solution to the accuracy of a QR solution
//! while `X̃` is well conditioned (Björck 1996, §2.6.5). It is used only when every
//! diagonal entry of the Cholesky factor (the norm of a unit column's part orthogonal to the
//! columns before it) is at least [`SEMI_NORMAL_MIN_DIAG`]; otherwise faer's column-pivoted
//! Householder QR of `X̃` solves the problem. On 24 000 rows and 8 genes the fast path takes
//! 1.0 ms against 5.6 ms for the QR path (3.5 ms for nearly collinear genes), which matters
//! because every new individual of every generation needs it.
//!
//! Rank deficiency is decided on purpose, not left to round-off: in the Householder path,
//! faer's column-pivoted QR does not truncate, so the numerical rank is the number of leading
//! diagonal entries of `R` with `|R_kk| > RANK_RTOL·|R_00|` ([`RANK_RTOL`]); the trailing
//! pivoted columns depend on the leading ones and get weight 0.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::householder;
use faer::{Conj, Mat, Par};
use serde::{Deserialize, Serialize};

/// Relative tolerance of the rank decision: after centring and scaling every gene column to
/// unit norm, pivot `k` of the column-pivoted QR (the robust path) counts as independent when
/// `|R_kk| > RANK_RTOL·|R_00|`. A column whose component orthogonal to the earlier pivots is
/// smaller than this fraction of its own norm would get a weight amplified by more than
/// `1/RANK_RTOL`: such genes are numerical artefacts, not structure. The value sits well above
/// round-off for the data sizes of interest (`max(m, n)·ε ≈ 3e-12` for 12 000 rows) and far
/// below any collinearity worth keeping.
pub const RANK_RTOL: f64 = 1e-10;

/// Smallest diagonal entry of the Cholesky factor of the unit-column Gram matrix for which
/// [`least_squares`] uses the semi-normal equations: below it (a column whose part orthogonal
/// to the earlier ones is under 1e-5 of its norm, i.e. a condition number above about 1e5)
/// the Gram matrix has lost too many digits and the Householder QR decides instead.
pub const SEMI_NORMAL_MIN_DIAG: f64 = 1e-5;

/// Relative tolerance for a constant gene: a column whose centred norm is at most
/// `CONSTANT_RTOL` times its raw norm (or which is all zeros) carries no information beyond
/// the bias and is dropped before the QR.
pub const CONSTANT_RTOL: f64 = 1e-12;

/// The result of [`least_squares`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LsFit {
    /// The bias θ0.
    pub bias: f64,
    /// One weight per gene column, aligned with the input; 0 for every dropped column.
    /// Always finite.
    pub weights: Vec<f64>,
    /// Numerical rank of the centred gene matrix (the number of genes kept).
    pub rank: usize,
    /// Mean squared one-step residual `mean((y − ŷ)²)`; `f64::INFINITY` when it cannot be
    /// computed (non-finite `y`, no rows, or an overflowing prediction).
    pub mse: f64,
    /// Indices of the gene columns that got weight 0, ascending: non-finite, constant, or
    /// linearly dependent on the kept ones.
    pub dropped: Vec<usize>,
}

/// Least-squares bias and weights of `y ≈ θ0 + Σ θi·gene_columns[i]` (see the module docs for
/// the two solvers).
///
/// Gene columns with a NaN or infinite entry, constant columns ([`CONSTANT_RTOL`]) and
/// columns dependent on the others ([`RANK_RTOL`]) get weight 0 and are listed in
/// [`LsFit::dropped`]. No weight is ever NaN or infinite. When `y` has a non-finite entry or
/// there are no rows, every gene is dropped, the bias is 0 and the MSE is infinite. Faer runs
/// sequentially here: callers parallelise over individuals.
///
/// # Panics
/// If a gene column's length differs from `y.len()`.
///
/// # Examples
/// ```
/// use mggp::least_squares;
/// let x: Vec<f64> = (0..20).map(|i| i as f64 / 10.0).collect();
/// let x2: Vec<f64> = x.iter().map(|v| v * v).collect();
/// let twice: Vec<f64> = x.iter().map(|v| 2.0 * v).collect(); // collinear with `x`
/// let y: Vec<f64> = x.iter().map(|v| 1.0 + 3.0 * v - 0.5 * v * v).collect();
/// let fit = least_squares(&[&x, &x2, &twice], &y);
/// assert_eq!(fit.rank, 2);
/// assert_eq!(fit.dropped.len(), 1);
/// assert!((fit.bias - 1.0).abs() < 1e-10);
/// assert!(fit.mse < 1e-20);
/// ```
#[track_caller]
pub fn least_squares(gene_columns: &[&[f64]], y: &[f64]) -> LsFit {
    let m = y.len();
    let n = gene_columns.len();
    for (i, c) in gene_columns.iter().enumerate() {
        assert_eq!(
            c.len(),
            m,
            "least_squares: gene column {i} has {} rows, y has {m}",
            c.len()
        );
    }
    let all_dropped = || LsFit {
        bias: 0.0,
        weights: vec![0.0; n],
        rank: 0,
        mse: f64::INFINITY,
        dropped: (0..n).collect(),
    };
    if m == 0 || !y.iter().all(|v| v.is_finite()) {
        return all_dropped();
    }
    let y_mean = mean(y);
    if !y_mean.is_finite() {
        return all_dropped();
    }

    // Screen columns: finite and not constant. `kept` holds (column, mean, scale).
    let mut kept: Vec<(usize, f64, f64)> = Vec::with_capacity(n);
    for (i, c) in gene_columns.iter().enumerate() {
        if let Some((mu, centred, raw)) = moments(c)
            && centred > CONSTANT_RTOL * raw
        {
            kept.push((i, mu, centred));
        }
    }

    let mut weights = vec![0.0; n];
    let mut used = vec![false; n];
    if !kept.is_empty() {
        let mut x = Mat::<f64>::zeros(m, kept.len());
        for (j, &(i, mu, s)) in kept.iter().enumerate() {
            let inv = 1.0 / s;
            for (dst, v) in x.col_as_slice_mut(j).iter_mut().zip(gene_columns[i].iter()) {
                *dst = (v - mu) * inv;
            }
        }
        let yc: Vec<f64> = y.iter().map(|v| v - y_mean).collect();
        let beta = semi_normal(&x, &yc).unwrap_or_else(|| householder(&x, &yc));
        for (&(i, _, s), b) in kept.iter().zip(&beta) {
            let Some(b) = b else { continue };
            let w = b / s;
            // A non-finite weight cannot come out of a well-decided rank, but never let one
            // through: the gene is dropped instead.
            if w.is_finite() {
                weights[i] = w;
                used[i] = true;
            }
        }
    }
    let bias_raw = y_mean - kept.iter().map(|&(i, mu, _)| weights[i] * mu).sum::<f64>();
    let bias = if bias_raw.is_finite() { bias_raw } else { 0.0 };
    let dropped: Vec<usize> = (0..n).filter(|&i| !used[i]).collect();
    let rank = n - dropped.len();
    let mse = residual_mse(gene_columns, &weights, bias, y);
    LsFit {
        bias,
        weights,
        rank,
        mse,
        dropped,
    }
}

/// The fast path: corrected semi-normal equations (Björck, *Numerical Methods for Least
/// Squares Problems*, §2.6.5). `R` is the Cholesky factor of the Gram matrix `X̃ᵀX̃`; the
/// solution of `RᵀR β = X̃ᵀỹ` is corrected twice with the residual (`RᵀR δ = X̃ᵀ(ỹ − X̃β)`),
/// which brings it to the accuracy of a QR solution while `X̃` is well conditioned. `None`
/// (use [`householder`]) when a diagonal entry of `R`, the norm of a unit column's part
/// orthogonal to the columns before it, falls below [`SEMI_NORMAL_MIN_DIAG`]: then the
/// problem is too ill-conditioned for the Gram matrix, or rank-deficient.
fn semi_normal(x: &Mat<f64>, y: &[f64]) -> Option<Vec<Option<f64>>> {
    let k = x.ncols();
    let gram = x.transpose() * x;
    // Cholesky, upper: gram = RᵀR, stored row-major in `r`.
    let mut r = vec![0.0; k * k];
    for j in 0..k {
        let mut d = gram[(j, j)];
        for p in 0..j {
            d -= r[p * k + j] * r[p * k + j];
        }
        if !(d.is_finite() && d > SEMI_NORMAL_MIN_DIAG * SEMI_NORMAL_MIN_DIAG) {
            return None;
        }
        let d = d.sqrt();
        r[j * k + j] = d;
        for c in j + 1..k {
            let mut v = gram[(j, c)];
            for p in 0..j {
                v -= r[p * k + j] * r[p * k + c];
            }
            r[j * k + c] = v / d;
        }
    }
    let solve = |rhs: &mut [f64]| {
        // Rᵀ z = rhs, then R β = z.
        for i in 0..k {
            let mut v = rhs[i];
            for p in 0..i {
                v -= r[p * k + i] * rhs[p];
            }
            rhs[i] = v / r[i * k + i];
        }
        for i in (0..k).rev() {
            let mut v = rhs[i];
            for c in i + 1..k {
                v -= r[i * k + c] * rhs[c];
            }
            rhs[i] = v / r[i * k + i];
        }
    };
    let xt_times = |v: &[f64]| -> Vec<f64> {
        (0..k)
            .map(|j| x.col_as_slice(j).iter().zip(v).map(|(a, b)| a * b).sum())
            .collect()
    };
    let mut beta = xt_times(y);
    solve(&mut beta);
    let mut resid = vec![0.0; y.len()];
    for _ in 0..2 {
        resid.copy_from_slice(y);
        for (j, b) in beta.iter().enumerate() {
            for (e, v) in resid.iter_mut().zip(x.col_as_slice(j)) {
                *e -= b * v;
            }
        }
        let mut delta = xt_times(&resid);
        solve(&mut delta);
        for (b, d) in beta.iter_mut().zip(&delta) {
            *b += d;
        }
    }
    beta.iter()
        .all(|b| b.is_finite())
        .then(|| beta.into_iter().map(Some).collect())
}

/// The robust path: column-pivoted Householder QR of `X̃` (`X̃·P = Q·R`, pivots in
/// non-increasing order of the remaining column norms). The numerical rank is the number of
/// leading diagonal entries with `|R_kk| > RANK_RTOL·|R_00|`; the trailing pivoted columns
/// depend on the leading ones and get `None` (the "basic" solution of Golub & Van Loan,
/// *Matrix Computations*, 4th ed., §5.5.6).
fn householder(x: &Mat<f64>, y: &[f64]) -> Vec<Option<f64>> {
    let (m, k) = (x.nrows(), x.ncols());
    let mut out = vec![None; k];
    let qr = x.col_piv_qr();
    let r = qr.thin_R();
    let size = m.min(k);
    let r00 = r[(0, 0)].abs();
    let rank = (0..size)
        .take_while(|&j| {
            let d = r[(j, j)].abs();
            d.is_finite() && d > RANK_RTOL * r00
        })
        .count();
    if rank == 0 {
        return out;
    }
    // z = Qᵀ·ỹ, then back substitution on the leading rank×rank block of R.
    let mut z = Mat::<f64>::from_fn(m, 1, |i, _| y[i]);
    let block = qr.Q_coeff().nrows();
    let mut buf = MemBuffer::new(
        householder::apply_block_householder_sequence_transpose_on_the_left_in_place_scratch::<f64>(
            m, block, 1,
        ),
    );
    householder::apply_block_householder_sequence_transpose_on_the_left_in_place_with_conj(
        qr.Q_basis(),
        qr.Q_coeff(),
        Conj::No,
        z.as_mut(),
        Par::Seq,
        MemStack::new(&mut buf),
    );
    let mut beta = vec![0.0; rank];
    for row in (0..rank).rev() {
        let mut acc = z[(row, 0)];
        for (j, b) in beta.iter().enumerate().skip(row + 1) {
            acc -= r[(row, j)] * b;
        }
        beta[row] = acc / r[(row, row)];
    }
    let (forward, _) = qr.P().arrays();
    for (j, b) in beta.into_iter().enumerate() {
        out[forward[j]] = Some(b);
    }
    out
}

/// `mean((y − bias − Σ wi·ci)²)`, or `f64::INFINITY` when not finite.
fn residual_mse(columns: &[&[f64]], weights: &[f64], bias: f64, y: &[f64]) -> f64 {
    // Column by column into a residual buffer: contiguous, vectorisable passes.
    let mut r: Vec<f64> = y.iter().map(|v| v - bias).collect();
    for (c, &w) in columns.iter().zip(weights) {
        // Dropped columns may hold NaN; their weight is exactly zero, skip them.
        if w.to_bits() != 0 {
            for (ri, ci) in r.iter_mut().zip(c.iter()) {
                *ri -= w * ci;
            }
        }
    }
    let mse = r.iter().map(|e| e * e).sum::<f64>() / y.len() as f64;
    if mse.is_finite() { mse } else { f64::INFINITY }
}

/// `(mean, centred norm, raw norm)` of a column in one pass when that is accurate, `None`
/// when the column has a non-finite entry. The one-pass centred norm `√(Σv² − m·mean²)` loses
/// digits when the column is nearly constant, which is exactly when the constant test needs
/// them; then (and on overflow) it is recomputed in two passes.
fn moments(c: &[f64]) -> Option<(f64, f64, f64)> {
    let (mut sum, mut sq) = (0.0f64, 0.0f64);
    for &v in c {
        sum += v;
        sq += v * v;
    }
    if !sum.is_finite() || !sq.is_finite() {
        if !c.iter().all(|v| v.is_finite()) {
            return None;
        }
        // Finite entries whose sums overflow: the scaled two-pass path.
        let mu = mean(c);
        let raw = stable_norm(c.iter().copied());
        let centred = stable_norm(c.iter().map(|v| v - mu));
        return (mu.is_finite() && centred.is_finite()).then_some((mu, centred, raw));
    }
    let mf = c.len() as f64;
    let mu = sum / mf;
    let one_pass = (sq - mf * mu * mu).max(0.0);
    // Relative cancellation error is about ε·Σv²/centred²: trust it above 1e-6 of Σv².
    let centred = if one_pass > 1e-6 * sq && sq > f64::MIN_POSITIVE {
        one_pass.sqrt()
    } else {
        stable_norm(c.iter().map(|v| v - mu))
    };
    let raw = if sq > f64::MIN_POSITIVE {
        sq.sqrt()
    } else {
        stable_norm(c.iter().copied())
    };
    Some((mu, centred, raw))
}

/// Arithmetic mean; when the plain sum overflows, recomputed on values scaled by the
/// largest magnitude.
fn mean(v: &[f64]) -> f64 {
    let plain = v.iter().sum::<f64>() / v.len() as f64;
    if plain.is_finite() {
        return plain;
    }
    let scale = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    if !scale.is_finite() {
        return f64::NAN;
    }
    scale * (v.iter().map(|x| x / scale).sum::<f64>() / v.len() as f64)
}

/// Euclidean norm; when the plain sum of squares overflows or underflows to zero, recomputed
/// with scaling by the largest magnitude.
fn stable_norm(v: impl Iterator<Item = f64> + Clone) -> f64 {
    let plain = v.clone().map(|x| x * x).sum::<f64>();
    if plain.is_finite() && plain > f64::MIN_POSITIVE {
        return plain.sqrt();
    }
    let scale = v.clone().fold(0.0f64, |a, x| a.max(x.abs()));
    if scale == 0.0 || !scale.is_finite() {
        return scale;
    }
    scale * v.map(|x| (x / scale) * (x / scale)).sum::<f64>().sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Independent reference: normal equations of `[1 X]` solved by Gaussian elimination
    /// with partial pivoting (fine for the well-conditioned data used here).
    #[allow(clippy::needless_range_loop)] // textbook index form, kept obviously correct
    fn dense_solve(cols: &[Vec<f64>], y: &[f64]) -> Vec<f64> {
        let m = y.len();
        let p = cols.len() + 1;
        let a = |r: usize, j: usize| if j == 0 { 1.0 } else { cols[j - 1][r] };
        let mut g = vec![vec![0.0; p + 1]; p];
        for (i, gi) in g.iter_mut().enumerate() {
            for j in 0..p {
                gi[j] = (0..m).map(|r| a(r, i) * a(r, j)).sum();
            }
            gi[p] = (0..m).map(|r| a(r, i) * y[r]).sum();
        }
        for k in 0..p {
            let piv = (k..p)
                .max_by(|&x, &z| g[x][k].abs().total_cmp(&g[z][k].abs()))
                .unwrap();
            g.swap(k, piv);
            for i in k + 1..p {
                let f = g[i][k] / g[k][k];
                for j in k..=p {
                    g[i][j] -= f * g[k][j];
                }
            }
        }
        let mut x = vec![0.0; p];
        for k in (0..p).rev() {
            let s: f64 = (k + 1..p).map(|j| g[k][j] * x[j]).sum();
            x[k] = (g[k][p] - s) / g[k][k];
        }
        x
    }

    fn refs(cols: &[Vec<f64>]) -> Vec<&[f64]> {
        cols.iter().map(Vec::as_slice).collect()
    }

    /// Unit-norm centred columns whose conditioning is set by `eps` (column j mixes column
    /// j−1 with a fresh direction of weight `eps`).
    fn mixed_columns(seed: u64, n: usize, m: usize, eps: f64) -> Mat<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut x = Mat::<f64>::zeros(m, n);
        for j in 0..n {
            for r in 0..m {
                let fresh: f64 = rng.random_range(-1.0..1.0);
                x[(r, j)] = if j == 0 {
                    fresh
                } else {
                    x[(r, j - 1)] + eps * fresh
                };
            }
            let c = x.col_as_slice_mut(j);
            let mu = c.iter().sum::<f64>() / m as f64;
            c.iter_mut().for_each(|v| *v -= mu);
            let norm = c.iter().map(|v| v * v).sum::<f64>().sqrt();
            c.iter_mut().for_each(|v| *v /= norm);
        }
        x
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

        // The semi-normal fast path gives the Householder solution (fitted values to 1e-10
        // of ‖y‖) whenever it accepts a problem, from well to badly conditioned.
        #[test]
        fn semi_normal_equations_match_householder(seed in any::<u64>(), n in 1usize..8, m in 20usize..300, log_eps in -7.0f64..0.0) {
            let x = mixed_columns(seed, n, m, 10f64.powf(log_eps));
            let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 1);
            let y: Vec<f64> = (0..m).map(|_| rng.random_range(-1.0..1.0)).collect();
            let slow = householder(&x, &y);
            if let Some(fast) = semi_normal(&x, &y) {
                let fitted = |b: &[Option<f64>]| -> Vec<f64> {
                    (0..m).map(|r| (0..n).map(|j| x[(r, j)] * b[j].unwrap_or(0.0)).sum()).collect()
                };
                let (a, b) = (fitted(&fast), fitted(&slow));
                let ynorm = y.iter().map(|v| v * v).sum::<f64>().sqrt();
                let diff = a.iter().zip(&b).map(|(p, q)| (p - q) * (p - q)).sum::<f64>().sqrt();
                prop_assert!(diff <= 1e-10 * ynorm, "diff {diff} at eps 1e{log_eps}");
                prop_assert!(slow.iter().all(Option::is_some));
            }
            // Conditioning beyond the threshold always goes to Householder.
            if log_eps < -6.5 && n > 1 {
                prop_assert!(semi_normal(&x, &y).is_none());
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]
        #[test]
        fn matches_dense_solve_on_well_conditioned_data(seed in any::<u64>(), n in 1usize..7, m in 30usize..120) {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let cols: Vec<Vec<f64>> = (0..n)
                .map(|_| (0..m).map(|_| rng.random_range(-3.0..3.0)).collect())
                .collect();
            let y: Vec<f64> = (0..m).map(|_| rng.random_range(-10.0..10.0)).collect();
            let fit = least_squares(&refs(&cols), &y);
            let reference = dense_solve(&cols, &y);
            prop_assert_eq!(fit.rank, n);
            prop_assert!(fit.dropped.is_empty());
            prop_assert!((fit.bias - reference[0]).abs() < 1e-8 * (1.0 + reference[0].abs()));
            for (w, r) in fit.weights.iter().zip(&reference[1..]) {
                prop_assert!((w - r).abs() < 1e-8 * (1.0 + r.abs()), "{} vs {}", w, r);
            }
            // The MSE is the residual of the reference solution too.
            let mse_ref = residual_mse(&refs(&cols), &reference[1..], reference[0], &y);
            prop_assert!((fit.mse - mse_ref).abs() <= 1e-9 * mse_ref);
        }

        #[test]
        fn weights_are_never_nan(seed in any::<u64>(), n in 0usize..6, m in 0usize..20) {
            // Small, degenerate, repeated and non-finite columns mixed together.
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut cols: Vec<Vec<f64>> = Vec::new();
            for _ in 0..n {
                let col = match rng.random_range(0..5) {
                    0 => vec![rng.random_range(-1.0..1.0); m],
                    1 if !cols.is_empty() => cols[0].iter().map(|v| v * 3.0).collect(),
                    2 => (0..m).map(|i| if i == 0 { f64::NAN } else { 1.0 }).collect(),
                    3 => (0..m).map(|_| rng.random_range(-1e150..1e150)).collect(),
                    _ => (0..m).map(|_| rng.random_range(-1.0..1.0)).collect(),
                };
                cols.push(col);
            }
            let y: Vec<f64> = (0..m).map(|_| rng.random_range(-1.0..1.0)).collect();
            let fit = least_squares(&refs(&cols), &y);
            prop_assert!(fit.bias.is_finite());
            prop_assert!(fit.weights.iter().all(|w| w.is_finite()));
            prop_assert_eq!(fit.weights.len(), n);
            prop_assert_eq!(fit.rank + fit.dropped.len(), n);
            prop_assert!(!fit.mse.is_nan());
            for &d in &fit.dropped {
                prop_assert_eq!(fit.weights[d].to_bits(), 0);
            }
        }
    }

    #[test]
    fn exact_fit_recovers_coefficients() {
        let x: Vec<f64> = (0..50).map(|i| f64::from(i) * 0.1 - 2.0).collect();
        let cols = vec![
            x.iter().map(|v| v * v * v).collect::<Vec<_>>(),
            x.iter().map(|v| v * v).collect(),
            x.clone(),
        ];
        let y: Vec<f64> = x.iter().map(|v| v * v * v + v * v + v - 0.5).collect();
        let fit = least_squares(&refs(&cols), &y);
        assert_relative_eq!(fit.bias, -0.5, epsilon = 1e-10);
        for w in &fit.weights {
            assert_relative_eq!(*w, 1.0, epsilon = 1e-10);
        }
        assert!(fit.mse < 1e-24);
    }

    #[test]
    fn collinear_constant_and_nonfinite_columns_are_dropped() {
        let x: Vec<f64> = (0..40).map(|i| f64::from(i).sin()).collect();
        let z: Vec<f64> = (0..40).map(|i| f64::from(i).cos()).collect();
        let combo: Vec<f64> = x.iter().zip(&z).map(|(a, b)| 2.0 * a - b).collect();
        let constant = vec![4.2; 40];
        let mut nan = x.clone();
        nan[7] = f64::NAN;
        let mut inf = z.clone();
        inf[3] = f64::INFINITY;
        let y: Vec<f64> = x.iter().zip(&z).map(|(a, b)| 1.0 + a + 0.5 * b).collect();
        let cols = vec![x.clone(), constant, z.clone(), nan, combo, inf];
        let fit = least_squares(&refs(&cols), &y);
        assert_eq!(fit.rank, 2);
        // Exactly one of {x, z, combo} is dependent; the others are surely dropped.
        assert_eq!(fit.dropped.len(), 4);
        assert!(fit.dropped.contains(&1) && fit.dropped.contains(&3) && fit.dropped.contains(&5));
        assert!(fit.mse < 1e-24, "mse {}", fit.mse);
    }

    #[test]
    fn degenerate_inputs() {
        // No genes: the bias is the mean and the MSE the variance.
        let y = [1.0, 2.0, 3.0, 6.0];
        let fit = least_squares(&[], &y);
        assert_relative_eq!(fit.bias, 3.0);
        assert_relative_eq!(fit.mse, 3.5);
        // Non-finite target: everything dropped, infinite MSE, finite parameters.
        let x = [1.0, 2.0, 3.0, 4.0];
        let fit = least_squares(&[&x], &[1.0, f64::NAN, 2.0, 3.0]);
        assert_eq!(fit.dropped, [0]);
        assert!(fit.mse.is_infinite());
        assert_eq!(fit.bias.to_bits(), 0.0f64.to_bits());
        // No rows.
        let fit = least_squares(&[&[]], &[]);
        assert_eq!(fit.dropped, [0]);
        assert!(fit.mse.is_infinite());
        // More genes than rows: rank limited by the rows (minus one for the bias).
        let a = [1.0, 2.0, 4.0];
        let b = [0.0, 1.0, -1.0];
        let c = [5.0, 1.0, 2.0];
        let fit = least_squares(&[&a, &b, &c], &[1.0, 0.0, 2.0]);
        assert_eq!(fit.rank, 2);
        assert!(fit.mse < 1e-20);
    }

    #[test]
    #[should_panic(expected = "gene column 0 has 2 rows")]
    fn length_mismatch_panics() {
        let _ = least_squares(&[&[1.0, 2.0]], &[1.0, 2.0, 3.0]);
    }
}
