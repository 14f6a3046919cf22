//! Benchmarks of `mggp::narx`: one horizon objective (eq. 4, P = 20) over 12 runs × 2000
//! samples with a 64-node, 8-gene model (`Throughput::Elements` = node-evaluations =
//! starts × horizon × nodes), its exact Jacobian by forward sensitivities, and the
//! finite-difference Jacobian `nlls` would compute instead.
//!
//! Run with `cargo bench -p benches --bench narx`.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use gp_core::{Symbol, Tree};
use mggp::Model;
use mggp::narx::{
    Channel, Coupling, HorizonConfig, HorizonObjective, NarxRun, NarxSpec, RunConstant,
};
use nlls::{FiniteDifference, LeastSquaresProblem, Parallelism, finite_difference_jacobian};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const RUNS: usize = 12;
const SAMPLES: usize = 2000;

/// The paper's simulation terminal set: u(k−1..k−5), y(k−1..k−3), m, g, 1/l, ts.
fn spec() -> NarxSpec {
    NarxSpec::new(
        vec![Channel::new("u", 1..=5)],
        vec![Channel::new("y", 1..=3)],
        ["m", "g", "1/l", "ts"]
            .into_iter()
            .map(RunConstant::new)
            .collect(),
        Coupling::Uncoupled,
    )
    .unwrap()
}

/// Runs of a damped oscillator driven by random inputs (stable, like crane sway).
fn runs() -> Vec<NarxRun> {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    (0..RUNS)
        .map(|r| {
            let u: Vec<f64> = (0..SAMPLES).map(|_| rng.random_range(-1.0..1.0)).collect();
            let mut y = vec![0.0; SAMPLES];
            for k in 2..SAMPLES {
                y[k] = 1.8 * y[k - 1] - 0.85 * y[k - 2] + 0.05 * u[k - 1];
            }
            let l = 0.5 + 0.2 * r as f64;
            NarxRun {
                name: format!("run{r}"),
                inputs: vec![u],
                outputs: vec![y],
                constants: vec![10.0 + r as f64, 9.81, 1.0 / l, 0.1],
            }
        })
        .collect()
}

/// A full binary tree of depth 4 (15 nodes) over the terminal indices `leaves`.
fn full_tree(leaves: [u16; 8], ops: [Symbol; 7]) -> Tree {
    let l = |i: usize| Symbol::Var(leaves[i]);
    Tree::from_postfix(&[
        l(0),
        l(1),
        ops[0],
        l(2),
        l(3),
        ops[1],
        ops[2],
        l(4),
        l(5),
        ops[3],
        l(6),
        l(7),
        ops[4],
        ops[5],
        ops[6],
    ])
    .unwrap()
}

/// 8 genes, 4 + 4·15 = 64 nodes: the linear core y(k−1), y(k−2), u(k−1), u(k−2) and four
/// nonlinear genes with small weights. Variables: 0..5 = u(k−1..5), 5..8 = y(k−1..3),
/// 8 = m, 9 = g, 10 = 1/l, 11 = ts.
fn model() -> Model {
    use Symbol::{Add, Aq, Mul, Sub};
    let leaf = |v| Tree::leaf(Symbol::Var(v));
    let genes = vec![
        leaf(5),
        leaf(6),
        leaf(0),
        leaf(1),
        full_tree(
            [5, 0, 6, 10, 1, 11, 7, 2],
            [Mul, Add, Sub, Mul, Aq, Add, Mul],
        ),
        full_tree(
            [0, 5, 9, 8, 6, 6, 1, 10],
            [Sub, Aq, Mul, Mul, Add, Sub, Add],
        ),
        full_tree(
            [7, 2, 5, 5, 3, 11, 0, 6],
            [Add, Mul, Mul, Aq, Sub, Mul, Sub],
        ),
        full_tree(
            [10, 6, 4, 0, 5, 7, 9, 1],
            [Mul, Sub, Add, Add, Mul, Aq, Mul],
        ),
    ];
    Model::new(
        genes,
        0.0,
        vec![1.8, -0.85, 0.05, 0.0, 1e-3, 1e-3, 1e-3, 1e-3],
    )
}

fn bench(c: &mut Criterion) {
    let spec = spec();
    let runs = runs();
    let model = model();
    let config = HorizonConfig::default(); // P = 20, all starts
    let obj = HorizonObjective::new(&spec, &runs, 0, &model, &config).unwrap();
    let x = model.parameters();
    assert!(obj.cost(&x).is_finite(), "the bench model must not diverge");
    let nodes = obj.node_evaluations() as u64;
    let (m, n) = (obj.num_residuals(), obj.num_params());
    let mut g = c.benchmark_group("narx");
    g.throughput(Throughput::Elements(nodes));
    g.bench_function("horizon_objective_p20_12x2000_64nodes", |b| {
        b.iter(|| black_box(obj.cost(black_box(&x))))
    });
    let mut r = vec![0.0; m];
    g.bench_function("residuals_p20_12x2000_64nodes", |b| {
        b.iter(|| obj.residuals(black_box(&x), &mut r))
    });
    let seq = HorizonObjective::new(
        &spec,
        &runs,
        0,
        &model,
        &HorizonConfig {
            parallel: false,
            ..config.clone()
        },
    )
    .unwrap();
    g.bench_function("horizon_objective_sequential", |b| {
        b.iter(|| black_box(seq.cost(black_box(&x))))
    });
    let mut jac = vec![0.0; m * n];
    g.bench_function("exact_jacobian_9_params", |b| {
        b.iter(|| obj.exact_jacobian(black_box(&x), &mut jac))
    });
    obj.residuals(&x, &mut r);
    g.bench_function("forward_difference_jacobian_9_params", |b| {
        b.iter(|| {
            finite_difference_jacobian(
                &obj,
                black_box(&x),
                &r,
                FiniteDifference::Forward,
                Parallelism::Sequential,
                &mut jac,
            )
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = benches::config();
    targets = bench
}
criterion_main!(benches);
