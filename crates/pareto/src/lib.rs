//! # pareto
//!
//! NSGA-II multi-objective optimisation: non-dominated sorting, crowding distance, selection, indicators and a generic driver.
#![deny(missing_docs)]
