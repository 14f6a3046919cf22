//! NSGA-II selection: ranking, the crowded-comparison order, environmental selection and
//! crowded tournaments (Deb et al. 2002, §III-B and §III-C).

use std::cmp::Ordering;

use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

use crate::crowding::crowding_distance_into;
use crate::sort::{fronts_from_ranks, non_dominated_sort};

/// Front rank and crowding distance of every point of a set, plus the fronts themselves.
///
/// `rank[i]` is the front of point `i` (0 best), `crowding[i]` its crowding distance within that
/// front, and `fronts[r]` lists (increasingly) the points of rank `r`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Ranking {
    /// Front index of each point, 0 best.
    pub rank: Vec<usize>,
    /// Crowding distance of each point within its own front (see [`crate::crowding`]).
    pub crowding: Vec<f64>,
    /// The fronts, best first, each listing indices increasingly.
    pub fronts: Vec<Vec<usize>>,
}

impl Ranking {
    /// Number of ranked points.
    pub fn len(&self) -> usize {
        self.rank.len()
    }

    /// Whether no point is ranked.
    pub fn is_empty(&self) -> bool {
        self.rank.is_empty()
    }

    /// The crowded-comparison order ≺ₙ of Deb et al. 2002 (§III-B): `Less` when `a` is better,
    /// i.e. has a lower rank, or the same rank and a larger crowding distance. `Equal` means
    /// indistinguishable by rank and crowding.
    ///
    /// # Panics
    /// If `a` or `b` is out of bounds.
    ///
    /// # Examples
    /// ```
    /// use pareto::rank_and_crowding;
    /// use std::cmp::Ordering;
    /// let r = rank_and_crowding(&[[0.0, 2.0], [1.0, 1.0], [2.0, 0.0], [2.0, 2.0]]);
    /// assert_eq!(r.crowded_cmp(0, 1), Ordering::Less); // boundary beats interior
    /// assert_eq!(r.crowded_cmp(3, 1), Ordering::Greater); // worse front loses
    /// ```
    #[track_caller]
    pub fn crowded_cmp(&self, a: usize, b: usize) -> Ordering {
        self.rank[a]
            .cmp(&self.rank[b])
            .then_with(|| self.crowding[b].total_cmp(&self.crowding[a]))
    }
}

/// Non-dominated sort plus crowding distance per front.
///
/// # Panics
/// If the vectors do not all have the same length.
///
/// # Examples
/// ```
/// use pareto::rank_and_crowding;
/// let r = rank_and_crowding(&[[0.0, 2.0], [1.0, 1.0], [2.0, 0.0], [2.0, 2.0]]);
/// assert_eq!(r.rank, vec![0, 0, 0, 1]);
/// assert_eq!(r.fronts, vec![vec![0, 1, 2], vec![3]]);
/// assert!(r.crowding[0].is_infinite() && (r.crowding[1] - 2.0).abs() < 1e-12);
/// ```
#[track_caller]
pub fn rank_and_crowding<O: AsRef<[f64]> + Sync>(objs: &[O]) -> Ranking {
    let fronts = non_dominated_sort(objs);
    let mut rank = vec![0; objs.len()];
    let mut crowding = vec![0.0; objs.len()];
    let mut buf = Vec::new();
    for (r, front) in fronts.iter().enumerate() {
        buf.resize(front.len(), 0.0);
        crowding_distance_into(objs, front, &mut buf);
        for (&i, &d) in front.iter().zip(&buf) {
            rank[i] = r;
            crowding[i] = d;
        }
    }
    Ranking {
        rank,
        crowding,
        fronts,
    }
}

/// Builds a [`Ranking`] from known ranks (e.g. from [`crate::front_ranks`]), computing the
/// crowding per front.
///
/// # Panics
/// If `rank.len() != objs.len()`, a rank is skipped, or the vectors differ in length.
#[track_caller]
pub fn ranking_from_ranks<O: AsRef<[f64]>>(objs: &[O], rank: Vec<usize>) -> Ranking {
    assert_eq!(
        rank.len(),
        objs.len(),
        "ranking_from_ranks: {} ranks for {} points",
        rank.len(),
        objs.len()
    );
    let fronts = fronts_from_ranks(&rank);
    let mut crowding = vec![0.0; objs.len()];
    let mut buf = Vec::new();
    for front in &fronts {
        buf.resize(front.len(), 0.0);
        crowding_distance_into(objs, front, &mut buf);
        for (&i, &d) in front.iter().zip(&buf) {
            crowding[i] = d;
        }
    }
    Ranking {
        rank,
        crowding,
        fronts,
    }
}

