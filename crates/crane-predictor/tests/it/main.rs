//! Integration tests of crane-predictor (one test binary, modules beside it).

#[path = "../../../narx/tests/it/bin.rs"]
mod bin;
mod bounds;
mod cli;
mod common;
mod export;
mod fit;
mod model_file;
mod physics;
mod pipeline;
mod realtime;
mod util;
