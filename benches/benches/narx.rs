//! Benchmarks of `mggp::narx`: one horizon objective (eq. 4, P = 20) over 12 runs × 2000
//! samples with a 64-node, 8-gene model (`Throughput::Elements` = node-evaluations =
//! starts × horizon × nodes), its exact Jacobian by forward sensitivities, and the
//! finite-difference Jacobian `nlls` would compute instead; once uncoupled (the model feeds
//! back its own 3 output lags) and once coupled (`narx_coupled`: a free 64-node model and a
//! fixed 64-node partner, iterated jointly, each seeing both outputs' 3 lags, so 6 fed-back
//! lags; 9 free parameters). `narx_cpu` repeats both on one thread, timed by on-CPU time.
//! `narx_choice` times the P-step error the default choice rule computes per front member
//! (`Predictor::k_step_metrics`, 20 steps ahead, per predicted sample) and the free-run RMS
//! the pipeline computes for every member (`identify::free_run_rms`). `narx_arx_search` times
//! the ARX order search `select_arx` over a grid of 8 × 48 = 384 orders (na 1..8, nb 1..48)
//! on 10 000 training and 10 000 validation samples (`Throughput::Elements` = orders).
//!
//! `narx_constants` times the Jacobian `tune_constants` solves with, for the 8-gene model
//! with two filter genes of 2 constants each appended (10 genes, 11 outer parameters, 4
//! constants): exact for every column, against the central differences of the constants'
//! columns it replaced (`Throughput::Elements` = constants' columns).
//!
//! Run with `cargo bench -p benches --bench narx`.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use gp_core::{Symbol, Tree};
use mggp::Model;
use mggp::narx::{
    Channel, Coupling, HorizonConfig, HorizonObjective, NarxRun, NarxSpec, Predictor, RunConstant,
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

/// The coupled terminal set: u(k−1..k−5), x(k−1..3), a(k−1..3), m, g, 1/l, ts.
fn coupled_spec() -> NarxSpec {
    NarxSpec::new(
        vec![Channel::new("u", 1..=5)],
        vec![Channel::new("x", 1..=3), Channel::new("a", 1..=3)],
        ["m", "g", "1/l", "ts"]
            .into_iter()
            .map(RunConstant::new)
            .collect(),
        Coupling::Coupled,
    )
    .unwrap()
}

/// Runs of two weakly coupled damped oscillators driven by one random input.
fn coupled_runs() -> Vec<NarxRun> {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    (0..RUNS)
        .map(|r| {
            let u: Vec<f64> = (0..SAMPLES).map(|_| rng.random_range(-1.0..1.0)).collect();
            let (mut x, mut a) = (vec![0.0; SAMPLES], vec![0.0; SAMPLES]);
            for k in 2..SAMPLES {
                x[k] = 1.8 * x[k - 1] - 0.85 * x[k - 2] + 0.05 * u[k - 1] + 0.01 * a[k - 1];
                a[k] = 1.6 * a[k - 1] - 0.7 * a[k - 2] + 0.04 * u[k - 1] - 0.02 * x[k - 1];
            }
            let l = 0.5 + 0.2 * r as f64;
            NarxRun {
                name: format!("run{r}"),
                inputs: vec![u],
                outputs: vec![x, a],
                constants: vec![10.0 + r as f64, 9.81, 1.0 / l, 0.1],
            }
        })
        .collect()
}

/// One coupled 8-gene, 64-node model: its own two lags and the input as the linear core,
/// four nonlinear genes over both outputs' lags. Variables: 0..5 = u(k−1..5),
/// 5..8 = x(k−1..3), 8..11 = a(k−1..3), 11 = m, 12 = g, 13 = 1/l, 14 = ts. `own` is 5 for
/// the x model, 8 for the a model.
fn coupled_model(own: u16, core: [f64; 3]) -> Model {
    use Symbol::{Add, Aq, Mul, Sub};
    let other = 13 - own; // 8 for x, 5 for a
    let leaf = |v| Tree::leaf(Symbol::Var(v));
    let genes = vec![
        leaf(own),
        leaf(own + 1),
        leaf(0),
        leaf(other),
        full_tree(
            [own, 0, other + 1, 13, 1, 14, own + 2, 2],
            [Mul, Add, Sub, Mul, Aq, Add, Mul],
        ),
        full_tree(
            [0, other, 12, 11, own + 1, other + 2, 1, 13],
            [Sub, Aq, Mul, Mul, Add, Sub, Add],
        ),
        full_tree(
            [other + 1, 2, own, other, 3, 14, 0, own + 1],
            [Add, Mul, Mul, Aq, Sub, Mul, Sub],
        ),
        full_tree(
            [13, other + 2, 4, 0, own, own + 2, 12, other + 1],
            [Mul, Sub, Add, Add, Mul, Aq, Mul],
        ),
    ];
    let cross = if own == 5 { 0.01 } else { -0.02 };
    Model::new(
        genes,
        0.0,
        vec![core[0], core[1], core[2], cross, 1e-3, 1e-3, 1e-3, 1e-3],
    )
}

/// Times `f` by wall clock, or by the calling thread's CPU time when `cpu` (a per-core
/// figure that waiting for a core on a shared machine does not inflate).
fn time(b: &mut criterion::Bencher<'_>, cpu: bool, mut f: impl FnMut()) {
    if cpu {
        b.iter_custom(|iters| {
            let start = benches::thread_cpu_time().expect("checked by the caller");
            for _ in 0..iters {
                f();
            }
            benches::thread_cpu_time().expect("checked by the caller") - start
        })
    } else {
        b.iter(f)
    }
}

/// Cost, exact Jacobian and forward-difference Jacobian of `obj` at `x`, named `prefix_…`.
fn bench_objective(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    prefix: &str,
    obj: &HorizonObjective<'_>,
    x: &[f64],
    cpu: bool,
) {
    let (m, n) = (obj.num_residuals(), obj.num_params());
    g.bench_function(format!("{prefix}_horizon_objective"), |b| {
        time(b, cpu, || {
            black_box(obj.cost(black_box(x)));
        })
    });
    let mut jac = vec![0.0; m * n];
    g.bench_function(format!("{prefix}_exact_jacobian_{n}_params"), |b| {
        time(b, cpu, || obj.exact_jacobian(black_box(x), &mut jac))
    });
    let mut r = vec![0.0; m];
    obj.residuals(x, &mut r);
    g.bench_function(
        format!("{prefix}_forward_difference_jacobian_{n}_params"),
        |b| {
            time(b, cpu, || {
                finite_difference_jacobian(
                    obj,
                    black_box(x),
                    &r,
                    FiniteDifference::Forward,
                    Parallelism::Sequential,
                    &mut jac,
                );
            })
        },
    );
}

fn bench_coupled(c: &mut Criterion) {
    let spec = coupled_spec();
    let runs = coupled_runs();
    let mx = coupled_model(5, [1.8, -0.85, 0.05]);
    let ma = coupled_model(8, [1.6, -0.7, 0.04]);
    let config = HorizonConfig::default(); // P = 20, all starts
    let obj =
        HorizonObjective::with_partners(&spec, &runs, (0, &mx), &[(1, &ma)], &config).unwrap();
    let x = mx.parameters();
    assert!(
        obj.cost(&x).is_finite(),
        "the bench models must not diverge"
    );
    let mut g = c.benchmark_group("narx_coupled");
    g.throughput(Throughput::Elements(obj.node_evaluations() as u64));
    bench_objective(&mut g, "partner", &obj, &x, false);
    g.finish();
}

/// Both workloads on one thread (`parallel: false`), timed by on-CPU time: the per-core
/// figures, robust to other work on a shared machine.
fn bench_cpu(c: &mut Criterion) {
    if benches::thread_cpu_time().is_none() {
        return;
    }
    let sequential = HorizonConfig {
        parallel: false,
        ..HorizonConfig::default()
    };
    let mut g = c.benchmark_group("narx_cpu");
    let (spec, runs, model) = (spec(), runs(), model());
    let obj = HorizonObjective::new(&spec, &runs, 0, &model, &sequential).unwrap();
    g.throughput(Throughput::Elements(obj.node_evaluations() as u64));
    bench_objective(&mut g, "uncoupled", &obj, &model.parameters(), true);
    let (spec, runs) = (coupled_spec(), coupled_runs());
    let mx = coupled_model(5, [1.8, -0.85, 0.05]);
    let ma = coupled_model(8, [1.6, -0.7, 0.04]);
    let obj =
        HorizonObjective::with_partners(&spec, &runs, (0, &mx), &[(1, &ma)], &sequential).unwrap();
    g.throughput(Throughput::Elements(obj.node_evaluations() as u64));
    bench_objective(&mut g, "partner", &obj, &mx.parameters(), true);
    g.finish();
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

    // The P-step error of a front member (the default choice rule): one 20-step-ahead
    // series per run, per predicted sample.
    let predictor = Predictor::new(&spec, &[(0, &model)]).unwrap();
    let samples: usize = (0..runs.len())
        .map(|i| predictor.k_step(&runs[i], 20).unwrap().len())
        .sum();
    let mut g = c.benchmark_group("narx_choice");
    g.throughput(Throughput::Elements(samples as u64));
    g.bench_function("k_step_metrics_p20_12x2000_64nodes", |b| {
        b.iter(|| black_box(predictor.k_step_metrics(black_box(&runs), 20).unwrap()))
    });
    // The free-run RMS every front member also gets: one start per run, one sample per step.
    g.bench_function("free_run_rms_12x2000_64nodes", |b| {
        b.iter(|| {
            black_box(mggp::narx::identify::free_run_rms(&predictor, black_box(&runs), 0).unwrap())
        })
    });
    g.finish();
}

/// The ARX order search of `narx fit --method arx --lags u=48 --lags y=8`: 384 orders, each
/// fitted from one QR and simulated on the validation run.
fn bench_arx_search(c: &mut Criterion) {
    use mggp::narx::{ArxConfig, ArxGrid, select_arx};
    let base = NarxSpec::new(
        vec![Channel::new("u", [1])],
        vec![Channel::new("y", [1])],
        vec![],
        Coupling::Uncoupled,
    )
    .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut run = |name: &str| {
        let n = 10_000;
        let u: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut y = vec![0.0; n];
        for k in 3..n {
            y[k] = 1.5 * y[k - 1] - 0.7 * y[k - 2]
                + 0.1 * y[k - 3]
                + u[k - 1]
                + 0.5 * u[k - 2]
                + 0.3 * u[k - 1].tanh()
                + 0.01 * rng.random_range(-1.0..1.0);
        }
        NarxRun {
            name: name.into(),
            inputs: vec![u],
            outputs: vec![y],
            constants: vec![],
        }
    };
    let (train, validation) = ([run("train")], [run("validation")]);
    let grid = ArxGrid {
        na: (1..=8).collect(),
        nb: (1..=48).collect(),
        nk: vec![1],
    };
    let config = ArxConfig {
        bias: true,
        ..ArxConfig::paper()
    };
    let mut g = c.benchmark_group("narx_arx_search");
    g.sample_size(10);
    g.throughput(Throughput::Elements(grid.len() as u64));
    g.bench_function("select_arx_384_orders_1e4_samples", |b| {
        b.iter(|| black_box(select_arx(&base, &train, &validation, &grid, &config).unwrap()))
    });
    g.finish();
}

/// The bench model with two filter genes appended, `y1 + c·y2 + c·y3` and
/// `u1 + c·u2 + c·u3` times a run constant, at small weights.
fn model_with_constants() -> Model {
    use Symbol::{Add, Const, Mul, Var};
    let filter = |vars: [u16; 3], c: [f64; 2]| {
        Tree::from_postfix(&[
            Var(vars[0]),
            Const(c[0]),
            Var(vars[1]),
            Mul,
            Add,
            Const(c[1]),
            Var(vars[2]),
            Mul,
            Add,
        ])
        .unwrap()
    };
    let base = model();
    let mut genes = base.genes().to_vec();
    genes.push(filter([5, 6, 7], [-0.9, 0.05]));
    let inputs = filter([0, 1, 2], [0.5, -0.25]);
    genes.push(
        Tree::from_postfix(&[inputs.symbols().collect::<Vec<_>>(), vec![Var(10), Mul]].concat())
            .unwrap(),
    );
    let mut weights = base.weights().to_vec();
    weights.extend([1e-3, 1e-3]);
    Model::new(genes, base.bias(), weights)
}

fn bench_constants(c: &mut Criterion) {
    let spec = spec();
    let runs = runs();
    let model = model_with_constants();
    let config = HorizonConfig::default();
    let obj = HorizonObjective::new(&spec, &runs, 0, &model, &config).unwrap();
    let x = model.parameters();
    assert!(obj.cost(&x).is_finite(), "the bench model must not diverge");
    let sites = model.constant_sites();
    let (m, n, q) = (obj.num_residuals(), obj.num_params(), sites.len());
    let mut g = c.benchmark_group("narx_constants");
    g.throughput(Throughput::Elements(q as u64));
    let mut jac = vec![0.0; m * (n + q)];
    g.bench_function(format!("exact_jacobian_{n}_params_{q}_constants"), |b| {
        b.iter(|| obj.exact_jacobian_with_constants(black_box(&x), &sites, &mut jac))
    });
    // What tune_constants did before: each constant's column by central differences, the
    // model rebuilt at each step.
    let at = |cs: &[f64], out: &mut [f64]| {
        let mut genes = model.genes().to_vec();
        for (&(g, i), &v) in sites.iter().zip(cs) {
            genes[g] = genes[g].with_symbol(i, Symbol::Const(v));
        }
        let m = Model::new(genes, model.bias(), model.weights().to_vec());
        HorizonObjective::new(&spec, &runs, 0, &m, &config)
            .unwrap()
            .residuals(&x, out);
    };
    let inner = nlls::FnProblem::new(q, m, at);
    let c0 = model.inner_constants();
    let mut r0 = vec![0.0; m];
    obj.residuals(&x, &mut r0);
    let mut cols = vec![0.0; m * q];
    g.bench_function(format!("central_difference_columns_{q}_constants"), |b| {
        b.iter(|| {
            finite_difference_jacobian(
                &inner,
                black_box(&c0),
                &r0,
                FiniteDifference::Central,
                Parallelism::Sequential,
                &mut cols,
            )
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = benches::config();
    targets = bench, bench_coupled, bench_cpu, bench_arx_search, bench_constants
}
criterion_main!(benches);
