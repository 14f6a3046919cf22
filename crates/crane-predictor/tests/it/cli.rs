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

/// `cli` run in `dir`.
fn cli_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_crane-predictor"))
        .args(args)
        .current_dir(dir)
        .env("RUST_LOG", "warn")
        .output()
        .expect("the binary runs")
}

/// Fails with one clear error (no panic) whose text contains `needle`.
fn fails_with(args: &[&str], needle: &str) {
    let e = fails(args);
    assert!(e.contains(needle), "{args:?}: expected {needle:?} in\n{e}");
    assert!(!e.contains("panicked"), "{e}");
}

/// A sway model file over the simulation terminal set: `alpha(k) = bias + w·alpha(k-1)`.
fn write_sway_model(path: &Path, bias: f64, w: f64) {
    use crane_predictor::{CraneModel, ModelFile, ModelKind, StoredModel, TerminalConfig};
    use gp_core::{Symbol, Tree};
    let config = TerminalConfig::simulation();
    let terminals = config.terminals(crane_predictor::Output::Sway);
    // alpha(k-1) is terminal 5 (after u(k-1..5)).
    assert_eq!(terminals[5].name(), "alpha(k-1)");
    let gene = Tree::from_postfix(&[Symbol::Var(5)]).unwrap();
    let model = CraneModel::new(
        crane_predictor::Output::Sway,
        terminals,
        vec![gene],
        bias,
        vec![w],
    )
    .unwrap();
    ModelFile {
        kind: ModelKind::Mggp,
        terminal_config: config,
        models: vec![StoredModel {
            model,
            metrics: Default::default(),
        }],
        settings: serde_json::Value::Null,
        seed: None,
    }
    .save(path)
    .unwrap();
}

/// A small simulated data set (300 samples per run) in `dir/data`, and one of its test runs.
fn small_set(dir: &Path) -> (std::path::PathBuf, std::path::PathBuf) {
    let data = dir.join("data");
    ok(&[
        "simulate",
        "--samples",
        "300",
        "--seed",
        "1",
        "--out",
        s(&data),
    ]);
    let run = data.join("sim-test-l0.9-m10.csv");
    assert!(run.exists());
    (data, run)
}

