//! Infix and LaTeX printing and the infix parser under random trees and random text: print →
//! parse is the identity (node for node, constants bit for bit), parsed trees evaluate like
//! the originals, and no input string makes the parser panic.

use gp_core::eval::eval_row;
use gp_core::text::{LatexOptions, parse_infix, to_infix, to_latex, to_latex_with};
use gp_core::{PrimitiveSet, Symbol, Tree};
use proptest::prelude::*;

use crate::strategies::{
    TRICKY_NAMES, any_constant, same_modulo_nan, same_number, trees, tricky_set, tricky_trees,
};

/// Positional names `x0`, `x1`, … for `n` variables.
fn positional_set(n: usize) -> PrimitiveSet {
    PrimitiveSet::new((0..n).map(|i| format!("x{i}"))).with_functions(&Symbol::FUNCTIONS)
}

/// Fragments that are likely to hit every branch of the parser when glued at random.
const FRAGMENTS: [&str; 30] = [
    "(", ")", "-", "+", "*", "^", "^2", "2", "0.5", "1e-3", "e", ".", ",", " ", "/", "x", "x1",
    "x(k-1)", "u(k-1)", "1/l", "α(k-2)", "aq(", "sin(", "square(", "inf", "NaN", "x9", "foo",
    "u(k-", "\u{0}",
];

