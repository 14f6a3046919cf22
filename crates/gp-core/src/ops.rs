//! Genetic operators on [`Tree`]s: subtree crossover, subtree mutation, point mutation and
//! constant perturbation. Every operator takes the random generator first and returns new
//! trees; the parents are never modified.

use rand::{Rng, RngExt};
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use crate::init::ptc2;
use crate::primitives::PrimitiveSet;
use crate::tree::{Symbol, Tree};

/// Size and depth limits the variation operators keep offspring within.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Limits {
    /// Largest allowed [`Tree::depth`] (a lone terminal has depth 1).
    pub max_depth: usize,
    /// Largest allowed number of nodes.
    pub max_size: usize,
}

impl Limits {
    /// Whether `tree` is within these limits.
    pub fn admits(&self, tree: &Tree) -> bool {
        tree.depth() <= self.max_depth && tree.len() <= self.max_size
    }
}

/// How many random point pairs (crossover) or points (subtree mutation) are tried before an
/// operator gives up and returns copies of its parents.
pub const MAX_TRIES: usize = 32;

/// Probability of choosing a crossover point among the function nodes rather than the
/// terminals, when a tree has both (Koza 1992's 90/10 rule, which keeps crossover from
/// degenerating into swapping leaves).
pub const FUNCTION_POINT_PROBABILITY: f64 = 0.9;

/// Below this magnitude [`constant_perturbation`] scales its noise by this floor instead of
/// by `|c|`, so a zero constant can still move.
pub const PERTURBATION_FLOOR: f64 = 1e-3;

/// Level (distance from the root) of every node, in one reverse pass.
fn levels(tree: &Tree) -> Vec<usize> {
    let nodes = tree.nodes();
    let mut level = vec![0; nodes.len()];
    for i in (0..nodes.len()).rev() {
        let mut child = i;
        for _ in 0..nodes[i].symbol().arity() {
            child -= 1;
            level[child] = level[i] + 1;
            child = child + 1 - nodes[child].len();
        }
    }
    level
}

/// Picks a crossover point: with [`FUNCTION_POINT_PROBABILITY`] among function nodes (if
/// any), otherwise among terminals.
fn pick_point<R: Rng + ?Sized>(rng: &mut R, functions: &[usize], terminals: &[usize]) -> usize {
    let pool = if !functions.is_empty() && rng.random_bool(FUNCTION_POINT_PROBABILITY) {
        functions
    } else {
        terminals
    };
    pool[rng.random_range(0..pool.len())]
}

fn split_points(tree: &Tree) -> (Vec<usize>, Vec<usize>) {
    (0..tree.len()).partition(|&i| !tree.nodes()[i].symbol().is_terminal())
}

/// Subtree crossover: a random subtree of `a` and one of `b` swap places, giving two
/// offspring.
///
/// A pair of points is accepted only if **both** offspring are within `limits`; up to
/// [`MAX_TRIES`] pairs are drawn, and if none fits, copies of the parents are returned.
/// Whole subtrees are exchanged, so arities stay consistent by construction.
///
/// # Examples
/// ```
/// use gp_core::{PrimitiveSet, init::ptc2, ops::{Limits, subtree_crossover}, rng::stream};
/// let ps = PrimitiveSet::new(["x", "y"]);
/// let mut rng = stream(5, &[]);
/// let (a, b) = (ptc2(&mut rng, &ps, 9, 5), ptc2(&mut rng, &ps, 15, 5));
/// let limits = Limits { max_depth: 5, max_size: 20 };
/// let (c, d) = subtree_crossover(&mut rng, &a, &b, &limits);
/// assert!(limits.admits(&c) && limits.admits(&d));
/// assert_eq!(c.len() + d.len(), a.len() + b.len());
/// ```
pub fn subtree_crossover<R: Rng + ?Sized>(
    rng: &mut R,
    a: &Tree,
    b: &Tree,
    limits: &Limits,
) -> (Tree, Tree) {
    let (af, at) = split_points(a);
    let (bf, bt) = split_points(b);
    let (la, lb) = (levels(a), levels(b));
    for _ in 0..MAX_TRIES {
        let i = pick_point(rng, &af, &at);
        let j = pick_point(rng, &bf, &bt);
        let (ni, nj) = (a.nodes()[i], b.nodes()[j]);
        let size_a = a.len() - ni.len() + nj.len();
        let size_b = b.len() - nj.len() + ni.len();
        // Necessary conditions, cheap; the full check below also covers parents that were
        // already beyond the limits elsewhere.
        if size_a > limits.max_size
            || size_b > limits.max_size
            || la[i] + nj.depth() > limits.max_depth
            || lb[j] + ni.depth() > limits.max_depth
        {
            continue;
        }
        let c = a.replace_subtree(i, &b.extract(j));
        let d = b.replace_subtree(j, &a.extract(i));
        if limits.admits(&c) && limits.admits(&d) {
            return (c, d);
        }
    }
    (a.clone(), b.clone())
}

