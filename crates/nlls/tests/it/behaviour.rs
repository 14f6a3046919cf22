//! Errors, hostile residuals, singular Jacobians, budgets, determinism, statistics.

use nlls::{
    Damping, FnProblem, LeastSquaresProblem, LevenbergMarquardt, NllsError, Parallelism,
    Termination, Tolerances, Workspace, statistics,
};

use crate::mgh::problems;

fn rosenbrock() -> FnProblem<impl Fn(&[f64], &mut [f64])> {
    FnProblem::new(2, 2, |p: &[f64], r: &mut [f64]| {
        r[0] = 10.0 * (p[1] - p[0] * p[0]);
        r[1] = 1.0 - p[0];
    })
}

#[test]
fn bad_dimensions_and_inputs_are_typed_errors() {
    let lm = LevenbergMarquardt::default();
    let p = rosenbrock();
    assert_eq!(
        lm.minimize(&p, &mut [1.0]).unwrap_err(),
        NllsError::ParameterCount {
            expected: 2,
            found: 1
        }
    );
    assert!(matches!(
        lm.minimize(&p, &mut [f64::NAN, 1.0]),
        Err(NllsError::NonFiniteParameter { index: 0, .. })
    ));
    let no_params = FnProblem::new(0, 2, |_: &[f64], _: &mut [f64]| {});
    assert_eq!(
        lm.minimize(&no_params, &mut []).unwrap_err(),
        NllsError::Empty { what: "parameter" }
    );
    let no_residuals = FnProblem::new(1, 0, |_: &[f64], _: &mut [f64]| {});
    assert_eq!(
        lm.minimize(&no_residuals, &mut [0.0]).unwrap_err(),
        NllsError::Empty { what: "residual" }
    );
    let nan_start = FnProblem::new(1, 2, |p: &[f64], r: &mut [f64]| {
        r[0] = p[0];
        r[1] = (-1.0f64).sqrt();
    });
    assert!(matches!(
        lm.minimize(&nan_start, &mut [1.0]),
        Err(NllsError::NonFiniteStart { index: 1, .. })
    ));
    let overflow = FnProblem::new(1, 1, |_: &[f64], r: &mut [f64]| r[0] = 1e300);
    assert!(matches!(
        lm.minimize(&overflow, &mut [1.0]),
        Err(NllsError::NonFiniteStart { .. })
    ));
    let bad = LevenbergMarquardt::default().with_initial_damping(0.0);
    assert!(matches!(
        bad.minimize(&p, &mut [0.0, 0.0]),
        Err(NllsError::InvalidSetting {
            name: "initial_damping",
            ..
        })
    ));
    let bad = LevenbergMarquardt::default().with_tolerances(Tolerances {
        cost: f64::NAN,
        ..Tolerances::default()
    });
    assert!(matches!(
        bad.minimize(&p, &mut [0.0, 0.0]),
        Err(NllsError::InvalidSetting { .. })
    ));
    // Messages name the input and the expectation.
    let msg = NllsError::ParameterCount {
        expected: 2,
        found: 1,
    }
    .to_string();
    assert!(msg.contains("expected 2") && msg.contains('1'), "{msg}");
}

#[test]
fn non_finite_residuals_reject_the_step_and_the_solver_stays_in_the_valid_region() {
    // r = p − 2 is NaN for p > 1: the best reachable point is at the boundary p → 1.
    let problem = FnProblem::new(1, 1, |p: &[f64], r: &mut [f64]| {
        r[0] = if p[0] > 1.0 { f64::NAN } else { p[0] - 2.0 };
    });
    let mut p = [0.0];
    let report = LevenbergMarquardt::default()
        .minimize(&problem, &mut p)
        .unwrap();
    assert!(p[0] <= 1.0 && p[0] > 0.99, "p = {}", p[0]);
    assert!(report.final_cost < report.initial_cost && report.final_cost.is_finite());
    // An infinite cost is as bad as NaN.
    let problem = FnProblem::new(1, 1, |p: &[f64], r: &mut [f64]| {
        r[0] = if p[0] > 1.0 {
            f64::INFINITY
        } else {
            (p[0] - 2.0) * 1e-3
        };
    });
    let mut p = [0.5];
    let report = LevenbergMarquardt::default()
        .minimize(&problem, &mut p)
        .unwrap();
    assert!(p[0] <= 1.0 && report.final_cost <= report.initial_cost);
}

