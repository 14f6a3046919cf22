//! ε-lexicase parent selection (La Cava, Spector and Danai, "Epsilon-lexicase selection for
//! regression", GECCO 2016) over the per-case errors a fitness reports
//! ([`crate::fitness::Evaluation::cases`]).
//!
//! Each selection shuffles the cases, then keeps, case after case, the individuals whose
//! error on that case is within `ε` of the best error among those still kept, until one
//! remains or the cases run out; a uniform draw picks among the rest. `ε` of a case is the
//! median absolute deviation of its errors over the population (the "semi-dynamic" variant's
//! population-wide ε), so a case separates individuals only by differences that are large
//! for that case. Unlike a tournament on the aggregate error, a parent can win by being the
//! best on a few cases — a run or a time window that most of the population predicts badly —,
//! which keeps such specialists in the gene pool for crossover to combine.
//!
//! Deterministic: only the random stream the caller passes decides, and the ε are a pure
//! function of the population.

use rand::{Rng, RngExt};

/// The ε of each case: the median absolute deviation of the finite errors on it over
/// `cases` (one slice per individual; slices of another length than the longest, and
/// non-finite errors, take no part). Empty when no individual has cases.
pub(crate) fn case_epsilons(cases: &[&[f64]]) -> Vec<f64> {
    let n_cases = cases.iter().map(|c| c.len()).max().unwrap_or(0);
    let mut values = Vec::with_capacity(cases.len());
    (0..n_cases)
        .map(|j| {
            values.clear();
            values.extend(
                cases
                    .iter()
                    .filter(|c| c.len() == n_cases)
                    .map(|c| c[j])
                    .filter(|e| e.is_finite()),
            );
            if values.is_empty() {
                return 0.0;
            }
            let m = median(&mut values);
            for v in values.iter_mut() {
                *v = (*v - m).abs();
            }
            median(&mut values)
        })
        .collect()
}

