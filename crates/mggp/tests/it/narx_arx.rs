//! ARX baseline: exact identification of known linear systems, shared prediction code.

use mggp::narx::{
    ArxConfig, ArxOrders, Channel, Coupling, HorizonConfig, HorizonObjective, Metrics, NarxRun,
    NarxSpec, RunConstant, fit_arx,
};

/// Two outputs driven by one input, with dead time 2:
/// x(k) = 1.6 x(k−1) − 0.64 x(k−2) + 0.3 u(k−2) + 0.1 u(k−3),
/// a(k) = 1.2 a(k−1) − 0.5 a(k−2) + 0.05 x(k−1) − 0.8 u(k−2) + 0.4 u(k−3)   (coupled).
fn system(coupled: bool) -> (NarxSpec, Vec<NarxRun>) {
    let base = NarxSpec::new(
        vec![Channel::new("u", [1])],
        vec![
            Channel::new("x", [1]),
            Channel::new("a", [1]).with_latex(r"\alpha"),
        ],
        vec![RunConstant::new("m")],
        Coupling::Uncoupled,
    )
    .unwrap();
    let runs = (0..3)
        .map(|r| {
            let n = 150;
            let u: Vec<f64> = (0..n)
                .map(|k| ((k * (17 + 2 * r) + r) % 13) as f64 / 6.0 - 1.0)
                .collect();
            let (mut x, mut a) = (vec![0.0; n], vec![0.0; n]);
            for k in 3..n {
                x[k] = 1.6 * x[k - 1] - 0.64 * x[k - 2] + 0.3 * u[k - 2] + 0.1 * u[k - 3];
                let cx = if coupled { 0.05 * x[k - 1] } else { 0.0 };
                a[k] = 1.2 * a[k - 1] - 0.5 * a[k - 2] + cx - 0.8 * u[k - 2] + 0.4 * u[k - 3];
            }
            NarxRun {
                name: format!("r{r}"),
                inputs: vec![u],
                outputs: vec![x, a],
                constants: vec![10.0 * (r + 1) as f64],
            }
        })
        .collect();
    (base, runs)
}

fn check(coefs: &[(String, f64)], want: &[(&str, f64)]) {
    for (name, w) in want {
        let got = coefs.iter().find(|(n, _)| n == name).map_or(0.0, |c| c.1);
        assert!((got - w).abs() < 1e-9, "{name}: {got} vs {w}");
    }
    for (name, got) in coefs {
        if !want.iter().any(|(n, _)| n == name) {
            assert!(got.abs() < 1e-9, "{name} should be 0, is {got}");
        }
    }
}

#[test]
fn identifies_known_uncoupled_arx_exactly() {
    let (base, runs) = system(false);
    let config = ArxConfig {
        orders: ArxOrders {
            na: 2,
            nb: 2,
            nk: 2,
        },
        ..ArxConfig::paper()
    };
    let arx = fit_arx(&base, &runs, &config).unwrap();
    assert_eq!(
        arx.spec().regressors(1).names(),
        ["u(k-2)", "u(k-3)", "a(k-1)", "a(k-2)", "m"]
    );
    check(
        &arx.coefficients(0),
        &[
            ("u(k-2)", 0.3),
            ("u(k-3)", 0.1),
            ("x(k-1)", 1.6),
            ("x(k-2)", -0.64),
        ],
    );
    check(
        &arx.coefficients(1),
        &[
            ("u(k-2)", -0.8),
            ("u(k-3)", 0.4),
            ("a(k-1)", 1.2),
            ("a(k-2)", -0.5),
        ],
    );
    assert!(
        arx.models()
            .iter()
            .all(|m| m.bias() == 0.0 && m.complexity() == 4)
    );
    // k-step prediction of an exact model has zero error at every horizon, through the same
    // predictor and metrics code as MGGP models.
    let p = arx.predictor().unwrap();
    for k in [1, 10, 20] {
        let per = p.k_step_metrics(&runs, k).unwrap();
        for m in per.iter().flatten() {
            assert!(m.mse < 1e-20 && (m.r_squared - 1.0).abs() < 1e-12, "{m:?}");
        }
    }
    let obj = HorizonObjective::new(
        arx.spec(),
        &runs,
        1,
        &arx.models()[1],
        &HorizonConfig::default(),
    )
    .unwrap();
    assert!(obj.cost(obj.initial_parameters()) < 1e-20);
}

#[test]
fn coupled_arx_identifies_cross_coupling_and_uncoupled_cannot() {
    let (base, runs) = system(true);
    let orders = ArxOrders {
        na: 2,
        nb: 2,
        nk: 2,
    };
    let coupled = fit_arx(
        &base,
        &runs,
        &ArxConfig {
            orders,
            coupling: Coupling::Coupled,
            bias: false,
        },
    )
    .unwrap();
    check(
        &coupled.coefficients(1),
        &[
            ("u(k-2)", -0.8),
            ("u(k-3)", 0.4),
            ("a(k-1)", 1.2),
            ("a(k-2)", -0.5),
            ("x(k-1)", 0.05),
        ],
    );
    let p = coupled.predictor().unwrap();
    let s = p.k_step(&runs[2], 20).unwrap();
    assert!(Metrics::of(s.measured(&runs[2], 1), &s.values[1]).mse < 1e-18);

    let uncoupled = fit_arx(
        &base,
        &runs,
        &ArxConfig {
            orders,
            coupling: Coupling::Uncoupled,
            bias: false,
        },
    )
    .unwrap();
    let s = uncoupled.predictor().unwrap().k_step(&runs[2], 20).unwrap();
    assert!(Metrics::of(s.measured(&runs[2], 1), &s.values[1]).mse > 1e-6);
}

#[test]
fn bias_is_identified_when_asked_for() {
    let (base, mut runs) = system(false);
    for r in &mut runs {
        let n = r.len();
        let u = r.inputs[0].clone();
        let x = &mut r.outputs[0];
        for k in 2..n {
            x[k] = 0.25 + 0.7 * x[k - 1] + 0.3 * u[k - 2];
        }
    }
    let config = ArxConfig {
        orders: ArxOrders {
            na: 1,
            nb: 1,
            nk: 2,
        },
        coupling: Coupling::Uncoupled,
        bias: true,
    };
    let arx = fit_arx(&base, &runs, &config).unwrap();
    check(
        &arx.coefficients(0),
        &[("bias", 0.25), ("u(k-2)", 0.3), ("x(k-1)", 0.7)],
    );
    assert_eq!(arx.fits()[0].rank, 2);
}