#[test]
fn singular_and_rank_deficient_jacobians_do_not_crash() {
    // Only p0 + p1 matters (rank 1) and p2 not at all (a zero column).
    let t = [0.0, 1.0, 2.0, 3.0];
    let problem = FnProblem::new(3, 4, move |p: &[f64], r: &mut [f64]| {
        for i in 0..4 {
            r[i] = (p[0] + p[1]) * t[i] - 2.0 * t[i];
        }
    });
    for damping in [Damping::Marquardt, Damping::Identity] {
        let mut p = [0.3, -0.7, 5.0];
        let lm = LevenbergMarquardt::default()
            .with_damping(damping)
            .with_statistics(true);
        let report = lm.minimize(&problem, &mut p).unwrap();
        approx::assert_relative_eq!(p[0] + p[1], 2.0, max_relative = 1e-9);
        assert_eq!(
            p[2].to_bits(),
            5.0f64.to_bits(),
            "a parameter without influence moved"
        );
        assert!(report.termination.converged(), "{:?}", report.termination);
        let stats = report.statistics.expect("statistics asked for");
        assert_eq!(stats.rank, 1);
        assert_eq!(stats.dependent.len(), 2);
        assert!(stats.dependent.contains(&2));
    }
    // An all-zero Jacobian (constant residuals): stops on the gradient test at once.
    let constant = FnProblem::new(2, 3, |_: &[f64], r: &mut [f64]| r.fill(1.0));
    let mut p = [1.0, 2.0];
    let report = LevenbergMarquardt::default()
        .minimize(&constant, &mut p)
        .unwrap();
    assert_eq!(report.termination, Termination::Gradient);
    assert_eq!(p.map(f64::to_bits), [1.0f64.to_bits(), 2.0f64.to_bits()]);
}

#[test]
fn budgets_stop_the_solver_and_say_so() {
    let problem = rosenbrock();
    let mut p = [-1.2, 1.0];
    let report = LevenbergMarquardt::default()
        .with_max_iterations(3)
        .minimize(&problem, &mut p)
        .unwrap();
    assert_eq!(
        (report.termination, report.iterations),
        (Termination::MaxIterations, 3)
    );
    assert!(report.final_cost < report.initial_cost);
    let mut p = [-1.2, 1.0];
    let report = LevenbergMarquardt::default()
        .with_max_evaluations(10)
        .minimize(&problem, &mut p)
        .unwrap();
    assert_eq!(report.termination, Termination::MaxEvaluations);
    // Checked before each step and Jacobian: overshoot at most one Jacobian (2n).
    assert!(report.residual_evaluations >= 10 && report.residual_evaluations <= 10 + 4);
}

/// Residual y = a·exp(b·t) with an analytic Jacobian: no finite differences are made.
struct Exponential {
    t: Vec<f64>,
    y: Vec<f64>,
}

impl LeastSquaresProblem for Exponential {
    fn num_params(&self) -> usize {
        2
    }
    fn num_residuals(&self) -> usize {
        self.t.len()
    }
    fn residuals(&self, p: &[f64], out: &mut [f64]) {
        for ((o, t), y) in out.iter_mut().zip(&self.t).zip(&self.y) {
            *o = p[0] * (p[1] * t).exp() - y;
        }
    }
    fn jacobian(&self, p: &[f64], jac: &mut [f64]) -> bool {
        let m = self.t.len();
        for (i, t) in self.t.iter().enumerate() {
            jac[i] = (p[1] * t).exp();
            jac[m + i] = p[0] * t * (p[1] * t).exp();
        }
        true
    }
}

#[test]
fn an_analytic_jacobian_is_used_when_provided() {
    let t: Vec<f64> = (0..10).map(|i| i as f64 / 3.0).collect();
    let y = t
        .iter()
        .map(|t| 0.7 * (-0.4 * t).exp() + 0.01 * (5.0 * t).sin())
        .collect();
    let problem = Exponential { t, y };
    let mut p = [1.0, 0.0];
    let report = LevenbergMarquardt::default()
        .minimize(&problem, &mut p)
        .unwrap();
    assert!(report.termination.converged(), "{:?}", report.termination);
    // One evaluation at the start plus one per step that was evaluated.
    assert!(report.residual_evaluations <= report.iterations + 1);
    // Same answer with forward differences.
    let closure = FnProblem::new(2, 10, |q: &[f64], r: &mut [f64]| problem.residuals(q, r));
    let mut q = [1.0, 0.0];
    LevenbergMarquardt::default()
        .minimize(&closure, &mut q)
        .unwrap();
    approx::assert_relative_eq!(p[0], q[0], max_relative = 1e-7);
    approx::assert_relative_eq!(p[1], q[1], max_relative = 1e-7);
}

#[test]
fn results_are_bitwise_identical_at_any_thread_count_and_with_a_reused_workspace() {
    let osborne2 = problems()
        .into_iter()
        .find(|p| p.name == "osborne2")
        .unwrap();
    let solve = |parallelism: Parallelism, threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut x = osborne2.start.clone();
            let lm = LevenbergMarquardt::default().with_parallelism(parallelism);
            let report = lm.minimize(&osborne2, &mut x).unwrap();
            (
                x.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                report.iterations,
            )
        })
    };
    let reference = solve(Parallelism::Sequential, 1);
    assert_eq!(solve(Parallelism::Parallel, 1), reference);
    assert_eq!(solve(Parallelism::Parallel, 4), reference);
    assert_eq!(solve(Parallelism::Auto, 3), reference);
    // A workspace reused across solves (and first sized for another problem).
    let mut ws = Workspace::new(3, 2);
    let lm = LevenbergMarquardt::default().with_parallelism(Parallelism::Sequential);
    for _ in 0..2 {
        let mut x = osborne2.start.clone();
        lm.minimize_with_workspace(&osborne2, &mut x, &mut ws)
            .unwrap();
        assert_eq!(
            x.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            reference.0
        );
    }
}

