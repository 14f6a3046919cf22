//! Evaluation counts on the MGH problems against MINPACK's published ones.
//!
//! The reference is the output of MINPACK's own test driver for `lmder1` (`lmddrv`, with
//! `tol = √ε`, analytic Jacobians), as distributed with MINPACK and C/MINPACK
//! (`examples/ref/lmddrv.fortran.ref`): for each problem and start (×1, ×10, ×100 the
//! standard start, MGH 1981 §3) the function evaluations `nfev` (start and trial points),
//! the Jacobian evaluations `njev` and the final `‖r‖`. Our counterparts are
//! [`Report::step_evaluations`] and [`Report::jacobian_evaluations`] of the default solver
//! (finite-difference Jacobians, whose residual calls are not function evaluations in
//! MINPACK's sense: `lmder` gets the Jacobian from the user).
//!
//! The bar (issue 17): the median over the problems of our count over MINPACK's is at
//! most 1.5, for function and for Jacobian evaluations. Only runs where MINPACK converged
//! (info 1–4) count, and each must end at MINPACK's final `‖r‖` (to 1e-6 relative, or both
//! below 1e-10), so a cheap stop at a worse point cannot pass.

use nlls::{LeastSquaresProblem, LevenbergMarquardt, Report};

use crate::mgh::problems;

/// (our problem name, start factor, MINPACK nfev, MINPACK njev, MINPACK final ‖r‖), from
/// the `lmder1` summary of `lmddrv` (MINPACK problem numbers 4–14, 17, 18 that our MGH
/// module implements; Watson with n = 6).
pub const MINPACK_LMDER1: &[(&str, f64, usize, usize, f64)] = &[
    ("rosenbrock", 1.0, 21, 16, 0.0),
    ("rosenbrock", 10.0, 8, 5, 0.0),
    ("rosenbrock", 100.0, 6, 4, 0.0),
    ("helical_valley", 1.0, 11, 8, 0.9936523e-16),
    ("helical_valley", 10.0, 20, 15, 0.1044679e-18),
    ("helical_valley", 100.0, 19, 16, 0.3138778e-28),
    ("powell_singular", 1.0, 59, 58, 0.6109328e-33),
    ("powell_singular", 10.0, 72, 71, 0.9103608e-39),
    ("powell_singular", 100.0, 68, 67, 0.2330524e-34),
    ("freudenstein_roth", 1.0, 14, 8, 0.6998875e+01),
    ("freudenstein_roth", 10.0, 19, 12, 0.6998875e+01),
    ("freudenstein_roth", 100.0, 24, 17, 0.6998875e+01),
    ("bard", 1.0, 6, 5, 0.9063596e-01),
    ("bard", 10.0, 37, 36, 0.4174769e+01),
    ("bard", 100.0, 14, 13, 0.4174769e+01),
    ("kowalik_osborne", 1.0, 18, 16, 0.1753584e-01),
    ("kowalik_osborne", 10.0, 78, 70, 0.3205219e-01),
    ("meyer", 1.0, 126, 116, 0.9377945e+01),
    ("watson", 1.0, 8, 7, 0.4782959e-01),
    ("watson", 10.0, 14, 13, 0.4782959e-01),
    ("watson", 100.0, 15, 14, 0.4782959e-01),
    ("box_3d", 1.0, 7, 6, 0.2419675e-15),
    ("jennrich_sampson", 1.0, 21, 12, 0.1115178e+02),
    ("brown_dennis", 1.0, 254, 236, 0.2929543e+03),
    ("brown_dennis", 10.0, 53, 42, 0.2929543e+03),
    ("brown_dennis", 100.0, 237, 221, 0.2929543e+03),
    ("osborne1", 1.0, 18, 15, 0.7392493e-02),
    ("osborne2", 1.0, 16, 12, 0.2003440e+00),
];

