//! Integration tests of crane-predictor (one test binary, modules beside it).

mod bounds;
mod cli;
mod common;
mod export;
mod model_file;
mod narx_cli;
mod narx_robust;
mod pipeline;
mod realtime;
mod util;
