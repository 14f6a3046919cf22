//! Indicators against brute force: the Pareto front against front 0 of the oracle, the 2-D
//! hypervolume against a grid decomposition, the knee against its definition.

use pareto::{hypervolume_2d, knee_point_2d, pareto_front};
use proptest::prelude::*;

use crate::common::{brute_fronts, point_set, points_2d};

/// Area of the union of boxes [p, r] by coordinate compression: sum the cells covered by some
/// box. O(N³), independent of the sweep.
fn brute_hypervolume(points: &[[f64; 2]], r: [f64; 2]) -> f64 {
    let pts: Vec<[f64; 2]> = points
        .iter()
        .copied()
        .filter(|p| p[0] < r[0] && p[1] < r[1])
        .collect();
    let mut xs: Vec<f64> = pts.iter().map(|p| p[0]).chain([r[0]]).collect();
    let mut ys: Vec<f64> = pts.iter().map(|p| p[1]).chain([r[1]]).collect();
    xs.sort_by(f64::total_cmp);
    ys.sort_by(f64::total_cmp);
    let mut area = 0.0;
    for i in 0..xs.len() - 1 {
        for j in 0..ys.len() - 1 {
            let (cx, cy) = (xs[i], ys[j]);
            if pts.iter().any(|p| p[0] <= cx && p[1] <= cy) {
                area += (xs[i + 1] - xs[i]) * (ys[j + 1] - ys[j]);
            }
        }
    }
    area
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn front_equals_oracle_front_zero(objs in point_set(3, 50, true), objs2 in point_set(2, 50, true)) {
        let expected = brute_fronts(&objs).into_iter().next().unwrap_or_default();
        prop_assert_eq!(pareto_front(&objs), expected);
        let expected2 = brute_fronts(&objs2).into_iter().next().unwrap_or_default();
        prop_assert_eq!(pareto_front(&objs2), expected2);
    }

    #[test]
    fn hypervolume_equals_grid(points in points_2d(30), rx in -5.0..12.0f64, ry in -5.0..12.0f64) {
        let r = [rx, ry];
        let got = hypervolume_2d(&points, r);
        let want = brute_hypervolume(&points, r);
        prop_assert!((got - want).abs() <= 1e-9 * want.max(1.0), "{} vs {}", got, want);
        // Only the front matters.
        let front: Vec<[f64; 2]> = pareto_front(&points).into_iter().map(|i| points[i]).collect();
        prop_assert!((hypervolume_2d(&front, r) - got).abs() <= 1e-9 * got.max(1.0));
    }

    #[test]
    fn knee_is_front_member_minimising_normalised_sum(points in points_2d(30)) {
        let front = pareto_front(&points);
        match knee_point_2d(&points) {
            None => prop_assert!(points.is_empty()),
            Some(k) => {
                prop_assert!(front.contains(&k));
                let lo = |j: usize| front.iter().map(|&i| points[i][j]).fold(f64::INFINITY, f64::min);
                let hi = |j: usize| front.iter().map(|&i| points[i][j]).fold(f64::NEG_INFINITY, f64::max);
                let norm = |i: usize, j: usize| if hi(j) > lo(j) { (points[i][j] - lo(j)) / (hi(j) - lo(j)) } else { 0.0 };
                let s = |i: usize| norm(i, 0) + norm(i, 1);
                for &i in &front {
                    prop_assert!(s(k) <= s(i) + 1e-12);
                }
            }
        }
    }
}

#[test]
fn hypervolume_of_a_dense_linear_front_approaches_the_triangle() {
    // f2 = 1 − f1 on [0, 1], reference (1, 1): the exact area is 1/2 − 1/(2n) for n + 1 points.
    let n = 1000;
    let pts: Vec<[f64; 2]> = (0..=n)
        .map(|i| {
            let x = f64::from(i) / f64::from(n);
            [x, 1.0 - x]
        })
        .collect();
    let hv = hypervolume_2d(&pts, [1.0, 1.0]);
    approx::assert_relative_eq!(hv, 0.5 - 0.5 / f64::from(n), epsilon = 1e-12);
}