/// The median of `v` (the upper one for an even length); reorders `v`.
fn median(v: &mut [f64]) -> f64 {
    let mid = v.len() / 2;
    *v.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// One ε-lexicase selection: the index of the chosen individual in `cases`, `None` when no
/// individual has all `eps.len()` cases finite-or-infinite to compare (nothing to select
/// on). An individual whose slice has another length is never kept.
pub(crate) fn select<R: Rng + ?Sized>(rng: &mut R, cases: &[&[f64]], eps: &[f64]) -> Option<usize> {
    let n_cases = eps.len();
    let mut kept: Vec<usize> = (0..cases.len())
        .filter(|&i| n_cases > 0 && cases[i].len() == n_cases)
        .collect();
    if kept.is_empty() {
        return None;
    }
    let mut order: Vec<usize> = (0..n_cases).collect();
    // Fisher–Yates on the caller's stream.
    for i in (1..n_cases).rev() {
        order.swap(i, rng.random_range(0..=i));
    }
    for &j in &order {
        let best = kept
            .iter()
            .map(|&i| cases[i][j])
            .fold(f64::INFINITY, f64::min);
        // An infinite best keeps everyone: the case separates nobody.
        if best.is_finite() {
            kept.retain(|&i| cases[i][j] <= best + eps[j]);
        }
        if kept.len() == 1 {
            break;
        }
    }
    Some(kept[rng.random_range(0..kept.len())])
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn refs(v: &[Vec<f64>]) -> Vec<&[f64]> {
        v.iter().map(Vec::as_slice).collect()
    }

    #[test]
    fn epsilon_is_the_median_absolute_deviation() {
        // Case 0: 1, 2, 4, 8, 16 → median 4, deviations 3, 2, 0, 4, 12 → 3.
        let c: Vec<Vec<f64>> = [1.0, 2.0, 4.0, 8.0, 16.0]
            .iter()
            .map(|&v| vec![v, 5.0])
            .collect();
        assert_eq!(case_epsilons(&refs(&c)), vec![3.0, 0.0]);
    }

    #[test]
    fn non_finite_errors_and_short_slices_take_no_part_in_epsilon() {
        let c = vec![
            vec![1.0],
            vec![f64::INFINITY],
            vec![3.0],
            vec![f64::NAN],
            vec![],
        ];
        // Only 1 and 3: upper median 3, deviations 2, 0 → upper median 2.
        assert_eq!(case_epsilons(&refs(&c)), vec![2.0]);
        assert!(case_epsilons(&[]).is_empty());
    }

    #[test]
    fn one_case_and_zero_epsilon_select_the_best() {
        let c = vec![vec![3.0], vec![1.0], vec![2.0]];
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        for _ in 0..20 {
            assert_eq!(select(&mut rng, &refs(&c), &[0.0]), Some(1));
        }
    }

    #[test]
    fn a_specialist_is_selected_where_a_tournament_would_not() {
        // Individual 0 is best on case 0 only and has by far the worst total error.
        let c = vec![
            vec![0.0, 9.0, 9.0, 9.0],
            vec![5.0, 1.0, 1.0, 1.0],
            vec![5.0, 1.1, 1.0, 1.2],
        ];
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let picks: Vec<usize> = (0..400)
            .filter_map(|_| select(&mut rng, &refs(&c), &[0.0; 4]))
            .collect();
        let share0 = picks.iter().filter(|&&i| i == 0).count() as f64 / 400.0;
        // It wins whenever case 0 comes first: a quarter of the orders.
        assert!((share0 - 0.25).abs() < 0.08, "{share0}");
    }

    #[test]
    fn nothing_to_select_on_gives_none() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        assert_eq!(select(&mut rng, &refs(&[vec![], vec![]]), &[]), None);
        assert_eq!(select(&mut rng, &refs(&[vec![1.0]]), &[0.0, 0.0]), None);
    }

    #[test]
    fn all_infinite_cases_keep_everyone() {
        let c = vec![vec![f64::INFINITY; 2], vec![f64::INFINITY; 2]];
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let picks: Vec<usize> = (0..50)
            .filter_map(|_| select(&mut rng, &refs(&c), &[0.0; 2]))
            .collect();
        assert_eq!(picks.len(), 50);
        assert!(picks.contains(&0) && picks.contains(&1));
    }

    fn population() -> impl Strategy<Value = Vec<Vec<f64>>> {
        (1usize..6).prop_flat_map(|n_cases| {
            prop::collection::vec(
                prop::collection::vec(
                    prop_oneof![9 => 0.0f64..10.0, 1 => Just(f64::INFINITY)],
                    n_cases,
                ),
                1..12,
            )
        })
    }

    proptest! {
        /// The winner passed the first case's filter: on some case it is within ε of the
        /// population's best (or that case's best is infinite).
        #[test]
        fn the_winner_is_within_epsilon_of_the_best_on_some_case(
            pop in population(), seed in any::<u64>(),
        ) {
            let r = refs(&pop);
            let eps = case_epsilons(&r);
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let w = select(&mut rng, &r, &eps).unwrap();
            let ok = (0..eps.len()).any(|j| {
                let best = pop.iter().map(|c| c[j]).fold(f64::INFINITY, f64::min);
                !best.is_finite() || pop[w][j] <= best + eps[j]
            });
            prop_assert!(ok);
        }

        /// An individual worse than another by more than ε on every case is never chosen.
        #[test]
        fn an_individual_dominated_beyond_epsilon_is_never_chosen(
            pop in population(), seed in any::<u64>(),
        ) {
            let r = refs(&pop);
            let eps = case_epsilons(&r);
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            for _ in 0..8 {
                let w = select(&mut rng, &r, &eps).unwrap();
                let dominated = pop.iter().any(|o| {
                    (0..eps.len()).all(|j| o[j].is_finite() && pop[w][j] > o[j] + eps[j])
                });
                prop_assert!(!dominated, "winner {w} of {pop:?}, eps {eps:?}");
            }
        }

        /// The same stream gives the same winner.
        #[test]
        fn selection_is_a_function_of_the_stream(pop in population(), seed in any::<u64>()) {
            let r = refs(&pop);
            let eps = case_epsilons(&r);
            let a = select(&mut ChaCha8Rng::seed_from_u64(seed), &r, &eps);
            let b = select(&mut ChaCha8Rng::seed_from_u64(seed), &r, &eps);
            prop_assert_eq!(a, b);
        }
    }
}
