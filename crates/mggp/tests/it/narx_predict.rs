//! Batched iterated prediction and the horizon objective against the naive per-start loop;
//! coupling, divergence, determinism, free run and k-step series.

use gp_core::{Symbol, Tree};
use mggp::Model;
use mggp::narx::{
    Channel, Coupling, HorizonConfig, HorizonObjective, NarxError, NarxRun, NarxSpec, Predictor,
    RunConstant, StartSelection, Starts,
};
use nlls::LeastSquaresProblem;
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::narx_util::{close, naive_horizons, random_model, random_run};

fn spec(coupling: Coupling, in_lags: Vec<usize>, out_lags: Vec<usize>) -> NarxSpec {
    NarxSpec::new(
        vec![Channel::new("u", in_lags)],
        vec![
            Channel::new("x", out_lags.clone()),
            Channel::new("a", out_lags),
        ],
        vec![RunConstant::new("c")],
        coupling,
    )
    .unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    /// The batched horizon predictions and the objective equal the naive per-start loop, for
    /// random models, lags, run lengths, horizons and segment sizes, coupled and uncoupled.
    #[test]
    fn batched_equals_naive(
        seed in any::<u64>(),
        coupled in any::<bool>(),
        max_in in 0usize..4,
        max_out in 1usize..4,
        p in 1usize..6,
        block in 1usize..9,
        lens in proptest::collection::vec(3usize..25, 1..4),
    ) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let coupling = if coupled { Coupling::Coupled } else { Coupling::Uncoupled };
        let spec = spec(coupling, (0..=max_in).collect(), (1..=max_out).collect());
        let runs: Vec<NarxRun> = lens.iter().enumerate()
            .map(|(i, &n)| random_run(&mut rng, &spec, &format!("r{i}"), n)).collect();
        let nv0 = spec.regressors(0).len();
        let nv1 = spec.regressors(1).len();
        let m0 = random_model(&mut rng, nv0, 3, 4);
        let m1 = random_model(&mut rng, nv1, 2, 3);
        let models: Vec<(usize, &Model)> = if coupled { vec![(0, &m0), (1, &m1)] } else { vec![(1, &m1)] };
        let max_lag = max_in.max(max_out);
        let config = HorizonConfig { horizon: p, block_len: block, ..HorizonConfig::default() };
        let obj = match HorizonObjective::joint(&spec, &runs, &models, &config) {
            Ok(o) => o,
            Err(NarxError::NoData { .. }) => {
                prop_assert!(runs.iter().all(|r| r.len() < max_lag + p));
                return Ok(());
            }
            Err(e) => panic!("{e}"),
        };
        let pred = Predictor::new(&spec, &models).unwrap()
            .predict_horizons(&runs, p, StartSelection::All).unwrap();
        let mut sse = vec![0.0; models.len()];
        let mut idx = 0;
        for (ri, run) in runs.iter().enumerate() {
            if run.len() < max_lag + p { continue; }
            for s in max_lag..=run.len() - p {
                let naive = naive_horizons(&spec, &models, &runs, run, s, p);
                let st = pred.starts().iter().nth(idx).unwrap();
                prop_assert_eq!((st.run, st.k), (ri, s));
                for h in 1..=p {
                    for m in 0..models.len() {
                        let fast = pred.get(m, idx, h);
                        prop_assert!(close(fast, naive[h - 1][m], 1e-12), "start {} h {} model {}: {} vs {}", s, h, m, fast, naive[h-1][m]);
                        let e = naive[h - 1][m] - run.outputs[models[m].0][s + h - 1];
                        sse[m] += e * e;
                    }
                }
                idx += 1;
            }
        }
        prop_assert_eq!(idx, obj.num_starts());
        let n = (idx * p) as f64;
        let per = obj.mse_per_output(obj.initial_parameters());
        for m in 0..models.len() {
            let want = sse[m] / n;
            if want.is_finite() {
                prop_assert!(close(per[m], want, 1e-10), "{} vs {}", per[m], want);
            } else {
                prop_assert!(per[m] == f64::INFINITY);
            }
        }
        let cost = obj.cost(obj.initial_parameters());
        if models.len() == 1 {
            // ½Σr² equals eq. 4 exactly for one model.
            prop_assert!(close(cost, per[0], 1e-10) || (cost.is_infinite() && per[0].is_infinite()));
        }
        // The residual vector agrees with the cost.
        let mut r = vec![0.0; obj.num_residuals()];
        obj.residuals(obj.initial_parameters(), &mut r);
        let half: f64 = 0.5 * r.iter().map(|v| v * v).sum::<f64>();
        prop_assert!(close(half, cost, 1e-10) || (!half.is_finite() && cost.is_infinite()));
    }

    /// The per-case errors (lexicase's cases) equal the naive loop's MSE of the first
    /// model's predictions in each window of time of each run.
    #[test]
    fn case_errors_equal_naive_window_means(
        seed in any::<u64>(),
        coupled in any::<bool>(),
        p in 1usize..5,
        windows in 0usize..5,
        lens in proptest::collection::vec(6usize..25, 1..4),
    ) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let coupling = if coupled { Coupling::Coupled } else { Coupling::Uncoupled };
        let spec = spec(coupling, vec![0, 1], vec![1, 2]);
        let runs: Vec<NarxRun> = lens.iter().enumerate()
            .map(|(i, &n)| random_run(&mut rng, &spec, &format!("r{i}"), n)).collect();
        let m0 = random_model(&mut rng, spec.regressors(0).len(), 3, 4);
        let m1 = random_model(&mut rng, spec.regressors(1).len(), 2, 3);
        let models: Vec<(usize, &Model)> = if coupled { vec![(0, &m0), (1, &m1)] } else { vec![(1, &m1)] };
        let config = HorizonConfig { horizon: p, ..HorizonConfig::default() };
        let obj = HorizonObjective::joint(&spec, &runs, &models, &config).unwrap();
        let w = windows.max(1);
        let mut sums = vec![(0.0f64, 0usize); runs.len() * w];
        for (ri, run) in runs.iter().enumerate() {
            for s in 2..=run.len() - p {
                let naive = naive_horizons(&spec, &models, &runs, run, s, p);
                for h in 1..=p {
                    let t = s + h - 1;
                    let e = naive[h - 1][0] - run.outputs[models[0].0][t];
                    let cell = &mut sums[ri * w + t * w / run.len()];
                    cell.0 += e * e;
                    cell.1 += 1;
                }
            }
        }
        let got = obj.case_errors(obj.initial_parameters(), windows);
        prop_assert_eq!(got.len(), runs.len() * w);
        // One pass gives both, the cost to the bit.
        let (cost, cases) = obj.cost_and_cases(obj.initial_parameters(), windows);
        prop_assert_eq!(cost.to_bits(), obj.cost(obj.initial_parameters()).to_bits());
        prop_assert_eq!(cases.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                        got.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
        for (g, (s, c)) in got.iter().zip(sums) {
            let want = if c == 0 { 0.0 } else { s / c as f64 };
            if want.is_finite() {
                prop_assert!(close(*g, want, 1e-10), "{} vs {}", g, want);
            } else {
                prop_assert!(*g == f64::INFINITY);
            }
        }
    }

    /// The exact Jacobian by forward sensitivities agrees with central differences.
    #[test]
    fn exact_jacobian_matches_finite_differences(
        seed in any::<u64>(),
        coupled in any::<bool>(),
        p in 1usize..7,
        block in 1usize..12,
    ) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let coupling = if coupled { Coupling::Coupled } else { Coupling::Uncoupled };
        let spec = spec(coupling, vec![1, 2], vec![1, 2]);
        let runs: Vec<NarxRun> = (0..2).map(|i| random_run(&mut rng, &spec, &format!("r{i}"), 15)).collect();
        let m0 = random_model(&mut rng, spec.regressors(0).len(), 3, 3);
        let m1 = random_model(&mut rng, spec.regressors(1).len(), 2, 3);
        let models: Vec<(usize, &Model)> = if coupled { vec![(0, &m0), (1, &m1)] } else { vec![(0, &m0)] };
        let config = HorizonConfig { horizon: p, block_len: block, divergence_factor: 1e6, ..HorizonConfig::default() };
        let obj = HorizonObjective::joint(&spec, &runs, &models, &config).unwrap();
        let x = obj.initial_parameters().to_vec();
        prop_assume!(obj.cost(&x).is_finite());
        let (m, n) = (obj.num_residuals(), obj.num_params());
        let mut jac = vec![0.0; m * n];
        prop_assert!(obj.jacobian(&x, &mut jac));
        // Central differences at two steps: where the model is strongly curved their
        // truncation error (O(h²)) shows as a disagreement between the two, which bounds how
        // far the finer one may be from the exact value. A wrong exact Jacobian would differ
        // from both by far more than they differ from each other.
        // Residual magnitudes set the absolute scale, as round-off in the differences does.
        let mut r0 = vec![0.0; m];
        obj.residuals(&x, &mut r0);
        let r_scale = r0.iter().fold(1e-3f64, |a, v| a.max(v.abs()));
        let central = |q: usize, step: f64| -> Vec<f64> {
            let mut xp = x.clone();
            xp[q] += step;
            let mut xm = x.clone();
            xm[q] -= step;
            let mut rp = vec![0.0; m];
            let mut rm = vec![0.0; m];
            obj.residuals(&xp, &mut rp);
            obj.residuals(&xm, &mut rm);
            rp.iter().zip(&rm).map(|(a, b)| (a - b) / (2.0 * step)).collect()
        };
        for q in 0..n {
            let step = 1e-6 * (1.0 + x[q].abs());
            let coarse = central(q, 2.0 * step);
            let fine = central(q, step);
            for i in 0..m {
                let ex = jac[q * m + i];
                let scale = r_scale.max(ex.abs());
                let truncation = (coarse[i] - fine[i]).abs();
                prop_assert!((fine[i] - ex).abs() <= 1e-5 * scale + truncation + 1e-7,
                    "param {} row {}: exact {} vs fd {} (coarse {})", q, i, ex, fine[i], coarse[i]);
            }
        }
    }
}

