//! The horizon objective of one free model iterated jointly with fixed partner models
//! (`HorizonObjective::with_partners`): cost against the naive joint loop, the exact Jacobian
//! against central differences and against the joint objective's columns, and LM recovery.

use gp_core::{Symbol, Tree};
use mggp::Model;
use mggp::narx::{
    Channel, Coupling, HorizonConfig, HorizonObjective, JacobianMode, NarxError, NarxRun, NarxSpec,
    RunConstant, refine, refine_joint,
};
use nlls::{LeastSquaresProblem, LevenbergMarquardt};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::narx_util::{close, naive_horizons, random_model, random_run};

fn coupled_spec(in_lags: Vec<usize>, out_lags: Vec<usize>) -> NarxSpec {
    NarxSpec::new(
        vec![Channel::new("u", in_lags)],
        vec![
            Channel::new("x", out_lags.clone()),
            Channel::new("a", out_lags),
        ],
        vec![RunConstant::new("c")],
        Coupling::Coupled,
    )
    .unwrap()
}

/// Central differences of the residuals at step `step` in parameter `q`.
fn central(obj: &HorizonObjective<'_>, x: &[f64], q: usize, step: f64) -> Vec<f64> {
    let m = obj.num_residuals();
    let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
    xp[q] += step;
    xm[q] -= step;
    let (mut rp, mut rm) = (vec![0.0; m], vec![0.0; m]);
    obj.residuals(&xp, &mut rp);
    obj.residuals(&xm, &mut rm);
    rp.iter()
        .zip(&rm)
        .map(|(a, b)| (a - b) / (2.0 * step))
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// The cost is the free output's eq.-4 MSE under joint iteration (the naive per-start
    /// loop), the residuals agree with it, and `mse_per_output` reports free and partner.
    #[test]
    fn cost_equals_naive_joint_loop(
        seed in any::<u64>(),
        free_output in 0usize..2,
        max_out in 1usize..4,
        p in 1usize..6,
        block in 1usize..9,
        lens in proptest::collection::vec(6usize..25, 1..4),
    ) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let spec = coupled_spec(vec![1, 2], (1..=max_out).collect());
        let runs: Vec<NarxRun> = lens.iter().enumerate()
            .map(|(i, &n)| random_run(&mut rng, &spec, &format!("r{i}"), n)).collect();
        let nv = spec.regressors(0).len();
        let free = random_model(&mut rng, nv, 3, 4);
        let partner = random_model(&mut rng, nv, 2, 3);
        let other = 1 - free_output;
        let max_lag = max_out.max(2);
        let config = HorizonConfig { horizon: p, block_len: block, ..HorizonConfig::default() };
        let obj = match HorizonObjective::with_partners(
            &spec, &runs, (free_output, &free), &[(other, &partner)], &config) {
            Ok(o) => o,
            Err(NarxError::NoData { .. }) => {
                prop_assert!(runs.iter().all(|r| r.len() < max_lag + p));
                return Ok(());
            }
            Err(e) => panic!("{e}"),
        };
        prop_assert_eq!(obj.num_params(), 4);
        prop_assert_eq!(obj.initial_parameters(), &free.parameters()[..]);
        let joint = [(free_output, &free), (other, &partner)];
        let (mut sse, mut n) = ([0.0; 2], 0usize);
        for run in &runs {
            if run.len() < max_lag + p { continue; }
            for s in max_lag..=run.len() - p {
                let naive = naive_horizons(&spec, &joint, &runs, run, s, p);
                for (h, at_h) in naive.iter().enumerate() {
                    for (m, &(o, _)) in joint.iter().enumerate() {
                        let e = at_h[m] - run.outputs[o][s + h];
                        sse[m] += e * e;
                    }
                }
                n += 1;
            }
        }
        prop_assert_eq!(n, obj.num_starts());
        prop_assert_eq!(obj.num_residuals(), n * p);
        let want: Vec<f64> = sse.iter().map(|s| s / (n * p) as f64).collect();
        let per = obj.mse_per_output(obj.initial_parameters());
        prop_assert_eq!(per.len(), 2);
        for m in 0..2 {
            if want[m].is_finite() {
                prop_assert!(close(per[m], want[m], 1e-10), "model {}: {} vs {}", m, per[m], want[m]);
            } else {
                prop_assert!(per[m] == f64::INFINITY);
            }
        }
        // Only the free output is scored: a diverged partner counts where it feeds back.
        let cost = obj.cost(obj.initial_parameters());
        if want[0].is_finite() {
            prop_assert!(close(cost, want[0], 1e-10), "{} vs {}", cost, want[0]);
        } else {
            prop_assert!(cost == f64::INFINITY);
        }
        let mut r = vec![0.0; obj.num_residuals()];
        obj.residuals(obj.initial_parameters(), &mut r);
        let half = 0.5 * r.iter().map(|v| v * v).sum::<f64>();
        prop_assert!(close(half, cost, 1e-10) || (!half.is_finite() && cost.is_infinite()));
    }

    /// The exact Jacobian of the free parameters, flowing through the partner, agrees with
    /// central differences, and with the free columns and free-output rows of the joint
    /// objective in which both models are free.
    #[test]
    fn exact_jacobian_with_partner_matches_differences_and_joint(
        seed in any::<u64>(),
        free_output in 0usize..2,
        p in 1usize..7,
        block in 1usize..12,
    ) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let spec = coupled_spec(vec![1, 2], vec![1, 2]);
        let runs: Vec<NarxRun> = (0..2)
            .map(|i| random_run(&mut rng, &spec, &format!("r{i}"), 15)).collect();
        let nv = spec.regressors(0).len();
        let free = random_model(&mut rng, nv, 3, 3);
        let partner = random_model(&mut rng, nv, 2, 3);
        let other = 1 - free_output;
        let config = HorizonConfig {
            horizon: p, block_len: block, divergence_factor: 1e6, ..HorizonConfig::default()
        };
        let obj = HorizonObjective::with_partners(
            &spec, &runs, (free_output, &free), &[(other, &partner)], &config).unwrap();
        let x = obj.initial_parameters().to_vec();
        prop_assume!(obj.cost(&x).is_finite());
        let (m, n) = (obj.num_residuals(), obj.num_params());
        let mut jac = vec![0.0; m * n];
        prop_assert!(obj.jacobian(&x, &mut jac));
        let mut r0 = vec![0.0; m];
        obj.residuals(&x, &mut r0);
        let r_scale = r0.iter().fold(1e-3f64, |a, v| a.max(v.abs()));
        for q in 0..n {
            // As in `exact_jacobian_matches_finite_differences`: two steps bound the
            // truncation error of the finer one.
            let step = 1e-6 * (1.0 + x[q].abs());
            let coarse = central(&obj, &x, q, 2.0 * step);
            let fine = central(&obj, &x, q, step);
            for i in 0..m {
                let ex = jac[q * m + i];
                let scale = r_scale.max(ex.abs());
                let truncation = (coarse[i] - fine[i]).abs();
                prop_assert!((fine[i] - ex).abs() <= 1e-5 * scale + truncation + 1e-7,
                    "param {} row {}: exact {} vs fd {} (coarse {})", q, i, ex, fine[i], coarse[i]);
            }
        }
        // The joint objective with both models free, weighted 1 each, scores the free output
        // with the same scale; its rows of that output and its columns of the free model's
        // parameters are this Jacobian.
        let jconf = HorizonConfig { output_weights: Some(vec![1.0, 1.0]), ..config.clone() };
        let joint = HorizonObjective::joint(
            &spec, &runs, &[(free_output, &free), (other, &partner)], &jconf).unwrap();
        let xj = joint.initial_parameters().to_vec();
        let (mj, nj) = (joint.num_residuals(), joint.num_params());
        let mut jj = vec![0.0; mj * nj];
        joint.exact_jacobian(&xj, &mut jj);
        let mut rj = vec![0.0; mj];
        joint.residuals(&xj, &mut rj);
        // Both layouts go segment by segment and horizon by horizon; the joint one interleaves
        // the two outputs per horizon, the free output first.
        let mut row = 0;
        let mut jrow = 0;
        for seg in obj.starts().segments() {
            for _h in 0..p {
                for i in 0..seg.len {
                    prop_assert!(close(r0[row + i], rj[jrow + i], 1e-14));
                    for q in 0..n {
                        let a = jac[q * m + row + i];
                        let b = jj[q * mj + jrow + i];
                        prop_assert!(close(a, b, 1e-12), "param {} row {}: {} vs joint {}", q, row + i, a, b);
                    }
                }
                row += seg.len;
                jrow += 2 * seg.len;
            }
        }
        prop_assert_eq!(row, m);
        prop_assert_eq!(jrow, mj);
    }
}

