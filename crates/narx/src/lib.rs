//! # narx
//!
//! Symbolic NARX models of any system from plain CSV input/output data, as an application:
//! the data arguments and CSV tables a command line reads, the versioned model file, the
//! output checks, settings files, export as equations and code, and the `narx` command
//! line. The identification itself is `mggp::narx`'s; this crate composes it.
#![deny(missing_docs)]

pub mod cli;
mod data_arg;
mod error;
mod evaluate;
pub mod export;
mod files;
pub mod fit;
mod model_file;
mod paths;
pub mod plot;
mod predict;
pub mod report;
mod resid;
mod settings;
mod table;

pub use data_arg::DataArg;
pub use error::Error;
pub use evaluate::{DivergedRun, Evaluation, Score, evaluate};
pub use files::{FileFormat, read_text, write_atomic};
pub use model_file::{
    MAX_LAG, MAX_LAGS_PER_CHANNEL, MAX_SPEC_LAG, ModelKind, NARX_FORMAT, NARX_FORMAT_VERSION,
    NARX_OLDEST_FORMAT_VERSION, NarxModelFile, NarxStoredModel,
};
pub use paths::{OutputError, check_output, same_file};
pub use predict::{DivergedOutput, Prediction, predict};
pub use resid::{resid, resid_table};
pub use settings::layer_file;
pub use table::{Columns, MAX_MAGNITUDE, read_columns};
