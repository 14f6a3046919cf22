//! Integration tests of crane-predictor (one test binary, modules beside it).

mod common;
mod export;
mod model_file;
mod realtime;