/// A nonlinear coupled pair driven by `u`, with run constant `c`:
/// x(k) = 0.05 + 0.8 x(k−1) + 0.15 a(k−1) − 0.1 x(k−1)·a(k−1) + 0.3 u(k−1),
/// a(k) = 0.6 a(k−1) − 0.4 x(k−1) + 0.5 u(k−1)·c − 0.2 a(k−2).
fn coupled_system() -> (NarxSpec, Vec<NarxRun>) {
    let spec = coupled_spec(vec![1], vec![1, 2]);
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let runs = (0..3)
        .map(|r| {
            let n = 150;
            let c = 0.5 + 0.25 * r as f64;
            let u: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let (mut x, mut a) = (vec![0.0; n], vec![0.0; n]);
            for k in 2..n {
                x[k] = 0.05 + 0.8 * x[k - 1] + 0.15 * a[k - 1] - 0.1 * x[k - 1] * a[k - 1]
                    + 0.3 * u[k - 1];
                a[k] = 0.6 * a[k - 1] - 0.4 * x[k - 1] + 0.5 * u[k - 1] * c - 0.2 * a[k - 2];
            }
            NarxRun {
                name: format!("r{r}"),
                inputs: vec![u],
                outputs: vec![x, a],
                constants: vec![c],
            }
        })
        .collect();
    (spec, runs)
}

