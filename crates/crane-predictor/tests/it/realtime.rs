//! The real-time predictor against a naive iterated prediction.

use crane_predictor::{
    Coupling, CraneModel, History, Output, RealtimePredictor, RunConstants, Terminal,
    TerminalConfig,
};
use gp_core::Symbol;
use proptest::prelude::*;

use crate::common::{naive_predict, random_model, random_tree};

const C: RunConstants = RunConstants {
    mass: 20.0,
    gravity: 9.81,
    rope_length: 1.5,
    sample_time: 0.1,
};

/// The terminal row of `model` at absolute time `t` of the given signals.
fn row(model: &CraneModel, t: usize, u: &[f64], y: [&[f64]; 2]) -> Vec<f64> {
    model
        .terminals()
        .iter()
        .map(|&term| match term {
            Terminal::Input { lag } => u[t - lag],
            Terminal::Output { output, lag } => y[output.index()][t - lag],
            c => C.value(c).unwrap(),
        })
        .collect()
}

/// Naive iterated prediction: copy the signals, overwrite predicted samples one by one.
fn naive(
    models: &[&CraneModel],
    k: usize,
    horizon: usize,
    u: &[f64],
    x: &[f64],
    a: &[f64],
) -> Vec<f64> {
    let mut y = [x[..k].to_vec(), a[..k].to_vec()];
    let mut out = vec![0.0; models.len() * horizon];
    for j in 0..horizon {
        let preds: Vec<f64> = models
            .iter()
            .map(|m| naive_predict(m, &row(m, k + j, u, [&y[0], &y[1]])))
            .collect();
        for (mi, (m, p)) in models.iter().zip(preds).enumerate() {
            y[m.output().index()].push(p);
            out[mi * horizon + j] = p;
        }
        // An output no model predicts is never read (checked by the predictor).
        for v in &mut y {
            if v.len() < k + j + 1 {
                v.push(f64::NAN);
            }
        }
    }
    out
}

fn signals(seed: u64, n: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let f = |a: f64, b: f64| {
        (0..n)
            .map(|i| (a * i as f64 + b + seed as f64).sin())
            .collect::<Vec<f64>>()
    };
    (f(0.37, 0.1), f(0.11, 1.0), f(0.23, 2.0))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn uncoupled_equals_naive_iteration(seed in 0u64..10_000, horizon in 1usize..25, sway in any::<bool>()) {
        let out = if sway { Output::Sway } else { Output::Position };
        let m = random_model(seed, out, &[Symbol::Add, Symbol::Sub, Symbol::Mul, Symbol::Aq, Symbol::Tanh]);
        let (u, x, a) = signals(seed, 60);
        let k = 10;
        let mut p = RealtimePredictor::new(&[&m], horizon, C).unwrap();
        let mut got = vec![0.0; horizon];
        let h = History { u_past: &u[..k], u_future: &u[k..k + horizon], x_past: &x[..k], alpha_past: &a[..k] };
        p.predict(&h, &mut got).unwrap();
        let want = naive(&[&m], k, horizon, &u, &x, &a);
        for (g, w) in got.iter().zip(&want) {
            prop_assert_eq!(g.to_bits(), w.to_bits());
        }
    }

    #[test]
    fn coupled_equals_naive_iteration(seed in 0u64..10_000, horizon in 1usize..25) {
        let cfg = TerminalConfig::simulation().with_coupling(Coupling::Coupled);
        let mk = |s: u64, o: Output| {
            let base = random_model(s, o, &[Symbol::Add, Symbol::Sub, Symbol::Mul, Symbol::Aq]);
            let terms = cfg.terminals(o);
            // Re-draw the genes over the coupled set (which has 3 more terminals).
            let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(s);
            let genes = base.genes().iter().map(|_| random_tree(&mut rng, terms.len(), &[Symbol::Add, Symbol::Mul, Symbol::Aq], 4)).collect();
            CraneModel::new(o, terms, genes, base.bias(), base.weights().to_vec()).unwrap()
        };
        let mx = mk(seed, Output::Position);
        let ma = mk(seed + 1, Output::Sway);
        let (u, x, a) = signals(seed, 60);
        let k = 7;
        let mut p = RealtimePredictor::new(&[&mx, &ma], horizon, C).unwrap();
        let mut got = vec![0.0; 2 * horizon];
        let h = History { u_past: &u[..k], u_future: &u[k..k + horizon - 1], x_past: &x[..k], alpha_past: &a[..k] };
        p.predict(&h, &mut got).unwrap();
        let want = naive(&[&mx, &ma], k, horizon, &u, &x, &a);
        for (g, w) in got.iter().zip(&want) {
            prop_assert_eq!(g.to_bits(), w.to_bits());
        }
    }
}

