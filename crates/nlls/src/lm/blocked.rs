//! Levenberg–Marquardt on a problem given by row blocks ([`RowBlockProblem`]): the Nielsen
//! iteration of the parent module with the Jacobian never stored. Each Jacobian pass
//! computes every block's rows of `[J r]` (in parallel, one buffer per worker), reduces each
//! to its `(n+1) × (n+1)` Householder triangle and merges the triangles in block order (the
//! tall-skinny QR the parent module uses for tall Jacobians, with the problem's blocks); a
//! trial point's cost is the sum of the blocks' sums of squares in block order. Memory is
//! one block per worker and one triangle per block, whatever `m`; the iterates are the same
//! bits at any thread count and SIMD level. They are not the bits of
//! [`LevenbergMarquardt::minimize`] on the same residuals, whose blocks are cut by row
//! count and whose sums run over whole columns.

use std::time::Instant;

use linalg::Triangle;
use rayon::prelude::*;

use super::options::{Report, Run};
use super::{LevenbergMarquardt, Method, Rows, Workspace};
use crate::fd::{AUTO_PARALLEL_MIN_SECONDS, FiniteDifference, Parallelism, fd_column};
use crate::problem::check_sizes;
use crate::{LeastSquaresProblem, NllsError, RowBlockProblem};

impl LevenbergMarquardt {
    /// Minimises `½‖r(p)‖²` over a problem given by row blocks, from `params`, updated in
    /// place; the result is never worse than the start. The Jacobian and the residual vector
    /// are never stored (see [`RowBlockProblem`]), so a problem of millions of rows takes
    /// the memory of a few blocks. A block without an analytic Jacobian (or with non-finite
    /// entries in it) gets finite differences of its residuals, as
    /// [`LevenbergMarquardt::minimize`] does for a whole problem.
    ///
    /// # Errors
    /// As [`LevenbergMarquardt::minimize`]; [`NllsError::InvalidSetting`] for
    /// [`Method::TrustRegion`] (whose step needs the Jacobian's columns, not only its
    /// triangle) or with statistics requested.
    pub fn minimize_blocks<P>(&self, problem: &P, params: &mut [f64]) -> Result<Report, NllsError>
    where
        P: RowBlockProblem + ?Sized,
    {
        self.validate()?;
        if self.method != Method::Nielsen {
            return Err(NllsError::InvalidSetting {
                name: "method",
                value: f64::NAN,
                expected: "Method::Nielsen for a problem by row blocks",
            });
        }
        if self.statistics {
            return Err(NllsError::InvalidSetting {
                name: "statistics",
                value: 1.0,
                expected: "off for a problem by row blocks",
            });
        }
        let n = problem.num_params();
        let m: usize = (0..problem.num_blocks())
            .map(|b| problem.block_rows(b))
            .sum();
        check_sizes(m, n, params)?;
        let mut ws = Workspace::for_blocks(m, n);
        ws.x.copy_from_slice(params);
        let mut rows = Blocks::new(problem);
        let clock = Instant::now();
        let cost = match rows.cost(&ws.x, true) {
            Ok(cost) => cost,
            Err((index, value)) => return Err(NllsError::NonFiniteStart { index, value }),
        };
        let residual_seconds = clock.elapsed().as_secs_f64();
        let parallel = match self.parallelism {
            Parallelism::Parallel => true,
            Parallelism::Sequential => false,
            Parallelism::Auto => {
                rayon::current_num_threads() > 1
                    && (problem.num_blocks() > 1 || residual_seconds >= AUTO_PARALLEL_MIN_SECONDS)
            }
        };
        rows.parallel = parallel;
        let mut run = Run::start(cost, self.cost_history, self.max_iterations);
        let termination = self.nielsen(&mut rows, &mut ws, &mut run, parallel);
        params.copy_from_slice(&ws.x);
        Ok(run.into_report(termination, cost, None))
    }
}

/// One block of a [`RowBlockProblem`] as a whole problem, for the finite differences.
struct OneBlock<'p, P: ?Sized> {
    problem: &'p P,
    block: usize,
    rows: usize,
}

