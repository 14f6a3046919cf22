//! # crane-predictor
//!
//! Identification of overhead-crane prediction models by multi-gene genetic programming: the
//! paper's method end to end, model files, export and the `crane-predictor` CLI.
//!
//! This crate is a façade: the generic machinery lives in `gp-core` (trees), `mggp` (the
//! multi-gene engine and NARX identification), `crane-model` (the plant, plans and the stand
//! adapter) and `narx` (the generic application: CSV data, the generic model file, export,
//! output checks). What it adds is the crane: terminals from runs
//! ([`terminals`]), crane models ([`CraneModel`]) and their model file, export of crane
//! models ([`export`]) and a real-time predictor ([`realtime`]).
#![deny(missing_docs)]

pub mod error;
mod exportable;
pub mod fit;
pub mod identify;
pub mod import;
pub mod model;
pub mod model_file;
pub mod realtime;
pub mod runs;
pub mod score;
pub mod terminals;

pub use error::PredictorError;
pub use exportable::default_function_name;
pub use identify::{Identified, IdentifySettings, identify};
pub use model::CraneModel;
pub use model_file::{ModelFile, ModelKind, StoredModel};
/// The export generators (LaTeX, text, C, Rust, Structured Text), which write crane models
/// as they write any `Exportable` model.
pub use narx::export;
pub use realtime::{History, RealtimePredictor};
pub use terminals::{Coupling, Output, RunConstants, Terminal, TerminalConfig};
