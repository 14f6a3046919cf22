//! Symbolic regression recovers exact polynomial targets with `+ − × aq` (issue 6).
//!
//! The criterion is R² > 0.999999 in at least 8 of 10 seeds with the default budget
//! (population 200, 100 generations); that version runs with `CRANE_SLOW_TESTS=1`. By
//! default a reduced version runs: 3 seeds with population 100 and 40 generations, and at
//! least 2 of the 3 must reach the same R², on the training grid and on a held-out grid.

use mggp::{MggpConfig, symbolic_regression};

use crate::mggp_util::{Problem, with_data};

const R2: f64 = 0.999999;

fn slow() -> bool {
    std::env::var("CRANE_SLOW_TESTS").is_ok_and(|v| v == "1")
}

fn successes(f: fn(&[f64]) -> f64, vars: usize) -> (usize, usize) {
    let (seeds, config) = if slow() {
        (10, MggpConfig::default())
    } else {
        (
            3,
            MggpConfig {
                population_size: 100,
                generations: 40,
                ..MggpConfig::default()
            },
        )
    };
    let train = Problem::new(vars, 60, -1.0, 1.0, f);
    // Held out: a shifted, finer grid inside the training range.
    let test = Problem::new(vars, 90, -0.97, 0.98, f);
    let mut ok = 0;
    for seed in 0..seeds {
        let config = MggpConfig {
            seed,
            ..config.clone()
        }
        .validate()
        .unwrap();
        let result = with_data(&train, |d| symbolic_regression(&config, &train.ps, d)).unwrap();
        let best = result.best().unwrap();
        let (r2_train, r2_test) = (train.r2(&best.model), test.r2(&best.model));
        if r2_train > R2 && r2_test > R2 {
            ok += 1;
        } else {
            eprintln!(
                "seed {seed}: R² {r2_train} / {r2_test}: {}",
                best.model.to_infix(&train.ps)
            );
        }
    }
    (ok, seeds as usize)
}

fn check(f: fn(&[f64]) -> f64, vars: usize) {
    let (ok, seeds) = successes(f, vars);
    let need = if seeds == 10 { 8 } else { 2 };
    assert!(
        ok >= need,
        "{ok} of {seeds} seeds reached R² > {R2}, need {need}"
    );
}

#[test]
fn cubic_polynomial() {
    check(|x| x[0].powi(3) + x[0].powi(2) + x[0], 1);
}

#[test]
fn quartic_polynomial() {
    check(|x| x[0].powi(4) + x[0].powi(3) + x[0].powi(2) + x[0], 1);
}

#[test]
fn two_variable_polynomial() {
    check(|x| x[0] * x[1] + x[0] * x[0], 2);
}