// Variables of both models: 0 = u(k-1), 1 = x(k-1), 2 = x(k-2), 3 = a(k-1), 4 = a(k-2), 5 = c.
fn leaf(v: u16) -> Tree {
    Tree::leaf(Symbol::Var(v))
}

fn product(a: u16, b: u16) -> Tree {
    Tree::from_postfix(&[Symbol::Var(a), Symbol::Var(b), Symbol::Mul]).unwrap()
}

fn x_genes() -> Vec<Tree> {
    vec![leaf(1), leaf(3), product(1, 3), leaf(0)]
}

fn a_model() -> Model {
    Model::new(
        vec![leaf(3), leaf(1), product(0, 5), leaf(4)],
        0.0,
        vec![0.6, -0.4, 0.5, -0.2],
    )
}

#[test]
fn refine_recovers_free_weights_with_exact_partner() {
    let (spec, runs) = coupled_system();
    let partner = a_model();
    let start = Model::new(x_genes(), 0.0, vec![0.7, 0.1, 0.0, 0.25]);
    let want = [0.05, 0.8, 0.15, -0.1, 0.3];
    for mode in [JacobianMode::Exact, JacobianMode::FiniteDifference] {
        let config = HorizonConfig {
            horizon: 15,
            jacobian: mode,
            ..HorizonConfig::default()
        };
        let obj =
            HorizonObjective::with_partners(&spec, &runs, (0, &start), &[(1, &partner)], &config)
                .unwrap();
        assert_eq!(obj.num_params(), 5);
        assert!(obj.cost(&start.parameters()) > 1e-4);
        let (best, report) = refine(&start, &obj, &LevenbergMarquardt::default()).unwrap();
        assert!(report.final_cost < 1e-20, "{mode:?}: {report:?}");
        for (g, w) in best.parameters().iter().zip(want) {
            assert!((g - w).abs() < 1e-8, "{mode:?}: {:?}", best.parameters());
        }
        assert!(
            best.genes()
                .iter()
                .zip(start.genes())
                .all(|(a, b)| a.same_as(b))
        );
        // The partner's own error is zero too once the free model is exact.
        let per = obj.mse_per_output(&best.parameters());
        assert!(per[0] < 1e-20 && per[1] < 1e-20, "{per:?}");
        if mode == JacobianMode::Exact {
            let lm = report.lm.unwrap();
            assert!(lm.residual_evaluations <= lm.iterations + 2, "{lm:?}");
        }
    }
    // The same free model refines the other way round: `a` free, `x` the exact partner.
    let x_true = Model::new(x_genes(), want[0], want[1..].to_vec());
    let a_start = Model::new(a_model().genes().to_vec(), 0.02, vec![0.5, -0.3, 0.4, -0.1]);
    let obj = HorizonObjective::with_partners(
        &spec,
        &runs,
        (1, &a_start),
        &[(0, &x_true)],
        &HorizonConfig::default(),
    )
    .unwrap();
    let (best, report) = refine(&a_start, &obj, &LevenbergMarquardt::default()).unwrap();
    assert!(report.final_cost < 1e-20, "{report:?}");
    for (g, w) in best.parameters().iter().zip([0.0, 0.6, -0.4, 0.5, -0.2]) {
        assert!((g - w).abs() < 1e-8, "{:?}", best.parameters());
    }
}

