//! `narx resid` and `narx::resid`: the ARX model of a bilinear system fails the cross-term
//! test, the true structure passes every test, and bad settings are clear errors.

use gp_core::{Symbol, Tree};
use mggp::Model;
use mggp::narx::{Channel, Coupling, NarxSpec};
use narx::{ModelKind, NarxModelFile, NarxStoredModel};

use crate::util::{NARX, fixture, narx_fit_args, s};

/// `y(k) = 0.5 y(k−1) + u(k−1) + 0.4 u(k−1) y(k−1) + e(k)` with a deterministic
/// pseudo-random input and noise (a xorshift generator), as CSV.
fn bilinear_csv(dir: &std::path::Path) -> std::path::PathBuf {
    // (A correct model fails a test by chance about 1 % of the time: module docs of
    // `mggp::narx::residuals`.)
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut uniform = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let mut text = String::from("u,y\n");
    let (mut u_prev, mut y_prev) = (0.0, 0.0);
    for k in 0..3000 {
        let y = if k == 0 {
            0.0
        } else {
            0.5 * y_prev + u_prev + 0.4 * u_prev * y_prev + 0.05 * uniform()
        };
        let u = uniform();
        text += &format!("{u},{y}\n");
        (u_prev, y_prev) = (u, y);
    }
    let p = dir.join("bilinear.csv");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn resid_flags_the_arx_of_a_bilinear_system_and_passes_the_true_structure() {
    let dir = tempfile::tempdir().unwrap();
    let data = bilinear_csv(dir.path());
    let arg = format!("{},u=u,y=y", s(&data));
    let arx = dir.path().join("arx.json");
    NARX.ok(&narx_fit_args(&arg, "arx", &arx));
    let table = NARX.ok(&["resid", "--model", s(&arx), "--data", &arg]);
    assert!(table.starts_with("residual tests: N = "), "{table}");
    let line = |needle: &str| {
        table
            .lines()
            .find(|l| l.contains(needle))
            .unwrap_or_else(|| panic!("{needle} in\n{table}"))
            .to_string()
    };
    assert!(
        line("φ_ε(εu)").contains("FAIL (missing cross terms"),
        "{table}"
    );
    assert!(line("φ_uε").contains("pass"), "{table}");
    assert!(table.contains("residual tests fail"), "{table}");

    // The true structure, written as a model file: y(k) = u(k−1) + 0.5 y(k−1) + 0.4 u(k−1)·y(k−1).
    let spec = NarxSpec::new(
        vec![Channel::new("u", [1])],
        vec![Channel::new("y", [1])],
        vec![],
        Coupling::Uncoupled,
    )
    .unwrap();
    let model = Model::new(
        vec![
            Tree::leaf(Symbol::Var(0)),
            Tree::leaf(Symbol::Var(1)),
            Tree::from_postfix(&[Symbol::Var(0), Symbol::Var(1), Symbol::Mul]).unwrap(),
        ],
        0.0,
        vec![1.0, 0.5, 0.4],
    );
    let file = NarxModelFile {
        kind: ModelKind::Mggp,
        spec,
        sample_time: None,
        models: vec![NarxStoredModel {
            output: 0,
            model,
            metrics: Default::default(),
            origin: None,
        }],
        members: vec![],
        settings: serde_json::Value::Null,
        divergence_bounds: None,
        divergence_factor: 10.0,
    };
    let truth = dir.path().join("truth.json");
    file.save(&truth).unwrap();
    let table = NARX.ok(&["resid", "--model", s(&truth), "--data", &arg]);
    assert!(table.contains("y: every residual test passes"), "{table}");
    assert!(!table.contains("FAIL"), "{table}");

    NARX.fails_with(
        &[
            "resid",
            "--model",
            s(&truth),
            "--data",
            &arg,
            "--max-lag",
            "0",
        ],
        "residual test lag",
    );
    NARX.fails_with(
        &[
            "resid",
            "--model",
            s(&truth),
            "--data",
            &arg,
            "--significance",
            "2",
        ],
        "significance",
    );
    let short = format!("{}:0..20,u=u,y=y", s(&data));
    NARX.fails_with(
        &["resid", "--model", s(&truth), "--data", &short],
        "need at least 27",
    );
}

#[test]
fn resid_flags_the_residual_correlation_of_an_arx_on_cascaded_tanks() {
    let dir = tempfile::tempdir().unwrap();
    let d = fixture("cascaded-tanks/dataBenchmark.csv");
    let d = s(&d);
    let arx = dir.path().join("arx.json");
    NARX.ok(&narx_fit_args(&format!("{d},u=uEst,y=yEst"), "arx", &arx));
    let table = NARX.ok(&[
        "resid",
        "--model",
        s(&arx),
        "--data",
        &format!("{d},u=uVal,y=yVal"),
    ]);
    assert!(table.contains("FAIL"), "{table}");
}
