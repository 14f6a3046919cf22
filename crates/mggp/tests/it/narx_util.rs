//! Shared helpers of the NARX tests: random trees and data, and the naive per-start
//! reference of the iterated prediction.

use gp_core::eval::eval_row;
use gp_core::{Symbol, Tree};
use mggp::Model;
use mggp::narx::{NarxRun, NarxSpec, Term};
use rand::{Rng, RngExt};

/// A random tree over `nvars` variables with `+ − × aq` and constants, at most `depth` deep.
pub fn random_tree<R: Rng + ?Sized>(rng: &mut R, nvars: usize, depth: usize) -> Tree {
    fn go<R: Rng + ?Sized>(rng: &mut R, nvars: usize, depth: usize, out: &mut Vec<Symbol>) {
        if depth <= 1 || rng.random_bool(0.35) {
            if rng.random_bool(0.8) {
                out.push(Symbol::Var(rng.random_range(0..nvars) as u16));
            } else {
                out.push(Symbol::Const(rng.random_range(-1.0..1.0)));
            }
            return;
        }
        go(rng, nvars, depth - 1, out);
        go(rng, nvars, depth - 1, out);
        let ops = [Symbol::Add, Symbol::Sub, Symbol::Mul, Symbol::Aq];
        out.push(ops[rng.random_range(0..ops.len())]);
    }
    let mut s = Vec::new();
    go(rng, nvars, depth, &mut s);
    Tree::from_postfix(&s).unwrap()
}

/// A random model of `genes` genes over `nvars` variables with small weights.
pub fn random_model<R: Rng + ?Sized>(
    rng: &mut R,
    nvars: usize,
    genes: usize,
    depth: usize,
) -> Model {
    let g = (0..genes).map(|_| random_tree(rng, nvars, depth)).collect();
    let w = (0..genes).map(|_| rng.random_range(-0.6..0.6)).collect();
    Model::new(g, rng.random_range(-0.2..0.2), w)
}

/// A run with random smooth-ish inputs/outputs.
pub fn random_run<R: Rng + ?Sized>(rng: &mut R, spec: &NarxSpec, name: &str, n: usize) -> NarxRun {
    let mut series = |_| {
        (0..n)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect::<Vec<f64>>()
    };
    let inputs = (0..spec.inputs().len()).map(&mut series).collect();
    let outputs = (0..spec.outputs().len()).map(&mut series).collect();
    let constants = (0..spec.constants().len())
        .map(|_| rng.random_range(0.5..2.0))
        .collect();
    NarxRun {
        name: name.into(),
        inputs,
        outputs,
        constants,
    }
}

/// Naive reference: the iterated predictions of `models` (output, model) from start `s` of
/// `run` for horizons 1..=p, one start at a time with the recursive row evaluator, with the
/// divergence rule of `mggp::narx::predict` (bounds from `bound_runs`, factor 10).
/// Returns `[h][model]`.
pub fn naive_horizons(
    spec: &NarxSpec,
    models: &[(usize, &Model)],
    bound_runs: &[NarxRun],
    run: &NarxRun,
    s: usize,
    p: usize,
) -> Vec<Vec<f64>> {
    let bounds: Vec<(f64, f64)> = models
        .iter()
        .map(|&(o, _)| {
            let all = bound_runs.iter().flat_map(|r| r.outputs[o].iter().copied());
            let lo = all.clone().fold(f64::INFINITY, f64::min);
            let hi = all.fold(f64::NEG_INFINITY, f64::max);
            let range = (hi - lo).max(1e-9 * lo.abs().max(hi.abs()).max(1.0));
            (0.5 * (lo + hi), 10.0 * range)
        })
        .collect();
    let mut pred: Vec<Vec<f64>> = Vec::new(); // [h][model]
    for h in 0..p {
        let t = s + h;
        let mut now = Vec::new();
        for (mi, &(o, model)) in models.iter().enumerate() {
            let rs = spec.regressors(o);
            let row: Vec<f64> = rs
                .terms()
                .iter()
                .map(|&term| match term {
                    Term::Output { channel, lag } if lag <= h => {
                        let slot = models.iter().position(|&(c, _)| c == channel).unwrap();
                        pred[h - lag][slot]
                    }
                    _ => run.value(term, t),
                })
                .collect();
            let mut y = model.bias();
            for (g, w) in model.genes().iter().zip(model.weights()) {
                y += w * eval_row(g, &row);
            }
            let (mid, half) = bounds[mi];
            if (y - mid).abs().is_nan() || (y - mid).abs() > half {
                y = f64::NAN;
            }
            now.push(y);
        }
        pred.push(now);
    }
    pred
}

/// Equal within a relative tolerance, or both NaN.
pub fn close(a: f64, b: f64, rel: f64) -> bool {
    (a.is_nan() && b.is_nan()) || (a - b).abs() <= rel * (1.0 + a.abs().max(b.abs()))
}
