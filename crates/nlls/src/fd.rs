//! Finite-difference Jacobians with steps relative to each parameter's own magnitude.
//!
//! Forward differences `J[:, j] ≈ (r(p + hⱼeⱼ) − r(p)) / hⱼ` with `hⱼ = √ε·|pⱼ|`, central
//! differences `J[:, j] ≈ (r(p + hⱼeⱼ) − r(p − hⱼeⱼ)) / (2hⱼ)` with `hⱼ = ∛ε·|pⱼ|`
//! (ε = `f64::EPSILON`; these balance truncation and rounding error, Nocedal & Wright,
//! *Numerical Optimization*, 2nd ed., §8.1). The step has a floor (`√ε` resp. `∛ε`) only
//! where `pⱼ = 0`: an absolute floor such as `√ε·max(|pⱼ|, 1)` would make the step of a
//! parameter of size 1e-8 a million times larger than the parameter itself. Each step is
//! rounded so that `pⱼ + hⱼ` is exactly representable (`hⱼ = (pⱼ + hⱼ) − pⱼ`).
//!
//! When a perturbed evaluation is not finite the column falls back to the one-sided
//! difference on the other side; when both sides fail the column is zero (the parameter
//! does not move in that iteration).

use rayon::prelude::*;

/// Which finite-difference formula the solver uses when the problem has no analytic
/// Jacobian.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum FiniteDifference {
    /// Forward differences: `n` extra residual evaluations per Jacobian, error `O(√ε)`
    /// relative (about 8 digits).
    Forward,
    /// Central differences: `2n` extra residual evaluations per Jacobian, error `O(ε^(2/3))`
    /// relative (about 11 digits).
    Central,
    /// Forward differences far from the solution, central near it (the default): the
    /// solver uses forward ones until a stopping rule holds, then switches to central ones
    /// for good and stops only when a rule holds on a central Jacobian. A forward-difference
    /// model is good enough for the long steps; near the solution its `O(√ε)` error
    /// limits the parameters to 5–7 digits on ill-conditioned fits (exponentials, Lanczos
    /// and rational models), which central differences lift to 9–11. Cost: `n` evaluations
    /// per Jacobian plus `2n` for each of the last few (typically 1–3) Jacobians. For a
    /// single Jacobian ([`finite_difference_jacobian`]) it means central differences.
    #[default]
    Adaptive,
}

/// Whether finite-difference columns are evaluated on the rayon pool.
///
/// The result is bitwise identical in every mode: each column is computed independently by
/// the same code, only the thread it runs on changes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Parallelism {
    /// Parallel when one residual evaluation takes at least
    /// [`AUTO_PARALLEL_MIN_SECONDS`], there are at least two parameters and the rayon pool
    /// has more than one thread.
    #[default]
    Auto,
    /// Always one column after the other on the calling thread.
    Sequential,
    /// Always on the rayon pool.
    Parallel,
}

/// Residual evaluations shorter than this (20 µs) are not worth sending to other threads
/// under [`Parallelism::Auto`]: rayon's fork-join costs a few microseconds.
pub const AUTO_PARALLEL_MIN_SECONDS: f64 = 20e-6;

/// The forward-difference step for a parameter of value `p`: `√ε·|p|`, or `√ε` when `p = 0`,
/// rounded so that `p + h` is exact.
///
/// # Examples
///
/// ```
/// let h = nlls::forward_step(1e-8);
/// assert!(h > 0.0 && h < 1e-15); // relative to the parameter, not to 1
/// ```
pub fn forward_step(p: f64) -> f64 {
    representable_step(p, f64::EPSILON.sqrt(), 0.0)
}

/// The central-difference step for a parameter of value `p`: `∛ε·|p|`, or `∛ε` when `p = 0`,
/// rounded so that `p + h` is exact.
pub fn central_step(p: f64) -> f64 {
    representable_step(p, f64::EPSILON.cbrt(), 0.0)
}

/// `relative·max(|p|, floor)`, or `relative` when that is 0, rounded so `p + h` is exact.
fn representable_step(p: f64, relative: f64, floor: f64) -> f64 {
    let size = p.abs().max(floor);
    let raw = if size == 0.0 {
        relative
    } else {
        relative * size
    };
    let h = (p + raw) - p;
    // Subnormal p: the rounded step can vanish; keep the raw one rather than divide by 0.
    if h > 0.0 { h } else { raw }
}