#[test]
fn outputs_never_replace_inputs_links_or_devices() {
    let dir = tempfile::tempdir().unwrap();
    let (data, run) = small_set(dir.path());
    let model = dir.path().join("model.json");
    write_sway_model(&model, 0.0, 0.99);
    let model_bytes = std::fs::read(&model).unwrap();
    let run_bytes = std::fs::read(&run).unwrap();
    let predict = |out: &Path| {
        vec![
            "predict".to_string(),
            "--model".into(),
            s(&model).into(),
            "--run".into(),
            s(&run).into(),
            "--out".into(),
            s(out).into(),
        ]
    };
    // The same file as an input, by its own name, another spelling, a link or a hard link.
    let a = predict(&model);
    fails_with(&strs(&a), "the same file as --model");
    let a = predict(&run);
    fails_with(&strs(&a), "the same file as --run");
    let a = predict(&data.join("../model.json"));
    fails_with(&strs(&a), "the same file as --model");
    #[cfg(unix)]
    {
        let hard = dir.path().join("hard.json");
        std::fs::hard_link(&model, &hard).unwrap();
        let a = predict(&hard);
        fails_with(&strs(&a), "the same file as --model");
        // A symbolic link to elsewhere is refused, not followed nor replaced.
        let elsewhere = dir.path().join("elsewhere.csv");
        std::fs::write(&elsewhere, "keep").unwrap();
        let link = dir.path().join("link.csv");
        std::os::unix::fs::symlink(&elsewhere, &link).unwrap();
        let a = predict(&link);
        fails_with(&strs(&a), "is a symbolic link");
        assert!(link.symlink_metadata().unwrap().file_type().is_symlink());
        assert_eq!(std::fs::read_to_string(&elsewhere).unwrap(), "keep");
        // A device is never replaced.
        let a = predict(Path::new("/dev/null"));
        fails_with(&strs(&a), "is a device");
        use std::os::unix::fs::FileTypeExt as _;
        let t = std::fs::symlink_metadata("/dev/null").unwrap().file_type();
        assert!(t.is_char_device());
    }
    let a = predict(&data);
    fails_with(&strs(&a), "is a directory");
    let a = predict(&dir.path().join("no/such/folder/p.csv"));
    fails_with(&strs(&a), "does not exist");
    assert_eq!(std::fs::read(&model).unwrap(), model_bytes);
    assert_eq!(std::fs::read(&run).unwrap(), run_bytes);
    // export --out = --model.
    fails_with(
        &[
            "export",
            "--model",
            s(&model),
            "--format",
            "c",
            "--out",
            s(&model),
        ],
        "the same file as --model",
    );
    assert_eq!(std::fs::read(&model).unwrap(), model_bytes);
    // stand-import --out = --log or --config.
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/bad-inputs");
    let log = dir.path().join("gap.log");
    std::fs::copy(corpus.join("stand-gap-one.log"), &log).unwrap();
    let config = dir.path().join("repair.json");
    std::fs::copy(corpus.join("config-repair.json"), &config).unwrap();
    let log_bytes = std::fs::read(&log).unwrap();
    for (out, needle) in [(&log, "--log"), (&config, "--config")] {
        fails_with(
            &[
                "stand-import",
                "--log",
                s(&log),
                "--config",
                s(&config),
                "--name",
                "r",
                "--l",
                "0.9",
                "--m",
                "10",
                "--out",
                s(out),
            ],
            &format!("the same file as {needle}"),
        );
    }
    assert_eq!(std::fs::read(&log).unwrap(), log_bytes);
    // fit: --arx-out = --out, and an unwritable --out, refused before the (long, default
    // size) fit starts.
    let m = dir.path().join("m.json");
    fails_with(
        &[
            "fit",
            "--data",
            s(&data),
            "--output",
            "sway",
            "--out",
            s(&m),
            "--arx-out",
            s(&m),
        ],
        "--arx-out",
    );
    fails_with(
        &[
            "fit",
            "--data",
            s(&data),
            "--output",
            "sway",
            "--out",
            s(&dir.path().join("missing/m.json")),
        ],
        "does not exist",
    );
    fails_with(
        &[
            "fit",
            "--data",
            s(&data),
            "--output",
            "sway",
            "--out",
            s(&data),
        ],
        "is a directory",
    );
    let run_file = s(&run).to_owned();
    fails_with(
        &[
            "fit",
            "--data",
            s(&data),
            "--output",
            "sway",
            "--out",
            &run_file,
        ],
        "the same file as the data set's run",
    );
    fails_with(
        &[
            "fit",
            "--data",
            s(&data),
            "--output",
            "sway",
            "--out",
            s(&data.join("manifest.json")),
        ],
        "the same file as --data",
    );
    assert_eq!(std::fs::read(&run).unwrap(), run_bytes);
    assert!(!m.exists());
    // No temporary is left behind by the refusals.
    let stray: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(stray.is_empty(), "{stray:?}");
}

