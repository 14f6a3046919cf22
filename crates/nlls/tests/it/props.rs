//! Property tests: finite-difference Jacobians against analytic ones on random smooth
//! problems whose parameters span 1e-8 … 2, and LM's cost never increasing.

use nlls::{
    FiniteDifference, FnProblem, LeastSquaresProblem, LevenbergMarquardt, Parallelism,
    finite_difference_jacobian,
};
use proptest::prelude::*;

/// r_i(p) = c_i·exp(a_i·u₀) + sin(b_i·u₁·u₂) + d_i·u₃² + u₀·u₃/(1 + u₁²) with u_j = p_j/s_j:
/// smooth, and column j of the Jacobian scales like 1/s_j, so a parameter of size 1e-8 has
/// a column 1e8 times larger than one of size 1.
#[derive(Clone, Debug)]
struct Scaled {
    scale: [f64; 4],
    coef: Vec<[f64; 4]>,
}

impl Scaled {
    fn u(&self, p: &[f64]) -> [f64; 4] {
        [
            p[0] / self.scale[0],
            p[1] / self.scale[1],
            p[2] / self.scale[2],
            p[3] / self.scale[3],
        ]
    }
}

impl LeastSquaresProblem for Scaled {
    fn num_params(&self) -> usize {
        4
    }
    fn num_residuals(&self) -> usize {
        self.coef.len()
    }
    fn residuals(&self, p: &[f64], out: &mut [f64]) {
        let u = self.u(p);
        for (o, [a, b, c, d]) in out.iter_mut().zip(&self.coef) {
            *o = c * (a * u[0]).exp()
                + (b * u[1] * u[2]).sin()
                + d * u[3] * u[3]
                + u[0] * u[3] / (1.0 + u[1] * u[1]);
        }
    }
    fn jacobian(&self, p: &[f64], jac: &mut [f64]) -> bool {
        let u = self.u(p);
        let m = self.coef.len();
        let q = 1.0 + u[1] * u[1];
        for (i, [a, b, c, d]) in self.coef.iter().enumerate() {
            let cs = (b * u[1] * u[2]).cos();
            let du = [
                c * a * (a * u[0]).exp() + u[3] / q,
                cs * b * u[2] - u[0] * u[3] * 2.0 * u[1] / (q * q),
                cs * b * u[1],
                2.0 * d * u[3] + u[0] / q,
            ];
            for j in 0..4 {
                jac[j * m + i] = du[j] / self.scale[j];
            }
        }
        true
    }
}

fn scaled_problem() -> impl Strategy<Value = (Scaled, Vec<f64>)> {
    (
        prop::array::uniform4(-8.0f64..0.3),
        prop::array::uniform4(0.5f64..2.0),
        prop::array::uniform4(prop::bool::ANY),
        prop::collection::vec(prop::array::uniform4(-1.0f64..1.0), 3..12),
    )
        .prop_map(|(log_scale, mag, neg, coef)| {
            let scale = log_scale.map(|e| 10f64.powf(e));
            let p = (0..4)
                .map(|j| scale[j] * mag[j] * if neg[j] { -1.0 } else { 1.0 })
                .collect();
            (Scaled { scale, coef }, p)
        })
}

/// Largest error in each column relative to that column's largest entry (so every
/// column is judged at its own scale), over all columns.
fn column_relative_error(fd: &[f64], exact: &[f64], m: usize) -> f64 {
    fd.chunks(m)
        .zip(exact.chunks(m))
        .map(|(a, e)| {
            let size = e
                .iter()
                .fold(0.0f64, |s, v| s.max(v.abs()))
                .max(f64::MIN_POSITIVE);
            a.iter()
                .zip(e)
                .fold(0.0f64, |s, (a, e)| s.max((a - e).abs() / size))
        })
        .fold(0.0, f64::max)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, .. ProptestConfig::default() })]

    #[test]
    fn finite_differences_match_analytic_jacobians_at_every_scale((problem, p) in scaled_problem()) {
        let m = problem.num_residuals();
        let mut r0 = vec![0.0; m];
        problem.residuals(&p, &mut r0);
        let mut exact = vec![0.0; m * 4];
        problem.jacobian(&p, &mut exact);
        for (kind, tol) in [(FiniteDifference::Forward, 2e-6), (FiniteDifference::Central, 1e-8)] {
            let mut fd = vec![0.0; m * 4];
            let evals = finite_difference_jacobian(&problem, &p, &r0, kind, Parallelism::Sequential, &mut fd);
            prop_assert_eq!(evals, if kind == FiniteDifference::Forward { 4 } else { 8 });
            let err = column_relative_error(&fd, &exact, m);
            prop_assert!(err <= tol, "{:?}: column-relative error {:e} at p = {:?}", kind, err, p);
            // Parallel columns are bitwise the same.
            let mut par = vec![0.0; m * 4];
            finite_difference_jacobian(&problem, &p, &r0, kind, Parallelism::Parallel, &mut par);
            prop_assert!(fd.iter().zip(&par).all(|(a, b)| a.to_bits() == b.to_bits()));
        }
    }

    /// On random exponential-sum fits from random starts, every recorded cost is at most
    /// the previous one and the final one is the cost at the returned parameters.
    #[test]
    fn lm_cost_never_increases(
        truth in prop::array::uniform4(-2.0f64..2.0),
        start in prop::array::uniform4(-3.0f64..3.0),
        noise in prop::collection::vec(-0.1f64..0.1, 15),
    ) {
        let t: Vec<f64> = (0..15).map(|i| i as f64 / 5.0).collect();
        let model = |p: &[f64], t: f64| p[0] * (p[1] * t).exp() + p[2] * (p[3] * t).sin();
        let y: Vec<f64> = t.iter().zip(&noise).map(|(&t, e)| model(&truth, t) + e).collect();
        let problem = FnProblem::new(4, 15, |p: &[f64], r: &mut [f64]| {
            for i in 0..15 {
                r[i] = model(p, t[i]) - y[i];
            }
        });
        let mut p = start;
        let report = LevenbergMarquardt::default()
            .with_cost_history(true)
            .with_max_iterations(200)
            .minimize(&problem, &mut p)
            .unwrap();
        let h = &report.cost_history;
        prop_assert_eq!(h.len(), report.iterations + 1);
        prop_assert!(h.windows(2).all(|w| w[1] <= w[0]), "history {:?}", h);
        let mut r = vec![0.0; 15];
        problem.residuals(&p, &mut r);
        let cost = 0.5 * r.iter().map(|v| v * v).sum::<f64>();
        prop_assert_eq!(cost.to_bits(), report.final_cost.to_bits());
        prop_assert!(report.final_cost <= report.initial_cost);
    }
}
