//! Shared generators and brute-force oracles, written from the definitions only.

use proptest::prelude::*;

/// Brute-force dominance straight from the definition (minimisation), with the crate's
/// documented NaN rule: a NaN vector is dominated by every NaN-free vector and dominates none.
pub fn brute_dominates(a: &[f64], b: &[f64]) -> bool {
    let a_nan = a.iter().any(|x| x.is_nan());
    let b_nan = b.iter().any(|x| x.is_nan());
    if a_nan {
        return false;
    }
    if b_nan {
        return true;
    }
    let no_worse = (0..a.len()).all(|j| a[j] <= b[j]);
    let better = (0..a.len()).any(|j| a[j] < b[j]);
    no_worse && better
}

/// Fronts by repeated peeling: front k = the remaining points no remaining point dominates.
pub fn brute_fronts(objs: &[Vec<f64>]) -> Vec<Vec<usize>> {
    let mut remaining: Vec<usize> = (0..objs.len()).collect();
    let mut fronts = Vec::new();
    while !remaining.is_empty() {
        let front: Vec<usize> = remaining
            .iter()
            .copied()
            .filter(|&i| {
                !remaining
                    .iter()
                    .any(|&j| brute_dominates(&objs[j], &objs[i]))
            })
            .collect();
        remaining.retain(|i| !front.contains(i));
        fronts.push(front);
    }
    fronts
}

/// One objective value: mostly a few small integers (many ties and duplicates), sometimes a
/// signed zero, an infinity or NaN when `non_finite`.
pub fn value(non_finite: bool) -> BoxedStrategy<f64> {
    if non_finite {
        prop_oneof![
            20 => (0..4i32).prop_map(f64::from),
            2 => Just(-0.0),
            1 => Just(f64::INFINITY),
            1 => Just(f64::NEG_INFINITY),
            1 => Just(f64::NAN),
            3 => -10.0..10.0f64,
        ]
        .boxed()
    } else {
        prop_oneof![
            6 => (0..5i32).prop_map(f64::from),
            1 => Just(-0.0),
            3 => -10.0..10.0f64,
        ]
        .boxed()
    }
}

/// A set of up to `max_n` vectors of length `m`, with some rows duplicated on purpose.
pub fn point_set(m: usize, max_n: usize, non_finite: bool) -> BoxedStrategy<Vec<Vec<f64>>> {
    (
        prop::collection::vec(prop::collection::vec(value(non_finite), m), 0..max_n),
        prop::collection::vec(any::<prop::sample::Index>(), 0..8),
    )
        .prop_map(|(mut rows, dups)| {
            if !rows.is_empty() {
                for d in dups {
                    let r = rows[d.index(rows.len())].clone();
                    rows.push(r);
                }
            }
            rows
        })
        .boxed()
}

/// NaN-free 2-D points with coordinates in a small grid plus continuous values.
pub fn points_2d(max_n: usize) -> BoxedStrategy<Vec<[f64; 2]>> {
    prop::collection::vec(
        (value(false), value(false)).prop_map(|(a, b)| [a, b]),
        0..max_n,
    )
    .boxed()
}
