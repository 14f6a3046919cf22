//! Parameter covariance and standard errors at a least-squares solution.
//!
//! The asymptotic covariance of the estimate is `σ²·(JᵀJ)⁻¹` with `σ² = Σrᵢ²/(m − rank)`
//! (e.g. Seber & Wild, *Nonlinear Regression*, 1989, §2.1; with the crate's cost
//! `F = ½Σr²` that is `σ² = 2F/(m − rank)`). It is computed from a column-pivoted QR of the
//! column-normalised Jacobian `J·S`, `S = diag(1/‖Jⱼ‖)`, so the rank decision does not
//! depend on the parameters' units: `(JᵀJ)⁻¹ = S·R₁₁⁻¹R₁₁⁻ᵀ·S` on the identifiable columns,
//! with `R₁₁⁻¹` from triangular solves (no general inverse). The QR is done in two steps,
//! both with one fixed order of operations (the same bits on every CPU): the Householder
//! triangle of `J·S` accumulated by rows ([`linalg::Triangle`], no copy of `J`), then the
//! column-pivoted QR of that `n × n` triangle ([`linalg::pivoted_qr`]), which is the
//! pivoted QR of `J·S` since `Q` is orthogonal.
//!
//! A column whose pivot `|Rᵢᵢ|` is at most [`RANK_TOLERANCE`]·`|R₀₀|` is dependent on the
//! others: its parameter is not identifiable, its variance is reported as `+∞` and its
//! covariances with the other parameters as NaN.

use crate::fd::{FdScratch, FiniteDifference};
use crate::lm::half_squared_norm;
use crate::problem::check_dimensions;
use crate::{LeastSquaresProblem, NllsError};

/// Relative pivot size below which a normalised Jacobian column counts as dependent. Above
/// the ~1e-11 relative error of central differences, so exact dependence is recognised.
pub const RANK_TOLERANCE: f64 = 1e-9;

/// Covariance and standard errors of the parameters at a solution.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct Statistics {
    /// Numerical rank of the Jacobian; `rank < n` means some parameters are not identifiable.
    pub rank: usize,
    /// Indices of the parameters whose Jacobian columns depend on the others (empty at full
    /// rank), ascending.
    pub dependent: Vec<usize>,
    /// `m − rank`.
    pub degrees_of_freedom: usize,
    /// Residual variance `σ² = Σrᵢ²/(m − rank)`.
    pub sigma2: f64,
    /// `σ²·(JᵀJ)⁻¹`, column-major `n × n`; rows and columns of dependent parameters are NaN
    /// except their diagonal, which is `+∞`.
    pub covariance: Vec<f64>,
    /// Square roots of the covariance diagonal (`+∞` for dependent parameters).
    pub standard_errors: Vec<f64>,
}

impl Statistics {
    /// Number of parameters.
    pub fn num_params(&self) -> usize {
        self.standard_errors.len()
    }

    /// Covariance of parameters `i` and `j`.
    ///
    /// # Panics
    ///
    /// If `i` or `j` is not below [`Statistics::num_params`].
    #[track_caller]
    pub fn covariance_of(&self, i: usize, j: usize) -> f64 {
        let n = self.num_params();
        assert!(
            i < n && j < n,
            "covariance_of({i}, {j}) with {n} parameters"
        );
        self.covariance[j * n + i]
    }
}

