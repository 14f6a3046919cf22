//! # mggp
//!
//! Multi-gene genetic programming with QR least-squares weights, NSGA-II selection, and NARX system identification.
#![deny(missing_docs)]
