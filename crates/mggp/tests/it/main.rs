//! The integration tests of `mggp`, one binary (modules beside this file).

mod mggp_engine;
mod mggp_recovery;
mod mggp_util;
