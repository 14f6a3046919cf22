//! Crowding distance (Deb et al. 2002, §III-B): how much room a point has on its front.
//!
//! For each objective m, the front's points are sorted by f_m; the two boundary points get an
//! infinite distance and every interior point i adds the normalised gap between its neighbours,
//!
//! ```text
//! d_i += (f_m[i+1] − f_m[i−1]) / (f_m^max − f_m^min).
//! ```
//!
//! Edge cases, decided on purpose (the paper leaves them open):
//! - **Duplicates.** Copies of one objective vector add no diversity: the copy with the lowest
//!   index is treated as the point, every other copy gets distance 0, and the formula runs over
//!   the distinct vectors only. (Otherwise which copy is "the boundary" is an accident of sort
//!   order, and duplicated points would survive truncation on a diversity they do not have.)
//! - **Fronts of ≤ 2 distinct points.** Every distinct point is a boundary point: distance
//!   `+inf`.
//! - **Zero-range objectives.** When every (finite) value of objective m on the front is equal,
//!   that objective adds nothing to any point — not even infinite boundaries, since there is no
//!   extreme to preserve. Other objectives still contribute.
//! - **Ties within an objective** between distinct points are ordered by index.
//! - **Non-finite values.** A point whose f_m is ±inf or NaN takes no part in objective m (it
//!   is neither a boundary nor an interior point there); the range is taken over the finite
//!   values. A range too large to represent (e.g. from −1e308 to 1e308) is computed on halved
//!   values, which leaves the ratios unchanged.
//!
//! The result is therefore never NaN: each entry is `+inf` or a finite value in `[0, M]`.

use std::cmp::Ordering;

use crate::sort::canonical;

/// Crowding distance of each member of `front` (indices into `objs`), aligned with `front`.
///
/// See the [module docs](self) for the formula and the edge cases.
///
/// # Panics
/// If an index in `front` is out of bounds, or the vectors in `front` have different lengths.
///
/// # Examples
/// ```
/// use pareto::crowding_distance;
/// let objs = [[0.0, 4.0], [1.0, 2.0], [3.0, 1.0], [4.0, 0.0]];
/// let d = crowding_distance(&objs, &[0, 1, 2, 3]);
/// assert!(d[0].is_infinite() && d[3].is_infinite());
/// // Point 1: (3 − 0)/4 + (4 − 1)/4 = 1.5; point 2: (4 − 1)/4 + (2 − 0)/4 = 1.25.
/// assert!((d[1] - 1.5).abs() < 1e-12 && (d[2] - 1.25).abs() < 1e-12);
/// ```
#[track_caller]
pub fn crowding_distance<O: AsRef<[f64]>>(objs: &[O], front: &[usize]) -> Vec<f64> {
    let mut out = vec![0.0; front.len()];
    crowding_distance_into(objs, front, &mut out);
    out
}

