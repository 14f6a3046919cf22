//! Benchmarks of `gp-core`'s text and simplification: printing infix and LaTeX, parsing infix
//! and simplifying, for random PTC2 trees of 10–60 nodes over crane-style variable names
//! (`Throughput::Elements` = tree nodes processed).
//!
//! Run with `cargo bench -p benches --bench gp_core_text`.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use gp_core::init::ptc2_sized;
use gp_core::rng::stream;
use gp_core::simplify::simplify;
use gp_core::text::{parse_infix, to_infix, to_latex};
use gp_core::{ConstantSpec, PrimitiveSet, Symbol, Tree};

const TREES: usize = 200;

fn set() -> PrimitiveSet {
    let names: Vec<String> = ["x", "u", "a"]
        .iter()
        .flat_map(|v| (1..=10).map(move |k| format!("{v}(k-{k})")))
        .chain(["1/l".to_string(), "ts".to_string(), "m".to_string()])
        .collect();
    PrimitiveSet::new(names)
        .with_functions(&Symbol::FUNCTIONS)
        .with_constants(ConstantSpec {
            weight: 1.0,
            low: -2.0,
            high: 2.0,
        })
}

fn text(c: &mut Criterion) {
    let ps = set();
    let mut rng = stream(11, &[]);
    let trees: Vec<Tree> = (0..TREES)
        .map(|_| ptc2_sized(&mut rng, &ps, 10, 60, 12))
        .collect();
    let texts: Vec<String> = trees.iter().map(|t| to_infix(t, &ps)).collect();
    let nodes: usize = trees.iter().map(Tree::len).sum();
    let mut group = c.benchmark_group("gp_core_text");
    group.throughput(Throughput::Elements(nodes as u64));
    group.bench_function("to_infix", |b| {
        b.iter(|| {
            for t in &trees {
                black_box(to_infix(t, &ps));
            }
        })
    });
    group.bench_function("to_latex", |b| {
        b.iter(|| {
            for t in &trees {
                black_box(to_latex(t, &ps));
            }
        })
    });
    group.bench_function("parse_infix", |b| {
        b.iter(|| {
            for s in &texts {
                black_box(parse_infix(s, &ps).expect("printed text parses"));
            }
        })
    });
    group.bench_function("simplify", |b| {
        b.iter(|| {
            for t in &trees {
                black_box(simplify(t));
            }
        })
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = benches::config();
    targets = text
}
criterion_main!(benches);
