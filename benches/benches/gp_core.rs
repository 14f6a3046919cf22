//! Benchmarks of `gp-core`: evaluation throughput in node-evaluations per second
//! (`Throughput::Elements` = nodes × rows, terminals included), for 50 random PTC2 trees of
//! 10–60 nodes over 10 000 rows of column-major data, with `+ − × aq` and with `+ − ×`, the
//! forward-mode pass with one derivative and the reverse sweep by three variables.
//!
//! Run with `cargo bench -p benches --bench gp_core`.
//!
//! Two groups measure the same work: `gp_core_eval` in wall-clock time (criterion's
//! default) at the level `Evaluator::new` picks, and `gp_core_eval_cpu` in the benchmark
//! thread's own on-CPU time, read from `/proc/thread-self/schedstat` (Linux only; the group
//! is skipped elsewhere), once per SIMD level the CPU supports (`…/baseline` is the SSE2
//! path on x86-64, `…/avx2`, `…/avx512`). On a shared machine with more runnable threads
//! than cores, wall-clock time mostly measures waiting; on-CPU time is what "per core"
//! means. The Operon-shaped comparison is `gp_core_operon`.

use std::hint::black_box;

use criterion::measurement::WallTime;
use criterion::{BenchmarkGroup, Criterion, Throughput, criterion_group, criterion_main};
use gp_core::eval::{Evaluator, SimdLevel, Wrt};
use gp_core::init::ptc2_sized;
use gp_core::rng::stream;
use gp_core::{ConstantSpec, PrimitiveSet, Symbol, Tree};
use rand::RngExt;

const ROWS: usize = 10_000;
const TREES: usize = 50;
const VARS: usize = 6;

fn set(functions: &[Symbol]) -> PrimitiveSet {
    PrimitiveSet::new((0..VARS).map(|i| format!("x{i}")))
        .with_functions(functions)
        .with_constants(ConstantSpec {
            weight: 1.0,
            low: -2.0,
            high: 2.0,
        })
}

fn trees(ps: &PrimitiveSet, seed: u64) -> Vec<Tree> {
    let mut rng = stream(seed, &[]);
    // Depth 12 leaves PTC2 free to reach 60 nodes with binary functions.
    (0..TREES)
        .map(|_| ptc2_sized(&mut rng, ps, 10, 60, 12))
        .collect()
}

fn data() -> Vec<Vec<f64>> {
    let mut rng = stream(7, &[]);
    (0..VARS)
        .map(|_| (0..ROWS).map(|_| rng.random_range(-3.0..3.0)).collect())
        .collect()
}

/// What one pass computes per tree.
#[derive(Clone, Copy)]
enum Pass {
    /// Values only (`eval_into`).
    Values,
    /// Value and ∂/∂x0 by forward mode (`eval_with_derivatives`).
    Derivative,
    /// Value and the gradient by x0, x1 and x2 in one reverse sweep (`eval_add_gradient`,
    /// what the NARX Jacobian runs).
    Gradient,
}

/// One pass over every tree.
struct Workload {
    trees: Vec<Tree>,
    ev: Evaluator,
    out: Vec<f64>,
    dout: Vec<f64>,
}

impl Workload {
    fn run(&mut self, views: &[&[f64]], pass: Pass) {
        for t in &self.trees {
            match pass {
                Pass::Values => self.ev.eval_into(t, views, &mut self.out),
                Pass::Derivative => self.ev.eval_with_derivatives(
                    t,
                    views,
                    &[Wrt::Var(0)],
                    &mut self.out,
                    &mut self.dout[..ROWS],
                ),
                Pass::Gradient => self.ev.eval_add_gradient(
                    t,
                    views,
                    0.5,
                    &[0, 1, 2],
                    &mut self.out,
                    &mut self.dout,
                ),
            }
            black_box(&self.out);
            black_box(&self.dout);
        }
    }
}

const SETS: [(&str, &[Symbol]); 2] = [
    (
        "add_sub_mul_aq",
        &[Symbol::Add, Symbol::Sub, Symbol::Mul, Symbol::Aq],
    ),
    ("add_sub_mul", &[Symbol::Add, Symbol::Sub, Symbol::Mul]),
];

fn each_workload(mut f: impl FnMut(&str, Pass, u64, &mut Workload)) {
    for (name, functions) in SETS {
        let trees = trees(&set(functions), 1);
        let nodes: usize = trees.iter().map(Tree::len).sum();
        let mut w = Workload {
            trees,
            ev: Evaluator::new(),
            out: vec![0.0; ROWS],
            dout: vec![0.0; 3 * ROWS],
        };
        for (pass, suffix) in [
            (Pass::Values, ""),
            (Pass::Derivative, "_derivative_x0"),
            (Pass::Gradient, "_gradient_x012"),
        ] {
            f(
                &format!("{name}{suffix}"),
                pass,
                (nodes * ROWS) as u64,
                &mut w,
            );
        }
    }
}

fn wall(c: &mut Criterion) {
    let cols = data();
    let views: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
    let mut group: BenchmarkGroup<'_, WallTime> = c.benchmark_group("gp_core_eval");
    each_workload(|label, pass, elements, w| {
        group.throughput(Throughput::Elements(elements));
        group.bench_function(label, |b| b.iter(|| w.run(&views, pass)));
    });
    group.finish();
}

fn cpu(c: &mut Criterion) {
    if benches::thread_cpu_time().is_none() {
        return;
    }
    let cols = data();
    let views: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
    let mut group = c.benchmark_group("gp_core_eval_cpu");
    each_workload(|label, pass, elements, w| {
        group.throughput(Throughput::Elements(elements));
        // The scalar level (one row per chunk) is a test oracle, not a path to time.
        for level in SimdLevel::supported().into_iter().skip(1) {
            w.ev = Evaluator::new().with_simd_level(level);
            group.bench_function(format!("{label}/{level}"), |b| {
                b.iter_custom(|iters| {
                    let start = benches::thread_cpu_time().expect("checked above");
                    for _ in 0..iters {
                        w.run(&views, pass);
                    }
                    benches::thread_cpu_time().expect("checked above") - start
                })
            });
        }
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = benches::config();
    targets = wall, cpu
}
criterion_main!(benches);
