//! The same MGH problems through an independent solver, the `levenberg-marquardt` crate (a
//! port of MINPACK's `lmder`), given a textbook central-difference Jacobian written here
//! (step `∛ε·max(|x|, 1)`, independent of `nlls`'s finite differences).
//!
//! Wherever the oracle reaches a published minimum, `nlls` must reach a sum of squares at
//! least as small, to relative 1e-6 (absolute `ZERO_ABS` at zero optima).

use levenberg_marquardt::{LeastSquaresProblem as OracleProblem, LevenbergMarquardt as Oracle};
use nalgebra::{DMatrix, DVector, Dyn, U1, VecStorage};
use nlls::{LeastSquaresProblem, LevenbergMarquardt};

use crate::mgh::{Mgh, ZERO_ABS, problems};

struct Wrapped<'a> {
    problem: &'a Mgh,
    x: DVector<f64>,
}

impl Wrapped<'_> {
    fn eval(&self, x: &[f64]) -> Vec<f64> {
        let mut r = vec![0.0; self.problem.m];
        self.problem.residuals(x, &mut r);
        r
    }
}

impl OracleProblem<f64, Dyn, Dyn> for Wrapped<'_> {
    type ResidualStorage = VecStorage<f64, Dyn, U1>;
    type JacobianStorage = VecStorage<f64, Dyn, Dyn>;
    type ParameterStorage = VecStorage<f64, Dyn, U1>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.x.copy_from(x);
    }

    fn params(&self) -> DVector<f64> {
        self.x.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        let r = self.eval(self.x.as_slice());
        r.iter()
            .all(|v| v.is_finite())
            .then(|| DVector::from_vec(r))
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let (m, n) = (self.problem.m, self.problem.n);
        let mut jac = DMatrix::zeros(m, n);
        let mut x = self.x.as_slice().to_vec();
        for j in 0..n {
            let xj = x[j];
            let h = f64::EPSILON.cbrt() * xj.abs().max(1.0);
            x[j] = xj + h;
            let plus = self.eval(&x);
            x[j] = xj - h;
            let minus = self.eval(&x);
            x[j] = xj;
            for i in 0..m {
                jac[(i, j)] = (plus[i] - minus[i]) / (2.0 * h);
            }
        }
        jac.iter().all(|v| v.is_finite()).then_some(jac)
    }
}

fn sum_sq(problem: &Mgh, x: &[f64]) -> f64 {
    let mut r = vec![0.0; problem.m];
    problem.residuals(x, &mut r);
    r.iter().map(|v| v * v).sum()
}

#[test]
fn nlls_is_at_least_as_good_as_minpack_wherever_minpack_reaches_a_published_minimum() {
    let mut compared = 0;
    let mut report = Vec::new();
    for problem in problems() {
        let wrapped = Wrapped {
            problem: &problem,
            x: DVector::from_vec(problem.start.clone()),
        };
        let (solved, _) = Oracle::new().with_patience(1000).minimize(wrapped);
        let f_oracle = sum_sq(&problem, solved.x.as_slice());
        let mut x = problem.start.clone();
        LevenbergMarquardt::default()
            .minimize(&problem, &mut x)
            .unwrap();
        let f_ours = sum_sq(&problem, &x);
        report.push(format!(
            "{:>20}: nlls {f_ours:.12e}  minpack {f_oracle:.12e}",
            problem.name
        ));
        if problem.matches(f_oracle).is_some() {
            compared += 1;
            assert!(
                f_ours <= f_oracle * (1.0 + 1e-6) + ZERO_ABS,
                "{}: nlls {f_ours:e} worse than the oracle's {f_oracle:e}",
                problem.name
            );
        }
    }
    // The comparison must not be vacuous: the oracle reaches most published minima.
    assert!(
        compared >= 15,
        "oracle reached only {compared} published minima:\n{}",
        report.join("\n")
    );
}
