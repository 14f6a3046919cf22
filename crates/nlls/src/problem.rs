//! The least-squares problem trait and an adapter for closures.

use crate::NllsError;

/// A nonlinear least-squares problem: `m` residuals `r(p)` of `n` parameters `p`; the
/// solver minimises the cost `½·Σᵢ rᵢ(p)²`.
///
/// Implementations must be deterministic (the same `params` give the same residuals) and
/// `Sync` when used with [`crate::LevenbergMarquardt::minimize`], which may evaluate
/// finite-difference columns on several threads.
pub trait LeastSquaresProblem {
    /// Number of parameters `n`.
    fn num_params(&self) -> usize;

    /// Number of residuals `m`.
    fn num_residuals(&self) -> usize;

    /// Writes the residuals `r(params)` into `out` (`out.len() == num_residuals()`).
    ///
    /// Non-finite entries are allowed: the solver treats them as a failed evaluation (a
    /// rejected step, or a one-sided difference in the Jacobian).
    fn residuals(&self, params: &[f64], out: &mut [f64]);

    /// Optional analytic Jacobian `J[i, j] = ∂rᵢ/∂pⱼ`, column-major `m × n` into `jac`
    /// (`jac[j*m + i]`, `jac.len() == m*n`). Return `true` if written, `false` (the default)
    /// to let the solver use finite differences. A Jacobian with non-finite entries is
    /// replaced by finite differences for that evaluation.
    fn jacobian(&self, params: &[f64], jac: &mut [f64]) -> bool {
        let _ = (params, jac);
        false
    }
}

/// A least-squares problem too tall to hold its Jacobian: its residual rows come in blocks,
/// each computed on its own (with its Jacobian rows), so
/// [`LevenbergMarquardt::minimize_blocks`](crate::LevenbergMarquardt::minimize_blocks)
/// keeps one block per thread and the `(n+1) × (n+1)` triangles instead of the `m × n`
/// Jacobian and the `m` residuals: memory independent of `m`.
///
/// Block `b` holds `block_rows(b)` rows; the blocks in order are the residual vector. A
/// block must be a deterministic function of the parameters.
///
/// # Examples
/// ```
/// use nlls::{LevenbergMarquardt, RowBlockProblem};
/// // Fitting y = a·x + b to 10,000 points, in blocks of 1,000 rows.
/// struct Line;
/// impl RowBlockProblem for Line {
///     fn num_params(&self) -> usize { 2 }
///     fn num_blocks(&self) -> usize { 10 }
///     fn block_rows(&self, _: usize) -> usize { 1000 }
///     fn block(&self, p: &[f64], b: usize, res: &mut [f64], jac: Option<&mut [f64]>) -> bool {
///         let x = |i: usize| (b * 1000 + i) as f64 / 1e4;
///         for (i, r) in res.iter_mut().enumerate() {
///             *r = p[0] * x(i) + p[1] - (3.0 * x(i) - 1.0);
///         }
///         if let Some(j) = jac {
///             for i in 0..1000 { j[i] = x(i); j[1000 + i] = 1.0; }
///         }
///         true
///     }
/// }
/// let mut p = [0.0, 0.0];
/// LevenbergMarquardt::nielsen_v1().minimize_blocks(&Line, &mut p)?;
/// assert!((p[0] - 3.0).abs() < 1e-9 && (p[1] + 1.0).abs() < 1e-9);
/// # Ok::<(), nlls::NllsError>(())
/// ```
pub trait RowBlockProblem: Sync {
    /// Number of parameters `n`.
    fn num_params(&self) -> usize;

    /// Number of row blocks.
    fn num_blocks(&self) -> usize;

    /// Rows of block `block`.
    fn block_rows(&self, block: usize) -> usize;

    /// Writes block `block`'s residuals at `params` into `residuals` (`block_rows` long)
    /// and, when `jac` is given, its Jacobian rows `∂rᵢ/∂pⱼ`, column-major
    /// `block_rows × n` (`jac[j·rows + i]`). Returns whether `jac` was written; `false`
    /// lets the solver use finite differences of the block's residuals. Non-finite entries
    /// are allowed, as for [`LeastSquaresProblem`].
    fn block(
        &self,
        params: &[f64],
        block: usize,
        residuals: &mut [f64],
        jac: Option<&mut [f64]>,
    ) -> bool;
}

/// Adapts a closure `Fn(&[f64], &mut [f64])` into a [`LeastSquaresProblem`] (Jacobian by
/// finite differences).
///
/// # Examples
///
/// ```
/// use nlls::{FnProblem, LeastSquaresProblem};
/// // r(p) = (p0 - 1, p1 + 2)
/// let problem = FnProblem::new(2, 2, |p: &[f64], r: &mut [f64]| {
///     r[0] = p[0] - 1.0;
///     r[1] = p[1] + 2.0;
/// });
/// let mut r = [0.0; 2];
/// problem.residuals(&[0.0, 0.0], &mut r);
/// assert_eq!(r, [-1.0, 2.0]);
/// ```
#[derive(Clone, Debug)]
pub struct FnProblem<F> {
    num_params: usize,
    num_residuals: usize,
    residuals: F,
}

impl<F> FnProblem<F>
where
    F: Fn(&[f64], &mut [f64]),
{
    /// A problem of `num_params` parameters and `num_residuals` residuals computed by
    /// `residuals(params, out)`.
    pub fn new(num_params: usize, num_residuals: usize, residuals: F) -> Self {
        Self {
            num_params,
            num_residuals,
            residuals,
        }
    }
}

impl<F> LeastSquaresProblem for FnProblem<F>
where
    F: Fn(&[f64], &mut [f64]),
{
    fn num_params(&self) -> usize {
        self.num_params
    }

    fn num_residuals(&self) -> usize {
        self.num_residuals
    }

    fn residuals(&self, params: &[f64], out: &mut [f64]) {
        (self.residuals)(params, out);
    }
}

impl<P: LeastSquaresProblem + ?Sized> LeastSquaresProblem for &P {
    fn num_params(&self) -> usize {
        (**self).num_params()
    }

    fn num_residuals(&self) -> usize {
        (**self).num_residuals()
    }

    fn residuals(&self, params: &[f64], out: &mut [f64]) {
        (**self).residuals(params, out);
    }

    fn jacobian(&self, params: &[f64], jac: &mut [f64]) -> bool {
        (**self).jacobian(params, jac)
    }
}

/// Checks a problem and a parameter vector before any evaluation: at least one parameter and
/// one residual, `params` of the problem's length, every parameter finite. Returns `(m, n)`.
pub(crate) fn check_dimensions<P>(problem: &P, params: &[f64]) -> Result<(usize, usize), NllsError>
where
    P: LeastSquaresProblem + ?Sized,
{
    let (m, n) = (problem.num_residuals(), problem.num_params());
    check_sizes(m, n, params)?;
    Ok((m, n))
}

/// [`check_dimensions`] for `m` residuals and `n` parameters, whatever gives them.
pub(crate) fn check_sizes(m: usize, n: usize, params: &[f64]) -> Result<(), NllsError> {
    if n == 0 {
        return Err(NllsError::Empty { what: "parameter" });
    }
    if m == 0 {
        return Err(NllsError::Empty { what: "residual" });
    }
    if params.len() != n {
        return Err(NllsError::ParameterCount {
            expected: n,
            found: params.len(),
        });
    }
    if let Some(index) = params.iter().position(|p| !p.is_finite()) {
        return Err(NllsError::NonFiniteParameter {
            index,
            value: params[index],
        });
    }
    Ok(())
}
