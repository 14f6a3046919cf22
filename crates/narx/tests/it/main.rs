//! Integration tests of narx (one test binary, modules beside it).

mod bounds;
mod cli;
mod robust;
mod util;