fn linear_pair() -> (NarxSpec, Vec<NarxRun>, Model, Model) {
    // Coupled: x(k) = 0.9 x(k−1) + 0.1 a(k−1) + 0.2 u(k−1),
    //          a(k) = 0.5 a(k−1) − 0.3 x(k−1) + u(k−1) + 0.1 c.
    let spec = NarxSpec::new(
        vec![Channel::new("u", [1])],
        vec![Channel::new("x", [1]), Channel::new("a", [1])],
        vec![RunConstant::new("c")],
        Coupling::Coupled,
    )
    .unwrap();
    let runs = (0..3)
        .map(|r| {
            let n = 40 + 5 * r;
            let u: Vec<f64> = (0..n)
                .map(|k| ((k * (3 + r) % 7) as f64 - 3.0) / 3.0)
                .collect();
            let c = 1.0 + r as f64;
            let (mut x, mut a) = (vec![0.1; n], vec![-0.2; n]);
            for k in 1..n {
                x[k] = 0.9 * x[k - 1] + 0.1 * a[k - 1] + 0.2 * u[k - 1];
                a[k] = 0.5 * a[k - 1] - 0.3 * x[k - 1] + u[k - 1] + 0.1 * c;
            }
            NarxRun {
                name: format!("run{r}"),
                inputs: vec![u],
                outputs: vec![x, a],
                constants: vec![c],
            }
        })
        .collect();
    // Variables: 0 = u(k-1), 1 = x(k-1), 2 = a(k-1), 3 = c.
    let leaf = |v| Tree::leaf(Symbol::Var(v));
    let mx = Model::new(vec![leaf(1), leaf(2), leaf(0)], 0.0, vec![0.9, 0.1, 0.2]);
    let ma = Model::new(
        vec![leaf(2), leaf(1), leaf(0), leaf(3)],
        0.0,
        vec![0.5, -0.3, 1.0, 0.1],
    );
    (spec, runs, mx, ma)
}

