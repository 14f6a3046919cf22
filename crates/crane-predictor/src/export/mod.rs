//! Export of a crane model as equations and as source code.
//!
//! - [`latex`]: equations like eqs. 15–18 of the paper, with θ symbols and a weights table, or
//!   with the numeric weights written in;
//! - [`text`]: the same equation as plain text;
//! - [`c`], [`rust`], [`structured_text`]: a function (a function block for IEC 61131-3 PLCs)
//!   computing the one-step prediction `ŷ(k)` from the lagged terminals. Iterate it for
//!   k-step-ahead prediction as [`crate::realtime::RealtimePredictor`] does.
//!
//! Every generated program evaluates the genes in the tree's order, fully parenthesised, and
//! sums `ŷ = θ₀ + θ₁·G₁ + θ₂·G₂ + …` left to right, as the library does; the analytic quotient
//! and the protected functions are written exactly as `gp_core::functions` defines them.
//! Numbers are printed in the shortest form that reads back to the same `f64`, so the C and
//! Rust functions give bit-identical predictions (C compiled without FMA contraction, i.e.
//! with `-ffp-contract=off`, as x86-64 compilers do by default without `-march` flags;
//! transcendental functions then come from the same libm as Rust's). The Structured Text
//! block computes in `LREAL` (IEC 60559 double); its `tanh` is built from `EXP` (the standard
//! library has none), so for that one function its results may differ in the last bits.

mod code;
mod equation;

pub use code::{c, rust, structured_text};
pub use equation::{WeightStyle, latex, text};

use gp_core::Symbol;

use crate::error::PredictorError;
use crate::model::CraneModel;

/// The default name of a generated function: `crane_position` or `crane_sway`.
pub fn default_name(model: &CraneModel) -> String {
    format!("crane_{}", model.output())
}

/// Checks that a model can be written as code: finite bias, weights and constants, and a
/// function name that is a plain identifier.
fn check_exportable(model: &CraneModel, name: &str) -> Result<(), PredictorError> {
    if !model.is_finite() {
        return Err(PredictorError::Export {
            reason: "the bias, a weight or a constant is not finite".into(),
        });
    }
    let ok = name.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    if !ok {
        return Err(PredictorError::Export {
            reason: format!(
                "function name `{name}` is not an identifier (letters, digits, `_`, starting with a letter)"
            ),
        });
    }
    Ok(())
}

/// The function symbols a model uses, each once, in [`Symbol::FUNCTIONS`] order.
fn used_functions(model: &CraneModel) -> Vec<Symbol> {
    Symbol::FUNCTIONS
        .iter()
        .copied()
        .filter(|f| {
            model
                .genes()
                .iter()
                .any(|g| g.symbols().any(|s| s.same_as(*f)))
        })
        .collect()
}

/// Renders a postfix tree bottom-up with a string stack. `leaf` renders terminals, `apply`
/// a function applied to its rendered arguments.
fn render(
    tree: &gp_core::Tree,
    mut leaf: impl FnMut(Symbol) -> String,
    mut apply: impl FnMut(Symbol, &[String]) -> String,
) -> String {
    let mut stack: Vec<String> = Vec::with_capacity(tree.len());
    for s in tree.symbols() {
        let arity = s.arity();
        if arity == 0 {
            stack.push(leaf(s));
        } else {
            let args = stack.split_off(stack.len() - arity);
            stack.push(apply(s, &args));
        }
    }
    stack.pop().expect("a tree has a root")
}

/// `f64` in the shortest exponent form that parses back exactly, e.g. `1e-4`, `-8.1689e-6`:
/// a valid literal in C and Rust.
fn exp_literal(x: f64) -> String {
    format!("{x:e}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_literal_round_trips() {
        for x in [
            1e-4,
            -8.1689e-6,
            1.9947,
            0.0,
            -0.0,
            1e300,
            5e-324,
            0.1 + 0.2,
        ] {
            let s = exp_literal(x);
            let back: f64 = s.parse().unwrap();
            assert_eq!(back.to_bits(), x.to_bits(), "{s}");
        }
    }
}
