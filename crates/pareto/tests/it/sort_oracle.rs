//! Every sort algorithm equals the brute-force definition, for M = 1, 2, 3, 5, with many ties,
//! duplicates, signed zeros, infinities and NaN; plus the front invariants.

use pareto::{SortAlgorithm, dominates, front_ranks, non_dominated_sort, non_dominated_sort_with};
use proptest::prelude::*;

use crate::common::{brute_fronts, point_set};

fn check_all_algorithms(objs: &[Vec<f64>]) -> Result<(), TestCaseError> {
    let m = objs.first().map_or(0, Vec::len);
    let expected = brute_fronts(objs);
    prop_assert_eq!(&non_dominated_sort(objs), &expected, "auto");
    prop_assert_eq!(
        &non_dominated_sort_with(objs, SortAlgorithm::EnsBs),
        &expected,
        "ens-bs"
    );
    prop_assert_eq!(
        &non_dominated_sort_with(objs, SortAlgorithm::Deb),
        &expected,
        "deb"
    );
    if m <= 2 {
        prop_assert_eq!(
            &non_dominated_sort_with(objs, SortAlgorithm::Sweep),
            &expected,
            "sweep"
        );
    }
    let ranks = front_ranks(objs);
    for (r, front) in expected.iter().enumerate() {
        for &i in front {
            prop_assert_eq!(ranks[i], r);
        }
    }
    Ok(())
}

fn check_invariants(objs: &[Vec<f64>]) -> Result<(), TestCaseError> {
    let fronts = non_dominated_sort(objs);
    // A partition of 0..N, each front increasing.
    let mut seen: Vec<usize> = fronts.iter().flatten().copied().collect();
    prop_assert!(
        fronts
            .iter()
            .all(|f| !f.is_empty() && f.windows(2).all(|w| w[0] < w[1]))
    );
    seen.sort_unstable();
    prop_assert_eq!(seen, (0..objs.len()).collect::<Vec<_>>());
    // Every front is mutually non-dominated.
    for f in &fronts {
        for &a in f {
            for &b in f {
                prop_assert!(
                    !dominates(&objs[a], &objs[b]),
                    "{a} dominates {b} in one front"
                );
            }
        }
    }
    // Every member of front k+1 is dominated by some member of front k.
    for w in fronts.windows(2) {
        for &b in &w[1] {
            prop_assert!(
                w[0].iter().any(|&a| dominates(&objs[a], &objs[b])),
                "{b} undominated"
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn m1_equals_oracle(objs in point_set(1, 40, true)) {
        check_all_algorithms(&objs)?;
    }

    #[test]
    fn m2_equals_oracle(objs in point_set(2, 60, true)) {
        check_all_algorithms(&objs)?;
        check_invariants(&objs)?;
    }

    #[test]
    fn m3_equals_oracle(objs in point_set(3, 60, true)) {
        check_all_algorithms(&objs)?;
        check_invariants(&objs)?;
    }

    #[test]
    fn m5_equals_oracle(objs in point_set(5, 60, true)) {
        check_all_algorithms(&objs)?;
        check_invariants(&objs)?;
    }

    #[test]
    fn finite_m2_m3_equal_oracle(objs2 in point_set(2, 80, false), objs3 in point_set(3, 80, false)) {
        check_all_algorithms(&objs2)?;
        check_all_algorithms(&objs3)?;
    }

    #[test]
    fn permutation_changes_nothing_but_labels(objs in point_set(3, 40, true), seed in any::<u64>()) {
        // Reversing and rotating the input relabels the fronts and changes nothing else.
        let n = objs.len();
        let shift = if n == 0 { 0 } else { (seed as usize) % n };
        let perm: Vec<usize> = (0..n).rev().cycle().skip(shift).take(n).collect();
        let permuted: Vec<Vec<f64>> = perm.iter().map(|&i| objs[i].clone()).collect();
        let ranks = front_ranks(&objs);
        let permuted_ranks = front_ranks(&permuted);
        for (k, &i) in perm.iter().enumerate() {
            prop_assert_eq!(permuted_ranks[k], ranks[i]);
        }
    }
}

#[test]
fn arrays_and_vectors_agree() {
    let arrays = [[3.0, 1.0], [1.0, 3.0], [2.0, 2.0], [3.0, 3.0], [2.0, 2.0]];
    let vectors: Vec<Vec<f64>> = arrays.iter().map(|a| a.to_vec()).collect();
    let slices: Vec<&[f64]> = arrays.iter().map(|a| a.as_slice()).collect();
    assert_eq!(non_dominated_sort(&arrays), non_dominated_sort(&vectors));
    assert_eq!(non_dominated_sort(&arrays), non_dominated_sort(&slices));
    assert_eq!(non_dominated_sort(&arrays), vec![vec![0, 1, 2, 4], vec![3]]);
}

#[test]
fn long_chain_and_antichain() {
    // A chain of N points gives N fronts; an antichain gives one.
    let chain: Vec<[f64; 3]> = (0..300).map(|i| [f64::from(i); 3]).collect();
    assert_eq!(non_dominated_sort(&chain).len(), 300);
    let anti: Vec<[f64; 2]> = (0..300).map(|i| [f64::from(i), f64::from(-i)]).collect();
    assert_eq!(
        non_dominated_sort(&anti),
        vec![(0..300).collect::<Vec<_>>()]
    );
}
