//! # mggp
//!
//! Multi-gene genetic programming with QR least-squares weights, NSGA-II selection, and NARX system identification.
#![deny(missing_docs)]

mod config;
mod engine;
mod error;
mod fitness;
mod model;
pub mod narx;
pub mod variation;
mod weights;

pub use config::{CheckedConfig, ComplexityMeasure, MggpConfig};
pub use engine::{
    Control, Dataset, Engine, EvaluationCounts, FrontModel, GenerationStats, MggpResult, Observer,
    PhaseTimes, run, run_seeded, symbolic_regression,
};
pub use error::MggpError;
pub use fitness::{Candidate, Evaluation, Fitness, OneStepMse};
pub use model::Model;
pub use weights::{CONSTANT_RTOL, LsFit, RANK_RTOL, SEMI_NORMAL_MIN_DIAG, least_squares};
