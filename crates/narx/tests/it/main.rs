//! Integration tests of narx (one test binary, modules beside it).

mod bin;
mod bounds;
mod cli;
mod fit;
mod model_file;
mod plot;
mod resid;
mod robust;
mod util;
