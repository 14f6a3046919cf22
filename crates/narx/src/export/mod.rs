//! Export of a model as equations and as source code: any model that says what its genes,
//! weights and terminals are ([`Exportable`]: [`NarxExport`] for a model of any system over a
//! `NarxSpec`; `crane-predictor` implements it for its crane models).
//!
//! - [`latex`]: equations like eqs. 15–18 of the paper, with θ symbols and a weights table, or
//!   with the numeric weights written in;
//! - [`text`]: the same equation as plain text;
//! - [`c`], [`rust`], [`structured_text`]: a function (a function block for IEC 61131-3 PLCs)
//!   computing the one-step prediction `ŷ(k)` from the lagged terminals. Iterate it for
//!   k-step-ahead prediction (as `crane-predictor`'s real-time predictor does).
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
mod names;

pub use code::{c, rust, structured_text};
pub use equation::{WeightStyle, latex, text};
pub use names::{Language, MAX_NAME_CHARS, check_function_name, is_reserved};

use gp_core::{PrimitiveSet, Symbol, Tree};
use mggp::Model;
use mggp::narx::NarxSpec;

use crate::error::Error;

/// What export needs of a model: its genes and weights, and the names of its output and of
/// each terminal. Implemented by [`NarxExport`] (a model of any system over a `NarxSpec`) and
/// by `crane-predictor`'s crane models.
pub trait Exportable {
    /// The genes, in order.
    fn genes(&self) -> &[Tree];
    /// The bias θ₀.
    fn bias(&self) -> f64;
    /// The gene weights.
    fn weights(&self) -> &[f64];
    /// The primitive set naming the variables (plain and LaTeX names).
    fn primitive_set(&self) -> PrimitiveSet;
    /// The output's name in prose (`position`, `level`).
    fn output_name(&self) -> String;
    /// The output's symbol in equations (`x`, `level`).
    fn output_symbol(&self) -> String;
    /// The output's symbol in LaTeX.
    fn output_latex(&self) -> String;
    /// The display name of every terminal (`u(k-1)`), in variable order.
    fn terminal_names(&self) -> Vec<String>;
    /// A distinct code identifier for every terminal (`u_k1`), in variable order.
    fn terminal_idents(&self) -> Vec<String>;
}

/// A model of output `output` of a system `spec` (any inputs, outputs and run constants), for
/// export: terminal names are the specification's regressor names, identifiers are those
/// names made code-safe (`level(k-2)` → `level_k2`, made distinct where two collide).
///
/// # Examples
/// ```
/// use narx::export::{self, NarxExport};
/// use gp_core::{Symbol, Tree};
/// use mggp::Model;
/// use mggp::narx::{Channel, Coupling, NarxSpec};
/// let spec = NarxSpec::new(vec![Channel::new("pump", [1])], vec![Channel::new("level", 1..=2)],
///                          vec![], Coupling::Uncoupled).unwrap();
/// let gene = Tree::from_postfix(&[Symbol::Var(1), Symbol::Sqrt]).unwrap();
/// let model = Model::new(vec![gene, Tree::leaf(Symbol::Var(0))], 0.1, vec![0.9, 0.2]);
/// let code = export::c(&NarxExport { spec: &spec, output: 0, model: &model }, "tank").unwrap();
/// assert!(code.contains("tank_psqrt(level_k1)") && code.contains("/* pump(k-1) */"));
/// ```
#[derive(Clone, Copy, Debug)]
pub struct NarxExport<'a> {
    /// The system.
    pub spec: &'a NarxSpec,
    /// The output the model predicts.
    pub output: usize,
    /// The model over `spec.regressors(output)`.
    pub model: &'a Model,
}

