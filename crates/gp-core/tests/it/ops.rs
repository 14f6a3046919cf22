//! Genetic operators: validity, limits, conservation and determinism.

use gp_core::ops::{
    Limits, constant_perturbation, point_mutation, subtree_crossover, subtree_mutation,
};
use gp_core::rng::stream;
use gp_core::{Symbol, Tree};
use proptest::prelude::*;

use crate::support::{any_tree, full_set};

fn limits() -> impl Strategy<Value = Limits> {
    (1usize..=9, 1usize..=70).prop_map(|(max_depth, max_size)| Limits {
        max_depth,
        max_size,
    })
}

/// Multiset of symbol kinds (variables and constants by value) of a tree.
fn kinds(t: &Tree) -> Vec<String> {
    let mut v: Vec<String> = t.symbols().map(|s| format!("{s:?}")).collect();
    v.sort();
    v
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Crossover gives valid trees within the limits (when the parents are within them),
    /// exchanges whole subtrees (nodes are conserved), and falls back to the parents.
    #[test]
    fn crossover_is_valid_and_within_limits(a in any_tree(), b in any_tree(), lim in limits(), seed: u64) {
        let (c, d) = subtree_crossover(&mut stream(seed, &[]), &a, &b, &lim);
        c.validate().unwrap();
        d.validate().unwrap();
        prop_assert_eq!(c.len() + d.len(), a.len() + b.len());
        let mut before = kinds(&a);
        before.extend(kinds(&b));
        before.sort();
        let mut after = kinds(&c);
        after.extend(kinds(&d));
        after.sort();
        prop_assert_eq!(before, after);
        if lim.admits(&a) && lim.admits(&b) {
            prop_assert!(lim.admits(&c) && lim.admits(&d));
        } else {
            let copies = c.same_as(&a) && d.same_as(&b);
            prop_assert!(copies || (lim.admits(&c) && lim.admits(&d)));
        }
    }

    #[test]
    fn subtree_mutation_is_valid_and_within_limits(t in any_tree(), lim in limits(), seed: u64) {
        let ps = full_set();
        let m = subtree_mutation(&mut stream(seed, &[]), &t, &ps, &lim);
        m.validate().unwrap();
        prop_assert!(lim.admits(&m) || m.same_as(&t));
        if lim.admits(&t) {
            prop_assert!(lim.admits(&m));
        }
    }

    #[test]
    fn point_mutation_keeps_the_shape(t in any_tree(), rate in 0.0f64..=1.0, seed: u64) {
        let m = point_mutation(&mut stream(seed, &[]), &t, &full_set(), rate);
        m.validate().unwrap();
        prop_assert_eq!(m.len(), t.len());
        for (x, y) in t.nodes().iter().zip(m.nodes()) {
            prop_assert_eq!(x.symbol().arity(), y.symbol().arity());
            prop_assert_eq!(x.len(), y.len());
            prop_assert_eq!(x.depth(), y.depth());
        }
    }

    #[test]
    fn constant_perturbation_moves_only_constants(t in any_tree(), sigma in 0.0f64..1.0, seed: u64) {
        let p = constant_perturbation(&mut stream(seed, &[]), &t, sigma);
        p.validate().unwrap();
        prop_assert_eq!(p.len(), t.len());
        for (x, y) in t.symbols().zip(p.symbols()) {
            match (x, y) {
                (Symbol::Const(a), Symbol::Const(b)) => {
                    // 8 standard deviations of the relative noise.
                    prop_assert!((a - b).abs() <= 8.0 * sigma * a.abs().max(1e-3) + 1e-300);
                }
                (x, y) => prop_assert!(x.same_as(y)),
            }
        }
    }
}

#[test]
fn crossover_of_impossible_limits_returns_the_parents() {
    let ps = full_set();
    let mut rng = stream(1, &[]);
    let a = gp_core::init::full(&mut rng, &ps, 4);
    let b = gp_core::init::full(&mut rng, &ps, 4);
    let tight = Limits {
        max_depth: 2,
        max_size: 3,
    };
    let (c, d) = subtree_crossover(&mut rng, &a, &b, &tight);
    assert!(c.same_as(&a) && d.same_as(&b));
}

#[test]
fn mutation_rate_zero_and_sigma_zero_are_identities() {
    let ps = full_set();
    let mut rng = stream(2, &[]);
    let t = gp_core::init::ptc2(&mut rng, &ps, 40, 8);
    assert!(point_mutation(&mut rng, &t, &ps, 0.0).same_as(&t));
    assert!(constant_perturbation(&mut rng, &t, 0.0).same_as(&t));
}

#[test]
fn point_mutation_rate_one_changes_most_nodes() {
    let ps = full_set();
    let mut rng = stream(4, &[]);
    let mut changed = 0;
    let mut total = 0;
    for _ in 0..50 {
        let t = gp_core::init::ptc2(&mut rng, &ps, 30, 8);
        let m = point_mutation(&mut rng, &t, &ps, 1.0);
        total += t.len();
        changed += t
            .symbols()
            .zip(m.symbols())
            .filter(|(a, b)| !a.same_as(*b))
            .count();
    }
    // Each node is redrawn among at least two choices of its arity.
    assert!(changed * 2 > total, "{changed} of {total}");
}

#[test]
fn perturbation_is_relative_and_gaussian() {
    // c = 1000 with σ = 0.01: changes have standard deviation 10 and mean 0.
    let t = Tree::leaf(Symbol::Const(1000.0));
    let mut rng = stream(5, &[]);
    let d: Vec<f64> = (0..4000)
        .map(
            |_| match constant_perturbation(&mut rng, &t, 0.01).root().symbol() {
                Symbol::Const(c) => c - 1000.0,
                _ => unreachable!(),
            },
        )
        .collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    let sd = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / d.len() as f64).sqrt();
    assert!(mean.abs() < 0.5, "{mean}");
    assert!((sd - 10.0).abs() < 0.5, "{sd}");
}

#[test]
fn subtree_mutation_brings_in_constants_when_the_set_has_them() {
    // Starting from variable-only trees, mutation over a set with constants must introduce
    // some (a third of the new terminals here), and over the same set without them none.
    let with = full_set();
    let without = gp_core::PrimitiveSet::new(["x0", "x1", "x2"]).with_functions(&Symbol::FUNCTIONS);
    let lim = Limits {
        max_depth: 6,
        max_size: 30,
    };
    let mut rng = stream(31, &[]);
    let start: Vec<Tree> = (0..500)
        .map(|_| gp_core::init::ptc2(&mut rng, &without, 12, 5))
        .collect();
    let count = |ps: &gp_core::PrimitiveSet, rng: &mut _| -> usize {
        start
            .iter()
            .map(|t| subtree_mutation(rng, t, ps, &lim))
            .flat_map(|t| t.symbols().collect::<Vec<_>>())
            .filter(|s| matches!(s, Symbol::Const(_)))
            .count()
    };
    assert!(count(&with, &mut rng) > 100);
    assert_eq!(count(&without, &mut rng), 0);
}
