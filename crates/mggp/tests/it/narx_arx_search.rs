//! The ARX order search (`select_arx`, `fit_arx_orders`) against the obvious slow method:
//! every order fitted on its own by `fit_arx` and simulated by the general predictor.

use mggp::narx::identify::free_run_rms;
use mggp::narx::{
    ArxConfig, ArxGrid, ArxOrders, Channel, Coupling, NarxRun, NarxSpec, RunConstant, fit_arx,
    fit_arx_orders, select_arx,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Two inputs, two outputs, dead time 2, a little noise (so no order fits exactly):
/// x(k) = 1.3 x(k−1) − 0.5 x(k−2) + 0.1 x(k−3) + 0.4 u(k−2) + 0.2 u(k−3) − 0.3 w(k−2) + 0.05 a(k−1) + e,
/// a(k) = 0.8 a(k−1) + 0.5 w(k−2) + 0.2 u(k−2) + e.
fn system(seed: u64, n: usize, noise: f64) -> (NarxSpec, Vec<NarxRun>) {
    let base = NarxSpec::new(
        vec![Channel::new("u", [2]), Channel::new("w", [2])],
        vec![Channel::new("x", [1]), Channel::new("a", [1])],
        vec![RunConstant::new("m")],
        Coupling::Uncoupled,
    )
    .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let runs = (0..2)
        .map(|r| {
            let u: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let w: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let (mut x, mut a) = (vec![0.0; n], vec![0.0; n]);
            for k in 3..n {
                x[k] = 1.3 * x[k - 1] - 0.5 * x[k - 2]
                    + 0.1 * x[k - 3]
                    + 0.4 * u[k - 2]
                    + 0.2 * u[k - 3]
                    - 0.3 * w[k - 2]
                    + 0.05 * a[k - 1]
                    + 0.5
                    + noise * rng.random_range(-1.0..1.0);
                a[k] = 0.8 * a[k - 1]
                    + 0.5 * w[k - 2]
                    + 0.2 * u[k - 2]
                    + noise * rng.random_range(-1.0..1.0);
            }
            NarxRun {
                name: format!("r{r}"),
                inputs: vec![u, w],
                outputs: vec![x, a],
                constants: vec![r as f64],
            }
        })
        .collect();
    (base, runs)
}

fn cut(run: &NarxRun, c: usize) -> NarxRun {
    NarxRun {
        name: run.name.clone(),
        inputs: run.inputs.iter().map(|v| v[c..].to_vec()).collect(),
        outputs: run.outputs.iter().map(|v| v[c..].to_vec()).collect(),
        constants: run.constants.clone(),
    }
}

fn grid() -> ArxGrid {
    ArxGrid {
        na: vec![1, 2, 3, 5],
        nb: vec![1, 2, 4],
        nk: vec![1, 2, 3],
    }
}

/// The largest lag of `grid()`: max na = 5, max nk + max nb − 1 = 6.
const START: usize = 6;

#[test]
fn every_order_equals_fit_arx_on_the_same_rows() {
    let (base, runs) = system(1, 300, 0.05);
    for (coupling, bias) in [
        (Coupling::Uncoupled, true),
        (Coupling::Coupled, true),
        (Coupling::Uncoupled, false),
    ] {
        let template = ArxConfig {
            orders: ArxOrders::paper(1),
            coupling,
            bias,
        };
        let fitted = fit_arx_orders(&base, &runs, &grid(), &template).unwrap();
        assert_eq!(fitted.len(), grid().len());
        for ((orders, fast), want) in fitted.iter().zip(grid().orders()) {
            assert_eq!(*orders, want);
            let config = ArxConfig {
                orders: *orders,
                ..template
            };
            let lag = config.spec(&base).unwrap().max_lag();
            let cut_runs: Vec<NarxRun> = runs.iter().map(|r| cut(r, START - lag)).collect();
            let slow = fit_arx(&base, &cut_runs, &config).unwrap();
            assert_eq!(fast.spec(), slow.spec());
            for o in 0..2 {
                let (f, s) = (fast.coefficients(o), slow.coefficients(o));
                let names = |c: &[(String, f64)]| c.iter().map(|x| x.0.clone()).collect::<Vec<_>>();
                // A bias of exactly 0 is left out of `coefficients`; compare by name.
                let get =
                    |c: &[(String, f64)], n: &str| c.iter().find(|x| x.0 == n).map_or(0.0, |x| x.1);
                let mut all = names(&f);
                all.extend(names(&s));
                for n in all {
                    let (a, b) = (get(&f, &n), get(&s, &n));
                    assert!(
                        (a - b).abs() <= 1e-8 * (1.0 + b.abs()),
                        "{orders:?} {coupling:?} bias {bias} output {o} {n}: {a} vs {b}"
                    );
                }
                let (mf, ms) = (fast.fits()[o].mse, slow.fits()[o].mse);
                assert!(
                    (mf - ms).abs() <= 1e-8 * ms.max(1e-300),
                    "{orders:?}: mse {mf} vs {ms}"
                );
                assert_eq!(fast.fits()[o].rank, slow.fits()[o].rank);
            }
        }
    }
}

#[test]
fn choice_and_scores_equal_the_brute_force_search() {
    let (base, train) = system(2, 400, 0.05);
    let (_, validation) = system(3, 300, 0.05);
    let template = ArxConfig {
        orders: ArxOrders::paper(1),
        coupling: Coupling::Uncoupled,
        bias: true,
    };
    let choice = select_arx(&base, &train, &validation, &grid(), &template).unwrap();
    let spread: Vec<f64> = (0..2)
        .map(|o| {
            let all: Vec<f64> = validation
                .iter()
                .flat_map(|r| r.outputs[o].clone())
                .collect();
            let m = all.iter().sum::<f64>() / all.len() as f64;
            (all.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / all.len() as f64).sqrt()
        })
        .collect();
    let mut brute = Vec::new();
    for orders in grid().orders() {
        let config = ArxConfig { orders, ..template };
        let lag = config.spec(&base).unwrap().max_lag();
        let cut_train: Vec<NarxRun> = train.iter().map(|r| cut(r, START - lag)).collect();
        let cut_val: Vec<NarxRun> = validation.iter().map(|r| cut(r, START - lag)).collect();
        let model = fit_arx(&base, &cut_train, &config).unwrap();
        let rms = free_run_rms(&model.predictor().unwrap(), &cut_val, 0)
            .ok()
            .filter(|v| v.iter().all(|x| x.is_finite()));
        let score = rms.map_or(f64::INFINITY, |r| {
            (r[0] / spread[0] + r[1] / spread[1]) / 2.0
        });
        brute.push((orders, score));
    }
    for ((o1, s1), (o2, s2)) in choice.scores.iter().zip(&brute) {
        assert_eq!(o1, o2);
        let same = (s1.is_infinite() && s2.is_infinite()) || (s1 - s2).abs() <= 1e-9 * s2;
        assert!(same, "{o1:?}: {s1} vs {s2}");
    }
    // The rule: within 1 % of the lowest, the fewest lags.
    let lowest = brute.iter().map(|b| b.1).fold(f64::INFINITY, f64::min);
    let pick = brute
        .iter()
        .filter(|b| b.1 <= lowest * 1.01 + 1e-12)
        .min_by(|a, b| {
            (a.0.na + a.0.nb)
                .cmp(&(b.0.na + b.0.nb))
                .then(a.1.total_cmp(&b.1))
        })
        .unwrap();
    assert_eq!(choice.config.orders, pick.0);
    // The model returned is fit_arx's at the chosen orders, on its own rows.
    let again = fit_arx(&base, &train, &choice.config).unwrap();
    for o in 0..2 {
        assert_eq!(choice.model.coefficients(o), again.coefficients(o));
    }
}

#[test]
fn recovers_the_orders_of_a_known_arx_system() {
    // x(k) = 1.3 x(k−1) − 0.5 x(k−2) + 0.1 x(k−3) + 0.4 u(k−2) + 0.2 u(k−3) − 0.3 w(k−2) + 0.5:
    // na = 3, nk = 2, nb = 2, noise-free, so the true orders fit exactly and every smaller
    // one is far from the lowest score.
    let base = NarxSpec::new(
        vec![Channel::new("u", [1]), Channel::new("w", [1])],
        vec![Channel::new("x", [1])],
        vec![],
        Coupling::Uncoupled,
    )
    .unwrap();
    let make = |seed: u64, n: usize| -> Vec<NarxRun> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let u: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let w: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut x = vec![0.0; n];
        for k in 3..n {
            x[k] =
                1.3 * x[k - 1] - 0.5 * x[k - 2] + 0.1 * x[k - 3] + 0.4 * u[k - 2] + 0.2 * u[k - 3]
                    - 0.3 * w[k - 2]
                    + 0.5;
        }
        vec![NarxRun {
            name: format!("s{seed}"),
            inputs: vec![u, w],
            outputs: vec![x],
            constants: vec![],
        }]
    };
    let (train, validation) = (make(4, 600), make(5, 400));
    let template = ArxConfig {
        orders: ArxOrders::paper(1),
        coupling: Coupling::Uncoupled,
        bias: true,
    };
    let grid = ArxGrid {
        na: (1..=6).collect(),
        nb: (1..=6).collect(),
        nk: vec![1, 2, 3],
    };
    let choice = select_arx(&base, &train, &validation, &grid, &template).unwrap();
    assert_eq!(choice.scores.len(), 108);
    assert_eq!(
        choice.config.orders,
        ArxOrders {
            na: 3,
            nb: 2,
            nk: 2
        }
    );
    let c = choice.model.coefficients(0);
    let get = |n: &str| c.iter().find(|x| x.0 == n).map_or(0.0, |x| x.1);
    for (n, w) in [
        ("x(k-1)", 1.3),
        ("x(k-2)", -0.5),
        ("x(k-3)", 0.1),
        ("u(k-2)", 0.4),
        ("u(k-3)", 0.2),
        ("w(k-2)", -0.3),
        ("w(k-3)", 0.0),
        ("bias", 0.5),
    ] {
        assert!((get(n) - w).abs() < 1e-8, "{n}: {} vs {w}", get(n));
    }
}