/// [`crowding_distance`] into a caller-provided buffer (`out.len() == front.len()`).
///
/// # Panics
/// As [`crowding_distance`], and if `out.len() != front.len()`.
#[track_caller]
pub fn crowding_distance_into<O: AsRef<[f64]>>(objs: &[O], front: &[usize], out: &mut [f64]) {
    assert_eq!(
        out.len(),
        front.len(),
        "crowding_distance_into: out has length {}, front has {}",
        out.len(),
        front.len()
    );
    out.fill(0.0);
    let Some(&first) = front.first() else {
        return;
    };
    let m = objs[first].as_ref().len();
    for &i in front {
        assert_eq!(
            objs[i].as_ref().len(),
            m,
            "crowding_distance: vector {i} has {} objectives, expected {m}",
            objs[i].as_ref().len()
        );
    }
    // Canonical values copied contiguously once: every comparison below reads this buffer.
    let keys: Vec<f64> = front
        .iter()
        .flat_map(|&i| objs[i].as_ref().iter().map(|&x| canonical(x)))
        .collect();
    let row = |p: usize| &keys[p * m..(p + 1) * m];

    // Distinct vectors: sort positions by (canonical vector, index); keep the first of each run.
    let mut by_vec: Vec<usize> = (0..front.len()).collect();
    let cmp_vec = |a: usize, b: usize| -> Ordering {
        for (x, y) in row(a).iter().zip(row(b)) {
            match x.total_cmp(y) {
                Ordering::Equal => {}
                other => return other,
            }
        }
        Ordering::Equal
    };
    by_vec.sort_unstable_by(|&a, &b| cmp_vec(a, b).then(front[a].cmp(&front[b])));
    let mut distinct: Vec<usize> = Vec::with_capacity(front.len());
    for (k, &p) in by_vec.iter().enumerate() {
        if k == 0 || cmp_vec(by_vec[k - 1], p) != Ordering::Equal {
            distinct.push(p);
        }
    }
    if distinct.len() <= 2 {
        for &p in &distinct {
            out[p] = f64::INFINITY;
        }
        return;
    }

    let mut sorted: Vec<(f64, usize)> = Vec::with_capacity(distinct.len());
    for j in 0..m {
        sorted.clear();
        sorted.extend(
            distinct
                .iter()
                .map(|&p| (row(p)[j], p))
                .filter(|(v, _)| v.is_finite()),
        );
        if sorted.len() < 2 {
            continue;
        }
        sorted.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(front[a.1].cmp(&front[b.1])));
        let (lo, hi) = (sorted[0].0, sorted[sorted.len() - 1].0);
        let mut scale = 1.0;
        if !(hi - lo).is_finite() {
            scale = 0.5;
        }
        let range = hi * scale - lo * scale;
        if range <= 0.0 {
            continue;
        }
        out[sorted[0].1] = f64::INFINITY;
        out[sorted[sorted.len() - 1].1] = f64::INFINITY;
        for k in 1..sorted.len() - 1 {
            let gap = sorted[k + 1].0 * scale - sorted[k - 1].0 * scale;
            out[sorted[k].1] += gap / range;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(objs: &[Vec<f64>], expected: &[f64]) {
        let front: Vec<usize> = (0..objs.len()).collect();
        let got = crowding_distance(objs, &front);
        assert_eq!(got.len(), expected.len());
        for (g, e) in got.iter().zip(expected) {
            let ok = if e.is_infinite() {
                g.is_infinite()
            } else {
                (g - e).abs() < 1e-12
            };
            assert!(
                ok,
                "crowding of {objs:?}: got {got:?}, expected {expected:?}"
            );
        }
    }

    const INF: f64 = f64::INFINITY;

    #[test]
    fn cases() {
        check(&[], &[]);
        check(&[vec![1.0, 2.0]], &[INF]);
        check(&[vec![1.0, 2.0], vec![2.0, 1.0]], &[INF, INF]);
        // Duplicates: the later copy gets 0; two distinct vectors are both boundaries.
        check(&[vec![1.0, 2.0], vec![1.0, 2.0]], &[INF, 0.0]);
        check(
            &[vec![1.0, 2.0], vec![2.0, 1.0], vec![1.0, 2.0]],
            &[INF, INF, 0.0],
        );
        check(
            &[vec![0.0, 2.0], vec![1.0, 1.0], vec![2.0, 0.0]],
            &[INF, 2.0, INF],
        );
        check(
            &[
                vec![0.0, 2.0],
                vec![1.0, 1.0],
                vec![-0.0, 2.0],
                vec![2.0, 0.0],
            ],
            &[INF, 2.0, 0.0, INF],
        );
        // Unequal spacing: interior 1 gets (3-0)/6 + (6-1)/6, interior 2 gets (6-1)/6 + (2-0)/6.
        check(
            &[
                vec![0.0, 6.0],
                vec![1.0, 2.0],
                vec![3.0, 1.0],
                vec![6.0, 0.0],
            ],
            &[INF, 3.0 / 6.0 + 5.0 / 6.0, 5.0 / 6.0 + 2.0 / 6.0, INF],
        );
        // Zero-range third objective adds nothing.
        check(
            &[
                vec![0.0, 2.0, 5.0],
                vec![1.0, 1.0, 5.0],
                vec![2.0, 0.0, 5.0],
            ],
            &[INF, 2.0, INF],
        );
        // All three distinct only in the zero-range-free first objective (M = 1 style).
        check(
            &[vec![0.0, 7.0], vec![1.0, 7.0], vec![4.0, 7.0]],
            &[INF, 1.0, INF],
        );
        // Infinite values sit out that objective; the range is over finite values.
        check(
            &[
                vec![INF, 0.0],
                vec![0.0, 3.0],
                vec![1.0, 2.0],
                vec![2.0, 1.0],
            ],
            &[INF, INF, 1.0 + 2.0 / 3.0, INF],
        );
        // Huge range computed on halves.
        check(
            &[vec![-1e308, 1e308], vec![0.0, 0.0], vec![1e308, -1e308]],
            &[INF, 2.0, INF],
        );
        // NaN sits out too, never producing NaN.
        check(
            &[
                vec![f64::NAN, 1.0],
                vec![f64::NAN, 2.0],
                vec![f64::NAN, 3.0],
            ],
            &[INF, 1.0, INF],
        );
    }

    #[test]
    fn subset_front_is_aligned() {
        let objs = [[9.0, 9.0], [0.0, 2.0], [9.0, 9.0], [1.0, 1.0], [2.0, 0.0]];
        let d = crowding_distance(&objs, &[4, 1, 3]);
        assert!(d[0].is_infinite() && d[1].is_infinite());
        assert!((d[2] - 2.0).abs() < 1e-12);
    }
}
