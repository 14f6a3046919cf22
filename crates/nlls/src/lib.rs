//! # nlls
//!
//! Nonlinear least squares: Levenberg-Marquardt with finite-difference Jacobians, on faer.
#![deny(missing_docs)]