/// NSGA-II environmental selection (Deb et al. 2002, §III-C): keeps exactly `n` of the points,
/// taking whole fronts best first, then filling up from the first front that does not fit by
/// decreasing crowding distance (ties by increasing index). Returns the survivors' indices in
/// increasing order.
///
/// Typically `objs` is parents + offspring (2N points) and `n` is N.
///
/// # Panics
/// If `n > objs.len()`, or the vectors do not all have the same length.
///
/// # Examples
/// ```
/// use pareto::environmental_selection;
/// let objs = [[0.0, 3.0], [1.0, 2.0], [3.0, 3.0], [2.0, 1.0], [3.0, 0.0], [1.5, 1.5]];
/// // Front 0 = {0, 1, 3, 4, 5}; keeping 4 drops its least crowded member.
/// let kept = environmental_selection(&objs, 4);
/// assert_eq!(kept.len(), 4);
/// assert!(!kept.contains(&2));
/// ```
#[track_caller]
pub fn environmental_selection<O: AsRef<[f64]> + Sync>(objs: &[O], n: usize) -> Vec<usize> {
    assert!(
        n <= objs.len(),
        "environmental_selection: cannot keep {n} of {} points",
        objs.len()
    );
    let fronts = non_dominated_sort(objs);
    let mut kept = Vec::with_capacity(n);
    for front in &fronts {
        let room = n - kept.len();
        if room == 0 {
            break;
        }
        if front.len() <= room {
            kept.extend_from_slice(front);
            continue;
        }
        let d = crate::crowding_distance(objs, front);
        let mut order: Vec<usize> = (0..front.len()).collect();
        order.sort_by(|&a, &b| d[b].total_cmp(&d[a]).then(front[a].cmp(&front[b])));
        kept.extend(order[..room].iter().map(|&p| front[p]));
        break;
    }
    kept.sort_unstable();
    kept
}

/// Crowded tournament selection: draws `k` points uniformly with replacement and returns the
/// best by [`Ranking::crowded_cmp`] (ties go to the point drawn first). The paper uses k = 8;
/// Deb et al. 2002 use binary tournaments (k = 2).
///
/// # Panics
/// If `k == 0` or the ranking is empty.
///
/// # Examples
/// ```
/// use pareto::{crowded_tournament, rank_and_crowding};
/// use rand::SeedableRng;
/// let r = rank_and_crowding(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]);
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
/// let winner = crowded_tournament(&mut rng, &r, 8);
/// assert!(winner < 3);
/// ```
#[track_caller]
pub fn crowded_tournament<R: Rng + ?Sized>(rng: &mut R, ranking: &Ranking, k: usize) -> usize {
    assert!(
        k > 0,
        "crowded_tournament: tournament size must be at least 1"
    );
    assert!(!ranking.is_empty(), "crowded_tournament: empty ranking");
    let n = ranking.len();
    let mut best = rng.random_range(0..n);
    for _ in 1..k {
        let c = rng.random_range(0..n);
        if ranking.crowded_cmp(c, best) == Ordering::Less {
            best = c;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::*;

    #[test]
    fn environmental_selection_cases() {
        let objs = [
            [0.0, 3.0],
            [1.0, 2.0],
            [3.0, 3.0],
            [2.0, 1.0],
            [3.0, 0.0],
            [1.5, 1.5],
        ];
        assert_eq!(environmental_selection(&objs, 6), vec![0, 1, 2, 3, 4, 5]);
        assert_eq!(environmental_selection(&objs, 5), vec![0, 1, 3, 4, 5]);
        assert_eq!(environmental_selection(&objs, 0), Vec::<usize>::new());
        // Crowding on front 0 (x order 0, 1, 5, 3, 4): 1 → (1.5-0)/3 + (3-1.5)/3 = 1.0,
        // 5 → (2-1)/3 + (2-1)/3 = 2/3, 3 → (3-1.5)/3 + (1.5-0)/3 = 1.0. Point 5 goes first.
        assert_eq!(environmental_selection(&objs, 4), vec![0, 1, 3, 4]);
        // Then 1 and 3 tie at 1.0 (recomputed on the front, not the survivors): lower index wins.
        assert_eq!(environmental_selection(&objs, 3), vec![0, 1, 4]);
    }

    #[test]
    #[should_panic(expected = "cannot keep 3 of 2")]
    fn selection_too_many_panics() {
        let _ = environmental_selection(&[[0.0], [1.0]], 3);
    }

    #[test]
    fn tournament_prefers_better() {
        let objs = [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0]];
        let r = rank_and_crowding(&objs);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let wins = (0..1000)
            .filter(|_| crowded_tournament(&mut rng, &r, 2) == 0)
            .count();
        // P(best among 2 draws) = 1 − (3/4)² = 0.4375.
        assert!((380..=500).contains(&wins), "wins = {wins}");
        let r1: Vec<usize> = (0..200)
            .map(|_| crowded_tournament(&mut rng, &r, 1))
            .collect();
        assert!(r1.iter().all(|&w| w < 4) && r1.contains(&3));
    }

    #[test]
    #[should_panic(expected = "at least 1")]
    fn tournament_zero_panics() {
        let r = rank_and_crowding(&[[0.0]]);
        let _ = crowded_tournament(&mut ChaCha8Rng::seed_from_u64(0), &r, 0);
    }
}