#[test]
fn partner_jacobian_is_bitwise_independent_of_threads() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let spec = coupled_spec(vec![1, 2, 3], vec![1, 2, 3]);
    let runs: Vec<NarxRun> = (0..3)
        .map(|i| random_run(&mut rng, &spec, &format!("r{i}"), 400))
        .collect();
    let nv = spec.regressors(0).len();
    let free = random_model(&mut rng, nv, 4, 4);
    let partner = random_model(&mut rng, nv, 3, 4);
    let run = |parallel: bool| {
        let config = HorizonConfig {
            parallel,
            block_len: 100,
            divergence_factor: 1e9,
            ..HorizonConfig::default()
        };
        let obj =
            HorizonObjective::with_partners(&spec, &runs, (1, &free), &[(0, &partner)], &config)
                .unwrap();
        let x = obj.initial_parameters().to_vec();
        let mut j = vec![0.0; obj.num_residuals() * obj.num_params()];
        obj.exact_jacobian(&x, &mut j);
        let mut r = vec![0.0; obj.num_residuals()];
        obj.residuals(&x, &mut r);
        (obj.cost(&x), r, j)
    };
    let (c0, r0, j0) = run(false);
    assert!(c0.is_finite());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap();
    for (c, r, j) in [run(true), pool.install(|| run(true))] {
        assert_eq!(c.to_bits(), c0.to_bits());
        assert!(r.iter().zip(&r0).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert!(j.iter().zip(&j0).all(|(a, b)| a.to_bits() == b.to_bits()));
    }
}