#[test]
fn coupled_exact_models_predict_exactly_at_every_horizon() {
    let (spec, runs, mx, ma) = linear_pair();
    let p = Predictor::new(&spec, &[(0, &mx), (1, &ma)]).unwrap();
    for run in &runs {
        for k in [1, 5, 20] {
            let s = p.k_step(run, k).unwrap();
            assert_eq!(s.first, k);
            for slot in 0..2 {
                let m = mggp::narx::Metrics::of(s.measured(run, slot), &s.values[slot]);
                assert!(m.mse < 1e-24, "k {k} slot {slot}: {m:?}");
            }
        }
        let free = p.simulate(run).unwrap();
        assert!(mggp::narx::mse(free.measured(run, 1), &free.values[1]) < 1e-24);
    }
    let obj = HorizonObjective::joint(
        &spec,
        &runs,
        &[(0, &mx), (1, &ma)],
        &HorizonConfig::default(),
    )
    .unwrap();
    assert!(obj.cost(obj.initial_parameters()) < 1e-26);
    // A wrong weight makes the joint objective positive.
    assert!(obj.cost(&[0.0, 0.9, 0.1, 0.2, 0.0, 0.5, -0.3, 1.0, 0.12]) > 1e-6);
}

#[test]
fn coupled_model_alone_is_a_mismatch() {
    let (spec, _, mx, _) = linear_pair();
    assert!(matches!(
        Predictor::single(&spec, 0, &mx),
        Err(NarxError::ModelMismatch { .. })
    ));
    let bad = Model::new(vec![Tree::leaf(Symbol::Var(9))], 0.0, vec![1.0]);
    assert!(matches!(
        Predictor::new(&spec, &[(0, &mx), (1, &bad)]),
        Err(NarxError::ModelMismatch { .. })
    ));
    assert!(matches!(
        Predictor::new(&spec, &[(0, &mx), (0, &mx)]),
        Err(NarxError::ModelMismatch { .. })
    ));
}

