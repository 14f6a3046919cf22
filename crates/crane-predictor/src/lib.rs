//! # crane-predictor
//!
//! Identification of overhead-crane prediction models by multi-gene genetic programming: the paper's method end to end, model files, export and CLI.
#![deny(missing_docs)]
