//! A crane model: one output's multi-gene model together with the meaning of its variables.
//!
//! `ŷ(k) = θ₀ + Σᵢ θᵢ·Gᵢ(terminals at k)` (eq. 1 of the paper), where `Symbol::Var(j)` in a
//! gene is the terminal `terminals[j]`.

use gp_core::{PrimitiveSet, Symbol, Tree};
use mggp::Model;
use serde::{Deserialize, Serialize};

use crate::error::PredictorError;
use crate::terminals::{Output, Terminal};

/// One output's one-step model with its terminal definitions.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CraneModel {
    output: Output,
    terminals: Vec<Terminal>,
    model: Model,
}

impl CraneModel {
    /// Builds a model, checking that it is consistent.
    ///
    /// # Errors
    /// [`PredictorError::InvalidField`] when the weights and genes differ in number, a gene
    /// uses a variable with no terminal, a terminal repeats, or a model of `output` in an
    /// uncoupled set would see the other output (that is allowed: coupled sets do).
    pub fn new(
        output: Output,
        terminals: Vec<Terminal>,
        genes: Vec<Tree>,
        bias: f64,
        weights: Vec<f64>,
    ) -> Result<CraneModel, PredictorError> {
        if genes.len() != weights.len() {
            return Err(PredictorError::InvalidField {
                field: "weights".into(),
                message: format!("{} weights for {} genes", weights.len(), genes.len()),
            });
        }
        for (i, t) in terminals.iter().enumerate() {
            if terminals[..i].contains(t) {
                return Err(PredictorError::InvalidField {
                    field: format!("terminals[{i}]"),
                    message: format!("terminal {} appears twice", t.name()),
                });
            }
            let lag = match *t {
                Terminal::Input { lag } | Terminal::Output { lag, .. } => lag,
                _ => 1,
            };
            if lag == 0 {
                return Err(PredictorError::InvalidField {
                    field: format!("terminals[{i}]"),
                    message: "lag 0, expected >= 1".into(),
                });
            }
        }
        for (g, tree) in genes.iter().enumerate() {
            if let Some(&v) = tree
                .variables()
                .iter()
                .find(|&&v| usize::from(v) >= terminals.len())
            {
                return Err(PredictorError::InvalidField {
                    field: format!("genes[{g}]"),
                    message: format!(
                        "uses variable {v} but only {} terminals exist",
                        terminals.len()
                    ),
                });
            }
        }
        Ok(CraneModel {
            output,
            terminals,
            model: Model::new(genes, bias, weights),
        })
    }

    /// Wraps a multi-gene model whose variable `j` is `terminals[j]`.
    ///
    /// # Errors
    /// As [`CraneModel::new`].
    pub fn from_model(
        output: Output,
        terminals: Vec<Terminal>,
        model: Model,
    ) -> Result<CraneModel, PredictorError> {
        CraneModel::new(
            output,
            terminals,
            model.genes().to_vec(),
            model.bias(),
            model.weights().to_vec(),
        )
    }

    /// The multi-gene model (`mggp::Model`).
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Replaces the bias and the weights.
    ///
    /// # Panics
    /// If the number of weights differs from the number of genes.
    #[track_caller]
    pub fn set_parameters(&mut self, bias: f64, weights: &[f64]) {
        self.model.set_parameters(bias, weights);
    }

    /// The output this model predicts.
    pub fn output(&self) -> Output {
        self.output
    }

    /// The terminals, indexed like `Symbol::Var`.
    pub fn terminals(&self) -> &[Terminal] {
        &self.terminals
    }

    /// The genes.
    pub fn genes(&self) -> &[Tree] {
        self.model.genes()
    }

    /// The bias θ₀.
    pub fn bias(&self) -> f64 {
        self.model.bias()
    }

    /// The gene weights θ₁…θₙ.
    pub fn weights(&self) -> &[f64] {
        self.model.weights()
    }

    /// Total node count of the genes (the paper's complexity objective).
    pub fn complexity(&self) -> usize {
        self.model.complexity()
    }

    /// The outputs whose lags the model reads (its own, and the other one when coupled).
    pub fn outputs_read(&self) -> Vec<Output> {
        let mut v: Vec<Output> = self
            .terminals
            .iter()
            .filter_map(|t| match *t {
                Terminal::Output { output, .. } => Some(output),
                _ => None,
            })
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    /// The largest lag of any terminal.
    pub fn max_lag(&self) -> usize {
        self.terminals
            .iter()
            .map(|t| match *t {
                Terminal::Input { lag } | Terminal::Output { lag, .. } => lag,
                _ => 0,
            })
            .max()
            .unwrap_or(0)
    }

    /// The primitive set naming the terminals (infix names and LaTeX names), with the
    /// function symbols the genes use, for printing and parsing the genes.
    pub fn primitive_set(&self) -> PrimitiveSet {
        primitive_set(&self.terminals, self.genes())
    }

    /// Whether every weight, the bias and every constant are finite.
    pub fn is_finite(&self) -> bool {
        self.bias().is_finite()
            && self.weights().iter().all(|w| w.is_finite())
            && self.genes().iter().all(|g| {
                g.symbols().all(|s| match s {
                    Symbol::Const(c) => c.is_finite(),
                    _ => true,
                })
            })
    }
}

/// A primitive set over crane terminals: infix and LaTeX names from the terminals, the
/// paper's functions plus any other function the genes use.
pub(crate) fn primitive_set(terminals: &[Terminal], genes: &[Tree]) -> PrimitiveSet {
    let mut functions: Vec<Symbol> = PrimitiveSet::PAPER_FUNCTIONS.to_vec();
    for g in genes {
        for s in g.symbols() {
            if !s.is_terminal() && !functions.iter().any(|f| f.same_as(s)) {
                functions.push(s);
            }
        }
    }
    let mut ps = PrimitiveSet::new(terminals.iter().map(|t| t.name())).with_functions(&functions);
    for (i, t) in terminals.iter().enumerate() {
        ps = ps.with_latex(i, t.latex());
    }
    ps
}
