//! Least-squares weights of a multi-gene model (eq. 2 of the paper) from the Householder
//! triangle of `[1 G y]`, accumulated row block by row block, in memory that does not depend
//! on the number of rows.
//!
//! The model is `ŷ = θ0 + Σ θi·Gi` (eq. 1). Rows of `[1, G1 … Gn, y]` are merged into the
//! upper-triangular `R` of a Householder QR ([`linalg::Triangle`]: groups of rows merged by
//! reflections, `O((n+2)²)` memory, the same bits on every CPU). Everything the fit needs is
//! in `R`, no second pass over the data:
//!
//! - the first reflector maps the column of ones onto `R[0,0] = ±√m`, so `R[0,j] / R[0,0]` is
//!   the mean of column `j`, and rows `1..` of `R` are the triangle of the *centred* columns
//!   (the bias is removed by centring, as with an explicit column of ones);
//! - a column's raw norm is that of `R[0..=j, j]`, its centred norm `sⱼ` that of
//!   `R[1..=j, j]`: a column whose centred norm is at most [`CONSTANT_RTOL`] times its raw
//!   norm is constant and dropped;
//! - the centred, unit-scaled problem `min ‖X̃β − ỹ‖` (`x̃ⱼ = (Gⱼ − mean)/sⱼ`) has the same
//!   minimiser as `min ‖M·β − z‖` with `M` the kept columns of rows `1..` of `R` divided by
//!   their `sⱼ` and `z` the same rows of `y`'s column (`Q` is orthogonal). `M` is at most
//!   `(n+1) × n`: its column-pivoted QR ([`linalg::pivoted_qr`]) decides the rank on
//!   purpose, `|R_kk| > RANK_RTOL·|R_00|` ([`RANK_RTOL`]), and the trailing pivoted columns
//!   depend on the leading ones and get weight 0 (the basic solution of Golub & Van Loan,
//!   *Matrix Computations*, 4th ed., §5.5.6);
//! - `θⱼ = βⱼ / sⱼ`, `θ0 = mean(y) − Σ θⱼ·mean(Gⱼ)`, and the residual sum of squares is the
//!   squared norm of `z`'s entries from the rank on (after the pivoted QR's reflections), so
//!   the MSE needs no pass over the rows either.
//!
//! A Householder QR is backward stable: the weights are as accurate as those of a QR of the
//! whole centred matrix, also for nearly collinear genes, at one pass over the rows. On 24 000
//! rows and 8 genes it takes 12–13 ns per row of on-CPU time with AVX2 or AVX-512 and 21 ns at
//! the SSE2 baseline, against 50 ns (well conditioned) and 24 ns (near collinear) for the
//! earlier faer-based semi-normal equations and QR, whose QR needed the whole matrix in memory
//! (`docs/bench-records/2026-12-24-isa-independent-ls.md`).
//!
//! **Non-finite columns.** A NaN or an infinity in a gene column would poison the columns
//! after it in `R`; such a column gets weight 0 and the fit is made without it:
//! [`least_squares`] screens the columns first, [`BlockLeastSquares`] (rows arriving in
//! blocks, e.g. gene outputs evaluated block by block) notices it at the end and asks for the
//! rows once more without it. The result is the same bits either way.

use linalg::{Triangle, pivoted_qr, solve_upper};
use serde::{Deserialize, Serialize};

/// Relative tolerance of the rank decision: after centring and scaling every gene column to
/// unit norm, pivot `k` of the column-pivoted QR counts as independent when
/// `|R_kk| > RANK_RTOL·|R_00|`. A column whose component orthogonal to the earlier pivots is
/// smaller than this fraction of its own norm would get a weight amplified by more than
/// `1/RANK_RTOL`: such genes are numerical artefacts, not structure. The value sits well above
/// round-off for the data sizes of interest (`max(m, n)·ε ≈ 3e-12` for 12 000 rows) and far
/// below any collinearity worth keeping.
pub const RANK_RTOL: f64 = 1e-10;

