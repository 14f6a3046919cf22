//! Proptest strategies for the text and simplification tests: random valid trees built by
//! recursive composition (independent of the engine's PTC2, and shrinkable), constants from
//! tame to hostile, and primitive sets with awkward variable names.

use gp_core::{PrimitiveSet, Symbol, Tree};
use proptest::prelude::*;

/// Variable names as the crane models use them: parentheses, minus signs, a slash, Greek, a
/// name that is a prefix of another (`x`, `x1`, `x(k-1)`) and one spelled like a positional
/// name of a different index (`x1` is variable 5).
pub const TRICKY_NAMES: [&str; 8] = [
    "x(k-1)", "u(k-1)", "1/l", "α(k-2)", "x", "x1", "t_s", "u(k-10)",
];

/// A set over [`TRICKY_NAMES`] with every function, and LaTeX names for some variables.
pub fn tricky_set() -> PrimitiveSet {
    PrimitiveSet::new(TRICKY_NAMES)
        .with_functions(&Symbol::FUNCTIONS)
        .with_latex(2, r"\frac{1}{l}")
        .with_latex(3, r"\alpha(k-2)")
        .with_latex(6, "t_s")
}

/// Any `f64` at all: NaN, ±∞, ±0, subnormals, every exponent, and plenty of ordinary values.
pub fn any_constant() -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        3 => -10.0f64..10.0,
        2 => prop::num::f64::ANY,
        1 => prop::sample::select(vec![0.0, -0.0, 1.0, -1.0, 2.0, 0.5]),
        1 => prop::sample::select(vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY]),
        1 => prop::sample::select(vec![f64::MIN_POSITIVE, 5e-324, f64::MAX, -f64::MAX, 1e-3, 1e6]),
    ]
}

/// Finite constants, with the identity elements (`0`, `±1`) frequent enough that the
/// simplifier's rules fire often.
pub fn finite_constant() -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        4 => -5.0f64..5.0,
        2 => prop::sample::select(vec![0.0, -0.0, 1.0, -1.0, 2.0]),
        1 => (-30i32..30).prop_map(|e| 1.5 * 10f64.powi(e)),
    ]
}

/// Random valid trees over `nvars` variables, the given functions and constants: at most
/// `depth` levels of functions, around `size` nodes.
pub fn trees(
    nvars: u16,
    functions: &[Symbol],
    constants: impl Strategy<Value = f64> + Clone + 'static,
    depth: u32,
    size: u32,
) -> impl Strategy<Value = Tree> {
    assert!(nvars > 0, "trees need at least one variable");
    let unary: Vec<Symbol> = functions
        .iter()
        .copied()
        .filter(|f| f.arity() == 1)
        .collect();
    let binary: Vec<Symbol> = functions
        .iter()
        .copied()
        .filter(|f| f.arity() == 2)
        .collect();
    let leaf = prop_oneof![
        2 => (0..nvars).prop_map(|v| vec![Symbol::Var(v)]),
        1 => constants.prop_map(|c| vec![Symbol::Const(c)]),
    ];
    leaf.prop_recursive(depth, size, 2, move |inner| {
        let mut arms: Vec<BoxedStrategy<Vec<Symbol>>> = Vec::new();
        if !binary.is_empty() {
            arms.push(
                (
                    inner.clone(),
                    inner.clone(),
                    prop::sample::select(binary.clone()),
                )
                    .prop_map(|(mut a, b, f)| {
                        a.extend(b);
                        a.push(f);
                        a
                    })
                    .boxed(),
            );
        }
        if !unary.is_empty() {
            arms.push(
                (inner, prop::sample::select(unary.clone()))
                    .prop_map(|(mut a, f)| {
                        a.push(f);
                        a
                    })
                    .boxed(),
            );
        }
        prop::strategy::Union::new(arms)
    })
    .prop_map(|postfix| Tree::from_postfix(&postfix).expect("composed postfix is well formed"))
}

/// Trees over [`tricky_set`] with every function and any constants (NaN and ∞ included).
pub fn tricky_trees() -> impl Strategy<Value = Tree> {
    trees(
        TRICKY_NAMES.len() as u16,
        &Symbol::FUNCTIONS,
        any_constant(),
        6,
        40,
    )
}

/// Structural identity that also treats any two NaN constants as equal (NaN payloads and
/// signs are not printed).
pub fn same_modulo_nan(a: &Tree, b: &Tree) -> bool {
    a.len() == b.len()
        && a.symbols().zip(b.symbols()).all(|(x, y)| match (x, y) {
            (Symbol::Const(p), Symbol::Const(q)) => {
                p.to_bits() == q.to_bits() || (p.is_nan() && q.is_nan())
            }
            (x, y) => x.same_as(y),
        })
}

/// Equal as numbers (`+0` equals `-0`), or both NaN.
pub fn same_number(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits()
        || (a.is_nan() && b.is_nan())
        || (a.abs().to_bits() == 0 && b.abs().to_bits() == 0)
}