#[test]
fn partner_cost_differs_from_the_uncoupled_view_and_bad_setups_are_errors() {
    let (spec, runs) = coupled_system();
    let partner = a_model();
    let free = Model::new(x_genes(), 0.05, vec![0.8, 0.15, -0.1, 0.3]);
    let config = HorizonConfig::default();
    let obj = HorizonObjective::with_partners(&spec, &runs, (0, &free), &[(1, &partner)], &config)
        .unwrap();
    assert!(obj.cost(obj.initial_parameters()) < 1e-26);
    // A wrong partner spoils the free output's cost through the feedback.
    let wrong = Model::new(partner.genes().to_vec(), 0.0, vec![0.6, -0.4, 0.45, -0.2]);
    let obj2 =
        HorizonObjective::with_partners(&spec, &runs, (0, &free), &[(1, &wrong)], &config).unwrap();
    assert!(obj2.cost(obj2.initial_parameters()) > 1e-6);
    // The free model alone cannot be iterated: it feeds back `a`.
    assert!(matches!(
        HorizonObjective::new(&spec, &runs, 0, &free, &config),
        Err(NarxError::ModelMismatch { .. })
    ));
    // A partner for the free output itself.
    assert!(matches!(
        HorizonObjective::with_partners(&spec, &runs, (0, &free), &[(0, &partner)], &config),
        Err(NarxError::ModelMismatch { .. })
    ));
    // One output weight, the free model's, or none.
    let weighted = HorizonConfig {
        output_weights: Some(vec![2.0]),
        ..config.clone()
    };
    let o3 = HorizonObjective::with_partners(&spec, &runs, (0, &free), &[(1, &wrong)], &weighted)
        .unwrap();
    let c2 = obj2.cost(obj2.initial_parameters());
    assert!(close(o3.cost(o3.initial_parameters()), 2.0 * c2, 1e-12));
    let two = HorizonConfig {
        output_weights: Some(vec![1.0, 1.0]),
        ..config.clone()
    };
    assert!(matches!(
        HorizonObjective::with_partners(&spec, &runs, (0, &free), &[(1, &partner)], &two),
        Err(NarxError::InvalidConfig { .. })
    ));
    // Refining needs the free model only: the pair, or the partner, is a mismatch.
    let lm = LevenbergMarquardt::default();
    assert!(refine_joint(&[free.clone(), partner.clone()], &obj, &lm).is_err());
    assert!(refine(&partner, &obj, &lm).is_err());
    let (same, report) = refine_joint(std::slice::from_ref(&free), &obj, &lm).unwrap();
    assert_eq!(same.len(), 1);
    assert!(report.final_cost <= report.initial_cost);
}

/// A coupled system's identification small enough for a test: population 16, horizon 5.
fn small_config(generations: usize) -> mggp::narx::identify::IdentifyConfig {
    let mut config = mggp::narx::identify::IdentifyConfig::default();
    config.mggp.population_size = 16;
    config.mggp.generations = generations;
    config.horizon.horizon = 5;
    config
}

/// `partner_budget` shortens only the passes that serve as partners and `repeat_budget`
/// only the final pass of an output identified before: the earlier position pass, the final
/// position pass and the sway pass each run their own share of the generations, and a share
/// outside (0, 1] is a settings error naming the field.
#[test]
fn partner_and_repeated_passes_run_their_own_generations() {
    use mggp::narx::identify::identify_system;
    let (spec, runs) = coupled_system();
    let mut config = small_config(4);
    config.partner_budget = 0.5;
    let system = identify_system(&spec, &runs, &[], &config, &[], None).unwrap();
    assert_eq!(system.earlier.len(), 1);
    assert_eq!(system.earlier[0].output, 0);
    assert_eq!(system.earlier[0].generations, 2);
    assert!(system.outputs.iter().all(|o| o.generations == 4));
    config.repeat_budget = 0.75;
    let system = identify_system(&spec, &runs, &[], &config, &[], None).unwrap();
    assert_eq!(system.earlier[0].generations, 2);
    assert_eq!(system.outputs[0].generations, 3);
    assert_eq!(system.outputs[1].generations, 4);
    // The final position pass had the sway model of the final sway pass as its partner.
    assert_eq!(
        system.outputs[0].partners[0].1.genes(),
        system.outputs[1]
            .evolved_choice(config.selection)
            .model
            .genes()
    );
    for bad in [0.0, -0.5, 1.5, f64::NAN] {
        let mut c = config.clone();
        c.partner_budget = bad;
        let err = identify_system(&spec, &runs, &[], &c, &[], None).unwrap_err();
        assert!(err.to_string().contains("partner_budget"), "{bad}: {err}");
        let mut c = config.clone();
        c.repeat_budget = bad;
        let err = identify_system(&spec, &runs, &[], &c, &[], None).unwrap_err();
        assert!(err.to_string().contains("repeat_budget"), "{bad}: {err}");
    }
}