/// Relative tolerance for a constant gene: a column whose centred norm is at most
/// `CONSTANT_RTOL` times its raw norm (or which is all zeros) carries no information beyond
/// the bias and is dropped.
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
    /// Mean squared one-step residual `mean((y − ŷ)²)` of the least-squares solution (from
    /// the triangle, see the module docs); `f64::INFINITY` when it cannot be computed
    /// (non-finite `y`, no rows, or sums that overflow).
    pub mse: f64,
    /// Indices of the gene columns that got weight 0, ascending: non-finite, constant, or
    /// linearly dependent on the kept ones.
    pub dropped: Vec<usize>,
}

impl LsFit {
    /// Every gene dropped, bias 0, infinite MSE.
    fn nothing(genes: usize) -> LsFit {
        LsFit {
            bias: 0.0,
            weights: vec![0.0; genes],
            rank: 0,
            mse: f64::INFINITY,
            dropped: (0..genes).collect(),
        }
    }
}

/// Least-squares bias and weights of `y ≈ θ0 + Σ θi·gene_columns[i]` (see the module docs).
///
/// Gene columns with a NaN or infinite entry, constant columns ([`CONSTANT_RTOL`]) and
/// columns dependent on the others ([`RANK_RTOL`]) get weight 0 and are listed in
/// [`LsFit::dropped`]. No weight is ever NaN or infinite. When `y` has a non-finite entry or
/// there are no rows, every gene is dropped, the bias is 0 and the MSE is infinite. The result
/// is bit for bit that of [`BlockLeastSquares`] fed the same rows in any blocks, on any CPU.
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
    for (i, c) in gene_columns.iter().enumerate() {
        assert_eq!(
            c.len(),
            m,
            "least_squares: gene column {i} has {} rows, y has {m}",
            c.len()
        );
    }
    let mut ls = BlockLeastSquares::new(gene_columns.len());
    // The columns [`BlockLeastSquares`] would find non-finite after a first pass.
    for (i, c) in gene_columns.iter().enumerate() {
        if !c.iter().all(|v| v.is_finite()) {
            ls.exclude(i);
        }
    }
    loop {
        ls.push_rows(gene_columns, y);
        if let Some(fit) = ls.finish() {
            return fit;
        }
    }
}

/// [`least_squares`] with the rows arriving in blocks, in `O(n²)` memory whatever their
/// number: push every block with [`BlockLeastSquares::push_rows`], then
/// [`BlockLeastSquares::finish`]. When a gene column turned out to hold a NaN or an infinity
/// (which poisons the triangle), `finish` returns `None` and the rows must be pushed again
/// from the first, without that gene ([`BlockLeastSquares::uses`] says which genes are still
/// read); this happens at most once per gene. The result is bit for bit that of
/// [`least_squares`] on the whole columns, whatever the blocks.
///
/// # Examples
/// ```
/// use mggp::{BlockLeastSquares, least_squares};
/// let x: Vec<f64> = (0..1000).map(|i| (i as f64 * 0.01).sin()).collect();
/// let mut bad: Vec<f64> = x.iter().map(|v| v * v).collect();
/// bad[700] = f64::NAN;
/// let y: Vec<f64> = x.iter().map(|v| 0.5 + 2.0 * v).collect();
/// let mut ls = BlockLeastSquares::new(2);
/// let fit = loop {
///     for lo in (0..1000).step_by(300) {
///         let hi = (lo + 300).min(1000);
///         ls.push_rows(&[&x[lo..hi], &bad[lo..hi]], &y[lo..hi]);
///     }
///     if let Some(fit) = ls.finish() {
///         break fit;
///     }
///     assert!(!ls.uses(1)); // pushed again without the NaN column
/// };
/// assert_eq!(fit, least_squares(&[&x, &bad], &y));
/// assert_eq!(fit.dropped, [1]);
/// assert!((fit.weights[0] - 2.0).abs() < 1e-12);
/// ```
#[derive(Clone, Debug)]
pub struct BlockLeastSquares {
    genes: usize,
    /// The genes still read, ascending: column `1 + p` of the triangle is gene `active[p]`.
    active: Vec<usize>,
    triangle: Triangle,
    /// Ones for the triangle's first column.
    ones: Vec<f64>,
}

