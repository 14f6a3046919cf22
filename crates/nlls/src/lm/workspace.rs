//! The reusable buffers of a solve and the blocked factorisation of tall Jacobians.

#[cfg(doc)]
use crate::LevenbergMarquardt;
use linalg::Triangle;
use rayon::prelude::*;

use crate::LeastSquaresProblem;
use crate::fd::{FdScratch, FiniteDifference};
use crate::trust::TrustScratch;

/// Rows per block of the blocked factorisation of a tall Jacobian ([`tall_blocks`]): a block
/// of 40 columns fits a core's cache.
pub(super) const BLOCK_ROWS: usize = 4096;

/// The number of row blocks a `m × n` Jacobian is factored in, `None` to factor it whole: a
/// Jacobian of at least four blocks' rows and at most `BLOCK_ROWS / 8` columns. Smaller
/// problems (every published test problem) keep the one Householder QR, bit for bit.
pub(super) fn tall_blocks(m: usize, n: usize) -> Option<usize> {
    (m >= 4 * BLOCK_ROWS && n < BLOCK_ROWS / 8).then_some(m / BLOCK_ROWS)
}

/// Every buffer one solve needs, allocated once: reuse it across solves of the same
/// dimensions with [`LevenbergMarquardt::minimize_with_workspace`].
pub struct Workspace {
    pub(crate) m: usize,
    pub(crate) n: usize,
    pub(super) k: usize,
    pub(crate) x: Vec<f64>,
    pub(crate) x_new: Vec<f64>,
    pub(crate) r: Vec<f64>,
    pub(crate) r_new: Vec<f64>,
    /// The Jacobian.
    pub(crate) jac: Vec<f64>,
    /// (Nielsen) the triangle of `[J r]`, `(n+1) × (n+1)` column-major: `R` in the first `n`
    /// columns, `Qᵀr` in the last.
    pub(super) rfac: Vec<f64>,
    /// The triangle the Jacobian is accumulated in (reused, so factoring allocates nothing).
    pub(super) triangle: Triangle,
    /// The damped step's triangle `[R, −Qᵀr; √(λD), 0]`, its start `[R, −Qᵀr]` and the
    /// rows `[√(λD), 0]` (`n + 1` columns of `n` rows).
    pub(super) damped: Triangle,
    pub(super) damped_start: Vec<f64>,
    pub(super) damping_rows: Vec<f64>,
    pub(super) g: Vec<f64>,
    pub(super) col_norm: Vec<f64>,
    /// The scaling: `diag(JᵀJ)` (Nielsen) or the column norms (trust region).
    pub(crate) diag: Vec<f64>,
    pub(super) h: Vec<f64>,
    pub(super) fd: FdScratch,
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

    /// Buffers for a problem of `num_residuals` rows given by row blocks: nothing of the
    /// rows' size (no residual vectors, no Jacobian, no finite-difference scratch).
    pub(super) fn for_blocks(num_residuals: usize, num_params: usize) -> Self {
        let mut ws = Workspace::new(0, num_params);
        ws.m = num_residuals;
        ws.k = num_residuals.min(num_params);
        ws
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
    pub(super) fn factor_jacobian(&mut self) {
        self.factor_jacobian_by(tall_blocks(self.m, self.n));
    }

    /// [`Self::factor_jacobian`] by `blocks` row blocks, or whole.
    pub(super) fn factor_jacobian_by(&mut self, blocks: Option<usize>) {
        let (m, n) = (self.m, self.n);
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
        self.gradient_from_triangle();
    }

    /// The gradient `g = Jᵀr = Rᵀ(Qᵀr)` from the triangle in `rfac`.
    pub(super) fn gradient_from_triangle(&mut self) {
        let (n, k) = (self.n, self.k);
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
    pub(super) fn solve_step(&mut self, lambda: f64) -> bool {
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
    pub(super) fn predicted_reduction(&self, lambda: f64) -> f64 {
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
pub(super) fn factor_by_blocks<'c>(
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
