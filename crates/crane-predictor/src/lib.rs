//! # crane-predictor
//!
//! Identification of overhead-crane prediction models by multi-gene genetic programming: the
//! paper's method end to end, model files, export and the `crane-predictor` CLI.
//!
//! This crate is a façade: the generic machinery lives in `gp-core` (trees), `mggp` (the
//! multi-gene engine and NARX identification), `nlls`, `pareto` and `crane-model` (the plant,
//! plans and the stand adapter). What it adds is the crane: terminals from runs ([`terminals`]),
//! crane models ([`CraneModel`]), export as equations and code ([`export`]) and a real-time
//! predictor ([`realtime`]).
#![deny(missing_docs)]

pub mod cli_util;
pub mod data_arg;
pub mod error;
pub mod export;
pub mod identify;
pub mod import;
pub mod model;
pub mod model_file;
pub mod narx_file;
pub mod paths;
pub mod realtime;
pub mod runs;
pub mod settings;
pub mod table;
pub mod terminals;

pub use error::PredictorError;
pub use identify::{Identified, IdentifySettings, identify};
pub use model::CraneModel;
pub use model_file::{ModelFile, ModelKind, StoredModel};
pub use realtime::{History, RealtimePredictor};
pub use terminals::{Coupling, Output, RunConstants, Terminal, TerminalConfig};