impl BlockLeastSquares {
    /// Least squares on `genes` gene columns, no rows yet.
    pub fn new(genes: usize) -> BlockLeastSquares {
        BlockLeastSquares {
            genes,
            active: (0..genes).collect(),
            triangle: Triangle::new(genes + 2),
            ones: Vec::new(),
        }
    }

    /// The number of gene columns.
    pub fn genes(&self) -> usize {
        self.genes
    }

    /// Whether gene `gene`'s rows are still read ([`BlockLeastSquares::push_rows`] ignores
    /// the others, so they need not be computed).
    pub fn uses(&self, gene: usize) -> bool {
        self.active.binary_search(&gene).is_ok()
    }

    /// Rows pushed since the last restart.
    pub fn rows(&self) -> usize {
        self.triangle.rows()
    }

    /// Appends rows: `gene_blocks[i]` holds gene `i`'s outputs on them (ignored, and may be
    /// empty, for a gene no longer [used](BlockLeastSquares::uses)), `y` the target.
    ///
    /// # Panics
    /// If there is not one slice per gene, or a used gene's slice differs from `y` in length.
    #[track_caller]
    pub fn push_rows(&mut self, gene_blocks: &[&[f64]], y: &[f64]) {
        assert_eq!(
            gene_blocks.len(),
            self.genes,
            "push_rows: {} gene blocks for {} genes",
            gene_blocks.len(),
            self.genes
        );
        let len = y.len();
        if self.ones.len() < len {
            self.ones.resize(len, 1.0);
        }
        let mut cols: Vec<&[f64]> = Vec::with_capacity(self.active.len() + 2);
        cols.push(&self.ones[..len]);
        for &g in &self.active {
            assert_eq!(
                gene_blocks[g].len(),
                len,
                "push_rows: gene {g} has {} rows, y has {len}",
                gene_blocks[g].len()
            );
            cols.push(gene_blocks[g]);
        }
        cols.push(y);
        self.triangle.push_rows(&cols);
    }

    /// Stops reading gene `gene` and starts from no rows.
    fn exclude(&mut self, gene: usize) {
        if let Ok(p) = self.active.binary_search(&gene) {
            self.active.remove(p);
        }
        self.triangle = Triangle::new(self.active.len() + 2);
    }

    /// The fit of the rows pushed, or `None` when a gene column held a non-finite value (or
    /// its sums overflowed): then push every row again, from the first (the gene is no longer
    /// [used](BlockLeastSquares::uses)).
    pub fn finish(&mut self) -> Option<LsFit> {
        let m = self.triangle.rows();
        let w = self.triangle.width();
        let r = self.triangle.finish().to_vec();
        if m == 0 || !self.triangle.column_finite(w - 1) {
            return Some(LsFit::nothing(self.genes));
        }
        // Data with a NaN or an infinity: drop every such gene and start again.
        let bad: Vec<usize> = (0..self.active.len())
            .filter(|&p| !self.triangle.column_finite(1 + p))
            .map(|p| self.active[p])
            .collect();
        if !bad.is_empty() {
            for g in bad {
                self.exclude(g);
            }
            return None;
        }
        // Finite data whose sums overflowed (entries near f64::MAX): the first such column
        // poisons the ones after it, so drop it and start again.
        let column = |c: usize| &r[c * w..c * w + c + 1];
        if let Some(p) =
            (0..self.active.len()).find(|&p| !column(1 + p).iter().all(|v| v.is_finite()))
        {
            let g = self.active[p];
            self.exclude(g);
            return None;
        }
        if !column(w - 1).iter().all(|v| v.is_finite()) {
            return Some(LsFit::nothing(self.genes));
        }
        let fit = self.solve(&r, m);
        // The next rows start a new fit.
        self.triangle.clear();
        Some(fit)
    }

