//! Non-dominated sorting: partitioning objective vectors into Pareto fronts.
//!
//! Front 0 holds the vectors no other vector dominates; front `k + 1` holds those dominated only
//! by members of fronts `0..=k` (equivalently: a vector's rank is one more than the highest rank
//! of the vectors dominating it). Ties and duplicates follow the definition of dominance exactly
//! (see [`mod@crate::dominance`]): duplicates share a front; NaN vectors form one last front.
//!
//! Three algorithms, all exact and returning identical fronts:
//! - [`SortAlgorithm::Sweep`], for M ≤ 2: sort lexicographically, then place each point in the
//!   first front whose last member does not dominate it, found by binary search over the fronts
//!   (Jensen 2003, "Reducing the run-time complexity of multiobjective EAs: the NSGA-II and other
//!   algorithms", IEEE TEC 7(5)). O(N log N).
//! - [`SortAlgorithm::EnsBs`], any M: Efficient Non-dominated Sort with binary search (Zhang,
//!   Tian, Cheng, Jin 2015, "An efficient approach to non-dominated sorting for evolutionary
//!   multiobjective optimization", IEEE TEC 19(2)). After a lexicographic sort a point can only
//!   be dominated by points before it; it goes into the first front (binary search) none of whose
//!   members dominates it, scanning each front from its newest member. O(M N log N) best case,
//!   O(M N²) worst case, far below Deb's sort on typical populations.
//! - [`SortAlgorithm::Deb`], any M: the fast non-dominated sort of Deb, Pratap, Agarwal,
//!   Meyarivan 2002 ("A fast and elitist multiobjective genetic algorithm: NSGA-II", IEEE TEC
//!   6(2), §III-A), O(M N²) time and O(N²) memory; kept as a reference.
//!
//! [`SortAlgorithm::Auto`] (used by [`non_dominated_sort`]) picks `Sweep` for M ≤ 2 and `EnsBs`
//! otherwise.

use std::cmp::Ordering;

use crate::dominance::{Dominance, dimension, dominance, has_nan};

/// Which non-dominated sorting algorithm to run; all give identical results.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum SortAlgorithm {
    /// `Sweep` for M ≤ 2, `EnsBs` otherwise.
    #[default]
    Auto,
    /// Lexicographic sort + binary search over fronts, O(N log N); M ≤ 2 only.
    Sweep,
    /// Efficient non-dominated sort with binary search; any M.
    EnsBs,
    /// Deb's fast non-dominated sort, O(M N²); any M.
    Deb,
}

/// Sorts `objs` (minimised) into Pareto fronts, front 0 best; each front lists indices into
/// `objs` in increasing order, and every index appears in exactly one front.
///
/// Vectors holding a NaN form one last front behind all NaN-free vectors.
///
/// # Panics
/// If the vectors do not all have the same length (see [`crate::check_dimensions`]).
///
/// # Examples
/// ```
/// use pareto::non_dominated_sort;
/// let objs = [[1.0, 4.0], [2.0, 2.0], [3.0, 3.0], [2.0, 2.0], [0.0, f64::NAN]];
/// assert_eq!(non_dominated_sort(&objs), vec![vec![0, 1, 3], vec![2], vec![4]]);
/// ```
#[track_caller]
pub fn non_dominated_sort<O: AsRef<[f64]> + Sync>(objs: &[O]) -> Vec<Vec<usize>> {
    non_dominated_sort_with(objs, SortAlgorithm::Auto)
}

/// [`non_dominated_sort`] with an explicit algorithm.
///
/// # Panics
/// If the vectors do not all have the same length, or `Sweep` is asked for M > 2.
#[track_caller]
pub fn non_dominated_sort_with<O: AsRef<[f64]> + Sync>(
    objs: &[O],
    algorithm: SortAlgorithm,
) -> Vec<Vec<usize>> {
    fronts_from_ranks(&front_ranks_with(objs, algorithm))
}

/// The front index (rank, 0 best) of every vector, aligned with `objs`.
///
/// # Panics
/// If the vectors do not all have the same length.
///
/// # Examples
/// ```
/// use pareto::front_ranks;
/// assert_eq!(front_ranks(&[[2.0, 2.0], [1.0, 1.0], [0.0, 3.0]]), vec![1, 0, 0]);
/// ```
#[track_caller]
pub fn front_ranks<O: AsRef<[f64]> + Sync>(objs: &[O]) -> Vec<usize> {
    front_ranks_with(objs, SortAlgorithm::Auto)
}

