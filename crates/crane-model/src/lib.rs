//! # crane-model
//!
//! Overhead-crane plant simulator, excitation signals, experiment plans, run files, and a PLC/encoder stand adapter and emulator.
#![deny(missing_docs)]
