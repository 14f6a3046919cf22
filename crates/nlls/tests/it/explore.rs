//! Measurements behind the defaults (docs/bench-records/2026-12-17-nlls.md): NIST StRD
//! digits and MGH evaluation ratios against MINPACK for several settings. Run with
//! `cargo test -p nlls --test it explore -- --ignored --nocapture`.

use nlls::{FiniteDifference, LevenbergMarquardt, Method, Tolerances};

use crate::mgh_counts::{MINPACK_LMDER1, run_all};
use crate::nist::{problems, solve};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let k = v.len();
    if k % 2 == 1 {
        v[k / 2]
    } else {
        0.5 * (v[k / 2 - 1] + v[k / 2])
    }
}

fn summary(label: &str, lm: &LevenbergMarquardt) {
    let nist = problems();
    let (mut ok1, mut ok2, mut evals) = (0, 0, 0usize);
    let mut low = Vec::new();
    for p in &nist {
        let (d1, _, r1) = solve(p, &p.start1, lm);
        let (d2, _, r2) = solve(p, &p.start2, lm);
        ok1 += usize::from(d1 >= 6.0);
        ok2 += usize::from(d2 >= 6.0);
        evals += r1.residual_evaluations + r2.residual_evaluations;
        if d1 < 6.0 || d2 < 6.0 {
            low.push(format!("{} {d1:.1}/{d2:.1}", p.name));
        }
    }
    let runs = run_all(lm);
    let mut fr = Vec::new();
    let mut jr = Vec::new();
    let mut failed = 0;
    for ((_, _, report, norm), &(_, _, nfev, njev, minpack_norm)) in runs.iter().zip(MINPACK_LMDER1)
    {
        let same = (norm - minpack_norm).abs() <= 1e-6 * minpack_norm
            || (*norm <= 1e-10 && minpack_norm <= 1e-10);
        failed += usize::from(!same);
        fr.push(report.step_evaluations as f64 / nfev as f64);
        jr.push(report.jacobian_evaluations as f64 / njev as f64);
    }
    println!(
        "EXPLORE {label:<44} NIST >=6 digits {ok1:2}/27 {ok2:2}/27, {evals:6} evaluations | MGH median nfev {:.2} njev {:.2}, {failed} off the minimum | below 6: {}",
        median(fr),
        median(jr),
        low.join(", ")
    );
}

#[test]
#[ignore = "measurement; prints a table"]
fn explore_settings() {
    let tight = Tolerances::default();
    let minpack = Tolerances {
        gradient: 0.0,
        step: 1.49e-8,
        cost: 1.49e-8,
        absolute_cost: 0.0,
    };
    let mid = Tolerances {
        gradient: 0.0,
        step: 1e-10,
        cost: 1e-12,
        absolute_cost: 0.0,
    };
    for (fd_label, fd) in [
        ("adaptive", FiniteDifference::Adaptive),
        ("central", FiniteDifference::Central),
        ("forward", FiniteDifference::Forward),
    ] {
        for (tol_label, tol) in [
            ("tol default", tight),
            ("tol xtol 1e-10 ftol 1e-12", mid),
            ("tol MINPACK sqrt(eps)", minpack),
        ] {
            let lm = LevenbergMarquardt::default()
                .with_finite_difference(fd)
                .with_tolerances(tol);
            summary(&format!("trust {fd_label} {tol_label}"), &lm);
        }
    }
    for xtol in [1e-8, 1e-10, 1e-12, 1e-15] {
        for ftol in [1e-12, 1e-13, 1e-14, 1e-15] {
            let tol = Tolerances {
                gradient: 0.0,
                step: xtol,
                cost: ftol,
                absolute_cost: 0.0,
            };
            summary(
                &format!("trust adaptive xtol {xtol:e} ftol {ftol:e}"),
                &LevenbergMarquardt::default().with_tolerances(tol),
            );
        }
    }
    summary("nielsen_v1", &LevenbergMarquardt::nielsen_v1());
    summary(
        "nielsen adaptive tol 1e-15",
        &LevenbergMarquardt::nielsen_v1()
            .with_finite_difference(FiniteDifference::Adaptive)
            .with_tolerances(tight),
    );
    let _ = Method::Nielsen;
}

#[test]
#[ignore = "measurement; prints a table"]
fn explore_tables() {
    for (label, lm) in [
        ("default", LevenbergMarquardt::default()),
        ("nielsen_v1", LevenbergMarquardt::nielsen_v1()),
    ] {
        for p in problems() {
            let (d1, _, r1) = solve(&p, &p.start1, &lm);
            let (d2, _, r2) = solve(&p, &p.start2, &lm);
            println!(
                "NIST {label} | {} | {d1:.2} | {} | {} | {d2:.2} | {} | {} |",
                p.name,
                r1.residual_evaluations,
                r1.iterations,
                r2.residual_evaluations,
                r2.iterations
            );
        }
        for ((name, factor, report, _), &(_, _, nfev, njev, _)) in
            run_all(&lm).iter().zip(MINPACK_LMDER1)
        {
            println!(
                "MGH {label} | {name} ×{factor} | {} / {nfev} | {} / {njev} | {:?} |",
                report.step_evaluations, report.jacobian_evaluations, report.termination
            );
        }
    }
}
