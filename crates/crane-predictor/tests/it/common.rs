//! Shared helpers: random crane models and an independent naive evaluator.

use crane_predictor::{CraneModel, Output, TerminalConfig};
use gp_core::functions::{aq, pexp, plog, psqrt};
use gp_core::{Symbol, Tree};
use rand::RngExt;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// A random tree over `n_vars` variables using the given functions, grown to `depth`.
pub fn random_tree(
    rng: &mut ChaCha8Rng,
    n_vars: usize,
    functions: &[Symbol],
    depth: usize,
) -> Tree {
    let mut out = Vec::new();
    grow(rng, n_vars, functions, depth, &mut out);
    Tree::from_postfix(&out).unwrap()
}

fn grow(
    rng: &mut ChaCha8Rng,
    n_vars: usize,
    functions: &[Symbol],
    depth: usize,
    out: &mut Vec<Symbol>,
) {
    if depth <= 1 || rng.random_bool(0.3) {
        if rng.random_bool(0.15) {
            out.push(Symbol::Const(rng.random_range(-3.0..3.0)));
        } else {
            out.push(Symbol::Var(rng.random_range(0..n_vars) as u16));
        }
        return;
    }
    let f = functions[rng.random_range(0..functions.len())];
    for _ in 0..f.arity() {
        grow(rng, n_vars, functions, depth - 1, out);
    }
    out.push(f);
}

/// A random model of up to 8 genes over the simulation terminal set of `output`.
pub fn random_model(seed: u64, output: Output, functions: &[Symbol]) -> CraneModel {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let terminals = TerminalConfig::simulation().terminals(output);
    let n_genes = rng.random_range(1..=8);
    let genes: Vec<Tree> = (0..n_genes)
        .map(|_| random_tree(&mut rng, terminals.len(), functions, 5))
        .collect();
    let weights: Vec<f64> = (0..n_genes).map(|_| rng.random_range(-2.0..2.0)).collect();
    let bias = rng.random_range(-1.0..1.0);
    CraneModel::new(output, terminals, genes, bias, weights).unwrap()
}

/// Random terminal rows (lagged signals in [-2, 2], then m, g, 1/l, ts).
pub fn random_rows(seed: u64, n_rows: usize, n_terminals: usize) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n_rows)
        .map(|_| {
            let mut r: Vec<f64> = (0..n_terminals)
                .map(|_| rng.random_range(-2.0..2.0))
                .collect();
            let n = r.len();
            r[n - 4] = rng.random_range(10.0..50.0);
            r[n - 3] = 9.81;
            r[n - 2] = 1.0 / rng.random_range(0.5..3.0);
            r[n - 1] = 0.1;
            r
        })
        .collect()
}

/// Naive recursive evaluation, written independently of the crate's compiled code.
pub fn naive_eval(tree: &Tree, row: &[f64]) -> f64 {
    fn at(tree: &Tree, i: usize, row: &[f64]) -> f64 {
        let s = tree.nodes()[i].symbol();
        let ch = tree.children(i);
        let arg = |k: usize| at(tree, ch[k], row);
        match s {
            Symbol::Var(v) => row[usize::from(v)],
            Symbol::Const(c) => c,
            Symbol::Add => arg(0) + arg(1),
            Symbol::Sub => arg(0) - arg(1),
            Symbol::Mul => arg(0) * arg(1),
            Symbol::Aq => aq(arg(0), arg(1)),
            Symbol::Neg => -arg(0),
            Symbol::Square => arg(0) * arg(0),
            Symbol::Sqrt => psqrt(arg(0)),
            Symbol::Sin => arg(0).sin(),
            Symbol::Cos => arg(0).cos(),
            Symbol::Tanh => arg(0).tanh(),
            Symbol::Exp => pexp(arg(0)),
            Symbol::Log => plog(arg(0)),
        }
    }
    at(tree, tree.len() - 1, row)
}

/// `θ₀ + Σ θᵢ Gᵢ(row)` summed left to right with the naive evaluator.
pub fn naive_predict(model: &CraneModel, row: &[f64]) -> f64 {
    let mut y = model.bias();
    for (g, w) in model.genes().iter().zip(model.weights()) {
        y += w * naive_eval(g, row);
    }
    y
}

/// The paper's eq. 16 (simulation sway) with the weights of Table 3.
pub fn paper_eq16() -> CraneModel {
    use Symbol::*;
    let terminals = TerminalConfig::simulation().terminals(Output::Sway);
    // indices: u(k-1..5) = 0..4, alpha(k-1..3) = 5..7, m 8, g 9, inv_l 10, ts 11
    let t = |s: &[Symbol]| Tree::from_postfix(s).unwrap();
    let genes = vec![
        t(&[Var(6)]),
        t(&[Var(10), Var(5), Mul]),
        t(&[Var(10), Var(1), Mul]),
        t(&[Var(5)]),
        t(&[Var(10), Var(2), Mul]),
        t(&[Var(5), Var(5), Mul, Var(0), Mul]),
    ];
    let weights = vec![-0.9987, -0.1042, -1.0723e-5, 1.9993, -8.4135e-6, -1.5966e-4];
    CraneModel::new(Output::Sway, terminals, genes, 0.0, weights).unwrap()
}

/// The paper's eq. 15 (simulation position) with the weights of Table 3.
pub fn paper_eq15() -> CraneModel {
    use Symbol::*;
    let terminals = TerminalConfig::simulation().terminals(Output::Position);
    let t = |s: &[Symbol]| Tree::from_postfix(s).unwrap();
    let genes = vec![
        t(&[Var(6)]),
        t(&[Var(5)]),
        t(&[Var(0)]),
        t(&[Var(11)]),
        t(&[Var(1)]),
        t(&[Var(4), Var(7), Aq]),
    ];
    let weights = vec![
        -0.9947, 1.9947, -8.1689e-6, 1.3829e-4, 2.6866e-5, -2.9573e-8,
    ];
    CraneModel::new(Output::Position, terminals, genes, 0.0, weights).unwrap()
}
