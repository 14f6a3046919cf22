//! Integration tests of `nlls`: the Moré–Garbow–Hillstrom problems against published minima
//! and an independent solver, behaviour on hostile inputs, and property tests.

mod behaviour;
mod explore;
mod mgh;
mod mgh_counts;
mod mgh_solve;
mod nielsen_v1;
mod nist;
mod oracle;
mod props;
