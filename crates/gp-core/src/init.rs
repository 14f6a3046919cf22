//! Creating random trees: PTC2 (Luke 2000) and Koza's grow, full and ramped half-and-half.
//!
//! Depth is counted as in [`Tree::depth`]: a lone terminal has depth 1, so a depth limit `d`
//! allows functions at levels `0 ..= d − 2` below the root and terminals down to level
//! `d − 1`.

use rand::{Rng, RngExt};

use crate::primitives::PrimitiveSet;
use crate::tree::{Symbol, Tree};

/// PTC2, the probabilistic tree-creation algorithm 2 of Luke (2000), "Two fast tree-creation
/// algorithms for genetic programming", IEEE Trans. Evol. Comput. 4(3).
///
/// Starting from a function root, a random open argument slot is filled with a function
/// (weighted by the primitive set) while the tree's size — placed nodes plus open slots — is
/// below `target_size`; a slot at the depth limit gets a terminal instead. When the target
/// is reached the remaining open slots are closed with terminals. Unlike Luke's original,
/// which may overshoot by up to `max arity − 1`, only functions whose arity still fits are
/// drawn, so the result has **at most** `target_size` nodes (exactly that many when the
/// depth limit does not bind and the arities allow it) and depth at most `max_depth`.
///
/// # Panics
/// If `target_size` or `max_depth` is 0, or the set has no terminal with positive weight.
///
/// # Examples
/// ```
/// use gp_core::{PrimitiveSet, Symbol, init::ptc2, rng::stream};
/// let ps = PrimitiveSet::new(["x", "y"]).with_functions(&[Symbol::Add, Symbol::Neg]);
/// let t = ptc2(&mut stream(1, &[]), &ps, 12, 8);
/// assert_eq!(t.len(), 12); // a unary function makes every size reachable
/// assert!(t.depth() <= 8);
/// ```
#[track_caller]
pub fn ptc2<R: Rng + ?Sized>(
    rng: &mut R,
    ps: &PrimitiveSet,
    target_size: usize,
    max_depth: usize,
) -> Tree {
    assert!(target_size > 0, "ptc2 needs a target size of at least 1");
    assert!(max_depth > 0, "ptc2 needs a depth limit of at least 1");
    let root = if max_depth >= 2 {
        ps.sample_function_with_max_arity(rng, target_size - 1)
    } else {
        None
    };
    let Some(root) = root else {
        return Tree::leaf(ps.sample_terminal(rng));
    };
    // An arena of nodes with their children, turned into postfix at the end.
    let mut arena: Vec<(Symbol, [usize; 2])> = vec![(root, [usize::MAX; 2])];
    // Open slots: (parent, argument position, level of the slot).
    let mut open: Vec<(usize, usize, usize)> = (0..root.arity()).map(|k| (0, k, 1)).collect();
    let mut count = 1;
    while !open.is_empty() && count + open.len() < target_size {
        let (parent, arg, level) = open.swap_remove(rng.random_range(0..open.len()));
        // Nodes after placing a function of arity k: count + 1 + open.len() + k.
        let room = target_size - count - 1 - open.len();
        let function = if level + 2 <= max_depth {
            ps.sample_function_with_max_arity(rng, room)
        } else {
            None
        };
        let symbol = function.unwrap_or_else(|| ps.sample_terminal(rng));
        let id = arena.len();
        arena.push((symbol, [usize::MAX; 2]));
        arena[parent].1[arg] = id;
        open.extend((0..symbol.arity()).map(|k| (id, k, level + 1)));
        count += 1;
    }
    for (parent, arg, _) in open {
        let id = arena.len();
        arena.push((ps.sample_terminal(rng), [usize::MAX; 2]));
        arena[parent].1[arg] = id;
    }
    let mut postfix = Vec::with_capacity(arena.len());
    push_postfix(&arena, 0, &mut postfix);
    Tree::from_postfix(&postfix).expect("PTC2 closes every open slot")
}

fn push_postfix(arena: &[(Symbol, [usize; 2])], id: usize, out: &mut Vec<Symbol>) {
    let (symbol, children) = arena[id];
    for &c in &children[..symbol.arity()] {
        push_postfix(arena, c, out);
    }
    out.push(symbol);
}

/// PTC2 with the target size drawn uniformly from `min_size ..= max_size` (Luke's usual way
/// of choosing it).
///
/// # Panics
/// If `min_size` is 0 or greater than `max_size`, and as [`ptc2`].
#[track_caller]
pub fn ptc2_sized<R: Rng + ?Sized>(
    rng: &mut R,
    ps: &PrimitiveSet,
    min_size: usize,
    max_size: usize,
    max_depth: usize,
) -> Tree {
    assert!(
        0 < min_size && min_size <= max_size,
        "ptc2_sized needs 0 < min_size <= max_size, got {min_size} and {max_size}"
    );
    let target = rng.random_range(min_size..=max_size);
    ptc2(rng, ps, target, max_depth)
}

