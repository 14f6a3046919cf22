//! Text forms of trees: readable infix ([`to_infix`]), LaTeX ([`to_latex`]) and a parser from
//! infix text back to a tree ([`parse_infix`]).
//!
//! # The infix language
//!
//! ```text
//! expr    := term (("+" | "-") term)*            left-associative
//! term    := unary ("*" unary)*                  left-associative
//! unary   := "-" unary | postfix                 "-2.5" directly before a digit is a literal
//! postfix := atom ("^" "2")*                     squaring only
//! atom    := variable | number | "(" expr ")" | function "(" expr ("," expr)* ")"
//! ```
//!
//! * **Variables** are the primitive set's names, matched literally and longest first, so names
//!   with parentheses or minus signs (`u(k-1)`, `1/l`) are single tokens. A name ending in a
//!   letter, digit or `_` only matches when no such character follows (`x` does not match the
//!   start of `x1`). Where no name matches, `x0`, `x1`, … are accepted as positional names.
//!   A name spelled like a function (`sin`) is read as the function when `(` follows.
//! * **Functions** are called by their [`Symbol::name`](crate::Symbol::name): `aq(a, b)`, `sin(a)`, `sqrt(a)`, …;
//!   the operators also have call forms (`add(a, b)`, `neg(a)`, `square(a)`).
//! * **Numbers** are decimal literals with an optional exponent (`2`, `0.5`, `1.5e-7`), and
//!   `inf`, `NaN` (case-insensitive). A `-` directly followed by a literal is part of it
//!   (`-2.5` is the constant −2.5, `-(2.5)` is `neg(2.5)`), except before `^`: like in
//!   mathematics, `-2^2` is `−(2²)`.
//! * **Division** is not an operator: the function set has only the analytic quotient, written
//!   `aq(a, b)`; a `/` outside a variable name is an error that says so.
//!
//! The printer emits exactly this language with the fewest parentheses that keep the tree's
//! structure, so printing and parsing back gives the same tree node for node, constants bit
//! for bit (the shortest decimal that parses to the same `f64`). Two exceptions: a NaN
//! constant comes back as the canonical NaN (its payload and sign are not printed), and text
//! is ambiguous by construction when a variable's name is itself a valid expression over the
//! others (say names `a`, `b` and `a - b`, with the spaces).
//!
//! ```
//! use gp_core::PrimitiveSet;
//! use gp_core::text::{parse_infix, to_infix, to_latex};
//! let ps = PrimitiveSet::new(["x(k-1)", "u(k-5)", "x(k-3)", "1/l"]).with_latex(3, r"\frac{1}{l}");
//! let tree = parse_infix("x(k-1) * aq(u(k-5), x(k-3)) - 1.5e-7 * 1/l^2", &ps).unwrap();
//! assert_eq!(to_infix(&tree, &ps), "x(k-1) * aq(u(k-5), x(k-3)) - 1.5e-7 * 1/l^2");
//! assert_eq!(
//!     to_latex(&tree, &ps),
//!     r"x(k-1) \cdot \operatorname{aq}\left(u(k-5), x(k-3)\right) - 1.5 \times 10^{-7} \cdot \left(\frac{1}{l}\right)^{2}"
//! );
//! ```
//!
//! `print.rs` holds the printers ([`to_infix`], [`to_latex`]), `parse.rs` the parser
//! ([`parse_infix`]); both follow the language above.

mod parse;
mod print;
#[cfg(test)]
mod tests;

pub use parse::parse_infix;
pub use print::{LatexOptions, to_infix, to_latex, to_latex_with};

/// Constants with a magnitude below this (and not zero) are printed in scientific notation.
pub const SCIENTIFIC_BELOW: f64 = 1e-3;

/// Constants with a magnitude at or above this are printed in scientific notation.
pub const SCIENTIFIC_FROM: f64 = 1e6;

/// Deepest nesting of parentheses, calls and unary minus signs the parser accepts; deeper
/// input is rejected with a [`ParseError`](crate::error::ParseError) instead of exhausting the stack.
pub const MAX_NESTING: usize = 256;

/// Longest token, in characters, a [`ParseError`](crate::error::ParseError) quotes in its `found` field; a longer one
/// is cut there and marked with `…`, so an error about a 1 GB identifier stays short.
pub const MAX_QUOTED_CHARS: usize = 64;

// The other limits: a parsed tree holds at most [`crate::MAX_NODES`] nodes (longer input is a
// `ParseError`, not a panic); printing and [`crate::simplify::simplify`] have no depth limit
// (both are iterative and linear in the tree's size).
