//! Integration tests of `crane-model`: one binary, one module per area.

mod corpus;
mod excitation;
mod fuzz;
mod plans;
mod plant;
mod runs;
mod stand;
