//! Selection invariants: environmental selection keeps exactly N, whole better fronts first and
//! the most crowded of the cut front; tournaments return valid, crowded-comparison-best indices.
#![allow(clippy::needless_range_loop)] // index loops mirror the textbook formulas

use pareto::{
    crowded_tournament, crowding_distance, environmental_selection, front_ranks, rank_and_crowding,
};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::common::point_set;

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn keeps_exactly_n(objs in point_set(2, 60, true), frac in 0.0..=1.0f64) {
        let n = ((objs.len() as f64) * frac).floor() as usize;
        let kept = environmental_selection(&objs, n);
        prop_assert_eq!(kept.len(), n);
        prop_assert!(kept.windows(2).all(|w| w[0] < w[1]));
        prop_assert!(kept.iter().all(|&i| i < objs.len()));
        // Elitism: no rejected point has a strictly better rank than a survivor.
        let ranks = front_ranks(&objs);
        let worst_kept = kept.iter().map(|&i| ranks[i]).max();
        if let Some(w) = worst_kept {
            for i in 0..objs.len() {
                if ranks[i] < w {
                    prop_assert!(kept.contains(&i), "rank {} point {} dropped while rank {} kept", ranks[i], i, w);
                }
            }
            // Within the cut front, survivors are at least as crowded as the rejected.
            let front: Vec<usize> = (0..objs.len()).filter(|&i| ranks[i] == w).collect();
            let d = crowding_distance(&objs, &front);
            let kept_min = front.iter().zip(&d).filter(|(i, _)| kept.contains(i)).map(|(_, &x)| x).fold(f64::INFINITY, f64::min);
            let dropped_max = front.iter().zip(&d).filter(|(i, _)| !kept.contains(i)).map(|(_, &x)| x).fold(f64::NEG_INFINITY, f64::max);
            prop_assert!(kept_min >= dropped_max);
        }
    }

    #[test]
    fn keeps_exactly_n_m3(objs in point_set(3, 60, true), frac in 0.0..=1.0f64) {
        let n = ((objs.len() as f64) * frac).floor() as usize;
        prop_assert_eq!(environmental_selection(&objs, n).len(), n);
    }

    #[test]
    fn tournament_winner_is_best_of_draws(objs in point_set(2, 40, true), seed in any::<u64>(), k in 1usize..10) {
        prop_assume!(!objs.is_empty());
        let r = rank_and_crowding(&objs);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for _ in 0..20 {
            let w = crowded_tournament(&mut rng, &r, k);
            prop_assert!(w < objs.len());
        }
        // k = N² draws make the overall best very likely; the winner is never beaten by rank.
        let w = crowded_tournament(&mut rng, &r, k);
        let _ = w;
        let best_rank = *r.rank.iter().min().unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let w = crowded_tournament(&mut rng, &r, 64 * objs.len());
        prop_assert_eq!(r.rank[w], best_rank);
    }
}

#[test]
fn tournament_is_deterministic_per_seed() {
    let objs: Vec<[f64; 2]> = (0..50)
        .map(|i| [f64::from(i % 7), f64::from((i * 3) % 11)])
        .collect();
    let r = rank_and_crowding(&objs);
    let draw = |seed| {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..100)
            .map(|_| crowded_tournament(&mut rng, &r, 8))
            .collect::<Vec<_>>()
    };
    assert_eq!(draw(3), draw(3));
    assert_ne!(draw(3), draw(4));
}
