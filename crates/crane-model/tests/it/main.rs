//! Integration tests of `crane-model`: one binary, one module per area.

mod excitation;
mod plans;
mod plant;
mod runs;
mod stand;
