//! The Operon-shaped evaluation benchmark of issue 28: `gp-core`'s batched `Evaluator` on
//! the workload Operon's own evaluation benchmark uses, so the two can be compared side by
//! side (`benches/operon/operon_eval.py` times Operon's evaluator on the same shapes).
//!
//! The shapes follow Operon's benchmark: 5000 random trees with target lengths drawn
//! uniformly from 1–50 nodes, built breadth first the way Operon's balanced tree creator
//! builds them (function nodes while the length budget allows, then leaves; with binary
//! functions only, an even target becomes the odd length below it), leaves that are a
//! constant or a variable with equal probability (Operon's arithmetic primitive set gives
//! both frequency 1), variables uniform over 10 columns, constants from N(0, 1) (Operon's
//! normal coefficient initialiser), data uniform in [−1, 1) over 10,000 rows × 10
//! columns. Operon works in `f32` and multiplies every variable by a weight; `gp-core`
//! works in `f64` and reads variables unweighted.
//!
//! Throughput is in node-evaluations (nodes × rows, terminals included, as Operon counts),
//! timed in the benchmark thread's on-CPU time, once per SIMD level the CPU supports and for
//! the function sets `+ − × aq` and `+ − ×`.
//!
//! Run with `cargo bench -p benches --bench gp_core_operon`.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use gp_core::eval::{Evaluator, SimdLevel};
use gp_core::rng::stream;
use gp_core::{Symbol, Tree};
use rand::{Rng, RngExt};

const TREES: usize = 5000;
const MAX_LEN: usize = 50;
const ROWS: usize = 10_000;
const COLS: u16 = 10;

/// A standard normal draw (Box–Muller; the benches crate has no `rand_distr`).
fn normal(rng: &mut impl Rng) -> f64 {
    let u: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let v: f64 = rng.random();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

fn leaf(rng: &mut impl Rng) -> Symbol {
    if rng.random_bool(0.5) {
        Symbol::Const(normal(rng))
    } else {
        Symbol::Var(rng.random_range(0..COLS))
    }
}

/// A balanced tree of the largest odd length `≤ target`: breadth first, every child is a
/// function while the nodes promised so far leave room for two more, then leaves.
fn balanced(rng: &mut impl Rng, functions: &[Symbol], target: usize) -> Tree {
    let len = if target.is_multiple_of(2) {
        target - 1
    } else {
        target
    };
    // Breadth-first order: `kids[i]` is the index of node `i`'s first child.
    let mut sym: Vec<Symbol> = Vec::with_capacity(len);
    let mut kids: Vec<usize> = Vec::with_capacity(len);
    let mut promised = 1; // nodes created or promised (open child slots)
    let root = if len > 1 {
        promised += 2;
        functions[rng.random_range(0..functions.len())]
    } else {
        leaf(rng)
    };
    sym.push(root);
    let mut i = 0;
    while i < sym.len() {
        if sym[i].arity() == 2 {
            kids.push(sym.len());
            for _ in 0..2 {
                let child = if promised + 2 <= len {
                    promised += 2;
                    functions[rng.random_range(0..functions.len())]
                } else {
                    leaf(rng)
                };
                sym.push(child);
            }
        } else {
            kids.push(usize::MAX);
        }
        i += 1;
    }
    // Postfix: left subtree, right subtree, node (an explicit stack, no recursion).
    let mut post = Vec::with_capacity(sym.len());
    let mut todo = vec![(0usize, false)];
    while let Some((k, expanded)) = todo.pop() {
        if expanded || sym[k].arity() == 0 {
            post.push(sym[k]);
        } else {
            todo.push((k, true));
            todo.push((kids[k] + 1, false));
            todo.push((kids[k], false));
        }
    }
    Tree::from_postfix(&post).expect("a breadth-first tree is well formed")
}

fn trees(functions: &[Symbol], seed: u64) -> Vec<Tree> {
    let mut rng = stream(seed, &[]);
    (0..TREES)
        .map(|_| {
            let target = rng.random_range(1..=MAX_LEN);
            balanced(&mut rng, functions, target)
        })
        .collect()
}

fn data() -> Vec<Vec<f64>> {
    let mut rng = stream(1234, &[]);
    (0..COLS)
        .map(|_| (0..ROWS).map(|_| rng.random_range(-1.0..1.0)).collect())
        .collect()
}

const SETS: [(&str, &[Symbol]); 2] = [
    (
        "add_sub_mul_aq",
        &[Symbol::Add, Symbol::Sub, Symbol::Mul, Symbol::Aq],
    ),
    ("add_sub_mul", &[Symbol::Add, Symbol::Sub, Symbol::Mul]),
];

fn operon_shaped(c: &mut Criterion) {
    if benches::thread_cpu_time().is_none() {
        return;
    }
    let cols = data();
    let views: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
    let mut group = c.benchmark_group("gp_core_operon_cpu");
    // One pass is 1.2e9 node-evaluations (0.1–0.5 s): criterion's minimum of ten samples
    // keeps a level's measurement under a minute.
    group.sample_size(10);
    for (name, functions) in SETS {
        let trees = trees(functions, 28);
        let nodes: usize = trees.iter().map(Tree::len).sum();
        group.throughput(Throughput::Elements((nodes * ROWS) as u64));
        let mut out = vec![0.0; ROWS];
        for level in SimdLevel::supported() {
            if level == SimdLevel::Scalar {
                continue; // one row per chunk: a test oracle, not a path worth timing here
            }
            let mut ev = Evaluator::new().with_simd_level(level);
            group.bench_function(format!("{name}/{level}"), |b| {
                b.iter_custom(|iters| {
                    let start = benches::thread_cpu_time().expect("checked above");
                    for _ in 0..iters {
                        for t in &trees {
                            ev.eval_into(t, &views, &mut out);
                            black_box(&out);
                        }
                    }
                    benches::thread_cpu_time().expect("checked above") - start
                })
            });
        }
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = benches::config();
    targets = operon_shaped
}
criterion_main!(benches);
