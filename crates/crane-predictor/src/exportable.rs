//! Export of crane models as equations and code: crane models are
//! [`narx::export::Exportable`], so every generator of `narx::export` (LaTeX, text, C, Rust,
//! Structured Text) writes them, with the crane's terminal names (`u(k-1)`, `1/l`) and
//! symbols (`x`, `\alpha`).

use gp_core::{PrimitiveSet, Tree};
use narx::export::Exportable;

use crate::model::CraneModel;

impl Exportable for CraneModel {
    fn genes(&self) -> &[Tree] {
        CraneModel::genes(self)
    }
    fn bias(&self) -> f64 {
        CraneModel::bias(self)
    }
    fn weights(&self) -> &[f64] {
        CraneModel::weights(self)
    }
    fn primitive_set(&self) -> PrimitiveSet {
        CraneModel::primitive_set(self)
    }
    fn output_name(&self) -> String {
        self.output().to_string()
    }
    fn output_symbol(&self) -> String {
        self.output().symbol().to_string()
    }
    fn output_latex(&self) -> String {
        self.output().latex().to_string()
    }
    fn terminal_names(&self) -> Vec<String> {
        self.terminals().iter().map(|t| t.name()).collect()
    }
    fn terminal_idents(&self) -> Vec<String> {
        self.terminals().iter().map(|t| t.ident()).collect()
    }
}

/// The default name of a crane model's generated function: `crane_position` or
/// `crane_sway`.
///
/// # Examples
/// ```
/// use crane_predictor::{CraneModel, Output, TerminalConfig, default_function_name};
/// let config = TerminalConfig::simulation();
/// let model = CraneModel::new(Output::Sway, config.terminals(Output::Sway), vec![], 0.0, vec![])
///     .unwrap();
/// assert_eq!(default_function_name(&model), "crane_sway");
/// ```
pub fn default_function_name(model: &CraneModel) -> String {
    format!("crane_{}", model.output())
}
