//! Crowding-distance invariants under proptest, and an independent textbook implementation on
//! sets without duplicates or non-finite values.
#![allow(clippy::needless_range_loop)] // index loops mirror the textbook formulas

use pareto::{crowding_distance, non_dominated_sort};
use proptest::prelude::*;

use crate::common::point_set;

/// Deb et al. 2002, Fig. "crowding-distance-assignment", for distinct finite vectors with
/// pairwise distinct values in every objective (so the sort order is unambiguous).
fn textbook(objs: &[Vec<f64>], front: &[usize]) -> Vec<f64> {
    let l = front.len();
    let mut d = vec![0.0; l];
    if l <= 2 {
        return vec![f64::INFINITY; l];
    }
    for j in 0..objs[front[0]].len() {
        let mut order: Vec<usize> = (0..l).collect();
        order.sort_by(|&a, &b| objs[front[a]][j].partial_cmp(&objs[front[b]][j]).unwrap());
        let (lo, hi) = (objs[front[order[0]]][j], objs[front[order[l - 1]]][j]);
        d[order[0]] = f64::INFINITY;
        d[order[l - 1]] = f64::INFINITY;
        for k in 1..l - 1 {
            d[order[k]] +=
                (objs[front[order[k + 1]]][j] - objs[front[order[k - 1]]][j]) / (hi - lo);
        }
    }
    d
}

fn all_distinct_per_objective(objs: &[Vec<f64>]) -> bool {
    let m = objs.first().map_or(0, Vec::len);
    (0..m).all(|j| {
        let mut v: Vec<u64> = objs.iter().map(|o| (o[j] + 0.0).to_bits()).collect();
        v.sort_unstable();
        v.windows(2).all(|w| w[0] != w[1])
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn invariants(objs in point_set(3, 50, true)) {
        for front in non_dominated_sort(&objs) {
            let d = crowding_distance(&objs, &front);
            prop_assert_eq!(d.len(), front.len());
            let m = 3.0;
            // Never NaN; +inf or within [0, M].
            prop_assert!(d.iter().all(|&x| x == f64::INFINITY || (0.0..=m).contains(&x)), "{:?}", d);
            // Fronts of <= 2 points: all infinite unless a duplicate copy.
            if front.len() <= 2 {
                let dup = front.len() == 2 && objs[front[0]].iter().zip(&objs[front[1]])
                    .all(|(a, b)| (a + 0.0).to_bits() == (b + 0.0).to_bits());
                if dup {
                    prop_assert!(d[0].is_infinite() && d[1].to_bits() == 0.0f64.to_bits());
                } else {
                    prop_assert!(d.iter().all(|x| x.is_infinite()));
                }
            }
            // Each non-constant objective's finite minimum and maximum is attained by some
            // point of infinite distance (copies and ties share the value, one gets the inf).
            for j in 0..3 {
                let finite: Vec<f64> = front.iter().map(|&i| objs[i][j]).filter(|x| x.is_finite()).collect();
                let lo = finite.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                if hi > lo {
                    for extreme in [lo, hi] {
                        prop_assert!(
                            front.iter().zip(&d).any(|(&i, x)| (objs[i][j] - extreme).abs() < 1e-300 && x.is_infinite()),
                            "extreme {} of objective {} has no infinite point: {:?}", extreme, j, d
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn equals_textbook_on_distinct_values(
        objs in prop::collection::vec(prop::collection::vec(-100.0..100.0f64, 2..=4), 0..40)
    ) {
        let m = objs.first().map_or(0, Vec::len);
        let objs: Vec<Vec<f64>> = objs.into_iter().filter(|o| o.len() == m).collect();
        prop_assume!(all_distinct_per_objective(&objs));
        let front: Vec<usize> = (0..objs.len()).collect();
        let got = crowding_distance(&objs, &front);
        let want = textbook(&objs, &front);
        for (g, w) in got.iter().zip(&want) {
            prop_assert!((g.is_infinite() && w.is_infinite()) || (g - w).abs() < 1e-9, "{:?} vs {:?}", got, want);
        }
    }

    #[test]
    fn order_of_front_does_not_matter(objs in point_set(2, 30, false)) {
        let front: Vec<usize> = (0..objs.len()).collect();
        let reversed: Vec<usize> = front.iter().rev().copied().collect();
        let a = crowding_distance(&objs, &front);
        let b = crowding_distance(&objs, &reversed);
        for (k, &i) in reversed.iter().enumerate() {
            prop_assert_eq!(b[k].to_bits(), a[i].to_bits());
        }
    }

    #[test]
    fn translation_and_scaling_invariant(objs in point_set(2, 30, false), shift in -5.0..5.0f64) {
        // Scaling by a power of two and shifting by an integer leaves the ratios exact enough.
        let moved: Vec<Vec<f64>> = objs.iter().map(|o| o.iter().map(|x| 4.0 * x + shift.round()).collect()).collect();
        let front: Vec<usize> = (0..objs.len()).collect();
        let a = crowding_distance(&objs, &front);
        let b = crowding_distance(&moved, &front);
        for (x, y) in a.iter().zip(&b) {
            prop_assert!((x.is_infinite() && y.is_infinite()) || (x - y).abs() < 1e-9);
        }
    }
}