impl<P: RowBlockProblem + ?Sized> LeastSquaresProblem for OneBlock<'_, P> {
    fn num_params(&self) -> usize {
        self.problem.num_params()
    }

    fn num_residuals(&self) -> usize {
        self.rows
    }

    fn residuals(&self, params: &[f64], out: &mut [f64]) {
        self.problem.block(params, self.block, out, None);
    }
}

/// A worker's buffers: one block's residuals, Jacobian, a parameter copy and a
/// finite-difference residual.
#[derive(Default)]
struct Buffers {
    r: Vec<f64>,
    jac: Vec<f64>,
    point: Vec<f64>,
    back: Vec<f64>,
}

fn grow(v: &mut Vec<f64>, len: usize) -> &mut [f64] {
    if v.len() < len {
        v.resize(len, 0.0);
    }
    &mut v[..len]
}

/// What one block gives a Jacobian pass.
struct BlockFactor {
    triangle: Triangle,
    /// Σ J² of each column over the block's rows.
    squares: Vec<f64>,
    /// Residual evaluations of the finite differences (0 for an analytic Jacobian).
    fd_evaluations: usize,
}

/// The [`Rows`] of a [`RowBlockProblem`].
pub(super) struct Blocks<'p, P: ?Sized> {
    problem: &'p P,
    parallel: bool,
}

impl<'p, P: RowBlockProblem + ?Sized> Blocks<'p, P> {
    fn new(problem: &'p P) -> Self {
        Blocks {
            problem,
            parallel: false,
        }
    }

    /// Runs `work` on every block (on rayon when parallel), results in block order.
    fn map_blocks<T: Send>(&self, work: impl Fn(&mut Buffers, usize) -> T + Sync) -> Vec<T> {
        let blocks = self.problem.num_blocks();
        if self.parallel {
            (0..blocks)
                .into_par_iter()
                .map_init(Buffers::default, |b, i| work(b, i))
                .collect()
        } else {
            let mut buffers = Buffers::default();
            (0..blocks).map(|i| work(&mut buffers, i)).collect()
        }
    }

    /// `½‖r(x)‖²`, the blocks' sums in block order; with `locate`, the first non-finite
    /// residual (global row and value) as the error, else NaN for one.
    fn cost(&self, x: &[f64], locate: bool) -> Result<f64, (usize, f64)> {
        let problem = self.problem;
        let sums = self.map_blocks(|buf, b| {
            let rows = problem.block_rows(b);
            let r = grow(&mut buf.r, rows);
            problem.block(x, b, r, None);
            match r.iter().position(|v| !v.is_finite()) {
                Some(i) => Err((i, r[i])),
                None => Ok(r.iter().map(|v| v * v).sum::<f64>()),
            }
        });
        let mut total = 0.0;
        let mut first_row = 0;
        for (b, sum) in sums.into_iter().enumerate() {
            match sum {
                Ok(s) => total += s,
                Err((i, v)) if locate => return Err((first_row + i, v)),
                Err(_) => return Ok(f64::NAN),
            }
            first_row += problem.block_rows(b);
        }
        let cost = 0.5 * total;
        if locate && !cost.is_finite() {
            // Finite residuals whose squares overflow: name the largest.
            let largest = self.map_blocks(|buf, b| {
                let r = grow(&mut buf.r, problem.block_rows(b));
                problem.block(x, b, r, None);
                let i = (0..r.len()).fold(
                    0,
                    |best, i| if r[i].abs() > r[best].abs() { i } else { best },
                );
                (i, r[i])
            });
            let mut first_row = 0;
            let mut worst = (0, 0.0f64);
            for (b, (i, v)) in largest.into_iter().enumerate() {
                if v.abs() > worst.1.abs() {
                    worst = (first_row + i, v);
                }
                first_row += problem.block_rows(b);
            }
            return Err(worst);
        }
        Ok(cost)
    }
}