#[test]
fn sizes_are_bounded_with_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let (data, run) = small_set(dir.path());
    let model = dir.path().join("model.json");
    write_sway_model(&model, 0.0, 0.99);
    let huge = u64::MAX.to_string();
    let out = dir.path().join("p.csv");
    fails_with(
        &[
            "predict",
            "--model",
            s(&model),
            "--run",
            s(&run),
            "--steps",
            &huge,
            "--out",
            s(&out),
        ],
        "--steps 18446744073709551615: expected at most 10000000",
    );
    fails_with(
        &[
            "predict",
            "--model",
            s(&model),
            "--run",
            s(&run),
            "--steps",
            "0",
            "--out",
            s(&out),
        ],
        "--steps 0: expected at least 1",
    );
    fails_with(
        &[
            "evaluate",
            "--model",
            s(&model),
            "--data",
            s(&data),
            "--steps",
            &format!("5,{huge}"),
        ],
        "expected at most 10000000",
    );
    for threads in [huge.as_str(), "1025"] {
        fails_with(
            &[
                "--threads",
                threads,
                "export",
                "--model",
                s(&model),
                "--format",
                "text",
            ],
            "expected at most 1024",
        );
    }
    fails_with(
        &[
            "simulate",
            "--samples",
            &huge,
            "--out",
            s(&dir.path().join("big")),
        ],
        "--samples 18446744073709551615: expected at most 10000000",
    );
    let m = dir.path().join("m.json");
    for (flag, needle) in [
        ("--horizon", "expected at most 10000000"),
        ("--population", "expected at most 1000000"),
        ("--generations", "expected at most 1000000"),
    ] {
        fails_with(
            &[
                "fit",
                "--data",
                s(&data),
                "--output",
                "sway",
                flag,
                &huge,
                "--out",
                s(&m),
            ],
            needle,
        );
    }
    // The same limit for a settings file's value.
    let settings = dir.path().join("settings.json");
    std::fs::write(
        &settings,
        r#"{"identify": {"mggp": {"population_size": 2000000}}}"#,
    )
    .unwrap();
    fails_with(
        &[
            "fit",
            "--data",
            s(&data),
            "--output",
            "sway",
            "--settings",
            s(&settings),
            "--out",
            s(&m),
        ],
        "2000000: expected at most 1000000",
    );
    // Training runs shorter than the lags plus the horizon are named; nothing is written.
    fails_with(
        &[
            "fit",
            "--data",
            s(&data),
            "--output",
            "sway",
            "--population",
            "8",
            "--generations",
            "1",
            "--horizon",
            "400",
            "--out",
            s(&m),
        ],
        "every training run is too short for lags up to 5 and a horizon of 400 (at least 405 \
         samples needed): sim-train-01 (300 samples)",
    );
    assert!(!m.exists());
}

#[test]
fn export_names_that_would_not_compile_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("model.json");
    write_sway_model(&model, 0.0, 0.99);
    for (format, name, needle) in [
        ("rust", "fn", "a reserved word in Rust"),
        ("c", "double", "a reserved word in C"),
        ("c", "sqrt", "a reserved word in C"),
        ("st", "end_if", "a reserved word in Structured Text"),
        ("c", "1x", "expected an identifier"),
        ("rust", "a-b", "expected an identifier"),
    ] {
        fails_with(
            &[
                "export",
                "--model",
                s(&model),
                "--format",
                format,
                "--name",
                name,
            ],
            needle,
        );
    }
    let long = "a".repeat(64);
    fails_with(
        &[
            "export",
            "--model",
            s(&model),
            "--format",
            "c",
            "--name",
            &long,
        ],
        "64 characters, expected at most 63",
    );
    // A keyword of one language is a fine name in another.
    let c = ok(&[
        "export",
        "--model",
        s(&model),
        "--format",
        "c",
        "--name",
        "fn",
    ]);
    assert!(c.contains("double fn(const double t["), "{c}");
}

