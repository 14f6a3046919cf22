//! The built `crane-predictor` binary on a small plan: every subcommand, and clear errors.

use std::path::Path;
use std::process::{Command, Output};

fn cli(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_crane-predictor"))
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .expect("the binary runs")
}

fn ok(args: &[&str]) -> String {
    let o = cli(args);
    assert!(
        o.status.success(),
        "{args:?} failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

fn fails(args: &[&str]) -> String {
    let o = cli(args);
    assert!(!o.status.success(), "{args:?} should fail");
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(err.starts_with("error"), "{err}");
    err
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn simulate_fit_evaluate_predict_export() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let model = dir.path().join("sway.json");
    let arx = dir.path().join("arx.json");
    ok(&[
        "simulate",
        "--samples",
        "200",
        "--seed",
        "4",
        "--out",
        s(&data),
    ]);
    let table = ok(&[
        "fit",
        "--data",
        s(&data),
        "--output",
        "sway",
        "--population",
        "16",
        "--generations",
        "2",
        "--horizon",
        "5",
        "--seed",
        "3",
        "--threads",
        "2",
        "--run-weighting",
        "pooled",
        "--validation-runs",
        "2",
        "--out",
        s(&model),
        "--arx-out",
        s(&arx),
    ]);
    assert!(
        table.contains("complexity") && table.contains('*'),
        "{table}"
    );
    let stored = std::fs::read_to_string(&model).unwrap();
    let json: serde_json::Value = serde_json::from_str(&stored).unwrap();
    assert_eq!(
        json["settings"]["identify"]["run_weighting"],
        serde_json::json!(["pooled"]),
        "{stored}"
    );
    let eval = ok(&[
        "evaluate",
        "--model",
        s(&model),
        "--data",
        s(&data),
        "--steps",
        "5,10",
    ]);
    assert_eq!(
        eval.lines().filter(|l| l.starts_with("sway")).count(),
        2,
        "{eval}"
    );
    let eval_arx = ok(&[
        "evaluate",
        "--model",
        s(&arx),
        "--data",
        s(&data),
        "--steps",
        "10",
    ]);
    assert!(eval_arx.contains("sway"), "{eval_arx}");
    let run = std::fs::read_dir(&data)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.to_string_lossy().contains("test"))
        .unwrap();
    let pred = dir.path().join("pred.csv");
    ok(&[
        "predict",
        "--model",
        s(&model),
        "--run",
        s(&run),
        "--steps",
        "10",
        "--out",
        s(&pred),
    ]);
    let csv = std::fs::read_to_string(&pred).unwrap();
    assert!(
        csv.starts_with("k,alpha_measured,alpha_predicted_10"),
        "{csv}"
    );
    assert!(csv.lines().count() > 150);
    for (format, needle) in [
        ("c", "double crane_sway(const double t["),
        ("rust", "pub fn crane_sway(t: &[f64; 12])"),
        ("st", "FUNCTION_BLOCK CRANE_SWAY"),
        ("latex", "\\alpha(k) ="),
        ("text", "alpha(k) ="),
    ] {
        let text = ok(&["export", "--model", s(&model), "--format", format]);
        assert!(text.contains(needle), "{format}: {text}");
    }
    // A model for a different output.
    let e = fails(&[
        "export",
        "--model",
        s(&model),
        "--format",
        "c",
        "--output",
        "position",
    ]);
    assert!(e.contains("no position model"), "{e}");
}

#[test]
fn bad_input_gets_one_clear_error_and_a_non_zero_exit() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing");
    let e = fails(&[
        "fit",
        "--data",
        s(&missing),
        "--output",
        "sway",
        "--out",
        s(&dir.path().join("m.json")),
    ]);
    assert!(e.contains("missing"), "{e}");
    let e = fails(&[
        "export",
        "--model",
        s(&dir.path().join("none.json")),
        "--format",
        "c",
    ]);
    assert!(e.contains("none.json"), "{e}");
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, r#"{"format": "crane-predictor-model", "version": 9}"#).unwrap();
    let e = fails(&["export", "--model", s(&bad), "--format", "c"]);
    assert!(e.contains("version 9"), "{e}");
    let e = fails(&[
        "fit",
        "--data",
        s(&missing),
        "--output",
        "trolley",
        "--out",
        "x.json",
    ]);
    assert!(e.contains("trolley"), "{e}");
    let e = fails(&[
        "stand-import",
        "--log",
        s(&missing),
        "--name",
        "r",
        "--out",
        "r.csv",
    ]);
    assert!(e.contains("missing"), "{e}");
}

#[test]
fn coupled_pair_is_fitted_stored_together_and_evaluated_jointly() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let pair = dir.path().join("pair.json");
    ok(&[
        "simulate",
        "--samples",
        "200",
        "--seed",
        "5",
        "--out",
        s(&data),
    ]);
    let tables = ok(&[
        "fit",
        "--data",
        s(&data),
        "--output",
        "both",
        "--coupled",
        "--population",
        "12",
        "--generations",
        "1",
        "--horizon",
        "5",
        "--seed",
        "2",
        "--out",
        s(&pair),
    ]);
    assert!(
        tables.contains("position front") && tables.contains("sway front"),
        "{tables}"
    );
    let text = std::fs::read_to_string(&pair).unwrap();
    let file: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(file["models"].as_array().unwrap().len(), 2);
    let eval = ok(&[
        "evaluate",
        "--model",
        s(&pair),
        "--data",
        s(&data),
        "--steps",
        "10",
    ]);
    for output in ["position", "sway"] {
        assert!(
            eval.lines().any(|l| l.starts_with(output)),
            "{output}: {eval}"
        );
    }
    // A single coupled model is stored with its (linear) partner, or it could not be
    // predicted.
    let one = dir.path().join("one.json");
    ok(&[
        "fit",
        "--data",
        s(&data),
        "--output",
        "sway",
        "--coupled",
        "--population",
        "12",
        "--generations",
        "1",
        "--horizon",
        "5",
        "--out",
        s(&one),
    ]);
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&one).unwrap()).unwrap();
    assert_eq!(file["models"].as_array().unwrap().len(), 2);
}