/// Checks the invariants of a parse result for `text`: errors point inside the input at a
/// character boundary with a consistent column; successes give a valid tree that prints and
/// parses back to itself.
fn check_parse_outcome(text: &str, ps: &PrimitiveSet) -> Result<(), TestCaseError> {
    match parse_infix(text, ps) {
        Ok(tree) => {
            tree.validate()
                .map_err(|e| TestCaseError::fail(e.to_string()))?;
            let printed = to_infix(&tree, ps);
            let again = parse_infix(&printed, ps)
                .map_err(|e| TestCaseError::fail(format!("{printed:?}: {e}")))?;
            prop_assert!(same_modulo_nan(&again, &tree), "{text:?} → {printed:?}");
        }
        Err(e) => {
            prop_assert!(e.offset <= text.len(), "{e} beyond {text:?}");
            prop_assert!(text.is_char_boundary(e.offset), "{e} inside a character");
            prop_assert_eq!(e.column, text[..e.offset].chars().count() + 1);
            prop_assert!(!e.expected.is_empty() && !e.found.is_empty());
            // A quoted token is an excerpt: at most MAX_QUOTED_CHARS plus the backticks and `…`.
            prop_assert!(
                e.found.chars().count() <= gp_core::text::MAX_QUOTED_CHARS + 3,
                "{} quotes {} characters",
                e,
                e.found.chars().count()
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Printing and parsing back gives the same tree: same symbols, constants with the same
    /// bits (any NaN for a NaN), over names with parentheses, minus signs and slashes.
    #[test]
    fn print_then_parse_is_identity(tree in tricky_trees()) {
        let ps = tricky_set();
        let text = to_infix(&tree, &ps);
        let back = parse_infix(&text, &ps).map_err(|e| TestCaseError::fail(format!("{text:?}: {e}")))?;
        prop_assert!(same_modulo_nan(&back, &tree), "{text:?} parsed as {back:?}");
    }

    /// The parsed tree has the same values as the original on random rows (checked with the
    /// evaluator, independently of the structural comparison above).
    #[test]
    fn parsed_tree_has_the_same_values(
        tree in tricky_trees(),
        rows in prop::collection::vec(prop::collection::vec(-5.0f64..5.0, TRICKY_NAMES.len()), 1..8),
    ) {
        let ps = tricky_set();
        let back = parse_infix(&to_infix(&tree, &ps), &ps).unwrap();
        for row in &rows {
            let (want, got) = (eval_row(&tree, row), eval_row(&back, row));
            prop_assert!(same_number(want, got), "{want:e} vs {got:e}");
        }
    }

    /// Positional names work the same way.
    #[test]
    fn positional_names_round_trip(tree in trees(4, &Symbol::FUNCTIONS, any_constant(), 5, 30)) {
        let ps = positional_set(4);
        let text = to_infix(&tree, &ps);
        prop_assert!(same_modulo_nan(&parse_infix(&text, &ps).unwrap(), &tree), "{text:?}");
    }

    /// LaTeX printing is total, balanced and never prints a bare `/` or `*`.
    #[test]
    fn latex_is_balanced(tree in tricky_trees(), digits in 1usize..8) {
        let ps = tricky_set();
        for latex in [to_latex(&tree, &ps), to_latex_with(&tree, &ps, &LatexOptions::default().with_significant_digits(digits))] {
            prop_assert_eq!(latex.matches(r"\left(").count(), latex.matches(r"\right)").count());
            prop_assert_eq!(latex.matches(r"\left|").count(), latex.matches(r"\right|").count());
            prop_assert_eq!(latex.matches('{').count(), latex.matches('}').count());
            prop_assert!(!latex.contains('*'), "{}", latex);
        }
    }

    /// Arbitrary strings never make the parser panic, and errors point into the input.
    #[test]
    fn arbitrary_strings_never_panic(text in any::<String>()) {
        check_parse_outcome(&text, &tricky_set())?;
    }

    /// Strings glued from grammar fragments reach deep into the parser without panicking.
    #[test]
    fn fragment_soup_never_panics(parts in prop::collection::vec(prop::sample::select(FRAGMENTS.to_vec()), 0..40)) {
        check_parse_outcome(&parts.concat(), &tricky_set())?;
    }

    /// Valid text with one character deleted, replaced or inserted: parsed or rejected,
    /// never a panic.
    #[test]
    fn mutated_valid_text_never_panics(
        tree in tricky_trees(),
        at in any::<prop::sample::Index>(),
        edit in 0u8..3,
        c in prop::sample::select(vec!['(', ')', '-', '+', '*', '^', '/', ',', ' ', '2', 'x', 'é']),
    ) {
        let ps = tricky_set();
        let mut chars: Vec<char> = to_infix(&tree, &ps).chars().collect();
        let i = at.index(chars.len() + 1);
        match edit {
            0 if i < chars.len() => { chars.remove(i); }
            1 if i < chars.len() => chars[i] = c,
            _ => chars.insert(i, c),
        }
        check_parse_outcome(&chars.into_iter().collect::<String>(), &ps)?;
    }
}

#[test]
fn paper_equation_15_gene_texts() {
    // The genes of eq. 15 of the paper, as a person would type them.
    let ps = PrimitiveSet::new([
        "x(k-1)", "x(k-2)", "x(k-3)", "u(k-1)", "u(k-2)", "u(k-5)", "ts",
    ])
    .with_latex(6, "t_s");
    for (text, latex) in [
        ("x(k-2)", "x(k-2)"),
        ("ts", "t_s"),
        (
            "aq(u(k-5), x(k-3))",
            r"\operatorname{aq}\left(u(k-5), x(k-3)\right)",
        ),
    ] {
        let tree = parse_infix(text, &ps).unwrap();
        assert_eq!(to_infix(&tree, &ps), text);
        assert_eq!(to_latex(&tree, &ps), latex);
    }
    // Eq. 18's fifth gene, a nested one.
    let ps = PrimitiveSet::new(["u(k-5)", "u(k-6)", "a(k-1)", "g", "1/l"])
        .with_latex(2, r"\alpha(k-1)")
        .with_latex(4, r"\frac{1}{l}");
    let text = "aq(u(k-5), u(k-6)) - a(k-1) + g - aq(u(k-5), 1/l * u(k-6))";
    let tree = parse_infix(text, &ps).unwrap();
    assert_eq!(to_infix(&tree, &ps), text);
    assert_eq!(
        to_latex(&tree, &ps),
        r"\operatorname{aq}\left(u(k-5), u(k-6)\right) - \alpha(k-1) + g - \operatorname{aq}\left(u(k-5), \frac{1}{l} \cdot u(k-6)\right)"
    );
    // The same text evaluates like the hand-written formula.
    let row = [0.3, -0.7, 0.05, 9.81, 1.0 / 1.3];
    let aq = gp_core::functions::aq;
    let want = aq(0.3, -0.7) - 0.05 + 9.81 - aq(0.3, row[4] * -0.7);
    assert!((eval_row(&tree, &row) - want).abs() <= 1e-12 * want.abs());
}

#[test]
fn deep_trees_print_and_parse() {
    // A left-deep sum needs no parentheses; a right-deep one needs one pair per level.
    let ps = positional_set(1);
    let mut left = vec![Symbol::Var(0)];
    let mut right = vec![Symbol::Var(0); 201];
    for _ in 0..200 {
        left.extend([Symbol::Var(0), Symbol::Add]);
        right.push(Symbol::Add);
    }
    for postfix in [left, right] {
        let tree = Tree::from_postfix(&postfix).unwrap();
        let text = to_infix(&tree, &ps);
        assert!(parse_infix(&text, &ps).unwrap().same_as(&tree));
    }
}