#[test]
fn diverged_predictions_are_reported_not_printed_quietly() {
    let dir = tempfile::tempdir().unwrap();
    let (data, run) = small_set(dir.path());
    // alpha(k) = 1 + 2·alpha(k-1) doubles every step: far beyond the data's range.
    let model = dir.path().join("unstable.json");
    write_sway_model(&model, 1.0, 2.0);
    let out = dir.path().join("p.csv");
    let o = cli(&[
        "predict",
        "--model",
        s(&model),
        "--run",
        s(&run),
        "--steps",
        "20",
        "--out",
        s(&out),
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(
        stderr.contains("warning:")
            && stderr.contains("the 20-step prediction of the sway diverged"),
        "{stderr}"
    );
    let csv = std::fs::read_to_string(&out).unwrap();
    assert!(csv.contains("NaN"), "{csv}");
    let o = cli(&[
        "evaluate",
        "--model",
        s(&model),
        "--data",
        s(&data),
        "--steps",
        "20",
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stderr}");
    assert!(stderr.contains("diverged (NaN) on 4 of 4 runs"), "{stderr}");
    let row = table.lines().find(|l| l.starts_with("sway")).unwrap();
    assert!(row.ends_with("4/4"), "{table}");
    // A stable model: no warning, and the table says 0 of 4.
    let stable = dir.path().join("stable.json");
    write_sway_model(&stable, 0.0, 0.5);
    let o = cli(&[
        "evaluate",
        "--model",
        s(&stable),
        "--data",
        s(&data),
        "--steps",
        "20",
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.success() && !stderr.contains("diverged"),
        "{stderr}"
    );
    let table = String::from_utf8_lossy(&o.stdout);
    let row = table.lines().find(|l| l.starts_with("sway")).unwrap();
    assert!(row.ends_with("0/4"), "{table}");
}

#[test]
fn stand_import_names_bad_metadata_and_prints_repairs() {
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/bad-inputs");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r.csv");
    // `# l: 0.9 m`: the line and what to write, not "no rope length".
    let o = cli_in(
        &corpus,
        &[
            "stand-import",
            "--log",
            "stand-l-with-unit.log",
            "--name",
            "r",
            "--out",
            s(&out),
        ],
    );
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        e.contains(
            "stand-l-with-unit.log:1:6: metadata `l`: `0.9 m` is not a plain number of metres"
        ),
        "{e}"
    );
    assert!(!out.exists());
    // The flag replaces the log's value.
    let o = cli_in(
        &corpus,
        &[
            "stand-import",
            "--log",
            "stand-l-with-unit.log",
            "--name",
            "r",
            "--l",
            "0.9",
            "--out",
            s(&out),
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Flag values are checked and named (a huge value is not written out in full).
    for (flag, value, needle) in [
        (
            "--l",
            "1e300",
            "--l 1e300: expected a rope length in m, finite, > 0 and at most 1e9",
        ),
        ("--l", "nan", "--l NaN: expected a rope length in m"),
        ("--m", "0", "--m 0e0: expected a payload mass in kg"),
        ("--m", "inf", "--m inf: expected a payload mass in kg"),
    ] {
        let o = cli_in(
            &corpus,
            &[
                "stand-import",
                "--log",
                "stand-l-with-unit.log",
                "--name",
                "r",
                flag,
                value,
                "--out",
                s(&dir.path().join("bad.csv")),
            ],
        );
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && e.contains(needle),
            "{flag} {value}: {e}"
        );
    }
    // A repaired gap is said in words.
    let out2 = dir.path().join("r2.csv");
    let o = cli_in(
        &corpus,
        &[
            "stand-import",
            "--log",
            "stand-gap-one.log",
            "--config",
            "config-repair.json",
            "--name",
            "r",
            "--l",
            "0.9",
            "--m",
            "10",
            "--out",
            s(&out2),
        ],
    );
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{e}");
    assert!(
        e.contains("warning: stand-gap-one.log: line 12: sample 10 at t = 1 s was missing"),
        "{e}"
    );
    assert!(out2.exists());
}

/// The `model` cases of the bad-input corpus: `export` refuses each with its error.
#[test]
fn model_file_corpus() {
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/bad-inputs");
    let manifest = std::fs::read_to_string(corpus.join("expected.tsv")).unwrap();
    let mut failures = Vec::new();
    let mut checked = 0;
    for line in manifest.lines().filter(|l| l.starts_with("model\t")) {
        let f: Vec<&str> = line.split('\t').collect();
        let (path, expected) = (f[1], f[2]);
        checked += 1;
        let o = cli_in(&corpus, &["export", "--model", path, "--format", "text"]);
        let e = String::from_utf8_lossy(&o.stderr);
        if o.status.success() {
            failures.push(format!("{path}: accepted"));
        } else if !e.contains(expected) || e.contains("panicked") {
            failures.push(format!("{path}:\n  got      {e}  expected {expected}"));
        }
        assert!(e.len() < 600, "{path}: {} bytes", e.len());
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
    assert!(checked >= 10, "only {checked} model cases");
}

fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}