/// Subtree mutation: a random node is replaced by a fresh PTC2 subtree no deeper than the
/// depth budget left at that node (`max_depth − level`) and no larger than the size budget
/// (`max_size − nodes outside the subtree`); the new subtree's target size is uniform in
/// `1 ..= size budget`.
///
/// Points without budget are redrawn, up to [`MAX_TRIES`] times; then a copy of `tree` is
/// returned.
///
/// # Panics
/// If the set has no terminal with positive weight.
///
/// # Examples
/// ```
/// use gp_core::{PrimitiveSet, init::ptc2, ops::{Limits, subtree_mutation}, rng::stream};
/// let ps = PrimitiveSet::new(["x"]);
/// let mut rng = stream(6, &[]);
/// let t = ptc2(&mut rng, &ps, 11, 5);
/// let limits = Limits { max_depth: 5, max_size: 15 };
/// let m = subtree_mutation(&mut rng, &t, &ps, &limits);
/// assert!(limits.admits(&m));
/// ```
#[track_caller]
pub fn subtree_mutation<R: Rng + ?Sized>(
    rng: &mut R,
    tree: &Tree,
    ps: &PrimitiveSet,
    limits: &Limits,
) -> Tree {
    let level = levels(tree);
    for _ in 0..MAX_TRIES {
        let i = rng.random_range(0..tree.len());
        let outside = tree.len() - tree.nodes()[i].len();
        if level[i] >= limits.max_depth || outside >= limits.max_size {
            continue;
        }
        let depth_budget = limits.max_depth - level[i];
        let size_budget = limits.max_size - outside;
        let target = rng.random_range(1..=size_budget);
        let fresh = ptc2(rng, ps, target, depth_budget);
        let out = tree.replace_subtree(i, &fresh);
        if limits.admits(&out) {
            return out;
        }
    }
    tree.clone()
}

/// Point mutation: every node, independently with probability `rate`, gets a new symbol of
/// the same arity — a function drawn (weighted) among the set's functions of that arity
/// (kept if there is none), a terminal drawn as in [`PrimitiveSet::sample_terminal`]. The
/// shape, and so size and depth, never change.
///
/// # Panics
/// If `rate` is not in `[0, 1]`, or a terminal must be drawn from a set without terminals.
///
/// # Examples
/// ```
/// use gp_core::{PrimitiveSet, init::full, ops::point_mutation, rng::stream};
/// let ps = PrimitiveSet::new(["x", "y"]);
/// let mut rng = stream(7, &[]);
/// let t = full(&mut rng, &ps, 4);
/// let m = point_mutation(&mut rng, &t, &ps, 0.5);
/// assert_eq!((m.len(), m.depth()), (t.len(), t.depth()));
/// ```
#[track_caller]
pub fn point_mutation<R: Rng + ?Sized>(
    rng: &mut R,
    tree: &Tree,
    ps: &PrimitiveSet,
    rate: f64,
) -> Tree {
    assert!(
        (0.0..=1.0).contains(&rate),
        "point mutation rate must be in [0, 1], got {rate}"
    );
    let symbols: Vec<Symbol> = tree
        .symbols()
        .map(|s| {
            if !rng.random_bool(rate) {
                s
            } else if s.is_terminal() {
                ps.sample_terminal(rng)
            } else {
                ps.sample_function_with_arity(rng, s.arity()).unwrap_or(s)
            }
        })
        .collect();
    Tree::from_postfix(&symbols).expect("same-arity replacement keeps the postfix shape")
}

/// Constant perturbation: every finite constant `c` becomes `c + σ·max(|c|,
/// PERTURBATION_FLOOR)·z` with `z ~ N(0, 1)` — Gaussian noise relative to the constant's
/// magnitude. Non-finite constants and everything else are left as they are.
///
/// # Panics
/// If `sigma` is negative or not finite.
///
/// # Examples
/// ```
/// use gp_core::{Symbol, Tree, ops::constant_perturbation, rng::stream};
/// let t = Tree::from_postfix(&[Symbol::Var(0), Symbol::Const(2.0), Symbol::Mul]).unwrap();
/// let p = constant_perturbation(&mut stream(8, &[]), &t, 0.1);
/// let Symbol::Const(c) = p.nodes()[1].symbol() else { unreachable!() };
/// assert!((c - 2.0).abs() < 2.0); // 10 standard deviations
/// ```
#[track_caller]
pub fn constant_perturbation<R: Rng + ?Sized>(rng: &mut R, tree: &Tree, sigma: f64) -> Tree {
    assert!(
        sigma.is_finite() && sigma >= 0.0,
        "perturbation sigma must be finite and >= 0, got {sigma}"
    );
    let symbols: Vec<Symbol> = tree
        .symbols()
        .map(|s| match s {
            Symbol::Const(c) if c.is_finite() => {
                let z: f64 = rng.sample(StandardNormal);
                Symbol::Const(c + sigma * c.abs().max(PERTURBATION_FLOOR) * z)
            }
            s => s,
        })
        .collect();
    Tree::from_postfix(&symbols).expect("replacing constants keeps the postfix shape")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::init::ptc2;
    use crate::rng::stream;

    #[test]
    fn levels_agree_with_tree_level() {
        let ps = PrimitiveSet::new(["x", "y"]).with_functions(&Symbol::FUNCTIONS);
        let mut rng = stream(9, &[]);
        for _ in 0..50 {
            let t = ptc2(&mut rng, &ps, 40, 9);
            let l = levels(&t);
            for (i, &li) in l.iter().enumerate() {
                assert_eq!(li, t.level(i));
            }
        }
    }

    #[test]
    fn crossover_points_prefer_functions() {
        let (f, t) = ([1, 2], [0]);
        let mut rng = stream(10, &[]);
        let n = 10_000;
        let hits = (0..n).filter(|_| pick_point(&mut rng, &f, &t) != 0).count();
        let p = hits as f64 / f64::from(n);
        assert!((p - FUNCTION_POINT_PROBABILITY).abs() < 0.02, "{p}");
        // A lone terminal has no function to prefer.
        assert_eq!(pick_point(&mut rng, &[], &t), 0);
    }
}
