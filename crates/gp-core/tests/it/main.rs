//! Integration tests of `gp-core` (one binary; one module per area).

mod corpus;
mod eval;
mod init;
mod ops;
mod serde;
mod simd;
mod simplify;
mod strategies;
mod support;
mod text;
