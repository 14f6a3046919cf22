//! Integration tests of `pareto`: fast algorithms against brute-force oracles, invariants under
//! proptest, and NSGA-II end to end on ZDT1/ZDT2.

mod common;
mod crowding_props;
mod driver;
mod indicators_props;
mod selection_props;
mod sort_oracle;