impl<P: RowBlockProblem + ?Sized> Rows for Blocks<'_, P> {
    fn factor(
        &mut self,
        ws: &mut Workspace,
        kind: FiniteDifference,
        _parallel: bool,
        floor: f64,
    ) -> (usize, bool) {
        let (problem, n) = (self.problem, ws.n);
        let x = &ws.x;
        let level = linalg::simd_level();
        let parts = self.map_blocks(|buf, b| {
            let rows = problem.block_rows(b);
            let Buffers {
                r,
                jac,
                point,
                back,
            } = buf;
            let r = grow(r, rows);
            let jac = grow(jac, rows * n);
            let analytic = problem.block(x, b, r, Some(jac)) && jac.iter().all(|v| v.is_finite());
            let mut fd_evaluations = 0;
            if !analytic {
                let one = OneBlock {
                    problem,
                    block: b,
                    rows,
                };
                let point = grow(point, n);
                point.copy_from_slice(x);
                let back = grow(back, rows);
                for (j, col) in jac.chunks_exact_mut(rows).enumerate() {
                    fd_evaluations += fd_column(&one, point, j, r, kind, floor, col, back);
                    point[j] = x[j];
                }
            }
            let squares = jac
                .chunks_exact(rows)
                .map(|c| c.iter().map(|v| v * v).sum())
                .collect();
            let mut triangle = linalg::with_simd_level(level, || Triangle::new(n + 1));
            let (jac, r) = (&*jac, &*r);
            triangle.push_rows_by(rows, |c| {
                if c < n {
                    &jac[c * rows..(c + 1) * rows]
                } else {
                    r
                }
            });
            triangle.finish();
            BlockFactor {
                triangle,
                squares,
                fd_evaluations,
            }
        });
        let mut squares = vec![0.0; n];
        let mut fd_evaluations = 0;
        let mut merged: Option<Triangle> = None;
        for mut part in parts {
            for (s, v) in squares.iter_mut().zip(&part.squares) {
                *s += v;
            }
            // A block's differences are one evaluation of the whole problem's.
            fd_evaluations = fd_evaluations.max(part.fd_evaluations);
            match merged.as_mut() {
                None => merged = Some(part.triangle),
                Some(t) => t.merge(&mut part.triangle),
            }
        }
        let mut merged = merged.expect("at least one block");
        for (c, s) in ws.col_norm.iter_mut().zip(&squares) {
            *c = s.sqrt();
        }
        ws.rfac.copy_from_slice(merged.finish());
        ws.gradient_from_triangle();
        (fd_evaluations, fd_evaluations > 0)
    }

    fn trial_cost(&mut self, ws: &mut Workspace) -> f64 {
        self.cost(&ws.x_new, false).unwrap_or(f64::NAN)
    }

    fn accept(&mut self, _ws: &mut Workspace) {}
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::FnProblem;

    /// A smooth nonlinear model over `m` rows: r = a·exp(−b·t) + c·t² − data.
    fn data(m: usize) -> Vec<(f64, f64)> {
        (0..m)
            .map(|i| {
                let t = i as f64 / m as f64 * 3.0;
                (
                    t,
                    2.0 * (-0.7 * t).exp() + 0.1 * t * t + 0.01 * (i as f64 * 1.7).sin(),
                )
            })
            .collect()
    }

    fn residual(p: &[f64], (t, y): (f64, f64)) -> f64 {
        p[0] * (-p[1] * t).exp() + p[2] * t * t - y
    }

    /// The model in blocks of `len` rows, with or without its analytic Jacobian.
    struct Curve {
        data: Vec<(f64, f64)>,
        len: usize,
        analytic: bool,
    }

    impl RowBlockProblem for Curve {
        fn num_params(&self) -> usize {
            3
        }
        fn num_blocks(&self) -> usize {
            self.data.len().div_ceil(self.len)
        }
        fn block_rows(&self, b: usize) -> usize {
            (self.data.len() - b * self.len).min(self.len)
        }
        fn block(&self, p: &[f64], b: usize, res: &mut [f64], jac: Option<&mut [f64]>) -> bool {
            let rows = &self.data[b * self.len..][..res.len()];
            for (r, &d) in res.iter_mut().zip(rows) {
                *r = residual(p, d);
            }
            match jac {
                Some(j) if self.analytic => {
                    let n = res.len();
                    for (i, &(t, _)) in rows.iter().enumerate() {
                        let e = (-p[1] * t).exp();
                        j[i] = e;
                        j[n + i] = -p[0] * t * e;
                        j[2 * n + i] = t * t;
                    }
                    true
                }
                _ => false,
            }
        }
    }

    #[test]
    fn blocks_reach_the_whole_problems_minimum() {
        let d = data(5000);
        let whole = FnProblem::new(3, d.len(), |p: &[f64], r: &mut [f64]| {
            for (r, &x) in r.iter_mut().zip(&d) {
                *r = residual(p, x);
            }
        });
        let lm = LevenbergMarquardt::nielsen_v1();
        let mut want = [1.0, 0.3, 0.0];
        let whole_report = lm.minimize(&whole, &mut want).unwrap();
        for (len, analytic) in [(700, true), (5000, true), (333, false)] {
            let problem = Curve {
                data: d.clone(),
                len,
                analytic,
            };
            let mut p = [1.0, 0.3, 0.0];
            let report = lm.minimize_blocks(&problem, &mut p).unwrap();
            assert!(report.termination.converged(), "{report:?}");
            assert!(report.final_cost <= report.initial_cost);
            let rel = (report.final_cost - whole_report.final_cost).abs() / whole_report.final_cost;
            assert!(
                rel < 1e-9,
                "blocks of {len}: cost {} against {}",
                report.final_cost,
                whole_report.final_cost
            );
            for (a, b) in p.iter().zip(&want) {
                assert!((a - b).abs() < 1e-6, "{p:?} against {want:?}");
            }
            assert_eq!(report.statistics, None);
        }
    }

    #[test]
    fn the_same_bits_at_any_thread_count() {
        let problem = Curve {
            data: data(9000),
            len: 1000,
            analytic: true,
        };
        let solve = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut p = [1.0, 0.3, 0.0];
                let report = LevenbergMarquardt::nielsen_v1()
                    .with_parallelism(Parallelism::Auto)
                    .minimize_blocks(&problem, &mut p)
                    .unwrap();
                (
                    p.map(f64::to_bits),
                    report.final_cost.to_bits(),
                    report.iterations,
                )
            })
        };
        let one = solve(1);
        assert_eq!(solve(2), one);
        assert_eq!(solve(5), one);
    }

    #[test]
    fn bad_starts_and_settings_are_errors() {
        let problem = Curve {
            data: data(100),
            len: 30,
            analytic: true,
        };
        let lm = LevenbergMarquardt::nielsen_v1();
        assert!(matches!(
            lm.minimize_blocks(&problem, &mut [1.0, f64::NAN, 0.0]),
            Err(NllsError::NonFiniteParameter { index: 1, .. })
        ));
        assert!(matches!(
            lm.minimize_blocks(&problem, &mut [1.0, 0.0]),
            Err(NllsError::ParameterCount {
                expected: 3,
                found: 2
            })
        ));
        // exp(800·3) overflows in the last rows: the first non-finite residual is named.
        match lm.minimize_blocks(&problem, &mut [1.0, -800.0, 0.0]) {
            Err(NllsError::NonFiniteStart { index, .. }) => assert!(index > 0 && index < 100),
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            LevenbergMarquardt::default().minimize_blocks(&problem, &mut [1.0, 0.3, 0.0]),
            Err(NllsError::InvalidSetting { name: "method", .. })
        ));
        assert!(matches!(
            lm.clone()
                .with_statistics(true)
                .minimize_blocks(&problem, &mut [1.0, 0.3, 0.0]),
            Err(NllsError::InvalidSetting {
                name: "statistics",
                ..
            })
        ));
    }
}