/// [`front_ranks`] with an explicit algorithm.
///
/// # Panics
/// If the vectors do not all have the same length, or `Sweep` is asked for M > 2.
#[track_caller]
pub fn front_ranks_with<O: AsRef<[f64]> + Sync>(
    objs: &[O],
    algorithm: SortAlgorithm,
) -> Vec<usize> {
    let m = dimension(objs);
    let algorithm = match algorithm {
        SortAlgorithm::Auto if m <= 2 => SortAlgorithm::Sweep,
        SortAlgorithm::Auto => SortAlgorithm::EnsBs,
        SortAlgorithm::Sweep => {
            assert!(
                m <= 2,
                "SortAlgorithm::Sweep needs at most 2 objectives, got {m}"
            );
            SortAlgorithm::Sweep
        }
        other => other,
    };
    if algorithm == SortAlgorithm::Deb {
        // Deb's sort compares pairs with `dominance`, which already ranks NaN last.
        return deb_ranks(objs);
    }
    let (clean, nan): (Vec<usize>, Vec<usize>) =
        (0..objs.len()).partition(|&i| !has_nan(objs[i].as_ref()));
    let points = SortedPoints::new(objs, &clean, m);
    let mut rank = vec![0; objs.len()];
    let clean_ranks = match algorithm {
        SortAlgorithm::Sweep => points.sweep_ranks(),
        _ => points.ens_ranks(),
    };
    let mut fronts = 0;
    for (&pos, &r) in points.order.iter().zip(&clean_ranks) {
        rank[pos] = r;
        fronts = fronts.max(r + 1);
    }
    for i in nan {
        rank[i] = fronts;
    }
    rank
}

/// Groups indices by rank: `fronts[r]` lists, increasingly, the indices whose rank is `r`.
///
/// # Panics
/// If some rank `r` between 0 and the maximum rank is never used.
#[track_caller]
pub fn fronts_from_ranks(rank: &[usize]) -> Vec<Vec<usize>> {
    let count = rank.iter().max().map_or(0, |&r| r + 1);
    let mut fronts = vec![Vec::new(); count];
    for (i, &r) in rank.iter().enumerate() {
        fronts[r].push(i);
    }
    assert!(
        fronts.iter().all(|f| !f.is_empty()),
        "fronts_from_ranks: a rank is skipped"
    );
    fronts
}

/// Canonical key of an objective value for sorting: NaN-free values compared by `total_cmp`
/// after mapping -0.0 to +0.0, which then agrees with `<` / `==`.
#[inline]
pub(crate) fn canonical(x: f64) -> f64 {
    // IEEE 754: -0.0 + 0.0 == +0.0 in round-to-nearest; every other value is unchanged.
    x + 0.0
}

/// An integer whose order is `f64::total_cmp`'s order of `x`.
#[inline]
fn order_key(x: f64) -> i64 {
    let b = x.to_bits() as i64;
    // Negative floats: flip the magnitude bits so larger magnitudes sort lower.
    b ^ ((((b >> 63) as u64) >> 1) as i64)
}

/// Lexicographic order of canonical vectors.
#[inline]
pub(crate) fn lex_cmp(a: &[f64], b: &[f64]) -> Ordering {
    for (x, y) in a.iter().zip(b) {
        match x.total_cmp(y) {
            Ordering::Equal => {}
            other => return other,
        }
    }
    Ordering::Equal
}

/// NaN-free points copied contiguously in lexicographic order, for cache-friendly sweeps.
pub(crate) struct SortedPoints {
    m: usize,
    /// `order[r]` is the index into `objs` of the r-th point in lexicographic order.
    pub(crate) order: Vec<usize>,
    /// Row-major canonical values, row r = point `order[r]`.
    values: Vec<f64>,
    /// For M ≤ 2: the integer sort keys (f1, f2) of row r (see `order_key`), else empty.
    keys2: Vec<(i64, i64)>,
}

