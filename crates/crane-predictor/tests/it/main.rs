//! Integration tests of crane-predictor (one test binary, modules beside it).

mod bounds;
mod cli;
mod common;
mod export;
mod fit;
mod model_file;
mod pipeline;
mod realtime;
mod util;
