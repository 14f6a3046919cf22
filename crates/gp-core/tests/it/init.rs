//! Tree creation: PTC2's size and depth guarantees, grow/full/ramped depth guarantees.

use gp_core::init::{full, grow, ptc2, ptc2_sized, ramped_half_and_half};
use gp_core::rng::stream;
use gp_core::{PrimitiveSet, Symbol};
use proptest::prelude::*;

use crate::support::{any_set, full_set};

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// PTC2 never exceeds its target size or depth limit, and reaches the target (up to the
    /// one node a binary-only set may fall short by) whenever the depth limit cannot bind.
    #[test]
    fn ptc2_respects_size_and_depth(ps in any_set(), seed: u64, target in 1usize..80, depth in 1usize..10) {
        let tree = ptc2(&mut stream(seed, &[]), &ps, target, depth);
        tree.validate().unwrap();
        prop_assert!(tree.len() <= target, "{} nodes for target {}", tree.len(), target);
        prop_assert!(tree.depth() <= depth);
        let unary = ps.functions().iter().any(|(f, w)| f.arity() == 1 && *w > 0.0);
        if depth >= target {
            let shortfall = if unary { 0 } else { 1 };
            prop_assert!(tree.len() + shortfall >= target, "{} nodes for target {}", tree.len(), target);
        }
    }

    #[test]
    fn ptc2_sized_stays_in_range(seed: u64, lo in 1usize..30, extra in 0usize..30) {
        let ps = full_set();
        let tree = ptc2_sized(&mut stream(seed, &[]), &ps, lo, lo + extra, 64);
        prop_assert!((lo..=lo + extra).contains(&tree.len()));
    }

    #[test]
    fn grow_full_and_ramped_respect_depth(ps in any_set(), seed: u64, lo in 1usize..6, extra in 0usize..3) {
        let mut rng = stream(seed, &[]);
        let g = grow(&mut rng, &ps, lo + extra);
        g.validate().unwrap();
        prop_assert!(g.depth() <= lo + extra);
        let f = full(&mut rng, &ps, lo);
        f.validate().unwrap();
        prop_assert_eq!(f.depth(), lo);
        // Full: every terminal sits at the bottom level.
        let r = ramped_half_and_half(&mut rng, &ps, lo, lo + extra);
        r.validate().unwrap();
        prop_assert!(r.depth() <= lo + extra);
    }
}

#[test]
fn full_trees_of_binary_functions_are_complete() {
    let ps = PrimitiveSet::new(["x"]);
    for d in 1..7 {
        let t = full(&mut stream(d as u64, &[]), &ps, d);
        assert_eq!(t.len(), (1 << d) - 1);
    }
}

#[test]
fn creation_is_deterministic_per_stream() {
    let ps = full_set();
    let a = ptc2(&mut stream(11, &[1, 2]), &ps, 30, 6);
    let b = ptc2(&mut stream(11, &[1, 2]), &ps, 30, 6);
    assert!(a.same_as(&b));
}

#[test]
fn sets_without_functions_give_terminals() {
    let ps = PrimitiveSet::new(["x"]).with_functions(&[]);
    assert_eq!(ptc2(&mut stream(0, &[]), &ps, 10, 5).len(), 1);
    assert_eq!(grow(&mut stream(0, &[]), &ps, 5).len(), 1);
    assert_eq!(full(&mut stream(0, &[]), &ps, 5).len(), 1);
}

#[test]
fn ptc2_uses_every_symbol_eventually() {
    // Over many trees every function and every variable and constants appear.
    let ps = full_set();
    let mut seen_f = [false; 12];
    let mut seen_v = [false; 3];
    let mut seen_c = false;
    let mut rng = stream(3, &[]);
    for _ in 0..200 {
        for s in ptc2(&mut rng, &ps, 25, 7).symbols() {
            match s {
                Symbol::Var(v) => seen_v[usize::from(v)] = true,
                Symbol::Const(_) => seen_c = true,
                f => seen_f[usize::from(f.kind_id())] = true,
            }
        }
    }
    assert!(seen_f.iter().all(|&x| x) && seen_v.iter().all(|&x| x) && seen_c);
}

/// Share of the terminals of `trees` that are constants, and the number of terminals;
/// panics on a constant outside `[lo, hi)`.
fn constant_share<'a>(
    trees: impl Iterator<Item = &'a gp_core::Tree>,
    lo: f64,
    hi: f64,
) -> (f64, usize) {
    let (mut constants, mut terminals) = (0usize, 0usize);
    for t in trees {
        for s in t.symbols().filter(|s| s.is_terminal()) {
            terminals += 1;
            if let Symbol::Const(c) = s {
                assert!((lo..hi).contains(&c), "constant {c} outside [{lo}, {hi})");
                constants += 1;
            }
        }
    }
    (constants as f64 / terminals as f64, terminals)
}

#[test]
fn ptc2_draws_constants_with_their_configured_share() {
    // Three variables of weight 1 and constants of weight 1.5: every terminal slot is a
    // constant with probability 1.5 / 4.5 = 1/3, whatever the tree's shape.
    let ps = PrimitiveSet::new(["a", "b", "c"]).with_constants(gp_core::ConstantSpec {
        weight: 1.5,
        low: -0.5,
        high: 2.0,
    });
    let mut rng = stream(21, &[]);
    let trees: Vec<gp_core::Tree> = (0..2000).map(|_| ptc2(&mut rng, &ps, 15, 6)).collect();
    let (share, n) = constant_share(trees.iter(), -0.5, 2.0);
    // Binomial standard error sqrt(p(1 − p)/n) with n ≈ 16 000 terminals is about 0.004.
    let se = (share * (1.0 - share) / n as f64).sqrt();
    assert!(
        (share - 1.0 / 3.0).abs() < 5.0 * se,
        "share {share} over {n} terminals"
    );
    // Grow draws its terminals the same way.
    let grown: Vec<gp_core::Tree> = (0..2000).map(|_| grow(&mut rng, &ps, 5)).collect();
    let (share, n) = constant_share(grown.iter(), -0.5, 2.0);
    let se = (share * (1.0 - share) / n as f64).sqrt();
    assert!(
        (share - 1.0 / 3.0).abs() < 5.0 * se,
        "grow: share {share} over {n} terminals"
    );
}

#[test]
fn constants_off_draw_no_extra_random_numbers() {
    // A set without constants and the same set with constants of weight 0 must give the same
    // trees and leave the stream at the same place: switching constants off costs no draws.
    let off = PrimitiveSet::new(["a", "b", "c"]);
    let zero = off.clone().with_constants(gp_core::ConstantSpec {
        weight: 0.0,
        low: -1.0,
        high: 1.0,
    });
    let (mut r1, mut r2) = (stream(22, &[3]), stream(22, &[3]));
    for target in 1..60 {
        let a = ptc2(&mut r1, &off, target, 7);
        let b = ptc2(&mut r2, &zero, target, 7);
        assert!(a.same_as(&b), "target {target}");
        assert!(a.symbols().all(|s| !matches!(s, Symbol::Const(_))));
    }
    assert_eq!(
        rand::RngExt::random::<u64>(&mut r1),
        rand::RngExt::random::<u64>(&mut r2)
    );
}