/// MGH's scaled starts: `factor·x₀`, or `factor` in every entry when `x₀ = 0` (MINPACK's
/// `initpt`, used for Watson); the standard start itself for factor 1.
fn scaled_start(start: &[f64], factor: f64) -> Vec<f64> {
    if factor.to_bits() == 1.0f64.to_bits() {
        start.to_vec()
    } else if start.iter().all(|&v| v == 0.0) {
        vec![factor; start.len()]
    } else {
        start.iter().map(|v| v * factor).collect()
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let k = v.len();
    if k % 2 == 1 {
        v[k / 2]
    } else {
        0.5 * (v[k / 2 - 1] + v[k / 2])
    }
}

/// Runs every reference case; returns (name, factor, report, final ‖r‖) per case.
pub fn run_all(lm: &LevenbergMarquardt) -> Vec<(&'static str, f64, Report, f64)> {
    let all = problems();
    MINPACK_LMDER1
        .iter()
        .map(|&(name, factor, ..)| {
            let problem = all.iter().find(|p| p.name == name).unwrap();
            let mut x = scaled_start(&problem.start, factor);
            let report = lm.minimize(problem, &mut x).unwrap();
            let mut r = vec![0.0; problem.num_residuals()];
            problem.residuals(&x, &mut r);
            let norm = r.iter().map(|v| v * v).sum::<f64>().sqrt();
            (name, factor, report, norm)
        })
        .collect()
}

#[test]
fn scaled_starts_match_minpack_initial_norms() {
    // MINPACK's printed initial ‖r‖ for a few scaled starts: the starts are the same.
    let all = problems();
    for (name, factor, norm) in [
        ("watson", 1.0, 0.5477226e+01),
        ("rosenbrock", 10.0, 0.1340063e+04),
        ("helical_valley", 10.0, 0.1029563e+03),
        ("watson", 10.0, 0.6433126e+04),
        ("brown_dennis", 100.0, 0.6121125e+08),
    ] {
        let problem = all.iter().find(|p| p.name == name).unwrap();
        let x = scaled_start(&problem.start, factor);
        let mut r = vec![0.0; problem.num_residuals()];
        problem.residuals(&x, &mut r);
        let ours = r.iter().map(|v| v * v).sum::<f64>().sqrt();
        approx::assert_relative_eq!(ours, norm, max_relative = 1e-6);
    }
}

#[test]
fn default_solver_needs_at_most_one_and_a_half_times_minpack_evaluations() {
    let runs = run_all(&LevenbergMarquardt::default());
    let mut fev_ratios = Vec::new();
    let mut jev_ratios = Vec::new();
    let mut table = Vec::new();
    let mut wrong = Vec::new();
    for ((name, factor, report, norm), &(_, _, nfev, njev, minpack_norm)) in
        runs.iter().zip(MINPACK_LMDER1)
    {
        let same = (norm - minpack_norm).abs() <= 1e-6 * minpack_norm
            || (*norm <= 1e-10 && minpack_norm <= 1e-10);
        if !same {
            wrong.push(format!(
                "{name} x{factor}: ‖r‖ {norm:e}, MINPACK {minpack_norm:e}"
            ));
        }
        let fr = report.step_evaluations as f64 / nfev as f64;
        let jr = report.jacobian_evaluations as f64 / njev as f64;
        fev_ratios.push(fr);
        jev_ratios.push(jr);
        table.push(format!(
            "{name:>18} x{factor:<3}: nfev {:4} / {nfev:4} = {fr:5.2}  njev {:4} / {njev:4} = {jr:5.2}  ({:?})",
            report.step_evaluations, report.jacobian_evaluations, report.termination
        ));
    }
    let table = table.join("\n");
    assert!(wrong.is_empty(), "{wrong:#?}\n{table}");
    let (mf, mj) = (median(fev_ratios), median(jev_ratios));
    assert!(
        mf <= 1.5 && mj <= 1.5,
        "median ratios: nfev {mf:.2}, njev {mj:.2}\n{table}"
    );
}