impl Exportable for NarxExport<'_> {
    fn genes(&self) -> &[Tree] {
        self.model.genes()
    }
    fn bias(&self) -> f64 {
        self.model.bias()
    }
    fn weights(&self) -> &[f64] {
        self.model.weights()
    }
    fn primitive_set(&self) -> PrimitiveSet {
        self.spec.regressors(self.output).primitive_set()
    }
    fn output_name(&self) -> String {
        self.spec.outputs()[self.output].name.clone()
    }
    fn output_symbol(&self) -> String {
        self.spec.outputs()[self.output].name.clone()
    }
    fn output_latex(&self) -> String {
        let c = &self.spec.outputs()[self.output];
        c.latex.clone().unwrap_or_else(|| c.name.clone())
    }
    fn terminal_names(&self) -> Vec<String> {
        self.spec.regressors(self.output).names().to_vec()
    }
    fn terminal_idents(&self) -> Vec<String> {
        let mut seen = std::collections::BTreeSet::new();
        self.terminal_names()
            .iter()
            .enumerate()
            .map(|(i, n)| {
                let mut id: String = n
                    .replace("(k-", "_k")
                    .chars()
                    .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
                    .collect();
                id = id.trim_end_matches('_').to_string();
                if !id.starts_with(|c: char| c.is_ascii_alphabetic()) {
                    id = format!("t_{id}");
                }
                if !seen.insert(id.clone()) {
                    id = format!("{id}_{i}");
                    seen.insert(id.clone());
                }
                id
            })
            .collect()
    }
}

/// Checks that a model can be written as code in `language`: finite bias, weights and
/// constants; a function name that passes [`check_function_name`]; and terminal identifiers
/// that compile there: no reserved word of the language, and none equal to a name the
/// generated code declares itself (`t`, `y`, `gene1`…, the helper functions, C's
/// `NAME_NUM_TERMINALS`; in Structured Text, which ignores case, the block's name too).
fn check_exportable(model: &impl Exportable, name: &str, language: Language) -> Result<(), Error> {
    let finite = model.bias().is_finite()
        && model.weights().iter().all(|w| w.is_finite())
        && model.genes().iter().all(|g| {
            g.symbols()
                .all(|s| !matches!(s, Symbol::Const(c) if !c.is_finite()))
        });
    if !finite {
        return Err(Error::Export {
            reason: "the bias, a weight or a constant is not finite".into(),
        });
    }
    check_function_name(name, language)?;
    let fold = |s: &str| match language {
        Language::StructuredText => s.to_ascii_uppercase(),
        Language::C | Language::Rust => s.to_string(),
    };
    // The names the generated code declares besides the terminals, and what each is.
    let mut own: Vec<(String, String)> = vec![("y".into(), "the output variable".into())];
    own.extend((1..=model.genes().len()).map(|g| (format!("gene{g}"), format!("gene {g}"))));
    let upper = name.to_ascii_uppercase();
    match language {
        Language::C => own.push((format!("{upper}_NUM_TERMINALS"), "a macro".into())),
        Language::StructuredText => own.push((name.into(), "the function block".into())),
        Language::Rust => {}
    }
    if language != Language::StructuredText {
        own.push(("t".into(), "the terminal array".into()));
    }
    for f in used_functions(model) {
        if matches!(f, Symbol::Add | Symbol::Sub | Symbol::Mul | Symbol::Neg) {
            continue;
        }
        let helper = code::helper_name(f);
        let written = match language {
            Language::C => format!("{name}_{helper}"),
            Language::Rust => helper.to_string(),
            Language::StructuredText => format!("{upper}_{}", helper.to_ascii_uppercase()),
        };
        own.push((written, format!("the helper function of {helper}")));
    }
    let own: Vec<(String, String)> = own.into_iter().map(|(n, w)| (fold(&n), w)).collect();
    // C and Rust declare the terminals the genes read; Structured Text declares them all.
    let declared: Vec<usize> = match language {
        Language::StructuredText => (0..model.terminal_idents().len()).collect(),
        Language::C | Language::Rust => code::used_terminals(model)
            .into_iter()
            .map(|(i, _, _)| i)
            .collect(),
    };
    let (idents, names) = (model.terminal_idents(), model.terminal_names());
    for i in declared {
        let ident = &idents[i];
        let clash = |what: &str| {
            let shown: String = names[i].chars().take(MAX_NAME_CHARS).collect();
            Err(Error::Export {
                reason: format!(
                    "terminal `{shown}` is written as `{ident}`, {what} in {}; rename the \
                     channel or constant",
                    language.name()
                ),
            })
        };
        if is_reserved(ident, language) {
            return clash("a reserved word");
        }
        if let Some((_, what)) = own.iter().find(|(n, _)| *n == fold(ident)) {
            return clash(&format!("the name of {what}"));
        }
        if language == Language::StructuredText
            && let Some(j) = (0..i).find(|&j| fold(&idents[j]) == fold(ident))
        {
            return clash(&format!("like terminal `{}` (case is ignored)", names[j]));
        }
    }
    Ok(())
}

