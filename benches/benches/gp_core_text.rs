//! Benchmarks of `gp-core`'s text and simplification: printing infix and LaTeX, parsing infix
//! and simplifying, for random PTC2 trees of 10–60 nodes over crane-style variable names, and
//! for three trees of about 200,000 nodes that used to overflow the stack or take quadratic
//! time: a flat sum (left-nested, 100,000 terms), a right-nested chain of differences (depth
//! 100,000) and `0 + (0 + (… + sum))` (100,000 levels around a 100,000-node sum)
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

/// `x(k-1) + u(k-1) + …`, left-nested, `terms` terms.
fn flat_sum(terms: usize) -> Tree {
    let mut post = vec![Symbol::Var(0)];
    for i in 1..terms {
        post.extend([Symbol::Var((i % 30) as u16), Symbol::Add]);
    }
    Tree::from_postfix(&post).expect("a well-formed sum")
}

/// `v0 - (v1 - (v2 - …))`: `depth` nested differences, every level parenthesised.
fn deep_chain(depth: usize) -> Tree {
    let mut post: Vec<Symbol> = (0..=depth).map(|i| Symbol::Var((i % 30) as u16)).collect();
    post.extend(std::iter::repeat_n(Symbol::Sub, depth));
    Tree::from_postfix(&post).expect("a well-formed chain")
}

/// `0 + (0 + (… + sum))`: `levels` zeros around a sum of `levels / 2` terms.
fn zeros_around_sum(levels: usize) -> Tree {
    let mut post = vec![Symbol::Const(0.0); levels];
    post.extend(flat_sum(levels / 2).symbols());
    post.extend(std::iter::repeat_n(Symbol::Add, levels));
    Tree::from_postfix(&post).expect("a well-formed tree")
}

fn large(c: &mut Criterion) {
    let ps = set();
    let shapes = [
        ("flat_sum", flat_sum(100_000)),
        ("deep_chain", deep_chain(100_000)),
        ("zeros_around_sum", zeros_around_sum(100_000)),
    ];
    let mut group = c.benchmark_group("gp_core_text_large");
    for (name, tree) in &shapes {
        group.throughput(Throughput::Elements(tree.len() as u64));
        group.bench_function(format!("to_infix/{name}"), |b| {
            b.iter(|| black_box(to_infix(tree, &ps)))
        });
        group.bench_function(format!("to_latex/{name}"), |b| {
            b.iter(|| black_box(to_latex(tree, &ps)))
        });
        group.bench_function(format!("simplify/{name}"), |b| {
            b.iter(|| black_box(simplify(tree)))
        });
    }
    // Only the flat sum parses back: the chain nests deeper than MAX_NESTING.
    let (_, sum) = &shapes[0];
    let text = to_infix(sum, &ps);
    group.throughput(Throughput::Elements(sum.len() as u64));
    group.bench_function("parse_infix/flat_sum", |b| {
        b.iter(|| black_box(parse_infix(&text, &ps).expect("printed text parses")))
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = benches::config();
    targets = text, large
}
criterion_main!(benches);
