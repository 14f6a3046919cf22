//! # crane-predictor
//!
//! Identification of overhead-crane prediction models by multi-gene genetic programming: the
//! paper's method end to end, model files, export and the `crane-predictor` CLI.
//!
//! This crate is a façade: the generic machinery lives in `gp-core` (trees), `mggp` (the
//! multi-gene engine and NARX identification), `crane-model` (the plant, plans and the stand
//! adapter) and `narx` (the generic application: CSV data, the generic model file, export,
//! output checks). What it adds is the crane: terminals from runs ([`TerminalConfig`]),
//! crane models ([`CraneModel`]) and their model file ([`ModelFile`]), export of crane models
//! ([`export`]), a real-time predictor ([`RealtimePredictor`]) and the `crane-predictor`
//! command line.
//!
//! # The surface
//!
//! The modules are private; every public item has one path, at the root, listed below by
//! what it is about. The types of `mggp` and `narx` that the signatures use are re-exported
//! with them (the NARX specification, runs and predictor, the identification's settings, the
//! ARX and FROLS settings, the metrics), so a user of the façade needs no other crate to call
//! it; each is the same type as in its own crate.
//!
//! - Cranes: [`Output`], [`Terminal`], [`TerminalConfig`] (the paper's terminal sets),
//!   [`RunConstants`], [`Coupling`]; [`CraneModel`].
//! - Crane runs as NARX runs: [`narx_spec`], [`narx_run`], [`narx_runs`], [`channel`],
//!   [`run_constants`], [`GRAVITY`].
//! - The pipeline for cranes: [`IdentifySettings`] (the presets), [`identify`],
//!   [`identify_with_partner`], [`identify_pair`] ([`Identified`], [`IdentifiedPair`],
//!   [`FrontMember`], [`Origin`], [`Progress`]), [`linear_model`], [`physics_individual`], [`run_weights`];
//!   baselines [`fit_arx`], [`fit_arx_pair`], [`fit_frols_pair`], [`arx_terminals`],
//!   [`arx_terminal_config`]; scores [`evaluate`], [`evaluate_with_bounds`] ([`StepMetrics`]).
//! - Model files: [`ModelFile`], [`StoredModel`], [`ModelKind`], [`training_bounds`],
//!   [`FORMAT`], [`FORMAT_VERSION`], [`OLDEST_FORMAT_VERSION`].
//! - What the command line computes: [`fit_model_file`], [`arx_model_file`] ([`FitMethod`],
//!   [`CraneFit`]), [`predict_files`], [`evaluate_files`] ([`FileScore`]).
//! - A plain CSV as a crane run: [`import_csv`] ([`CsvImport`], [`SampleTime`],
//!   [`DEFAULT_TS_TOLERANCE`], [`MAX_TS_TOLERANCE`], [`TS_DIGITS`]).
//! - Export: the generators of [`export`] write crane models ([`default_function_name`]).
//! - Real time: [`RealtimePredictor`], [`History`].
//! - Errors: [`PredictorError`].
#![deny(missing_docs)]

mod error;
mod exportable;
mod fit;
mod identify;
mod import;
mod model;
mod model_file;
mod physics;
mod realtime;
mod runs;
mod score;
mod terminals;

pub use error::PredictorError;
pub use exportable::default_function_name;
pub use fit::{CraneFit, FitMethod, arx_model_file, fit_model_file};
pub use identify::{
    FrontMember, HORIZON_MSE_PARSIMONY_TOLERANCE, Identified, IdentifiedPair, IdentifySettings,
    MIN_EFFECTIVE_RUNS, Objective, Origin, PARSIMONY_TOLERANCE, Progress, RunWeighting,
    SelectionRule, StepMetrics, Timings, arx_terminal_config, arx_terminals, choose, evaluate,
    evaluate_with_bounds, fit_arx, fit_arx_pair, fit_frols_pair, identify, identify_pair,
    identify_with_partner, linear_model, run_weights,
};
pub use import::{
    CsvImport, DEFAULT_TS_TOLERANCE, MAX_TS_TOLERANCE, SampleTime, TS_DIGITS, import_csv,
};
pub use model::CraneModel;
pub use model_file::{
    FORMAT, FORMAT_VERSION, ModelFile, ModelKind, OLDEST_FORMAT_VERSION, StoredModel,
    training_bounds,
};
pub use physics::physics_individual;
pub use realtime::{History, RealtimePredictor};
pub use runs::{GRAVITY, channel, narx_run, narx_runs, narx_spec, run_constants};
pub use score::{FileScore, evaluate_files, predict_files};
pub use terminals::{Coupling, Output, RunConstants, Terminal, TerminalConfig};

/// The export generators (LaTeX, text, C, Rust, Structured Text), which write crane models
/// as they write any `Exportable` model.
pub use narx::export;
/// The prediction CSV [`predict_files`] returns.
pub use narx::{DivergedOutput, Prediction};

// The types of `mggp` the signatures above use, so that the façade needs no other crate.
pub use mggp::Model;
pub use mggp::narx::frols::FrolsConfig;
pub use mggp::narx::identify::{ConstantTuning, IdentifyConfig, OutputSettings};
pub use mggp::narx::{
    ArxConfig, ArxOrders, DivergenceBounds, Metrics, MetricsSummary, NarxRun, NarxSpec,
    OutputBounds, PredictedSeries, Predictor,
};