impl SortedPoints {
    pub(crate) fn new<O: AsRef<[f64]>>(objs: &[O], clean: &[usize], m: usize) -> Self {
        let mut order = clean.to_vec();
        let mut values: Vec<f64> = Vec::with_capacity(clean.len() * m);
        let mut keys2: Vec<(i64, i64)> = Vec::new();
        // Sort copies of the rows so comparisons touch contiguous memory, then gather.
        if m <= 2 {
            // Integer keys that order like the canonical floats: tuple comparisons are cheaper
            // than float comparators, and the index makes the order total and deterministic.
            let mut keyed: Vec<(i64, i64, usize)> = clean
                .iter()
                .map(|&i| {
                    let o = objs[i].as_ref();
                    let k0 = o.first().copied().map_or(0.0, canonical);
                    let k1 = o.get(1).copied().map_or(0.0, canonical);
                    (order_key(k0), order_key(k1), i)
                })
                .collect();
            keyed.sort_unstable();
            order.clear();
            keys2.reserve(keyed.len());
            for (k0, k1, i) in keyed {
                keys2.push((k0, k1));
                let o = objs[i].as_ref();
                order.push(i);
                values.extend(o.iter().map(|&x| canonical(x)));
            }
        } else {
            let mut rows: Vec<(usize, Vec<f64>)> = clean
                .iter()
                .map(|&i| (i, objs[i].as_ref().iter().map(|&x| canonical(x)).collect()))
                .collect();
            rows.sort_unstable_by(|a, b| lex_cmp(&a.1, &b.1).then(a.0.cmp(&b.0)));
            order.clear();
            for (i, row) in rows {
                order.push(i);
                values.extend_from_slice(&row);
            }
        }
        Self {
            m,
            order,
            values,
            keys2,
        }
    }

    #[inline]
    fn row(&self, r: usize) -> &[f64] {
        &self.values[r * self.m..(r + 1) * self.m]
    }

    /// M ≤ 2. For a point p (in lexicographic order), an earlier point q dominates p iff
    /// q.f2 ≤ p.f2 and q ≠ p. Each front's newest member has its smallest f2, so front k
    /// dominates p iff (last_k.f2, last_k.f1) < (p.f2, p.f1) lexicographically; by transitivity
    /// this predicate is monotone in k, hence the binary search.
    fn sweep_ranks(&self) -> Vec<usize> {
        // last[k] = (f2, f1) keys of the newest member of front k; integer keys order like
        // the canonical floats, so `<` on the tuples is the lexicographic test.
        let mut last: Vec<(i64, i64)> = Vec::new();
        let mut ranks = Vec::with_capacity(self.keys2.len());
        for &(k0, k1) in &self.keys2 {
            let p = (k1, k0);
            let k = last.partition_point(|l| *l < p);
            if k == last.len() {
                last.push(p);
            } else {
                last[k] = p;
            }
            ranks.push(k);
        }
        ranks
    }

    /// Positions (in lexicographic order) of the non-dominated points: the single-front
    /// version of the sweep (M ≤ 2) and of ENS (M ≥ 3).
    pub(crate) fn first_front(&self) -> Vec<usize> {
        let n = self.order.len();
        let mut front: Vec<usize> = Vec::new();
        for r in 0..n {
            let dominated = if self.m <= 2 {
                // The newest member has the front's smallest second objective (see sweep_ranks).
                front.last().is_some_and(|&q| self.earlier_dominates(q, r))
            } else {
                front.iter().rev().any(|&q| self.earlier_dominates(q, r))
            };
            if !dominated {
                front.push(r);
            }
        }
        front
    }

    /// ENS-BS (Zhang et al. 2015), any M.
    fn ens_ranks(&self) -> Vec<usize> {
        let n = self.order.len();
        let mut fronts: Vec<Vec<usize>> = Vec::new();
        let mut ranks: Vec<usize> = Vec::with_capacity(n);
        for r in 0..n {
            let p = self.row(r);
            // A duplicate of the previous point shares its front (duplicates are adjacent).
            if r > 0 && lex_cmp(self.row(r - 1), p) == Ordering::Equal {
                let k = ranks[r - 1];
                fronts[k].push(r);
                ranks.push(k);
                continue;
            }
            let (mut lo, mut hi) = (0, fronts.len());
            while lo < hi {
                let mid = lo + (hi - lo) / 2;
                if fronts[mid]
                    .iter()
                    .rev()
                    .any(|&q| self.earlier_dominates(q, r))
                {
                    lo = mid + 1;
                } else {
                    hi = mid;
                }
            }
            if lo == fronts.len() {
                fronts.push(Vec::new());
            }
            fronts[lo].push(r);
            ranks.push(lo);
        }
        ranks
    }

    /// Whether row `q`, lexicographically no greater than row `p`, dominates it: q ≤ p in every
    /// objective after the first (the first is already ≤) and q ≠ p.
    #[inline]
    fn earlier_dominates(&self, q: usize, p: usize) -> bool {
        if self.m == 0 {
            return false;
        }
        let (a, b) = (self.row(q), self.row(p));
        let mut strict = a[0] < b[0];
        for j in 1..self.m {
            if a[j] > b[j] {
                return false;
            }
            strict |= a[j] < b[j];
        }
        strict
    }
}

