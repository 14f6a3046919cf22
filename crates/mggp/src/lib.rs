//! # mggp
//!
//! Multi-gene genetic programming with QR least-squares weights, NSGA-II selection, and NARX system identification.
#![deny(missing_docs)]

pub mod model;
pub mod weights;

pub use model::Model;
pub use weights::{LsFit, least_squares};