#[test]
fn marquardt_damping_is_invariant_to_parameter_scale() {
    // Bard with the parameters measured in units 1e-6 and 1e4 times the original.
    let bard = problems().into_iter().find(|p| p.name == "bard").unwrap();
    let scale = [1e-6, 1.0, 1e4];
    let scaled = FnProblem::new(3, 15, |q: &[f64], r: &mut [f64]| {
        let p = [q[0] * scale[0], q[1] * scale[1], q[2] * scale[2]];
        bard.residuals(&p, r);
    });
    let mut p = bard.start.clone();
    let a = LevenbergMarquardt::default()
        .minimize(&bard, &mut p)
        .unwrap();
    let mut q: Vec<f64> = bard.start.iter().zip(&scale).map(|(p, s)| p / s).collect();
    let b = LevenbergMarquardt::default()
        .minimize(&scaled, &mut q)
        .unwrap();
    approx::assert_relative_eq!(a.final_cost, b.final_cost, max_relative = 1e-9);
    for j in 0..3 {
        approx::assert_relative_eq!(p[j], q[j] * scale[j], max_relative = 1e-6);
    }
    assert!(
        a.iterations.abs_diff(b.iterations) <= 1,
        "{} vs {}",
        a.iterations,
        b.iterations
    );
}

/// Brute-force reference for the covariance: the normal-equations inverse of a quadratic
/// fit by cofactors.
#[test]
fn statistics_match_the_linear_regression_formula() {
    let t: Vec<f64> = (0..12).map(|i| i as f64 * 0.5 - 2.0).collect();
    let y: Vec<f64> = t
        .iter()
        .map(|t| 1.0 - 0.5 * t + 0.25 * t * t + 0.1 * (7.0 * t).sin())
        .collect();
    let problem = FnProblem::new(3, t.len(), |p: &[f64], r: &mut [f64]| {
        for i in 0..t.len() {
            r[i] = p[0] + p[1] * t[i] + p[2] * t[i] * t[i] - y[i];
        }
    });
    let mut p = [0.0; 3];
    let report = LevenbergMarquardt::default()
        .with_statistics(true)
        .minimize(&problem, &mut p)
        .unwrap();
    let stats = report.statistics.unwrap();
    // XᵀX and its inverse by cofactors.
    let mut a = [[0.0; 3]; 3];
    for &ti in &t {
        let row = [1.0, ti, ti * ti];
        for i in 0..3 {
            for j in 0..3 {
                a[i][j] += row[i] * row[j];
            }
        }
    }
    let cof = |i: usize, j: usize| {
        let r: Vec<usize> = (0..3).filter(|&k| k != i).collect();
        let c: Vec<usize> = (0..3).filter(|&k| k != j).collect();
        let minor = a[r[0]][c[0]] * a[r[1]][c[1]] - a[r[0]][c[1]] * a[r[1]][c[0]];
        if (i + j).is_multiple_of(2) {
            minor
        } else {
            -minor
        }
    };
    let det: f64 = (0..3).map(|j| a[0][j] * cof(0, j)).sum();
    let sse = 2.0 * report.final_cost;
    let sigma2 = sse / (t.len() - 3) as f64;
    approx::assert_relative_eq!(stats.sigma2, sigma2, max_relative = 1e-12);
    for i in 0..3 {
        for j in 0..3 {
            let expected = sigma2 * cof(j, i) / det;
            approx::assert_relative_eq!(
                stats.covariance_of(i, j),
                expected,
                max_relative = 1e-6,
                epsilon = 1e-15
            );
        }
    }
    assert_eq!((stats.rank, stats.degrees_of_freedom), (3, 9));
    // The standalone function agrees with the report.
    let again = statistics(&problem, &p).unwrap();
    for j in 0..3 {
        approx::assert_relative_eq!(
            again.standard_errors[j],
            stats.standard_errors[j],
            max_relative = 1e-9
        );
    }
}

#[test]
fn cost_history_is_recorded_and_ends_at_the_final_cost() {
    let mut p = [-1.2, 1.0];
    let report = LevenbergMarquardt::default()
        .with_cost_history(true)
        .minimize(&rosenbrock(), &mut p)
        .unwrap();
    assert_eq!(report.cost_history.len(), report.iterations + 1);
    assert_eq!(
        report.cost_history[0].to_bits(),
        report.initial_cost.to_bits()
    );
    assert_eq!(
        report.cost_history.last().unwrap().to_bits(),
        report.final_cost.to_bits()
    );
    assert!(report.cost_history.windows(2).all(|w| w[1] <= w[0]));
}