/// Deb's fast non-dominated sort (Deb et al. 2002, §III-A).
fn deb_ranks<O: AsRef<[f64]>>(objs: &[O]) -> Vec<usize> {
    let n = objs.len();
    let mut dominated_by_count = vec![0usize; n];
    let mut dominates_list: Vec<Vec<usize>> = vec![Vec::new(); n];
    for i in 0..n {
        for j in i + 1..n {
            match dominance(objs[i].as_ref(), objs[j].as_ref()) {
                Dominance::Dominates => {
                    dominates_list[i].push(j);
                    dominated_by_count[j] += 1;
                }
                Dominance::DominatedBy => {
                    dominates_list[j].push(i);
                    dominated_by_count[i] += 1;
                }
                Dominance::Equal | Dominance::Incomparable => {}
            }
        }
    }
    let mut rank = vec![0; n];
    let mut current: Vec<usize> = (0..n).filter(|&i| dominated_by_count[i] == 0).collect();
    let mut k = 0;
    while !current.is_empty() {
        let mut next = Vec::new();
        for &p in &current {
            rank[p] = k;
            for &q in &dominates_list[p] {
                dominated_by_count[q] -= 1;
                if dominated_by_count[q] == 0 {
                    next.push(q);
                }
            }
        }
        current = next;
        k += 1;
    }
    rank
}

#[cfg(test)]
mod tests {
    use super::*;

    const ALL: [SortAlgorithm; 4] = [
        SortAlgorithm::Auto,
        SortAlgorithm::Sweep,
        SortAlgorithm::EnsBs,
        SortAlgorithm::Deb,
    ];

    fn check(objs: &[Vec<f64>], expected: &[&[usize]]) {
        let m = objs.first().map_or(0, Vec::len);
        for alg in ALL {
            if alg == SortAlgorithm::Sweep && m > 2 {
                continue;
            }
            let got = non_dominated_sort_with(objs, alg);
            assert_eq!(got, expected, "{alg:?} on {objs:?}");
        }
    }

    #[test]
    fn cases() {
        check(&[], &[]);
        check(&[vec![]], &[&[0]]);
        check(&[vec![], vec![]], &[&[0, 1]]);
        check(
            &[vec![3.0], vec![1.0], vec![1.0], vec![2.0]],
            &[&[1, 2], &[3], &[0]],
        );
        check(&[vec![1.0, 2.0], vec![2.0, 1.0]], &[&[0, 1]]);
        check(
            &[
                vec![1.0, 1.0],
                vec![1.0, 2.0],
                vec![2.0, 1.0],
                vec![2.0, 2.0],
            ],
            &[&[0], &[1, 2], &[3]],
        );
        check(
            &[vec![0.0, 1.0], vec![-0.0, 1.0], vec![0.0, 2.0]],
            &[&[0, 1], &[2]],
        );
        check(
            &[
                vec![f64::INFINITY, 0.0],
                vec![0.0, f64::INFINITY],
                vec![f64::NAN, 0.0],
                vec![1.0, 1.0],
            ],
            &[&[0, 1, 3], &[2]],
        );
        check(&[vec![f64::NAN, 0.0], vec![0.0, f64::NAN]], &[&[0, 1]]);
        check(
            &[
                vec![1.0, 2.0, 3.0],
                vec![1.0, 2.0, 3.0],
                vec![1.0, 2.0, 4.0],
                vec![0.0, 5.0, 5.0],
            ],
            &[&[0, 1, 3], &[2]],
        );
        // A chain whose first objective ties: (1,1,2) ≺ (1,2,2) ≺ (1,2,3).
        check(
            &[
                vec![1.0, 2.0, 3.0],
                vec![1.0, 2.0, 2.0],
                vec![1.0, 1.0, 2.0],
            ],
            &[&[2], &[1], &[0]],
        );
    }

    #[test]
    fn order_key_agrees_with_total_cmp() {
        let xs = [
            f64::NEG_INFINITY,
            -1e300,
            -1.0,
            -1e-310,
            0.0,
            1e-310,
            1.0,
            1e300,
            f64::INFINITY,
        ];
        for a in xs {
            for b in xs {
                assert_eq!(
                    order_key(a).cmp(&order_key(b)),
                    a.total_cmp(&b),
                    "{a} vs {b}"
                );
            }
        }
    }

    #[test]
    #[should_panic(expected = "at most 2 objectives")]
    fn sweep_rejects_three_objectives() {
        let _ = non_dominated_sort_with(&[[1.0, 2.0, 3.0]], SortAlgorithm::Sweep);
    }

    #[test]
    #[should_panic(expected = "expected 2")]
    fn mismatched_lengths_panic() {
        let _ = non_dominated_sort(&[vec![1.0, 2.0], vec![1.0]]);
    }
}
