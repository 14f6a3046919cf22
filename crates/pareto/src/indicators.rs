//! Indicators of a set of minimised objective vectors: the Pareto front, the exact 2-D
//! hypervolume and the knee point of a 2-D front.

use crate::dominance::{dimension, has_nan};
use crate::sort::SortedPoints;

/// Indices (increasing) of the non-dominated points of `objs`: front 0 of
/// [`crate::non_dominated_sort`], computed without ranking the other fronts.
///
/// Duplicated non-dominated points are all returned. Points holding a NaN are returned only when
/// every point holds one (they rank behind all NaN-free points; see [`mod@crate::dominance`]).
///
/// # Panics
/// If the vectors do not all have the same length.
///
/// # Examples
/// ```
/// use pareto::pareto_front;
/// let objs = [[1.0, 4.0], [2.0, 2.0], [3.0, 3.0], [2.0, 2.0], [4.0, 1.0]];
/// assert_eq!(pareto_front(&objs), vec![0, 1, 3, 4]);
/// ```
#[track_caller]
pub fn pareto_front<O: AsRef<[f64]> + Sync>(objs: &[O]) -> Vec<usize> {
    let m = dimension(objs);
    let clean: Vec<usize> = (0..objs.len())
        .filter(|&i| !has_nan(objs[i].as_ref()))
        .collect();
    if clean.is_empty() {
        return (0..objs.len()).collect();
    }
    // Lexicographic order: a point can only be dominated by points before it.
    let points = SortedPoints::new(objs, &clean, m);
    let mut out: Vec<usize> = points
        .first_front()
        .into_iter()
        .map(|r| points.order[r])
        .collect();
    out.sort_unstable();
    out
}

/// Exact hypervolume (area) of the region dominated by `points` and bounded by `reference`,
/// objectives minimised: the Lebesgue measure of ⋃ₚ [p₁, r₁] × [p₂, r₂] (Zitzler & Thiele 1998).
///
/// Computed by one sweep over the points sorted by the first objective, adding the rectangle
/// each new staircase step contributes; O(N log N). Points that are not strictly better than
/// the reference in both objectives add nothing; points holding a NaN are ignored (a NaN
/// reference coordinate therefore gives 0). A point with a `-inf` coordinate gives `+inf`.
///
/// # Examples
/// ```
/// use pareto::hypervolume_2d;
/// let front = [[1.0, 3.0], [2.0, 2.0], [3.0, 1.0]];
/// // Staircase under the reference (4, 4): 3·1 + 2·1 + 1·1 = 6.
/// assert!((hypervolume_2d(&front, [4.0, 4.0]) - 6.0).abs() < 1e-12);
/// ```
pub fn hypervolume_2d(points: &[[f64; 2]], reference: [f64; 2]) -> f64 {
    let mut inside: Vec<[f64; 2]> = points
        .iter()
        .filter(|p| p[0] < reference[0] && p[1] < reference[1])
        .copied()
        .collect();
    inside.sort_unstable_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let mut area = 0.0;
    let mut level = reference[1];
    for p in inside {
        if p[1] < level {
            area += (reference[0] - p[0]) * (level - p[1]);
            level = p[1];
        }
    }
    area
}

