//! Divergence bounds from the training data in the crane model file and command line: files
//! round-trip them, version-1 files (without them) still load and fall back to the run's own
//! range, fits store the training runs' range, and `predict`/`evaluate` report a divergence
//! that the predicted run's own range would hide. (The generic file and `narx`: `narx`'s
//! tests, `bounds.rs`.)

use std::path::Path;

use crane_model::{DataSet, Run};
use crane_predictor::{CraneModel, ModelFile, ModelKind, Output, StoredModel, TerminalConfig};
use crane_predictor::{FORMAT_VERSION, training_bounds};
use crane_predictor::{evaluate, evaluate_with_bounds};
use gp_core::{Symbol, Tree};
use mggp::narx::{DivergenceBounds, OutputBounds};

use crate::bin::as_version_1;
use crate::util::{CRANE, evaluate_args, ok_stderr, predict_args, s, small_set, tiny_fit_args};

/// A sway model `alpha(k) = weight·alpha(k-1)` of the simulation terminal set.
fn sway_model(weight: f64) -> CraneModel {
    let terminals = TerminalConfig::simulation().terminals(Output::Sway);
    assert_eq!(terminals[5].name(), "alpha(k-1)");
    CraneModel::new(
        Output::Sway,
        terminals,
        vec![Tree::leaf(Symbol::Var(5))],
        0.0,
        vec![weight],
    )
    .unwrap()
}

fn sway_file(weight: f64, bounds: Option<DivergenceBounds>) -> ModelFile {
    ModelFile {
        kind: ModelKind::Mggp,
        terminal_config: TerminalConfig::simulation(),
        models: vec![StoredModel {
            model: sway_model(weight),
            metrics: Default::default(),
            origin: None,
        }],
        settings: serde_json::Value::Null,
        divergence_bounds: bounds,
        divergence_factor: mggp::narx::DEFAULT_DIVERGENCE_FACTOR,
    }
}

fn bounds(pairs: &[(f64, f64)]) -> DivergenceBounds {
    DivergenceBounds::new(
        pairs
            .iter()
            .map(|&(midpoint, half_range)| OutputBounds {
                midpoint,
                half_range,
            })
            .collect(),
    )
    .unwrap()
}

#[test]
fn crane_files_round_trip_their_bounds_bit_for_bit() {
    // Values with no short decimal form: the file keeps every bit.
    let b = bounds(&[(0.1 + 0.2, 1.0 / 3.0), (-1e-300, 7.0e-3 / 3.0)]);
    let file = sway_file(0.5, Some(b.clone()));
    let text = file.to_json().unwrap();
    assert!(
        text.contains(&format!("\"version\": {FORMAT_VERSION}")),
        "{text}"
    );
    assert!(text.contains("\"divergence_bounds\""), "{text}");
    let back = ModelFile::from_json(&text).unwrap();
    let got = back.divergence_bounds.clone().unwrap();
    for (x, y) in got.outputs().iter().zip(b.outputs()) {
        assert_eq!(x.midpoint.to_bits(), y.midpoint.to_bits());
        assert_eq!(x.half_range.to_bits(), y.half_range.to_bits());
    }
    assert_eq!(back.to_json().unwrap(), text);
    assert_eq!(back.predictor().unwrap().divergence_bounds(), Some(&b));
}

#[test]
fn version_1_files_load_without_bounds_and_predict_as_before() {
    // a version-1 file (the text a version-1 build wrote) loads, without bounds.
    let v2 = sway_file(0.5, Some(bounds(&[(0.0, 1.0), (0.0, 1e-3)])));
    let old = as_version_1(&v2.to_json().unwrap());
    assert!(old.contains("\"version\": 1"), "{old}");
    let loaded = ModelFile::from_json(&old).unwrap();
    assert!(loaded.divergence_bounds.is_none());
    assert!(loaded.predictor().unwrap().divergence_bounds().is_none());
    // Saved again it is a version-2 file without bounds, which loads the same way.
    let again = loaded.to_json().unwrap();
    assert!(
        again.contains(&format!("\"version\": {FORMAT_VERSION}")),
        "{again}"
    );
    assert!(!again.contains("divergence_bounds"), "{again}");
    assert!(
        ModelFile::from_json(&again)
            .unwrap()
            .divergence_bounds
            .is_none()
    );
    // A version-1 file with bounds was not written by any build: refused, naming the field.
    let mut v: serde_json::Value = serde_json::from_str(&v2.to_json().unwrap()).unwrap();
    v["version"] = 1.into();
    let e = ModelFile::from_json(&v.to_string())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`divergence_bounds`: not a field of format version 1"),
        "{e}"
    );
}

#[test]
fn bad_bounds_in_a_file_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let good = sway_file(0.5, Some(bounds(&[(0.0, 1.0), (0.0, 0.1)])));
    let mut v: serde_json::Value = serde_json::from_str(&good.to_json().unwrap()).unwrap();
    v["divergence_bounds"]["outputs"][1]["half_range"] = (-0.1).into();
    let bad = dir.path().join("bad-bounds.json");
    std::fs::write(&bad, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    let o = CRANE.run(&["export", "--model", s(&bad), "--format", "text"]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        e.contains("bad-bounds.json")
            && e.contains("divergence_bounds.half_range")
            && e.contains("output 1: -0.1: expected finite and > 0"),
        "{e}"
    );
    // One bound for the crane's two outputs.
    v["divergence_bounds"]["outputs"] = serde_json::json!([{"midpoint": 0.0, "half_range": 1.0}]);
    std::fs::write(&bad, v.to_string()).unwrap();
    let o = CRANE.run(&["evaluate", "--model", s(&bad), "--data", "."]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        e.contains("bad-bounds.json") && e.contains("1 bounds, expected 2 (x, then alpha)"),
        "{e}"
    );
}

