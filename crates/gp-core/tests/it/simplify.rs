//! The simplifier under random trees and data: values are preserved wherever the original
//! tree's intermediates are finite, the result is valid, never larger, and a fixpoint; and
//! the rules documented as exact preserve even non-finite values.

use gp_core::eval::eval_row;
use gp_core::simplify::simplify;
use gp_core::{Symbol, Tree};
use proptest::prelude::*;

use crate::strategies::{any_constant, finite_constant, same_number, trees};

const NVARS: u16 = 3;

/// Whether every node of `tree` evaluates to a finite number on `row` (the premise of the
/// simplifier's guarantee).
fn all_nodes_finite(tree: &Tree, row: &[f64]) -> bool {
    (0..tree.len()).all(|i| eval_row(&tree.extract(i), row).is_finite())
}

fn data_value() -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        6 => -5.0f64..5.0,
        1 => prop::sample::select(vec![0.0, -0.0, 1.0, -1.0]),
        1 => prop::sample::select(vec![1e200, -1e200, 1e-200]),
    ]
}

fn rows() -> impl Strategy<Value = Vec<Vec<f64>>> {
    prop::collection::vec(prop::collection::vec(data_value(), NVARS as usize), 1..12)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// On rows where every node of the original is finite the simplified tree has the same
    /// value; the result is a valid tree, never larger, and simplifying it again is a no-op.
    #[test]
    fn simplification_preserves_values(
        tree in trees(NVARS, &Symbol::FUNCTIONS, finite_constant(), 6, 48),
        rows in rows(),
    ) {
        let s = simplify(&tree);
        s.validate().unwrap();
        prop_assert!(s.len() <= tree.len(), "{} nodes became {}", tree.len(), s.len());
        prop_assert!(simplify(&s).same_as(&s), "not a fixpoint");
        for row in &rows {
            if all_nodes_finite(&tree, row) {
                let (want, got) = (eval_row(&tree, row), eval_row(&s, row));
                prop_assert!(same_number(want, got), "row {row:?}: {want:e} became {got:e}");
            }
        }
    }

    /// The same over the paper's `+ − × aq` alone, where identities meet more often.
    #[test]
    fn paper_set_simplification_preserves_values(
        tree in trees(NVARS, &[Symbol::Add, Symbol::Sub, Symbol::Mul, Symbol::Aq], finite_constant(), 6, 48),
        rows in rows(),
    ) {
        let s = simplify(&tree);
        prop_assert!(s.len() <= tree.len());
        for row in &rows {
            if all_nodes_finite(&tree, row) {
                prop_assert!(same_number(eval_row(&tree, row), eval_row(&s, row)));
            }
        }
    }

    /// Where only exact rules can fire, values are kept on every row, NaN and infinite ones
    /// included, and with hostile constants. Finite-only rules are out of reach with `+`
    /// but no `-`, `neg`, `*` or `aq` (folding, `x + 0`), or with `neg` but no binary
    /// function (`-(-x)`, `(-x)^2`, `sqrt(-x)`, `log(-x)`, folding); `+` and `neg` together
    /// are not exact, since `x + (-x)` becomes `x - x` and then `0`.
    #[test]
    fn exact_rules_keep_non_finite_values(
        tree in prop_oneof![
            trees(NVARS, &[Symbol::Add, Symbol::Square, Symbol::Sqrt, Symbol::Log, Symbol::Sin, Symbol::Exp], any_constant(), 6, 40),
            trees(NVARS, &[Symbol::Neg, Symbol::Square, Symbol::Sqrt, Symbol::Log, Symbol::Cos, Symbol::Tanh], any_constant(), 8, 40),
        ],
        rows in prop::collection::vec(prop::collection::vec(any_constant(), NVARS as usize), 1..8),
    ) {
        let s = simplify(&tree);
        for row in &rows {
            let (want, got) = (eval_row(&tree, row), eval_row(&s, row));
            prop_assert!(same_number(want, got), "row {row:?}: {want:e} became {got:e}");
        }
    }
}

#[test]
fn random_trees_do_get_smaller() {
    // Guard against a simplifier that silently does nothing: over a fixed sample, identities
    // and folding must remove nodes from a good share of the trees.
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let strategy = trees(NVARS, &Symbol::FUNCTIONS, finite_constant(), 6, 48);
    let mut runner = TestRunner::deterministic();
    let (mut shrunk, total) = (0, 400);
    for _ in 0..total {
        let tree = strategy.new_tree(&mut runner).unwrap().current();
        if simplify(&tree).len() < tree.len() {
            shrunk += 1;
        }
    }
    assert!(
        shrunk * 4 > total,
        "only {shrunk} of {total} trees simplified"
    );
}

#[test]
fn readme_example() {
    // The example in the crate README, kept true here.
    use gp_core::PrimitiveSet;
    use gp_core::text::{parse_infix, to_infix, to_latex};
    let ps = PrimitiveSet::new(["x(k-1)", "u(k-5)", "x(k-3)", "1/l"]).with_latex(3, r"\frac{1}{l}");
    let tree = parse_infix("1 * x(k-1) * aq(u(k-5), -x(k-3)) + 0 * 1/l", &ps).unwrap();
    let simple = simplify(&tree);
    assert_eq!(to_infix(&simple, &ps), "x(k-1) * aq(u(k-5), x(k-3))");
    assert_eq!(
        to_latex(&simple, &ps),
        r"x(k-1) \cdot \operatorname{aq}\left(u(k-5), x(k-3)\right)"
    );
}
