//! The paper plans: sizes, ranges, determinism and excitation levels.

use crane_model::paper::{SimulationPlan, StandPlan, TEST_POINTS, simulation_plan, stand_plan};
use crane_model::{DataSet, Role};
use proptest::prelude::*;

fn check_shape(set: &DataSet, samples: usize, l: (f64, f64), m: (f64, f64)) {
    assert_eq!(set.entries.len(), 16);
    let train: Vec<_> = set.train().collect();
    let test: Vec<_> = set.test().collect();
    assert_eq!((train.len(), test.len()), (12, 4));
    for r in &train {
        assert!(
            r.l >= l.0 && r.l <= l.1 && r.m >= m.0 && r.m <= m.1,
            "{} at ({}, {})",
            r.name,
            r.l,
            r.m
        );
    }
    // Latin hypercube: one training run per twelfth of each range.
    for (range, get) in [
        (
            l,
            (|r: &crane_model::Run| r.l) as fn(&crane_model::Run) -> f64,
        ),
        (m, |r| r.m),
    ] {
        let mut strata: Vec<usize> = train
            .iter()
            .map(|r| (((get(r) - range.0) / (range.1 - range.0) * 12.0) as usize).min(11))
            .collect();
        strata.sort_unstable();
        assert_eq!(strata, (0..12).collect::<Vec<_>>());
    }
    for (r, (tl, tm)) in test.iter().zip(TEST_POINTS) {
        assert!((r.l - tl).abs() < 1e-12 && (r.m - tm).abs() < 1e-12);
        assert_eq!(r.u, test[0].u, "all tests share one input");
    }
    for e in &set.entries {
        assert_eq!(e.run.len(), samples);
        assert_eq!(e.run.x.len(), samples);
        e.run.validate().unwrap();
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn any_seed_gives_plans_of_the_stated_sizes_and_ranges(seed in any::<u64>(), samples in 60usize..120) {
        let sim = SimulationPlan { samples, ..SimulationPlan::default() }.generate(seed).unwrap();
        check_shape(&sim, samples, (0.5, 3.0), (10.0, 50.0));
        let stand = StandPlan { samples, ..StandPlan::default() }.generate(seed).unwrap();
        check_shape(&stand, samples, (0.6, 2.0), (10.0, 50.0));
        prop_assert!(stand.entries.iter().all(|e| e.run.dx.is_none()));
        prop_assert!(sim.entries.iter().all(|e| e.run.dx.is_some()));
    }
}

fn sway(r: &crane_model::Run) -> f64 {
    r.alpha.iter().fold(0.0f64, |a, v| a.max(v.abs()))
}

fn travel(r: &crane_model::Run) -> f64 {
    let (lo, hi) =
        r.x.iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
    hi - lo
}

fn check_levels(set: &DataSet) {
    let mut sways: Vec<f64> = set.entries.iter().map(|e| sway(&e.run)).collect();
    sways.sort_by(f64::total_cmp);
    for e in &set.entries {
        let (s, t) = (sway(&e.run), travel(&e.run));
        assert!((0.05..=0.4).contains(&s), "{}: sway {s}", e.run.name);
        assert!((0.2..=6.0).contains(&t), "{}: travel {t}", e.run.name);
    }
    let median = 0.5 * (sways[7] + sways[8]);
    assert!((0.1..=0.25).contains(&median), "median sway {median}");
    let far = set.entries.iter().filter(|e| travel(&e.run) > 1.0).count();
    assert!(far >= 4, "only {far} runs travel more than a metre");
}

#[test]
fn default_plans_excite_the_nonlinear_range_and_are_deterministic() {
    for seed in [1, 2] {
        let sim = simulation_plan(seed);
        check_shape(&sim, 2000, (0.5, 3.0), (10.0, 50.0));
        check_levels(&sim);
        let stand = stand_plan(seed);
        check_shape(&stand, 2000, (0.6, 2.0), (10.0, 50.0));
        check_levels(&stand);
        // The stand respects its ±2 m track (the drive lag only averages predicted positions).
        for r in stand.with_role(Role::Train) {
            assert!(r.x.iter().all(|x| x.abs() < 2.0 + 0.01), "{}", r.name);
        }
        if seed == 1 {
            assert_eq!(simulation_plan(1), sim);
            assert_eq!(stand_plan(1), stand);
        }
    }
    assert_ne!(
        simulation_plan(1).entries[0].run.u,
        simulation_plan(2).entries[0].run.u
    );
}
