//! # mggp
//!
//! Multi-gene genetic programming with QR least-squares weights, NSGA-II selection, and NARX
//! system identification for any system.
//!
//! Identifying a dynamic model of a system from measured runs: name the channels and their
//! lags, hand over the runs, and get a front of symbolic models and the chosen one
//! ([`narx::identify`]):
//!
//! ```
//! use mggp::narx::identify::{IdentifyConfig, Identification, Objective};
//! use mggp::narx::{Channel, Coupling, NarxRun, NarxSpec};
//! // A tank: the level y falls with the square root of itself and rises with the pump u.
//! let spec = NarxSpec::new(vec![Channel::new("u", [1])], vec![Channel::new("y", [1])],
//!                          vec![], Coupling::Uncoupled).unwrap();
//! let u: Vec<f64> = (0..300).map(|k| 1.0 + ((k / 25) % 3) as f64).collect();
//! let mut y = vec![4.0_f64; 300];
//! for k in 1..300 { y[k] = y[k - 1] - 0.1 * y[k - 1].sqrt() + 0.1 * u[k - 1]; }
//! let runs = [NarxRun { name: "tank".into(), inputs: vec![u], outputs: vec![y], constants: vec![] }];
//! let mut config = IdentifyConfig::default();
//! config.functions.push(gp_core::Symbol::Sqrt);
//! config.objective = Objective::FreeRun; // score whole simulations, not k steps
//! config.mggp.population_size = 40;
//! config.mggp.generations = 10;
//! let found = Identification::new(&spec, &runs, 0, &config).run().unwrap();
//! assert!(found.chosen().free_run_rms < 0.05, "{}", found.chosen().free_run_rms);
//! ```
#![deny(missing_docs)]

mod config;
mod engine;
mod error;
mod fitness;
mod local_search;
mod model;
pub mod narx;
pub mod variation;
mod weights;

pub use config::{
    CheckedConfig, ComplexityMeasure, DEFAULT_GENE_COLUMN_BUDGET, Islands, MAX_DEPTH,
    MAX_GENE_SIZE, MAX_GENERATIONS, MAX_GENES, MAX_POPULATION, MggpConfig,
};
pub use engine::{
    Control, Dataset, Engine, EvaluationCounts, FrontModel, GenerationStats, MggpResult, Observer,
    PhaseTimes, run, run_seeded, symbolic_regression,
};
pub use error::MggpError;
pub use fitness::{Candidate, Evaluation, Fitness, OneStepMse};
pub use local_search::{DEFAULT_LOCAL_SEARCH_ROWS, LocalSearch};
pub use model::Model;
pub use weights::{BlockLeastSquares, CONSTANT_RTOL, LsFit, RANK_RTOL, least_squares};
