//! `nlls` on the MGH problems from their standard starts must reach a published minimum.

use nlls::{Damping, FiniteDifference, LeastSquaresProblem, LevenbergMarquardt};

use crate::mgh::{Mgh, problems};

fn sum_sq(problem: &Mgh, x: &[f64]) -> f64 {
    let mut r = vec![0.0; problem.num_residuals()];
    problem.residuals(x, &mut r);
    r.iter().map(|v| v * v).sum()
}

/// Solves every problem and returns a description of each failure.
fn failures(solver: &LevenbergMarquardt) -> Vec<String> {
    let mut failed = Vec::new();
    for problem in problems() {
        let mut x = problem.start.clone();
        let report = match solver.minimize(&problem, &mut x) {
            Ok(report) => report,
            Err(e) => {
                failed.push(format!("{}: error {e}", problem.name));
                continue;
            }
        };
        let f = sum_sq(&problem, &x);
        // The report's cost is the cost at the returned parameters.
        approx::assert_relative_eq!(
            2.0 * report.final_cost,
            f,
            max_relative = 1e-12,
            epsilon = 1e-300
        );
        assert!(
            report.final_cost <= report.initial_cost,
            "{}: cost went up",
            problem.name
        );
        if problem.matches(f).is_none() {
            failed.push(format!(
                "{}: f = {f:e} after {:?} ({} iterations), published {:?}",
                problem.name, report.termination, report.iterations, problem.minima
            ));
        }
    }
    failed
}

#[test]
fn forward_differences_reach_the_published_minima() {
    let failed = failures(&LevenbergMarquardt::default());
    assert!(failed.is_empty(), "{failed:#?}");
}

#[test]
fn central_differences_reach_the_published_minima() {
    let solver = LevenbergMarquardt::default().with_finite_difference(FiniteDifference::Central);
    let failed = failures(&solver);
    assert!(failed.is_empty(), "{failed:#?}");
}

/// The paper's λ·I damping is not scale invariant: on the badly scaled problems it may stop
/// short; it must still never make the cost worse, and reach the minimum on the others.
#[test]
fn identity_damping_reaches_the_minima_of_well_scaled_problems() {
    let solver = LevenbergMarquardt::default().with_damping(Damping::Identity);
    let failed = failures(&solver);
    let allowed = ["powell_badly_scaled", "brown_badly_scaled", "meyer"];
    let unexpected: Vec<_> = failed
        .iter()
        .filter(|f| !allowed.iter().any(|a| f.starts_with(a)))
        .collect();
    assert!(unexpected.is_empty(), "{unexpected:#?}");
}
