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
    Ok((m, n))
}