    /// The fit from the finite triangle `r` of `[1, active genes, y]` over `m` rows.
    fn solve(&self, r: &[f64], m: usize) -> LsFit {
        let w = self.triangle.width();
        let a = self.active.len();
        let r00 = r[0];
        let y_mean = r[(w - 1) * w] / r00;
        // (gene, mean, centred norm, triangle column) of every non-constant gene.
        let mut kept: Vec<(usize, f64, f64, usize)> = Vec::with_capacity(a);
        for (p, &g) in self.active.iter().enumerate() {
            let c = 1 + p;
            let col = &r[c * w..c * w + c + 1];
            let centred = norm(&col[1..]);
            if centred > CONSTANT_RTOL * norm(col) {
                kept.push((g, col[0] / r00, centred, c));
            }
        }
        // Rows 1..w of the triangle: the centred problem, `a + 1` rows.
        let rows = w - 1;
        let z0: Vec<f64> = r[(w - 1) * w + 1..w * w].to_vec();
        let (weights, rank, residual) = loop {
            let mut mat = vec![0.0; rows * kept.len()];
            for (q, &(_, _, s, c)) in kept.iter().enumerate() {
                for (dst, v) in mat[q * rows..(q + 1) * rows]
                    .iter_mut()
                    .zip(&r[c * w + 1..(c + 1) * w])
                {
                    *dst = v / s;
                }
            }
            let mut z = z0.clone();
            let perm = pivoted_qr(&mut mat, rows, kept.len(), Some(&mut z));
            let d0 = mat.first().map_or(0.0, |v| v.abs());
            let rank = (0..kept.len().min(rows))
                .take_while(|&j| {
                    let d = mat[j * rows + j].abs();
                    d.is_finite() && d > RANK_RTOL * d0
                })
                .count();
            let mut beta = z[..rank].to_vec();
            solve_upper(&mat, rows, rank, &mut beta);
            // A non-finite weight cannot come out of a well-decided rank, but never let one
            // through: its gene is dropped and the small problem solved again.
            let mut weights: Vec<(usize, f64)> = Vec::with_capacity(rank);
            let mut broken = None;
            for (j, b) in beta.iter().enumerate() {
                let q = perm[j];
                let t = b / kept[q].2;
                if t.is_finite() {
                    weights.push((q, t));
                } else {
                    broken = Some(q);
                    break;
                }
            }
            if let Some(q) = broken {
                kept.remove(q);
                continue;
            }
            let residual: f64 = z[rank..].iter().map(|v| v * v).sum();
            break (weights, rank, residual);
        };
        let mut out = vec![0.0; self.genes];
        let mut used = vec![false; self.genes];
        for &(q, t) in &weights {
            out[kept[q].0] = t;
            used[kept[q].0] = true;
        }
        let mut correction = 0.0;
        for &(g, mean, _, _) in &kept {
            if used[g] {
                correction += out[g] * mean;
            }
        }
        let bias_raw = y_mean - correction;
        let bias = if bias_raw.is_finite() { bias_raw } else { 0.0 };
        let mse = residual / m as f64;
        LsFit {
            bias,
            weights: out,
            rank,
            mse: if mse.is_finite() { mse } else { f64::INFINITY },
            dropped: (0..self.genes).filter(|&g| !used[g]).collect(),
        }
    }
}