/// Statistics of `problem` at `params`: residuals and a Jacobian (analytic if provided,
/// otherwise central differences, more accurate than the forward ones a solve may use).
///
/// # Errors
///
/// [`NllsError`] for empty problems, a wrong `params.len()`, non-finite parameters or
/// residuals, or no degrees of freedom (`m ≤ rank`).
///
/// # Examples
///
/// ```
/// use nlls::{FnProblem, statistics};
/// // A straight line y = a + b·t through four points: compare with the textbook formula.
/// let t = [0.0, 1.0, 2.0, 3.0];
/// let y = [0.1, 0.9, 2.1, 2.9];
/// let problem = FnProblem::new(2, 4, |p: &[f64], r: &mut [f64]| {
///     for i in 0..4 { r[i] = p[0] + p[1] * t[i] - y[i]; }
/// });
/// let s = statistics(&problem, &[0.06, 0.96])?;
/// // Var(b) = σ² / Σ(t - t̄)², σ² = SSE/(4 - 2).
/// let sse: f64 = (0..4).map(|i| (0.06 + 0.96 * t[i] - y[i]).powi(2)).sum();
/// let var_b = sse / 2.0 / 5.0;
/// assert!((s.standard_errors[1] - var_b.sqrt()).abs() < 1e-6);
/// # Ok::<(), nlls::NllsError>(())
/// ```
pub fn statistics<P>(problem: &P, params: &[f64]) -> Result<Statistics, NllsError>
where
    P: LeastSquaresProblem + Sync + ?Sized,
{
    let (m, n) = check_dimensions(problem, params)?;
    let mut r = vec![0.0; m];
    problem.residuals(params, &mut r);
    if let Some(index) = r.iter().position(|v| !v.is_finite()) {
        return Err(NllsError::NonFiniteStart {
            index,
            value: r[index],
        });
    }
    let mut jac = vec![0.0; m * n];
    if !(problem.jacobian(params, &mut jac) && jac.iter().all(|v| v.is_finite())) {
        let kind = FiniteDifference::Central;
        FdScratch::new(m, n, kind).jacobian(problem, params, &r, kind, false, 0.0, &mut jac);
    }
    statistics_from_jacobian(&jac, m, n, 2.0 * half_squared_norm(&r))
}