/// Computes a finite-difference Jacobian of `problem` at `params` into `jac` (column-major
/// `m × n`), reusing the residuals `r0 = r(params)` for forward differences. Returns the
/// number of residual evaluations it made.
///
/// This is the convenient tier: it allocates its scratch. The solver uses a workspace
/// allocated once per solve.
///
/// # Panics
///
/// If `params.len() != n`, `r0.len() != m` or `jac.len() != m*n`.
///
/// # Examples
///
/// ```
/// use nlls::{FiniteDifference, FnProblem, Parallelism, finite_difference_jacobian};
/// let problem = FnProblem::new(1, 2, |p: &[f64], r: &mut [f64]| {
///     r[0] = p[0] * p[0];
///     r[1] = 3.0 * p[0];
/// });
/// let p = [2.0];
/// let r0 = [4.0, 6.0];
/// let mut jac = [0.0; 2];
/// let evals = finite_difference_jacobian(
///     &problem, &p, &r0, FiniteDifference::Central, Parallelism::Sequential, &mut jac);
/// assert_eq!(evals, 2);
/// assert!((jac[0] - 4.0).abs() < 1e-8 && (jac[1] - 3.0).abs() < 1e-8);
/// ```
#[track_caller]
pub fn finite_difference_jacobian<P>(
    problem: &P,
    params: &[f64],
    r0: &[f64],
    kind: FiniteDifference,
    parallelism: Parallelism,
    jac: &mut [f64],
) -> usize
where
    P: crate::LeastSquaresProblem + Sync + ?Sized,
{
    let n = params.len();
    let m = r0.len();
    let mut scratch = FdScratch::new(m, n, kind);
    let parallel = match parallelism {
        Parallelism::Parallel => true,
        Parallelism::Sequential => false,
        // Without a timing of the residual the convenient tier stays on the calling thread.
        Parallelism::Auto => false,
    };
    scratch.jacobian(problem, params, r0, kind, parallel, 0.0, jac)
}

/// Scratch for finite-difference Jacobians: one parameter copy per column and, for central
/// differences, one backward residual vector per column (so columns can run in parallel).
#[derive(Clone, Debug)]
pub(crate) struct FdScratch {
    m: usize,
    n: usize,
    points: Vec<f64>,
    backward: Vec<f64>,
}

impl FdScratch {
    pub(crate) fn new(m: usize, n: usize, kind: FiniteDifference) -> Self {
        // Forward differences use the second residual vector only when the forward side
        // fails, central ones always; both need it per column to run columns in parallel.
        let _ = kind;
        Self {
            m,
            n,
            points: vec![0.0; n * n],
            backward: vec![0.0; m * n],
        }
    }

    // Internal: the convenient tier and the solver both come through here.
    #[allow(clippy::too_many_arguments)]
    #[track_caller]
    pub(crate) fn jacobian<P>(
        &mut self,
        problem: &P,
        params: &[f64],
        r0: &[f64],
        kind: FiniteDifference,
        parallel: bool,
        floor: f64,
        jac: &mut [f64],
    ) -> usize
    where
        P: crate::LeastSquaresProblem + Sync + ?Sized,
    {
        let (m, n) = (self.m, self.n);
        assert!(
            params.len() == n && r0.len() == m && jac.len() == m * n,
            "finite-difference Jacobian: expected params.len() = {n}, r0.len() = {m}, \
             jac.len() = {}, got {}, {}, {}",
            m * n,
            params.len(),
            r0.len(),
            jac.len()
        );
        if m == 0 || n == 0 {
            return 0;
        }
        let kind = match kind {
            FiniteDifference::Adaptive => FiniteDifference::Central,
            kind => kind,
        };
        let column = |(j, ((col, point), back)): Column<'_>| {
            point.copy_from_slice(params);
            fd_column(problem, point, j, r0, kind, floor, col, back)
        };
        if parallel {
            jac.par_chunks_mut(m)
                .zip(self.points.par_chunks_mut(n))
                .zip(self.backward.par_chunks_mut(m))
                .enumerate()
                .map(column)
                .sum()
        } else {
            jac.chunks_mut(m)
                .zip(self.points.chunks_mut(n))
                .zip(self.backward.chunks_mut(m))
                .enumerate()
                .map(column)
                .sum()
        }
    }
}

/// (column index, ((Jacobian column, parameter copy), backward residuals)).
type Column<'a> = (usize, ((&'a mut [f64], &'a mut [f64]), &'a mut [f64]));

fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// One column `j` of the Jacobian; `point` holds a copy of the base parameters on entry;
/// steps are relative to `max(|pⱼ|, floor)`. Returns the number of residual evaluations.
#[allow(clippy::too_many_arguments)]
pub(crate) fn fd_column<P>(
    problem: &P,
    point: &mut [f64],
    j: usize,
    r0: &[f64],
    kind: FiniteDifference,
    floor: f64,
    col: &mut [f64],
    back: &mut [f64],
) -> usize
where
    P: crate::LeastSquaresProblem + ?Sized,
{
    let p = point[j];
    let h = match kind {
        FiniteDifference::Forward => representable_step(p, f64::EPSILON.sqrt(), floor),
        _ => representable_step(p, f64::EPSILON.cbrt(), floor),
    };
    point[j] = p + h;
    problem.residuals(point, col);
    let forward_ok = all_finite(col);
    match kind {
        FiniteDifference::Forward => {
            if forward_ok {
                for (c, &b) in col.iter_mut().zip(r0) {
                    *c = (*c - b) / h;
                }
                return 1;
            }
            point[j] = p - h;
            problem.residuals(point, back);
            if all_finite(back) {
                for ((c, &b), &r) in col.iter_mut().zip(back.iter()).zip(r0) {
                    *c = (r - b) / h;
                }
            } else {
                col.fill(0.0);
            }
            2
        }
        FiniteDifference::Central | FiniteDifference::Adaptive => {
            point[j] = p - h;
            problem.residuals(point, back);
            let backward_ok = all_finite(back);
            match (forward_ok, backward_ok) {
                (true, true) => {
                    let two_h = (p + h) - (p - h);
                    for (c, &b) in col.iter_mut().zip(back.iter()) {
                        *c = (*c - b) / two_h;
                    }
                }
                (true, false) => {
                    for (c, &r) in col.iter_mut().zip(r0) {
                        *c = (*c - r) / h;
                    }
                }
                (false, true) => {
                    for ((c, &b), &r) in col.iter_mut().zip(back.iter()).zip(r0) {
                        *c = (r - b) / h;
                    }
                }
                (false, false) => col.fill(0.0),
            }
            2
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::FnProblem;

    #[test]
    fn steps_are_relative_with_a_floor_only_at_zero() {
        let s = f64::EPSILON.sqrt();
        approx::assert_relative_eq!(forward_step(1e-8), s * 1e-8, max_relative = 1e-6);
        approx::assert_relative_eq!(forward_step(-2.0), s * 2.0, max_relative = 1e-6);
        approx::assert_relative_eq!(forward_step(0.0), s, max_relative = 1e-12);
        approx::assert_relative_eq!(
            central_step(3.0),
            f64::EPSILON.cbrt() * 3.0,
            max_relative = 1e-6
        );
        // The step is exactly representable.
        for p in [0.1, 1.0 / 3.0, 1e-8, 12345.678] {
            let h = forward_step(p);
            assert_eq!(((p + h) - p).to_bits(), h.to_bits());
        }
    }

    #[test]
    fn non_finite_side_falls_back_to_the_other_side() {
        // r = p² left of p = 1 and NaN right of it: the derivative at 1 comes from the left.
        let problem = FnProblem::new(1, 1, |p: &[f64], r: &mut [f64]| {
            r[0] = if p[0] > 1.0 { f64::NAN } else { p[0] * p[0] };
        });
        let p = [1.0];
        let r0 = [1.0];
        for kind in [FiniteDifference::Forward, FiniteDifference::Central] {
            let mut jac = [0.0];
            finite_difference_jacobian(&problem, &p, &r0, kind, Parallelism::Sequential, &mut jac);
            approx::assert_relative_eq!(jac[0], 2.0, max_relative = 1e-4);
        }
        let dead = FnProblem::new(1, 1, |p: &[f64], r: &mut [f64]| {
            r[0] = if p[0].to_bits() == 1.0f64.to_bits() {
                0.0
            } else {
                f64::INFINITY
            };
        });
        let mut jac = [7.0];
        finite_difference_jacobian(
            &dead,
            &p,
            &[0.0],
            FiniteDifference::Forward,
            Parallelism::Sequential,
            &mut jac,
        );
        assert_eq!(jac[0].to_bits(), 0.0f64.to_bits());
    }
}
