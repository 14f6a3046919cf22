//! Tree evaluation: a naive recursive reference ([`eval_row`]) and, built on the same scalar
//! definitions in [`crate::functions`], the fast batched evaluator.

use crate::functions::{aq, pexp, plog, psqrt};
use crate::tree::{Symbol, Tree};

/// Applies a function symbol to its operands (`b` is ignored by unary functions), following
/// [`crate::functions`] exactly. Terminals are not functions and panic.
#[inline(always)]
pub(crate) fn apply(symbol: Symbol, a: f64, b: f64) -> f64 {
    match symbol {
        Symbol::Add => a + b,
        Symbol::Sub => a - b,
        Symbol::Mul => a * b,
        Symbol::Aq => aq(a, b),
        Symbol::Neg => -a,
        Symbol::Square => a * a,
        Symbol::Sqrt => psqrt(a),
        Symbol::Sin => a.sin(),
        Symbol::Cos => a.cos(),
        Symbol::Tanh => a.tanh(),
        Symbol::Exp => pexp(a),
        Symbol::Log => plog(a),
        Symbol::Var(_) | Symbol::Const(_) => unreachable!("terminals are not applied"),
    }
}

/// Evaluates `tree` on one data row by plain recursion: `row[v]` is the value of `Var(v)`.
///
/// This is the reference the batched evaluator is tested against; it is simple rather
/// than fast.
///
/// # Panics
/// If the tree uses a variable index `>= row.len()`.
///
/// # Examples
/// ```
/// use gp_core::{Symbol, Tree, eval::eval_row};
/// let t = Tree::from_postfix(&[Symbol::Var(0), Symbol::Var(1), Symbol::Mul]).unwrap();
/// assert_eq!(eval_row(&t, &[3.0, 4.0]), 12.0);
/// ```
#[track_caller]
pub fn eval_row(tree: &Tree, row: &[f64]) -> f64 {
    eval_node(tree, tree.len() - 1, row)
}

#[track_caller]
fn eval_node(tree: &Tree, i: usize, row: &[f64]) -> f64 {
    let node = &tree.nodes()[i];
    match node.symbol() {
        Symbol::Var(v) => {
            let v = usize::from(v);
            assert!(
                v < row.len(),
                "tree uses variable {v} but the row has only {} values",
                row.len()
            );
            row[v]
        }
        Symbol::Const(c) => c,
        s if s.arity() == 1 => apply(s, eval_node(tree, i - 1, row), 0.0),
        s => {
            // Postfix: the right child ends just before the parent, the left child before it.
            let right = i - 1;
            let left = right - tree.nodes()[right].len();
            apply(s, eval_node(tree, left, row), eval_node(tree, right, row))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Symbol::*;

    fn t(s: &[Symbol]) -> Tree {
        Tree::from_postfix(s).unwrap()
    }

    #[test]
    fn row_reference_on_hand_computed_values() {
        // (x0 - 2) * aq(x1, 0) = (5 - 2) * 7 / sqrt(1e-4) = 2100
        let tree = t(&[Var(0), Const(2.0), Sub, Var(1), Const(0.0), Aq, Mul]);
        approx::assert_relative_eq!(eval_row(&tree, &[5.0, 7.0]), 2100.0, max_relative = 1e-12);
        let tree = t(&[Var(0), Sin, Square, Var(0), Cos, Square, Add]);
        approx::assert_relative_eq!(eval_row(&tree, &[0.7]), 1.0, max_relative = 1e-12);
    }
}