/// Koza's *grow*: every node above the depth limit is drawn from functions and terminals
/// together (each kind with a positive weight counting once, as in Koza 1992), nodes at the
/// limit are terminals. The result has depth at most `max_depth`.
///
/// # Panics
/// If `max_depth` is 0 or the set has no terminal with positive weight.
///
/// # Examples
/// ```
/// use gp_core::{PrimitiveSet, init::grow, rng::stream};
/// let t = grow(&mut stream(2, &[]), &PrimitiveSet::new(["x"]), 4);
/// assert!(t.depth() <= 4);
/// ```
#[track_caller]
pub fn grow<R: Rng + ?Sized>(rng: &mut R, ps: &PrimitiveSet, max_depth: usize) -> Tree {
    assert!(max_depth > 0, "grow needs a depth limit of at least 1");
    let nf = ps.function_count() as f64;
    let nt = ps.terminal_count() as f64;
    let p_function = if nf > 0.0 { nf / (nf + nt) } else { 0.0 };
    let mut out = Vec::new();
    build(rng, ps, 0, max_depth, p_function, &mut out);
    Tree::from_postfix(&out).expect("grow builds a complete tree")
}

/// Koza's *full*: functions at every level above `depth − 1`, terminals at that level, so
/// every branch reaches exactly `depth` (if the set has functions; else a single terminal).
///
/// # Panics
/// If `depth` is 0 or the set has no terminal with positive weight.
///
/// # Examples
/// ```
/// use gp_core::{PrimitiveSet, init::full, rng::stream};
/// let t = full(&mut stream(3, &[]), &PrimitiveSet::new(["x"]), 3);
/// assert_eq!(t.depth(), 3);
/// assert_eq!(t.len(), 7); // + − × aq are all binary
/// ```
#[track_caller]
pub fn full<R: Rng + ?Sized>(rng: &mut R, ps: &PrimitiveSet, depth: usize) -> Tree {
    assert!(depth > 0, "full needs a depth of at least 1");
    let p_function = if ps.function_count() > 0 { 1.0 } else { 0.0 };
    let mut out = Vec::new();
    build(rng, ps, 0, depth, p_function, &mut out);
    Tree::from_postfix(&out).expect("full builds a complete tree")
}

/// Ramped half-and-half (Koza 1992): a depth drawn uniformly from `min_depth ..= max_depth`,
/// then [`grow`] or [`full`] with equal probability.
///
/// # Panics
/// If `min_depth` is 0 or greater than `max_depth`, or the set has no terminal with positive
/// weight.
#[track_caller]
pub fn ramped_half_and_half<R: Rng + ?Sized>(
    rng: &mut R,
    ps: &PrimitiveSet,
    min_depth: usize,
    max_depth: usize,
) -> Tree {
    assert!(
        0 < min_depth && min_depth <= max_depth,
        "ramped half-and-half needs 0 < min_depth <= max_depth, got {min_depth} and {max_depth}"
    );
    let depth = rng.random_range(min_depth..=max_depth);
    if rng.random_bool(0.5) {
        grow(rng, ps, depth)
    } else {
        full(rng, ps, depth)
    }
}

/// Appends a random subtree rooted at `level` in postfix order; a node is a function with
/// probability `p_function` while the depth limit allows one.
fn build<R: Rng + ?Sized>(
    rng: &mut R,
    ps: &PrimitiveSet,
    level: usize,
    max_depth: usize,
    p_function: f64,
    out: &mut Vec<Symbol>,
) {
    let function = if level + 2 <= max_depth && rng.random_bool(p_function) {
        ps.sample_function(rng)
    } else {
        None
    };
    match function {
        Some(f) => {
            for _ in 0..f.arity() {
                build(rng, ps, level + 1, max_depth, p_function, out);
            }
            out.push(f);
        }
        None => out.push(ps.sample_terminal(rng)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::stream;

    #[test]
    fn ptc2_hits_exact_sizes_with_unary_functions() {
        let ps = PrimitiveSet::new(["x"]).with_functions(&[Symbol::Add, Symbol::Sin]);
        let mut rng = stream(12, &[]);
        for target in 1..40 {
            assert_eq!(ptc2(&mut rng, &ps, target, 64).len(), target);
        }
    }

    #[test]
    fn ptc2_depth_two_is_one_function_over_terminals() {
        let ps = PrimitiveSet::new(["x"]);
        let t = ptc2(&mut stream(13, &[]), &ps, 50, 2);
        assert_eq!((t.len(), t.depth()), (3, 2));
    }

    #[test]
    fn grow_mixes_functions_and_terminals_at_the_root() {
        // 4 functions and 1 terminal: the root is a function 4/5 of the time.
        let ps = PrimitiveSet::new(["x"]);
        let mut rng = stream(14, &[]);
        let n = 5000;
        let functions = (0..n).filter(|_| grow(&mut rng, &ps, 4).len() > 1).count();
        let p = functions as f64 / f64::from(n);
        assert!((p - 0.8).abs() < 0.03, "{p}");
    }
}
