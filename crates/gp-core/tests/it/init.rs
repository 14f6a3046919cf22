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