#[test]
fn bad_setups_and_short_histories_are_errors() {
    let coupled = TerminalConfig::simulation().with_coupling(Coupling::Coupled);
    let terms = coupled.terminals(Output::Position);
    let reads_alpha = CraneModel::new(
        Output::Position,
        terms,
        vec![gp_core::Tree::leaf(Symbol::Var(8))],
        0.0,
        vec![1.0],
    )
    .unwrap();
    let e = RealtimePredictor::new(&[&reads_alpha], 5, C).unwrap_err();
    assert!(e.to_string().contains("reads alpha lags"), "{e}");
    let m = random_model(3, Output::Position, &[Symbol::Add]);
    assert!(RealtimePredictor::new(&[&m, &m], 5, C).is_err());
    assert!(RealtimePredictor::new(&[&m], 0, C).is_err());
    assert!(RealtimePredictor::new(&[], 5, C).is_err());
    let mut p = RealtimePredictor::new(&[&m], 5, C).unwrap();
    assert_eq!(p.input_history(), 5);
    assert_eq!(p.output_history(), 3);
    let mut out = [0.0; 5];
    let long = [0.0; 10];
    let h = History {
        u_past: &long[..4],
        u_future: &long,
        x_past: &long,
        alpha_past: &[],
    };
    assert!(
        p.predict(&h, &mut out)
            .unwrap_err()
            .to_string()
            .contains("u_past has 4 samples")
    );
    let h = History {
        u_past: &long,
        u_future: &long[..3],
        x_past: &long,
        alpha_past: &[],
    };
    assert!(
        p.predict(&h, &mut out)
            .unwrap_err()
            .to_string()
            .contains("u_future")
    );
    let h = History {
        u_past: &long,
        u_future: &long,
        x_past: &long[..2],
        alpha_past: &[],
    };
    assert!(
        p.predict(&h, &mut out)
            .unwrap_err()
            .to_string()
            .contains("x_past")
    );
    let h = History {
        u_past: &long,
        u_future: &long,
        x_past: &long,
        alpha_past: &[],
    };
    assert!(p.predict(&h, &mut out[..4]).is_err());
    p.predict(&h, &mut out).unwrap();
    assert!(
        p.set_constants(RunConstants {
            rope_length: -1.0,
            ..C
        })
        .is_err()
    );
}

#[test]
fn diverging_models_give_non_finite_predictions_not_panics() {
    // x(k) = 1e200 * x(k-1)^2 overflows within two steps.
    let terms = TerminalConfig::simulation().terminals(Output::Position);
    let gene = gp_core::Tree::from_postfix(&[Symbol::Var(5), Symbol::Var(5), Symbol::Mul]).unwrap();
    let m = CraneModel::new(Output::Position, terms, vec![gene], 0.0, vec![1e200]).unwrap();
    let mut p = RealtimePredictor::new(&[&m], 4, C).unwrap();
    let mut out = [0.0; 4];
    let s = [1.0; 8];
    p.predict(
        &History {
            u_past: &s,
            u_future: &s,
            x_past: &s,
            alpha_past: &[],
        },
        &mut out,
    )
    .unwrap();
    assert!(out[0].is_finite());
    assert!(out[1..].iter().all(|v| !v.is_finite()));
}