/// Per-output settings reach their output's passes alone: a coupled system whose sway entry
/// turns on the coefficient levers gives, pass for pass, the fronts of the passes run with
/// the resolved configs (`for_output`), the position passes those of the shared settings;
/// a bad entry is an error that names the field and the entry, and so is one entry too many.
#[test]
fn per_output_settings_reach_their_output_alone() {
    use mggp::LocalSearch;
    use mggp::narx::RefineOrder;
    use mggp::narx::identify::{ConstantTuning, Identification, OutputSettings, identify_system};
    let (spec, runs) = coupled_system();
    let mut shared = small_config(3);
    shared.refine_order = RefineOrder::Screened;
    let mut config = shared.clone();
    config.outputs = vec![
        OutputSettings::default(),
        OutputSettings {
            refine_order: Some(RefineOrder::OneStep),
            lag_expansion: Some(0.3),
            local_search: Some(LocalSearch {
                iterations: 3,
                max_rows: 64,
            }),
            tune_constants: Some(ConstantTuning::Polish),
        },
    ];
    let system = identify_system(&spec, &runs, &[], &config, &[], None).unwrap();
    let [first, position, sway] = [&system.earlier[0], &system.outputs[0], &system.outputs[1]];
    // The sway pass, rerun alone with its resolved settings and the same partner.
    let own = config.for_output(1);
    assert_eq!(own.mggp.lag_expansion.to_bits(), 0.3f64.to_bits());
    assert_eq!(own.refine_order, RefineOrder::OneStep);
    assert_eq!(own.tune_constants, ConstantTuning::Polish);
    assert_eq!(config.for_output(0).tune_constants, ConstantTuning::Off);
    let alone = Identification::new(&spec, &runs, 1, &own)
        .partners(sway.partners.clone())
        .run()
        .unwrap();
    let genes = |id: &mggp::narx::identify::Identified| -> Vec<_> {
        id.front.iter().map(|m| m.model.genes().to_vec()).collect()
    };
    assert_eq!(genes(&alone), genes(sway));
    // The same pass under the shared settings is another search.
    let shared_sway = Identification::new(&spec, &runs, 1, &shared)
        .partners(sway.partners.clone())
        .run()
        .unwrap();
    assert_ne!(genes(&shared_sway), genes(sway));
    // Both position passes ran with the shared settings.
    for pass in [first, position] {
        let rerun = Identification::new(&spec, &runs, 0, &shared)
            .partners(pass.partners.clone())
            .run()
            .unwrap();
        assert_eq!(genes(&rerun), genes(pass));
    }
    // A bad entry names the field and the entry.
    let mut bad = config.clone();
    bad.outputs[1].lag_expansion = Some(1.5);
    let err = identify_system(&spec, &runs, &[], &bad, &[], None).unwrap_err();
    let text = err.to_string();
    assert!(
        text.contains("lag_expansion") && text.contains("outputs[1]"),
        "{text}"
    );
    let mut bad = config.clone();
    bad.outputs[0].local_search = Some(LocalSearch {
        iterations: 2,
        max_rows: 0,
    });
    let text = identify_system(&spec, &runs, &[], &bad, &[], None)
        .unwrap_err()
        .to_string();
    assert!(
        text.contains("local_search.max_rows") && text.contains("outputs[0]"),
        "{text}"
    );
    // An entry for an output the system does not have is an error, not ignored.
    let mut bad = config.clone();
    bad.outputs.push(OutputSettings::default());
    let text = identify_system(&spec, &runs, &[], &bad, &[], None)
        .unwrap_err()
        .to_string();
    assert!(
        text.contains("outputs") && text.contains("3 entries"),
        "{text}"
    );
}