/// Euclidean norm of a short vector, scaled by its largest magnitude when the plain sum of
/// squares overflows or underflows.
fn norm(v: &[f64]) -> f64 {
    let plain: f64 = v.iter().map(|x| x * x).sum();
    if plain.is_normal() {
        return plain.sqrt();
    }
    let big = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    if big == 0.0 || !big.is_finite() {
        return big;
    }
    big * v.iter().map(|x| (x / big) * (x / big)).sum::<f64>().sqrt()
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

    /// `mean((y − bias − Σ wᵢcᵢ)²)`: the MSE of given parameters, by a pass over the rows.
    fn residual_mse(cols: &[Vec<f64>], w: &[f64], bias: f64, y: &[f64]) -> f64 {
        let m = y.len();
        (0..m)
            .map(|r| y[r] - bias - cols.iter().zip(w).map(|(c, w)| w * c[r]).sum::<f64>())
            .map(|e| e * e)
            .sum::<f64>()
            / m as f64
    }

    /// Unit-norm centred columns whose conditioning is set by `eps` (column j mixes column
    /// j−1 with a fresh direction of weight `eps`).
    fn mixed_columns(seed: u64, n: usize, m: usize, eps: f64) -> Vec<Vec<f64>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut x: Vec<Vec<f64>> = Vec::with_capacity(n);
        for j in 0..n {
            let mut c: Vec<f64> = (0..m)
                .map(|r| {
                    let fresh: f64 = rng.random_range(-1.0..1.0);
                    if j == 0 {
                        fresh
                    } else {
                        x[j - 1][r] + eps * fresh
                    }
                })
                .collect();
            let mu = c.iter().sum::<f64>() / m as f64;
            c.iter_mut().for_each(|v| *v -= mu);
            let norm = c.iter().map(|v| v * v).sum::<f64>().sqrt();
            c.iter_mut().for_each(|v| *v /= norm);
            x.push(c);
        }
        x
    }

    fn bits(fit: &LsFit) -> (u64, Vec<u64>, usize, u64, Vec<usize>) {
        (
            fit.bias.to_bits(),
            fit.weights.iter().map(|w| w.to_bits()).collect(),
            fit.rank,
            fit.mse.to_bits(),
            fit.dropped.clone(),
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

        // The fitted values are those of faer's column-pivoted QR least squares on `[1 X]`
        // (an independent implementation), from well to badly conditioned genes, and the rank
        // is full whenever faer's pivots are well above the rank tolerance.
        #[test]
        fn fitted_values_match_faer(seed in any::<u64>(), n in 1usize..8, m in 20usize..300, log_eps in -7.0f64..0.0) {
            use faer::linalg::solvers::SolveLstsqCore;
            let x = mixed_columns(seed, n, m, 10f64.powf(log_eps));
            let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 1);
            let y: Vec<f64> = (0..m).map(|_| rng.random_range(-1.0..1.0)).collect();
            let fit = least_squares(&refs(&x), &y);
            let a = faer::Mat::<f64>::from_fn(m, n + 1, |r, j| if j == 0 { 1.0 } else { x[j - 1][r] });
            let mut rhs = faer::Mat::<f64>::from_fn(m, 1, |r, _| y[r]);
            let qr = a.col_piv_qr();
            qr.solve_lstsq_in_place_with_conj(faer::Conj::No, rhs.as_mut());
            let theirs: Vec<f64> = (0..m)
                .map(|r| rhs[(0, 0)] + (0..n).map(|j| x[j][r] * rhs[(j + 1, 0)]).sum::<f64>())
                .collect();
            let ours: Vec<f64> = (0..m)
                .map(|r| fit.bias + (0..n).map(|j| x[j][r] * fit.weights[j]).sum::<f64>())
                .collect();
            let ynorm = y.iter().map(|v| v * v).sum::<f64>().sqrt();
            let diff = ours.iter().zip(&theirs).map(|(p, q)| (p - q) * (p - q)).sum::<f64>().sqrt();
            // Two backward-stable solvers agree on the fitted values to about machine
            // precision times the condition number, which the chain of columns puts near
            // 1/eps (a fixed 1e-9 failed at eps ≈ 1e-7 by a factor of 1.3).
            let bound = 1e-12 + 64.0 * f64::EPSILON / 10f64.powf(log_eps);
            prop_assert!(diff <= bound * ynorm, "diff {diff} at eps 1e{log_eps}, bound {bound}");
            if log_eps > -5.0 {
                prop_assert_eq!(fit.rank, n);
            }
            // The MSE from the triangle is that of a pass over the rows.
            let mse = residual_mse(&x, &fit.weights, fit.bias, &y);
            prop_assert!((fit.mse - mse).abs() <= 1e-9 * mse, "{} vs {mse}", fit.mse);
        }

        // Blocks of any sizes, a NaN anywhere, at every SIMD level: the same bits.
        #[test]
        fn blocks_and_levels_give_the_same_bits(seed in any::<u64>(), n in 0usize..6, m in 0usize..700, cuts in prop::collection::vec(any::<usize>(), 0..6), nan in any::<Option<(usize, usize)>>()) {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut cols: Vec<Vec<f64>> = (0..n)
                .map(|_| (0..m).map(|_| rng.random_range(-3.0..3.0)).collect())
                .collect();
            if let Some((c, r)) = nan
                && n > 0
                && m > 0
            {
                cols[c % n][r % m] = f64::NAN;
            }
            let y: Vec<f64> = (0..m).map(|_| rng.random_range(-1.0..1.0)).collect();
            let whole = bits(&least_squares(&refs(&cols), &y));
            let mut bounds: Vec<usize> = cuts.iter().map(|c| c % (m + 1)).collect();
            bounds.extend([0, m]);
            bounds.sort_unstable();
            for level in linalg::SimdLevel::supported() {
                prop_assert_eq!(&bits(&linalg::with_simd_level(level, || least_squares(&refs(&cols), &y))), &whole);
                let mut ls = linalg::with_simd_level(level, || BlockLeastSquares::new(n));
                let fit = loop {
                    for b in bounds.windows(2) {
                        let blocks: Vec<&[f64]> = cols.iter().map(|c| &c[b[0]..b[1]]).collect();
                        ls.push_rows(&blocks, &y[b[0]..b[1]]);
                    }
                    if let Some(fit) = ls.finish() {
                        break fit;
                    }
                };
                prop_assert_eq!(&bits(&fit), &whole, "{}", level);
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
            let mse_ref = residual_mse(&cols, &reference[1..], reference[0], &y);
            prop_assert!((fit.mse - mse_ref).abs() <= 1e-9 * mse_ref);
        }

        #[test]
        fn weights_are_never_nan(seed in any::<u64>(), n in 0usize..6, m in 0usize..20) {
            // Small, degenerate, repeated and non-finite columns mixed together.
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut cols: Vec<Vec<f64>> = Vec::new();
            for _ in 0..n {
                let col = match rng.random_range(0..6) {
                    0 => vec![rng.random_range(-1.0..1.0); m],
                    1 if !cols.is_empty() => cols[0].iter().map(|v| v * 3.0).collect(),
                    2 => (0..m).map(|i| if i == 0 { f64::NAN } else { 1.0 }).collect(),
                    3 => (0..m).map(|_| rng.random_range(-1e150..1e150)).collect(),
                    4 => (0..m).map(|_| rng.random_range(-1.0..1.0) * f64::MAX).collect(),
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
        assert!(fit.mse < 1e-24, "{}", fit.mse);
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
        assert_relative_eq!(fit.bias, 3.0, max_relative = 1e-15);
        assert_relative_eq!(fit.mse, 3.5, max_relative = 1e-15);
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
        // Finite values whose squares overflow still fit (scaled, not dropped).
        let big: Vec<f64> = (0..30).map(|i| 1e200 * f64::from(i % 7)).collect();
        let y: Vec<f64> = big.iter().map(|v| 2.0 + v * 1e-200).collect();
        let fit = least_squares(&[&big], &y);
        assert_eq!(fit.rank, 1);
        assert_relative_eq!(fit.weights[0], 1e-200, max_relative = 1e-12);
    }

    #[test]
    #[should_panic(expected = "gene column 0 has 2 rows")]
    fn length_mismatch_panics() {
        let _ = least_squares(&[&[1.0, 2.0]], &[1.0, 2.0, 3.0]);
    }
}