#[test]
fn k_step_series_matches_horizon_prediction() {
    let (spec, runs, mx, ma) = linear_pair();
    let mx2 = Model::new(mx.genes().to_vec(), 0.01, vec![0.8, 0.2, 0.25]);
    let p = Predictor::new(&spec, &[(0, &mx2), (1, &ma)]).unwrap();
    let run = &runs[1];
    let k = 4;
    let s = p.k_step(run, k).unwrap();
    for (i, &v) in s.values[0].iter().enumerate() {
        let t = s.first + i;
        let naive = crate::narx_util::naive_horizons(
            &spec,
            &[(0, &mx2), (1, &ma)],
            std::slice::from_ref(run),
            run,
            t + 1 - k,
            k,
        );
        assert!(close(v, naive[k - 1][0], 1e-12));
    }
    // The free run is the k-step prediction with the longest k.
    let free = p.simulate(run).unwrap();
    let longest = p.k_step(run, run.len() - 1).unwrap();
    assert_eq!(longest.values[0].len(), 1);
    assert!(close(
        *free.values[0].last().unwrap(),
        longest.values[0][0],
        1e-12
    ));
}

#[test]
fn diverging_prediction_gives_worst_objective_not_a_panic() {
    let spec = NarxSpec::new(
        vec![Channel::new("u", [1])],
        vec![Channel::new("y", [1])],
        vec![],
        Coupling::Uncoupled,
    )
    .unwrap();
    let u: Vec<f64> = (0..60).map(|k| (k as f64 * 0.3).sin()).collect();
    let mut y = vec![0.0; 60];
    for k in 1..60 {
        y[k] = 0.5 * y[k - 1] + u[k - 1];
    }
    let runs = [NarxRun {
        name: "r".into(),
        inputs: vec![u],
        outputs: vec![y],
        constants: vec![],
    }];
    // y(k) = 3·y(k−1)·y(k−1): explodes to infinity within the horizon.
    let sq = Tree::from_postfix(&[Symbol::Var(1), Symbol::Var(1), Symbol::Mul]).unwrap();
    let model = Model::new(vec![sq], 1.0, vec![3.0]);
    let obj = HorizonObjective::new(&spec, &runs, 0, &model, &HorizonConfig::default()).unwrap();
    assert!(obj.cost(obj.initial_parameters()).is_infinite());
    assert!(obj.mse_per_output(obj.initial_parameters())[0].is_infinite());
    let mut r = vec![0.0; obj.num_residuals()];
    obj.residuals(obj.initial_parameters(), &mut r);
    assert!(r.iter().any(|v| v.is_nan()));
    let mut jac = vec![1.0; r.len() * 2];
    obj.exact_jacobian(obj.initial_parameters(), &mut jac);
    assert!(jac.iter().all(|v| v.is_finite()));
    // A diverged residual's row is zero; the rows before the divergence are not.
    for (i, ri) in r.iter().enumerate() {
        let row = [jac[i], jac[r.len() + i]];
        if ri.is_nan() {
            assert_eq!(row.map(f64::to_bits), [0; 2], "row {i}");
        } else {
            assert!(row[0] != 0.0, "row {i}: {row:?}");
        }
    }
    let (same, report) =
        mggp::narx::refine(&model, &obj, &nlls::LevenbergMarquardt::default()).unwrap();
    assert!(report.lm.is_none());
    assert_eq!(same.parameters(), model.parameters());
    let s = Predictor::single(&spec, 0, &model)
        .unwrap()
        .simulate(&runs[0])
        .unwrap();
    assert!(s.values[0].iter().any(|v| v.is_nan()));
    assert!(
        mggp::narx::Metrics::of(s.measured(&runs[0], 0), &s.values[0])
            .theil
            .is_nan()
    );
}