/// Statistics from a Jacobian (column-major `m × n`) and the residual sum of squares
/// `Σrᵢ²` at the solution.
///
/// # Errors
///
/// [`NllsError::NoDegreesOfFreedom`] when `m ≤ rank`.
///
/// # Panics
///
/// If `jac.len() != m*n`.
#[track_caller]
pub fn statistics_from_jacobian(
    jac: &[f64],
    m: usize,
    n: usize,
    sum_of_squares: f64,
) -> Result<Statistics, NllsError> {
    assert!(
        jac.len() == m * n,
        "statistics: jac.len() = {} is not m*n = {}",
        jac.len(),
        m * n
    );
    let scale: Vec<f64> = jac
        .chunks_exact(m.max(1))
        .map(|col| {
            let c = linalg::dot(col, col).sqrt();
            if c > 0.0 && c.is_finite() {
                1.0 / c
            } else {
                0.0
            }
        })
        .collect();
    // The triangle of J·S, a block of rows at a time (entries that are not finite count as 0).
    let mut triangle = linalg::Triangle::new(n);
    const BLOCK: usize = 512;
    let mut block = vec![0.0; BLOCK * n];
    for lo in (0..m).step_by(BLOCK) {
        let hi = (lo + BLOCK).min(m);
        let len = hi - lo;
        for (j, s) in scale.iter().enumerate() {
            for (dst, &v) in block[j * len..(j + 1) * len]
                .iter_mut()
                .zip(&jac[j * m + lo..j * m + hi])
            {
                let v = v * s;
                *dst = if v.is_finite() { v } else { 0.0 };
            }
        }
        triangle.push_rows_by(len, |j| &block[j * len..(j + 1) * len]);
    }
    let mut r_factor = triangle.finish().to_vec();
    let perm = linalg::pivoted_qr(&mut r_factor, n, n, None);
    let k = m.min(n);
    let diag = |j: usize| r_factor[j * n + j].abs();
    let r00 = if k > 0 { diag(0) } else { 0.0 };
    let mut rank = 0;
    while rank < k && r00 > 0.0 && diag(rank) > RANK_TOLERANCE * r00 {
        rank += 1;
    }
    if m <= rank {
        return Err(NllsError::NoDegreesOfFreedom { residuals: m, rank });
    }
    let dof = m - rank;
    let sigma2 = sum_of_squares / dof as f64;

    // X = R₁₁⁻¹ by triangular solves against the identity; C = X·Xᵀ = (R₁₁ᵀR₁₁)⁻¹.
    let x = linalg::invert_upper(&r_factor, n, rank);
    let mut covariance = vec![f64::NAN; n * n];
    for a in 0..rank {
        for b in 0..rank {
            let mut c = 0.0;
            for l in a.max(b)..rank {
                c += x[l * rank + a] * x[l * rank + b];
            }
            let (pa, pb) = (perm[a], perm[b]);
            covariance[pb * n + pa] = sigma2 * scale[pa] * c * scale[pb];
        }
    }
    let mut dependent: Vec<usize> = perm[rank..].to_vec();
    dependent.sort_unstable();
    for &d in &dependent {
        covariance[d * n + d] = f64::INFINITY;
    }
    let standard_errors = (0..n).map(|j| covariance[j * n + j].sqrt()).collect();
    Ok(Statistics {
        rank,
        dependent,
        degrees_of_freedom: dof,
        sigma2,
        covariance,
        standard_errors,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute-force reference: (JᵀJ)⁻¹ of a 2×2 by the explicit formula.
    #[test]
    fn matches_the_explicit_two_by_two_inverse() {
        // J = [[1, 2], [3, 5], [4, -1]] column-major; scale the second column by 1e6 so
        // the normalisation matters.
        let jac = [1.0, 3.0, 4.0, 2e6, 5e6, -1e6];
        let s = statistics_from_jacobian(&jac, 3, 2, 3.0).unwrap();
        let (a, b, d) = (
            1.0 + 9.0 + 16.0,
            (2.0 + 15.0 - 4.0) * 1e6,
            (4.0 + 25.0 + 1.0) * 1e12,
        );
        let det = a * d - b * b;
        let sigma2 = 3.0 / 1.0;
        approx::assert_relative_eq!(
            s.covariance_of(0, 0),
            sigma2 * d / det,
            max_relative = 1e-10
        );
        approx::assert_relative_eq!(
            s.covariance_of(1, 1),
            sigma2 * a / det,
            max_relative = 1e-10
        );
        approx::assert_relative_eq!(
            s.covariance_of(0, 1),
            -sigma2 * b / det,
            max_relative = 1e-10
        );
        approx::assert_relative_eq!(
            s.covariance_of(1, 0),
            -sigma2 * b / det,
            max_relative = 1e-10
        );
        assert_eq!((s.rank, s.degrees_of_freedom), (2, 1));
        assert!(s.dependent.is_empty());
    }

    #[test]
    fn dependent_columns_are_reported_whichever_their_position() {
        // Column 0 = 2 × column 2, column 1 independent, column 3 zero.
        let c2 = [1.0, -2.0, 0.5, 3.0, 1.0];
        let c1 = [0.0, 1.0, 1.0, -1.0, 2.0];
        let mut jac = Vec::new();
        jac.extend(c2.iter().map(|v| 2.0 * v));
        jac.extend(c1);
        jac.extend(c2);
        jac.extend([0.0; 5]);
        let s = statistics_from_jacobian(&jac, 5, 4, 1.0).unwrap();
        assert_eq!(s.rank, 2);
        assert_eq!(s.dependent.len(), 2);
        assert!(s.dependent.contains(&3));
        assert!(s.dependent.contains(&0) || s.dependent.contains(&2));
        assert!(s.standard_errors[3].is_infinite());
        assert!(s.standard_errors[1].is_finite());
        assert_eq!(s.degrees_of_freedom, 3);
    }

    #[test]
    fn no_degrees_of_freedom_is_an_error() {
        let jac = [1.0, 0.0, 0.0, 1.0];
        assert_eq!(
            statistics_from_jacobian(&jac, 2, 2, 0.0),
            Err(NllsError::NoDegreesOfFreedom {
                residuals: 2,
                rank: 2
            })
        );
    }
}