/// The function symbols a model uses, each once, in [`Symbol::FUNCTIONS`] order.
fn used_functions(model: &impl Exportable) -> Vec<Symbol> {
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

/// A piece of the text of a function node in [`render`]: fixed text, or argument `n`.
enum Piece {
    /// Text written as it is.
    Text(String),
    /// The rendering of the node's `n`-th argument.
    Arg(usize),
}

/// Renders a postfix tree into one string, top down with an explicit stack: `leaf` renders
/// terminals, `template` a function node as pieces of text around its arguments. Each node
/// is visited once and each piece written once, so the time is linear in the output's
/// length and the depth costs heap, not call stack (a gene summing 200 000 terms renders in
/// one pass; a bottom-up rendering that pastes argument strings together copies the whole
/// left operand at every level, quadratic time).
fn render(
    tree: &gp_core::Tree,
    mut leaf: impl FnMut(Symbol) -> String,
    mut template: impl FnMut(Symbol) -> Vec<Piece>,
) -> String {
    enum Task {
        Node(usize),
        Text(String),
    }
    let mut out = String::with_capacity(8 * tree.len());
    let mut tasks = vec![Task::Node(tree.len() - 1)];
    while let Some(task) = tasks.pop() {
        match task {
            Task::Text(t) => out.push_str(&t),
            Task::Node(i) => {
                let s = tree.nodes()[i].symbol();
                if s.arity() == 0 {
                    out.push_str(&leaf(s));
                    continue;
                }
                let children = tree.children(i);
                // Pushed in reverse: the first piece is popped first.
                for piece in template(s).into_iter().rev() {
                    tasks.push(match piece {
                        Piece::Text(t) => Task::Text(t),
                        Piece::Arg(n) => Task::Node(children[n]),
                    });
                }
            }
        }
    }
    out
}

/// `f64` in the shortest exponent form that parses back exactly, e.g. `1e-4`, `-8.1689e-6`:
/// a valid literal in C and Rust.
fn exp_literal(x: f64) -> String {
    format!("{x:e}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use mggp::narx::{Channel, Coupling, RunConstant};

    /// The code of a model `bias + 1·G` over the inputs (lag 1), output `level` and the run
    /// constants `constants`, reading variable `var` through `function`, in `language`.
    fn export_with(
        constants: &[&str],
        inputs: &[&str],
        var: u16,
        function: Option<Symbol>,
        language: Language,
    ) -> Result<String, Error> {
        let spec = NarxSpec::new(
            inputs.iter().map(|n| Channel::new(*n, [1])).collect(),
            vec![Channel::new("level", [1])],
            constants.iter().map(|c| RunConstant::new(*c)).collect(),
            Coupling::Uncoupled,
        )
        .unwrap();
        let mut postfix = vec![Symbol::Var(var)];
        if let Some(f) = function {
            postfix.extend(std::iter::repeat_n(Symbol::Var(var), f.arity() - 1));
            postfix.push(f);
        }
        let model = Model::new(vec![Tree::from_postfix(&postfix).unwrap()], 0.5, vec![1.0]);
        let view = NarxExport {
            spec: &spec,
            output: 0,
            model: &model,
        };
        match language {
            Language::C => c(&view, "f"),
            Language::Rust => rust(&view, "f"),
            Language::StructuredText => structured_text(&view, "f"),
        }
    }

    /// Terminal identifiers that would not compile are refused, naming the terminal; the
    /// same names are fine where the language allows them.
    #[test]
    fn terminal_identifiers_that_would_not_compile_are_refused() {
        use Language::{C, Rust, StructuredText as St};
        // Regressors: u(k-1) = 0, level(k-1) = 1, then the constants from 2.
        for (constants, inputs, var, function, language, want) in [
            (
                &["int"][..],
                &["u"][..],
                2,
                None,
                C,
                Some("terminal `int` is written as `int`, a reserved word in C"),
            ),
            (&["int"], &["u"], 2, None, Rust, None),
            (
                &["fn"],
                &["u"],
                2,
                None,
                Rust,
                Some("a reserved word in Rust"),
            ),
            (&["NAN"], &["u"], 2, None, C, Some("a reserved word in C")),
            (
                &["Var"],
                &["u"],
                2,
                None,
                St,
                Some("a reserved word in Structured Text"),
            ),
            (&["gene1"], &["u"], 2, None, C, Some("the name of gene 1")),
            (
                &["y"],
                &["u"],
                2,
                None,
                Rust,
                Some("the name of the output variable"),
            ),
            (
                &["t"],
                &["u"],
                2,
                None,
                C,
                Some("the name of the terminal array"),
            ),
            (&["t"], &["u"], 2, None, St, None),
            (
                &["aq"],
                &["u"],
                2,
                Some(Symbol::Aq),
                Rust,
                Some("the helper function of aq"),
            ),
            (&["aq"], &["u"], 2, None, Rust, None),
            (
                &["f_psqrt"],
                &["u"],
                2,
                Some(Symbol::Sqrt),
                C,
                Some("the helper function of psqrt"),
            ),
            (
                &["F_NUM_TERMINALS"],
                &["u"],
                2,
                None,
                C,
                Some("the name of a macro"),
            ),
            (
                &["F"],
                &["u"],
                2,
                None,
                St,
                Some("the name of the function block"),
            ),
            (&["F"], &["u"], 2, None, C, None),
            // Structured Text ignores case: `a_k1` and `A_k1` are one name there.
            (
                &[],
                &["a", "A"],
                0,
                None,
                St,
                Some("like terminal `a(k-1)` (case is ignored)"),
            ),
            (&[], &["a", "A"], 0, None, C, None),
        ] {
            let r = export_with(constants, inputs, var, function, language);
            match want {
                None => assert!(
                    r.is_ok(),
                    "{constants:?} {inputs:?} in {}: {r:?}",
                    language.name()
                ),
                Some(want) => {
                    let e = r.unwrap_err().to_string();
                    assert!(e.contains(want), "{constants:?} {inputs:?}: {e}");
                }
            }
        }
    }

    /// The library refuses each language's reserved words as function names, not only the
    /// command lines.
    #[test]
    fn reserved_function_names_are_refused_by_the_library() {
        let spec = NarxSpec::new(
            vec![],
            vec![Channel::new("y", [1])],
            vec![],
            Coupling::Uncoupled,
        )
        .unwrap();
        let model = Model::new(vec![Tree::leaf(Symbol::Var(0))], 0.0, vec![0.5]);
        let v = NarxExport {
            spec: &spec,
            output: 0,
            model: &model,
        };
        let e = rust(&v, "fn").unwrap_err().to_string();
        assert!(e.contains("`fn` is a reserved word in Rust"), "{e}");
        let e = c(&v, "double").unwrap_err().to_string();
        assert!(e.contains("`double` is a reserved word in C"), "{e}");
        let e = structured_text(&v, "end_var").unwrap_err().to_string();
        assert!(e.contains("a reserved word in Structured Text"), "{e}");
        assert!(c(&v, "fn").is_ok() && structured_text(&v, "fn").is_ok());
    }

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