#[test]
fn results_do_not_depend_on_threads_or_blocks() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let spec = spec(Coupling::Uncoupled, vec![1, 2, 3], vec![1, 2]);
    let runs: Vec<NarxRun> = (0..4)
        .map(|i| random_run(&mut rng, &spec, &format!("r{i}"), 300))
        .collect();
    let model = random_model(&mut rng, spec.regressors(0).len(), 4, 4);
    let x = model.parameters();
    let cost = |parallel: bool, block_len: usize| {
        let c = HorizonConfig {
            parallel,
            block_len,
            divergence_factor: 1e9,
            ..HorizonConfig::default()
        };
        let obj = HorizonObjective::new(&spec, &runs, 0, &model, &c).unwrap();
        let mut j = vec![0.0; obj.num_residuals() * obj.num_params()];
        obj.exact_jacobian(&x, &mut j);
        (obj.cost(&x), j)
    };
    let (c0, j0) = cost(false, 64);
    let (c1, j1) = cost(true, 64);
    assert_eq!(c0.to_bits(), c1.to_bits());
    assert!(j0.iter().zip(&j1).all(|(a, b)| a.to_bits() == b.to_bits()));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap();
    let (c3, j3) = pool.install(|| cost(true, 64));
    assert_eq!(c0.to_bits(), c3.to_bits());
    assert!(j0.iter().zip(&j3).all(|(a, b)| a.to_bits() == b.to_bits()));
    // Other segment sizes reorder the sum only.
    let (c5, _) = cost(true, 5);
    assert!(close(c0, c5, 1e-12));
}

#[test]
fn subsample_is_deterministic_subset() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let spec = spec(Coupling::Uncoupled, vec![1], vec![1]);
    let runs: Vec<NarxRun> = (0..3)
        .map(|i| random_run(&mut rng, &spec, &format!("r{i}"), 200))
        .collect();
    let sel = StartSelection::Subsample {
        segment_len: 16,
        fraction: 0.25,
        seed: 11,
    };
    let a = Starts::new(&runs, 1, 20, sel, 512).unwrap();
    let b = Starts::new(&runs, 1, 20, sel, 512).unwrap();
    let all = Starts::new(&runs, 1, 20, StartSelection::All, 512).unwrap();
    assert_eq!(a, b);
    assert!(a.len() < all.len() / 3 && a.len() > all.len() / 6);
    let everything: Vec<_> = all.iter().collect();
    let mut last = None;
    for st in a.iter() {
        assert!(everything.contains(&st));
        assert!(last.is_none_or(|l: mggp::narx::RowIndex| (l.run, l.k) < (st.run, st.k)));
        last = Some(st);
    }
    let other = Starts::new(
        &runs,
        1,
        20,
        StartSelection::Subsample {
            segment_len: 16,
            fraction: 0.25,
            seed: 12,
        },
        512,
    )
    .unwrap();
    assert_ne!(other, a);
    assert!(matches!(
        Starts::new(
            &runs,
            1,
            20,
            StartSelection::Subsample {
                segment_len: 0,
                fraction: 0.5,
                seed: 0
            },
            512
        ),
        Err(NarxError::InvalidConfig { .. })
    ));
    assert!(matches!(
        Starts::new(&runs, 1, 0, StartSelection::All, 512),
        Err(NarxError::InvalidConfig { .. })
    ));
}

#[test]
fn one_step_prediction_equals_model_on_regressor_matrix() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let spec = spec(Coupling::Uncoupled, vec![0, 2, 3], vec![1, 2]);
    let runs: Vec<NarxRun> = (0..3)
        .map(|i| random_run(&mut rng, &spec, &format!("r{i}"), 30 + 7 * i))
        .collect();
    let model = random_model(&mut rng, spec.regressors(1).len(), 4, 4);
    let reg = mggp::narx::Regressors::build(&spec, 1, &runs).unwrap();
    let direct = model.predict(&reg.column_refs());
    let p = Predictor::single(&spec, 1, &model)
        .unwrap()
        .with_divergence_factor(1e12);
    let mut row = 0;
    for run in &runs {
        let s = p.one_step(run).unwrap();
        assert_eq!(s.first, reg.rows()[row].k);
        for v in &s.values[0] {
            assert!(close(*v, direct[row], 1e-13), "{v} vs {}", direct[row]);
            row += 1;
        }
    }
    assert_eq!(row, reg.len());
}
