//! Shared fixtures of the engine tests: primitive sets, random trees and random data.

use gp_core::init::ptc2;
use gp_core::rng::stream;
use gp_core::{ConstantSpec, PrimitiveSet, Symbol, Tree};
use proptest::prelude::*;

/// Number of variables in the test sets.
pub const NVARS: usize = 3;

/// Every function symbol, three variables and constants in [-3, 3).
pub fn full_set() -> PrimitiveSet {
    PrimitiveSet::new(["x0", "x1", "x2"])
        .with_functions(&Symbol::FUNCTIONS)
        .with_constants(ConstantSpec {
            weight: 1.0,
            low: -3.0,
            high: 3.0,
        })
}

/// The paper's `+ − × aq` with constants.
pub fn paper_set() -> PrimitiveSet {
    PrimitiveSet::new(["x0", "x1", "x2"]).with_constants(ConstantSpec {
        weight: 1.0,
        low: -3.0,
        high: 3.0,
    })
}

/// Either primitive set.
pub fn any_set() -> impl Strategy<Value = PrimitiveSet> {
    prop_oneof![Just(full_set()), Just(paper_set())]
}

/// A random PTC2 tree of 1–60 nodes and depth at most 8 over `ps`.
pub fn tree_over(ps: PrimitiveSet) -> impl Strategy<Value = Tree> {
    (any::<u64>(), 1usize..=60, 1usize..=8)
        .prop_map(move |(seed, size, depth)| ptc2(&mut stream(seed, &[]), &ps, size, depth))
}

/// A random tree over the full set.
pub fn any_tree() -> impl Strategy<Value = Tree> {
    tree_over(full_set())
}

/// Doubles including the awkward ones: NaN, ±∞, ±0, subnormals and huge magnitudes.
pub fn nasty_f64() -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        6 => -4.0f64..4.0,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(0.0),
        1 => Just(-0.0),
        1 => prop::num::f64::NORMAL,
        1 => prop::num::f64::SUBNORMAL,
    ]
}

/// `NVARS` columns of `rows` values from `values`.
pub fn columns(
    rows: std::ops::Range<usize>,
    values: impl Strategy<Value = f64> + Clone,
) -> impl Strategy<Value = Vec<Vec<f64>>> {
    rows.prop_flat_map(move |n| {
        prop::collection::vec(prop::collection::vec(values.clone(), n), NVARS)
    })
}

/// Column slices of owned columns.
pub fn views(cols: &[Vec<f64>]) -> Vec<&[f64]> {
    cols.iter().map(Vec::as_slice).collect()
}

/// Equal bit patterns, or both NaN (NaN payloads are not part of the contract).
pub fn same_value(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}