#[test]
fn up_to_covers_the_lags_and_bad_grids_are_errors() {
    let spec = NarxSpec::new(
        vec![Channel::new("u", 3..=7)],
        vec![Channel::new("y", [1, 4])],
        vec![],
        Coupling::Uncoupled,
    )
    .unwrap();
    let g = ArxGrid::up_to(&spec);
    assert_eq!(g.na, vec![1, 2, 3, 4]);
    assert_eq!(g.nb, vec![1, 2, 3, 4, 5]);
    assert_eq!(g.nk, vec![3]);
    assert_eq!(g.len(), 20);
    let (base, runs) = system(6, 100, 0.01);
    let template = ArxConfig::paper();
    for bad in [
        ArxGrid {
            na: vec![],
            nb: vec![1],
            nk: vec![1],
        },
        ArxGrid {
            na: vec![0],
            nb: vec![1],
            nk: vec![1],
        },
        ArxGrid {
            na: vec![1],
            nb: vec![1],
            nk: vec![0],
        },
    ] {
        let e = select_arx(&base, &runs, &runs, &bad, &template).unwrap_err();
        assert!(e.to_string().contains("ARX grid"), "{e}");
    }
    // Runs shorter than the grid's largest lag: an error, not a panic.
    let long = ArxGrid {
        na: vec![200],
        nb: vec![1],
        nk: vec![1],
    };
    assert!(select_arx(&base, &runs, &runs, &long, &template).is_err());
}