/// The knee of a 2-D front: among the Pareto-optimal points of `points` with finite
/// coordinates, the one that bulges furthest towards the ideal point from the line through the
/// front's two extremes (Das 1999, "On characterizing the 'knee' of the Pareto curve based on
/// normal-boundary intersection", Struct. Optim. 18). After normalising each objective to
/// `[0, 1]` over the front, the extremes are (0, 1) and (1, 0) and the signed distance towards
/// the origin is (1 − f̂₁ − f̂₂)/√2, so the knee minimises f̂₁ + f̂₂.
///
/// A zero-range objective normalises to 0. Ties (e.g. a front of two points) go to the smaller
/// first objective, then to the lower index. Returns `None` when no point has two finite
/// coordinates.
///
/// # Examples
/// ```
/// use pareto::knee_point_2d;
/// let front = [[0.0, 10.0], [1.0, 2.0], [5.0, 1.0], [10.0, 0.0], [6.0, 6.0]];
/// assert_eq!(knee_point_2d(&front), Some(1));
/// assert_eq!(knee_point_2d(&[]), None);
/// ```
pub fn knee_point_2d(points: &[[f64; 2]]) -> Option<usize> {
    let finite: Vec<usize> = (0..points.len())
        .filter(|&i| points[i].iter().all(|x| x.is_finite()))
        .collect();
    let sub: Vec<[f64; 2]> = finite.iter().map(|&i| points[i]).collect();
    let front: Vec<usize> = pareto_front(&sub).into_iter().map(|k| finite[k]).collect();
    let first = *front.first()?;
    let (mut lo, mut hi) = (points[first], points[first]);
    for &i in &front {
        for j in 0..2 {
            lo[j] = lo[j].min(points[i][j]);
            hi[j] = hi[j].max(points[i][j]);
        }
    }
    let norm = |i: usize, j: usize| -> f64 {
        // Halving keeps the range finite for coordinates near ±f64::MAX.
        let range = hi[j] * 0.5 - lo[j] * 0.5;
        if range > 0.0 {
            (points[i][j] * 0.5 - lo[j] * 0.5) / range
        } else {
            0.0
        }
    };
    front.into_iter().min_by(|&a, &b| {
        let (sa, sb) = (norm(a, 0) + norm(a, 1), norm(b, 0) + norm(b, 1));
        sa.total_cmp(&sb)
            .then(points[a][0].total_cmp(&points[b][0]))
            .then(a.cmp(&b))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn front_cases() {
        let empty: [[f64; 2]; 0] = [];
        assert_eq!(pareto_front(&empty), Vec::<usize>::new());
        assert_eq!(pareto_front(&[[1.0], [0.0], [0.0], [2.0]]), vec![1, 2]);
        assert_eq!(pareto_front(&[[f64::NAN, 0.0], [5.0, 5.0]]), vec![1]);
        assert_eq!(
            pareto_front(&[[f64::NAN, 0.0], [0.0, f64::NAN]]),
            vec![0, 1]
        );
        assert_eq!(
            pareto_front(&[[0.0, 1.0], [-0.0, 1.0], [0.0, 2.0]]),
            vec![0, 1]
        );
        assert_eq!(
            pareto_front(&[
                [1.0, 2.0, 3.0],
                [1.0, 2.0, 3.0],
                [0.0, 3.0, 3.0],
                [1.0, 2.0, 4.0]
            ]),
            vec![0, 1, 2]
        );
    }

    #[test]
    fn hypervolume_cases() {
        let hv = |p: &[[f64; 2]], r: [f64; 2]| hypervolume_2d(p, r);
        assert!(hv(&[], [1.0, 1.0]).abs() < 1e-15);
        assert!((hv(&[[0.0, 0.0]], [1.0, 2.0]) - 2.0).abs() < 1e-15);
        // Dominated and duplicate points add nothing.
        assert!((hv(&[[0.0, 0.0], [0.5, 0.5], [0.0, 0.0]], [1.0, 1.0]) - 1.0).abs() < 1e-15);
        // Points on or beyond the reference add nothing.
        assert!(hv(&[[1.0, 0.0], [0.0, 1.0], [2.0, -1.0]], [1.0, 1.0]).abs() < 1e-15);
        assert!(hv(&[[0.0, 0.0]], [f64::NAN, 1.0]).abs() < 1e-15);
        assert!((hv(&[[f64::NAN, 0.0], [0.5, 0.5]], [1.0, 1.0]) - 0.25).abs() < 1e-15);
        assert!(hv(&[[f64::NEG_INFINITY, 0.0]], [1.0, 1.0]).is_infinite());
        // Order does not matter.
        let a = [[0.2, 0.8], [0.5, 0.4], [0.9, 0.1]];
        let b = [[0.9, 0.1], [0.2, 0.8], [0.5, 0.4]];
        assert!((hv(&a, [1.0, 1.0]) - hv(&b, [1.0, 1.0])).abs() < 1e-15);
        assert!((hv(&a, [1.0, 1.0]) - (0.8 * 0.2 + 0.5 * 0.4 + 0.1 * 0.3)).abs() < 1e-12);
    }

    #[test]
    fn knee_cases() {
        assert_eq!(knee_point_2d(&[[3.0, 4.0]]), Some(0));
        assert_eq!(knee_point_2d(&[[2.0, 1.0], [1.0, 2.0]]), Some(1));
        assert_eq!(knee_point_2d(&[[1.0, 1.0], [1.0, 1.0]]), Some(0));
        assert_eq!(
            knee_point_2d(&[[f64::NAN, 1.0], [f64::INFINITY, 0.0]]),
            None
        );
        // Dominated points are never the knee even if closer to the line's far side.
        assert_eq!(
            knee_point_2d(&[[0.0, 1.0], [1.0, 0.0], [0.2, 0.2], [0.1, 0.1]]),
            Some(3)
        );
        // Infinite points are skipped, not allowed to flatten the normalisation.
        assert_eq!(
            knee_point_2d(&[
                [f64::NEG_INFINITY, 9.0],
                [0.0, 10.0],
                [1.0, 2.0],
                [10.0, 0.0]
            ]),
            Some(2)
        );
    }
}