/// The runs of `runs` with `x` and `alpha` scaled by `factor`.
fn scaled(runs: &[Run], factor: f64) -> Vec<Run> {
    runs.iter()
        .map(|r| Run {
            x: r.x.iter().map(|v| v * factor).collect(),
            alpha: r.alpha.iter().map(|v| v * factor).collect(),
            ..r.clone()
        })
        .collect()
}

#[test]
fn crane_fit_stores_the_training_range_and_evaluate_judges_by_it() {
    let dir = tempfile::tempdir().unwrap();
    let (data, run) = small_set(dir.path());
    let set = DataSet::load(&data).unwrap();
    let train: Vec<Run> = set.train().cloned().collect();
    let test: Vec<Run> = set.test().cloned().collect();

    // `fit` stores the range of the runs it fits on: every training run by default,
    let m = dir.path().join("arx.json");
    ok_stderr(CRANE.run(&[
        "fit",
        "--data",
        s(&data),
        "--output",
        "sway",
        "--method",
        "arx",
        "--out",
        s(&m),
    ]));
    let file = ModelFile::load(&m).unwrap();
    let want = training_bounds(&file.terminal_config, &train).unwrap();
    assert_eq!(file.divergence_bounds.as_ref(), Some(&want));
    // without the held-out validation runs (an evolution of one generation, and the ARX
    // file beside it).
    // Only the first training run is fitted on; the others are held out.
    let held_out = (train.len() - 1).to_string();
    let mg = dir.path().join("mggp.json");
    let arx_out = dir.path().join("arx-paper.json");
    let mut args = tiny_fit_args(&data, "sway", &mg);
    args.extend(["--validation-runs", &held_out, "--arx-out", s(&arx_out)]);
    ok_stderr(CRANE.run(&args));
    let fitted = &train[..1];
    for path in [&mg, &arx_out] {
        let file = ModelFile::load(path).unwrap();
        let want = training_bounds(&file.terminal_config, fitted).unwrap();
        assert_eq!(
            file.divergence_bounds.as_ref(),
            Some(&want),
            "{}",
            path.display()
        );
        let all = training_bounds(&file.terminal_config, &train).unwrap();
        assert_ne!(want, all, "the held-out run changes the range");
    }

    // Persistence, alpha(k) = alpha(k-1): its 20-step prediction is a measured value 20
    // samples back, so it never leaves a run's own range. Training runs with a sway a
    // thousand times smaller give bounds the test runs' sway leaves at once.
    let tight = training_bounds(&TerminalConfig::simulation(), &scaled(&train, 1e-3)).unwrap();
    let (with, without) = (
        dir.path().join("with.json"),
        dir.path().join("without.json"),
    );
    sway_file(1.0, Some(tight.clone())).save(&with).unwrap();
    sway_file(1.0, None).save(&without).unwrap();
    let n = test.len();
    let evaluate_cli = |model: &Path| {
        let o = CRANE.run(&evaluate_args(model, &data, "20"));
        let table = String::from_utf8_lossy(&o.stdout).into_owned();
        (ok_stderr(o), table)
    };
    let (e, table) = evaluate_cli(&with);
    assert!(
        e.contains(&format!("diverged (NaN) on {n} of {n} runs")),
        "{e}"
    );
    let row = table.lines().find(|l| l.starts_with("sway")).unwrap();
    assert!(row.ends_with(&format!("{n}/{n}")), "{table}");
    let (e, table) = evaluate_cli(&without);
    assert!(!e.contains("diverged"), "{e}");
    assert!(e.contains("has no divergence bounds"), "{e}");
    let row = table.lines().find(|l| l.starts_with("sway")).unwrap();
    assert!(row.ends_with(&format!("0/{n}")), "{table}");
    let out = dir.path().join("p.csv");
    let e = ok_stderr(CRANE.run(&predict_args(&with, &run, "20", &out)));
    assert!(
        e.contains("the 20-step prediction of the sway diverged"),
        "{e}"
    );

    // The library agrees: without bounds exactly `evaluate`, with them NaN on every run.
    let model = sway_model(1.0);
    let terminals = TerminalConfig::simulation();
    let plain = evaluate(&[&model], &terminals, &test, &[20]).unwrap();
    let none = evaluate_with_bounds(&[&model], &terminals, &test, &[20], None).unwrap();
    for (a, b) in plain[0].per_run.iter().zip(&none[0].per_run) {
        assert_eq!(a.mse.to_bits(), b.mse.to_bits());
        assert_eq!(a.theil.to_bits(), b.theil.to_bits());
    }
    assert!(plain[0].per_run.iter().all(|m| m.mse.is_finite()));
    let fixed = evaluate_with_bounds(&[&model], &terminals, &test, &[20], Some(&tight)).unwrap();
    assert!(fixed[0].per_run.iter().all(|m| m.mse.is_nan()));
    // Bounds of the training runs themselves: the persistence model stays inside them on the
    // training runs, so the scores are those of the runs' own ranges.
    let own = training_bounds(&terminals, &train).unwrap();
    let on_train = evaluate_with_bounds(&[&model], &terminals, &train, &[20], Some(&own)).unwrap();
    let plain_train = evaluate(&[&model], &terminals, &train, &[20]).unwrap();
    for (a, b) in on_train[0].per_run.iter().zip(&plain_train[0].per_run) {
        assert_eq!(a.mse.to_bits(), b.mse.to_bits());
    }
}
