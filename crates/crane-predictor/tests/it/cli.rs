//! The built `crane-predictor` binary on a small plan: every subcommand, and clear errors.

use std::path::Path;

use crate::util::{
    CRANE, evaluate_args, fixture, predict_args, s, small_set, tiny_fit_args, training_runs,
};

#[test]
fn simulate_fit_evaluate_predict_export() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let model = dir.path().join("sway.json");
    let arx = dir.path().join("arx.json");
    CRANE.ok(&[
        "simulate",
        "--samples",
        "200",
        "--seed",
        "4",
        "--out",
        s(&data),
    ]);
    let table = CRANE.ok(&[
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
    assert!(table.contains("cplx") && table.contains('*'), "{table}");
    assert_fits(&table, 100);
    let stored = std::fs::read_to_string(&model).unwrap();
    let json: serde_json::Value = serde_json::from_str(&stored).unwrap();
    assert_eq!(
        json["settings"]["identify"]["run_weighting"],
        serde_json::json!(["pooled"]),
        "{stored}"
    );
    let eval = CRANE.ok(&[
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
    let eval_arx = CRANE.ok(&evaluate_args(&arx, &data, "10"));
    assert!(eval_arx.contains("sway"), "{eval_arx}");
    let run = std::fs::read_dir(&data)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.to_string_lossy().contains("test"))
        .unwrap();
    let pred = dir.path().join("pred.csv");
    CRANE.ok(&predict_args(&model, &run, "10", &pred));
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
        let text = CRANE.ok(&["export", "--model", s(&model), "--format", format]);
        assert!(text.contains(needle), "{format}: {text}");
    }
    // A model for a different output.
    let e = CRANE.fails(&[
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
    let e = CRANE.fails(&[
        "fit",
        "--data",
        s(&missing),
        "--output",
        "sway",
        "--out",
        s(&dir.path().join("m.json")),
    ]);
    assert!(e.contains("missing"), "{e}");
    let e = CRANE.fails(&[
        "export",
        "--model",
        s(&dir.path().join("none.json")),
        "--format",
        "c",
    ]);
    assert!(e.contains("none.json"), "{e}");
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, r#"{"format": "crane-predictor-model", "version": 9}"#).unwrap();
    let e = CRANE.fails(&["export", "--model", s(&bad), "--format", "c"]);
    assert!(e.contains("version 9"), "{e}");
    let e = CRANE.fails(&[
        "fit",
        "--data",
        s(&missing),
        "--output",
        "trolley",
        "--out",
        "x.json",
    ]);
    assert!(e.contains("trolley"), "{e}");
    let e = CRANE.fails(&[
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
    CRANE.ok(&[
        "simulate",
        "--samples",
        "200",
        "--seed",
        "5",
        "--out",
        s(&data),
    ]);
    let tables = tiny_fit(&data, "both", &pair, &["--coupled", "--seed", "2"]);
    assert!(
        tables.contains("position front") && tables.contains("sway front"),
        "{tables}"
    );
    let text = std::fs::read_to_string(&pair).unwrap();
    let file: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(file["models"].as_array().unwrap().len(), 2);
    let eval = CRANE.ok(&evaluate_args(&pair, &data, "10"));
    for output in ["position", "sway"] {
        assert!(
            eval.lines().any(|l| l.starts_with(output)),
            "{output}: {eval}"
        );
    }
    // A single coupled model is stored with its (linear) partner, or it could not be
    // predicted.
    let one = dir.path().join("one.json");
    tiny_fit(&data, "sway", &one, &["--coupled"]);
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&one).unwrap()).unwrap();
    assert_eq!(file["models"].as_array().unwrap().len(), 2);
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
            origin: None,
        }],
        settings: serde_json::Value::Null,
        divergence_bounds: None,
        divergence_factor: mggp::narx::DEFAULT_DIVERGENCE_FACTOR,
    }
    .save(path)
    .unwrap();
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
    CRANE.fails_with(&strs(&a), "the same file as --model");
    let a = predict(&run);
    CRANE.fails_with(&strs(&a), "the same file as --run");
    let a = predict(&data.join("../model.json"));
    CRANE.fails_with(&strs(&a), "the same file as --model");
    #[cfg(unix)]
    {
        let hard = dir.path().join("hard.json");
        std::fs::hard_link(&model, &hard).unwrap();
        let a = predict(&hard);
        CRANE.fails_with(&strs(&a), "the same file as --model");
        // A symbolic link to elsewhere is refused, not followed nor replaced.
        let elsewhere = dir.path().join("elsewhere.csv");
        std::fs::write(&elsewhere, "keep").unwrap();
        let link = dir.path().join("link.csv");
        std::os::unix::fs::symlink(&elsewhere, &link).unwrap();
        let a = predict(&link);
        CRANE.fails_with(&strs(&a), "is a symbolic link");
        assert!(link.symlink_metadata().unwrap().file_type().is_symlink());
        assert_eq!(std::fs::read_to_string(&elsewhere).unwrap(), "keep");
        // A device is never replaced.
        let a = predict(Path::new("/dev/null"));
        CRANE.fails_with(&strs(&a), "is a device");
        use std::os::unix::fs::FileTypeExt as _;
        let t = std::fs::symlink_metadata("/dev/null").unwrap().file_type();
        assert!(t.is_char_device());
    }
    let a = predict(&data);
    CRANE.fails_with(&strs(&a), "is a directory");
    let a = predict(&dir.path().join("no/such/folder/p.csv"));
    CRANE.fails_with(&strs(&a), "does not exist");
    assert_eq!(std::fs::read(&model).unwrap(), model_bytes);
    assert_eq!(std::fs::read(&run).unwrap(), run_bytes);
    // export --out = --model.
    CRANE.fails_with(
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
    let corpus = fixture("bad-inputs");
    let log = dir.path().join("gap.log");
    std::fs::copy(corpus.join("stand-gap-one.log"), &log).unwrap();
    let config = dir.path().join("repair.json");
    std::fs::copy(corpus.join("config-repair.json"), &config).unwrap();
    let log_bytes = std::fs::read(&log).unwrap();
    for (out, needle) in [(&log, "--log"), (&config, "--config")] {
        CRANE.fails_with(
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
    CRANE.fails_with(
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
    CRANE.fails_with(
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
    CRANE.fails_with(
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
    CRANE.fails_with(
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
    CRANE.fails_with(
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
    CRANE.fails_with(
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
    CRANE.fails_with(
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
    CRANE.fails_with(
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
    // The same limit and words as `narx` (`narx::cli::Threads`).
    for threads in [huge.as_str(), "1025", "0"] {
        CRANE.fails_with(
            &[
                "--threads",
                threads,
                "export",
                "--model",
                s(&model),
                "--format",
                "text",
            ],
            "expected 1..1024 threads",
        );
    }
    CRANE.fails_with(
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
        CRANE.fails_with(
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
    CRANE.fails_with(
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
    CRANE.fails_with(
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
        CRANE.fails_with(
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
    CRANE.fails_with(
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
    let c = CRANE.ok(&[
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
    let o = CRANE.run(&predict_args(&model, &run, "20", &out));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(
        stderr.contains("warning:")
            && stderr.contains("the 20-step prediction of the sway diverged"),
        "{stderr}"
    );
    let csv = std::fs::read_to_string(&out).unwrap();
    assert!(csv.contains("NaN"), "{csv}");
    let o = CRANE.run(&evaluate_args(&model, &data, "20"));
    let stderr = String::from_utf8_lossy(&o.stderr);
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stderr}");
    assert!(stderr.contains("diverged (NaN) on 4 of 4 runs"), "{stderr}");
    let row = table.lines().find(|l| l.starts_with("sway")).unwrap();
    assert!(row.ends_with("4/4"), "{table}");
    // A stable model: no warning, and the table says 0 of 4.
    let stable = dir.path().join("stable.json");
    write_sway_model(&stable, 0.0, 0.5);
    let o = CRANE.run(&evaluate_args(&stable, &data, "20"));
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
    let corpus = fixture("bad-inputs");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r.csv");
    // `# l: 0.9 m`: the line and what to write, not "no rope length".
    let o = CRANE.run_in(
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
    let o = CRANE.run_in(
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
        let o = CRANE.run_in(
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
    let o = CRANE.run_in(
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
    let corpus = fixture("bad-inputs");
    let manifest = std::fs::read_to_string(corpus.join("expected.tsv")).unwrap();
    let mut failures = Vec::new();
    let mut checked = 0;
    for line in manifest.lines().filter(|l| l.starts_with("model\t")) {
        let f: Vec<&str> = line.split('\t').collect();
        let (path, expected) = (f[1], f[2]);
        checked += 1;
        let o = CRANE.run_in(&corpus, &["export", "--model", path, "--format", "text"]);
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

/// Every line of `text` has at most `width` characters and no escape sequence.
fn assert_fits(text: &str, width: usize) {
    for line in text.lines() {
        assert!(
            line.chars().count() <= width,
            "{} characters: {line}",
            line.chars().count()
        );
        assert!(!line.contains('\x1b'), "colour in a pipe: {line:?}");
    }
}

/// `fit` of `output` on `data` with a tiny budget, into `out`; its standard output.
fn tiny_fit(data: &Path, output: &str, out: &Path, extra: &[&str]) -> String {
    let mut args = tiny_fit_args(data, output, out);
    args.extend_from_slice(extra);
    CRANE.ok(&args)
}

#[test]
fn fit_table_fits_a_terminal_and_colours_only_when_asked() {
    let dir = tempfile::tempdir().unwrap();
    let (data, _) = small_set(dir.path());
    let model = dir.path().join("sway.json");
    // Into a pipe: 100 columns at most, no colour, also with validation columns.
    let table = tiny_fit(&data, "sway", &model, &["--validation-runs", "2"]);
    assert!(
        table.contains("val. Theil") && table.contains("cplx"),
        "{table}"
    );
    assert_fits(&table, 100);
    let narrow = tiny_fit(&data, "position", &dir.path().join("p.json"), &[]);
    assert!(
        narrow.contains("1-step MSE") && !narrow.contains("val."),
        "{narrow}"
    );
    assert_fits(&narrow, 100);
    // NO_COLOR (any non-empty value) never adds colour; `--color always` does.
    let o = CRANE
        .command()
        .args(tiny_fit_args(&data, "sway", &model))
        .args(["--validation-runs", "2"])
        .env("NO_COLOR", "1")
        .output()
        .unwrap();
    assert!(o.status.success());
    assert_eq!(String::from_utf8(o.stdout).unwrap(), table);
    // `--wide --color always`: every column, the whole equation of the stored model, the
    // chosen row green.
    let wide = tiny_fit(
        &data,
        "sway",
        &model,
        &["--validation-runs", "2", "--wide", "--color", "always"],
    );
    let equation = CRANE.ok(&["export", "--model", s(&model), "--format", "text"]);
    let chosen = wide
        .lines()
        .find(|l| l.starts_with("\x1b[32m*"))
        .unwrap_or_else(|| panic!("no green chosen row:\n{wide}"));
    assert!(
        chosen.ends_with(&format!("  {}\x1b[0m", equation.trim_end())),
        "{chosen}"
    );
    assert!(
        wide.contains("\x1b[1m   # complexity   one-step MSE"),
        "{wide}"
    );
    assert!(wide.contains("validation Theil"), "{wide}");
    // The same fit: the narrow table's rows are the wide table's members.
    assert_eq!(
        wide.lines().filter(|l| l.contains("alpha(k) =")).count(),
        table.lines().filter(|l| l.contains("alpha(k) =")).count()
    );
}

/// The columns of a run file as a plain CSV: `t` (from `t0` in steps of the run's `ts`, as
/// a logger writes them), then `u,x,alpha` under the given names, in another order.
fn plain_csv(run: &crane_model::Run, t0: f64, names: [&str; 4]) -> String {
    let [t, u, x, alpha] = names;
    let mut text = format!("{alpha},{t},{u},note,{x}\n");
    for k in 0..run.len() {
        text += &format!(
            "{},{},{},k{k},{}\n",
            run.alpha[k],
            t0 + k as f64 * run.ts,
            run.u[k],
            run.x[k]
        );
    }
    text
}

#[test]
fn import_reads_a_plain_csv_into_a_run_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let (_, run_path) = small_set(dir.path());
    let run = crane_model::Run::load(&run_path).unwrap();
    let csv = dir.path().join("plain.csv");
    std::fs::write(&csv, plain_csv(&run, 12.5, ["t", "u", "x", "alpha"])).unwrap();
    let out = dir.path().join("lab-01.csv");
    CRANE.ok(&[
        "import",
        "--csv",
        s(&csv),
        "--l",
        "0.9",
        "--m",
        "10",
        "--out",
        s(&out),
    ]);
    let imported = crane_model::Run::load(&out).unwrap();
    // The series bit for bit, the sample time from the t column, the name from --out.
    assert_eq!(imported.name, "lab-01");
    assert_eq!(imported.ts.to_bits(), run.ts.to_bits(), "{}", imported.ts);
    assert_eq!(
        (imported.l.to_bits(), imported.m.to_bits()),
        (0.9f64.to_bits(), 10f64.to_bits())
    );
    assert_eq!(
        (&imported.u, &imported.x, &imported.alpha),
        (&run.u, &run.x, &run.alpha)
    );
    // Other column names, a given sample time and name.
    let named = dir.path().join("named.csv");
    std::fs::write(&named, plain_csv(&run, 0.0, ["time", "F", "pos", "angle"])).unwrap();
    let out2 = dir.path().join("r2.csv");
    CRANE.ok(&[
        "import",
        "--csv",
        s(&named),
        "--l",
        "1.3",
        "--m",
        "40",
        "--ts",
        "0.05",
        "--u-column",
        "F",
        "--x-column",
        "pos",
        "--alpha-column",
        "angle",
        "--name",
        "other",
        "--out",
        s(&out2),
    ]);
    let other = crane_model::Run::load(&out2).unwrap();
    assert_eq!(
        (other.name.as_str(), other.ts.to_bits()),
        ("other", 0.05f64.to_bits())
    );
    assert_eq!(other.alpha, run.alpha);
    // The imported run predicts like the original (the same file but its name).
    let model = dir.path().join("m.json");
    write_sway_model(&model, 0.0, 0.99);
    let (p1, p2) = (dir.path().join("p1.csv"), dir.path().join("p2.csv"));
    for (r, p) in [(&run_path, &p1), (&out, &p2)] {
        CRANE.ok(&[
            "predict",
            "--model",
            s(&model),
            "--run",
            s(r),
            "--out",
            s(p),
        ]);
    }
    assert_eq!(std::fs::read(&p1).unwrap(), std::fs::read(&p2).unwrap());
}

#[test]
fn import_names_the_line_and_column_and_writes_nothing_on_error() {
    let dir = tempfile::tempdir().unwrap();
    let (_, run_path) = small_set(dir.path());
    let run = crane_model::Run::load(&run_path).unwrap();
    let text = plain_csv(&run, 0.0, ["t", "u", "x", "alpha"]);
    let out = dir.path().join("r.csv");
    // `--l 0.9 --m 10` unless `extra` gives them.
    // Into `to`.
    let import_to = |csv: &Path, to: &Path, extra: &[&str]| {
        let mut a = vec!["import", "--csv", s(csv), "--out", s(to)];
        for (flag, value) in [("--l", "0.9"), ("--m", "10")] {
            if !extra.contains(&flag) {
                a.extend([flag, value]);
            }
        }
        a.extend_from_slice(extra);
        a.iter().map(|x| x.to_string()).collect::<Vec<_>>()
    };
    let import = |csv: &Path, extra: &[&str]| import_to(csv, &out, extra);
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    // A dropped sample: the row after the gap (data row 100, line 102), column 2 (`t`).
    let mut lines: Vec<&str> = text.lines().collect();
    lines.remove(101);
    let gap = write("gap.csv", &(lines.join("\n") + "\n"));
    CRANE.fails_with(
        &strs(&import(&gap, &[])),
        "gap.csv:102:2: column `t`: time 10.1",
    );
    // With the sample time given, the time column is not read: the gap is the user's call.
    CRANE.ok(&strs(&import(&gap, &["--ts", "0.1"])));
    std::fs::remove_file(&out).unwrap();
    // A repeated line.
    let mut lines: Vec<&str> = text.lines().collect();
    lines.insert(7, lines[6]);
    let repeat = write("repeat.csv", &(lines.join("\n") + "\n"));
    CRANE.fails_with(&strs(&import(&repeat, &[])), "repeat.csv:8:2: column `t`");
    CRANE.fails_with(
        &strs(&import(&repeat, &[])),
        "the time stamps must increase",
    );
    // A bad cell, a value beyond a run file's range, a missing column.
    let bad = write("bad.csv", &text.replace(",k3,", ",k3,x"));
    CRANE.fails_with(&strs(&import(&bad, &[])), "bad.csv:5:5: column `x`");
    let huge = write("huge.csv", "t,u,x,alpha\n0,1,0,0\n0.1,5e9,0,0\n");
    CRANE.fails_with(
        &strs(&import(&huge, &[])),
        "huge.csv:3:2: column `u`: 5e9 exceeds",
    );
    let missing = write("missing.csv", "t,u,x\n0,0,0\n");
    CRANE.fails_with(&strs(&import(&missing, &[])), "no column `alpha`");
    // Flags out of range, each named.
    let good = write("good.csv", &text);
    for (flags, needle) in [
        (vec!["--l", "0"], "--l 0e0: expected a rope length in m"),
        (vec!["--m", "nan"], "--m NaN"),
        (vec!["--ts=-1"], "--ts -1e0"),
        (vec!["--ts-tolerance", "0.5"], "--ts-tolerance 5e-1"),
        (vec!["--name", "a b"], "run name"),
    ] {
        CRANE.fails_with(&strs(&import(&good, &flags)), needle);
    }
    CRANE.fails_with(
        &strs(&import(&good, &["--ts", "0.1", "--t-column", "time"])),
        "cannot be used with",
    );
    // A run named after --out whose stem cannot be a run name.
    let spaced = dir.path().join("lab run.csv");
    let a = import_to(&good, &spaced, &[]);
    CRANE.fails_with(&strs(&a), "the run is named after --out");
    CRANE.fails_with(&strs(&a), "pass --name");
    assert!(!spaced.exists());
    assert!(!out.exists(), "nothing is written on an error");
    // The output is never the input.
    let a = import_to(&good, &good, &[]);
    CRANE.fails_with(&strs(&a), "the same file as --csv");
    assert_eq!(std::fs::read_to_string(&good).unwrap(), text);
}

#[test]
fn predict_writes_an_uncoupled_pair_side_by_side_and_coupled_pairs_as_before() {
    let dir = tempfile::tempdir().unwrap();
    let (data, run) = small_set(dir.path());
    let (pos, sway, pair) = (
        dir.path().join("pos.json"),
        dir.path().join("sway.json"),
        dir.path().join("pair.json"),
    );
    let arx = dir.path().join("arx.json");
    tiny_fit(&data, "position", &pos, &["--arx-out", s(&arx)]);
    tiny_fit(&data, "sway", &sway, &[]);
    tiny_fit(&data, "both", &pair, &["--coupled"]);
    let predict = |models: &[&Path], out: &Path| {
        let mut a = vec!["predict".to_string()];
        for m in models {
            a.extend(["--model".into(), s(m).into()]);
        }
        a.extend(["--run", s(&run), "--steps", "7", "--out", s(out)].map(String::from));
        a
    };
    let read = |p: &Path| std::fs::read_to_string(p).unwrap();
    let (both, one_x, one_a, reversed) = (
        dir.path().join("both.csv"),
        dir.path().join("x.csv"),
        dir.path().join("a.csv"),
        dir.path().join("rev.csv"),
    );
    CRANE.ok(&strs(&predict(&[&pos, &sway], &both)));
    CRANE.ok(&strs(&predict(&[&pos], &one_x)));
    CRANE.ok(&strs(&predict(&[&sway], &one_a)));
    CRANE.ok(&strs(&predict(&[&sway, &pos], &reversed)));
    let both_text = read(&both);
    assert!(
        both_text.starts_with("k,x_measured,x_predicted_7,alpha_measured,alpha_predicted_7\n"),
        "{both_text}"
    );
    // Flag order does not matter, and each pair of columns is what one model alone gives.
    assert_eq!(both_text, read(&reversed));
    let (x, a) = (read(&one_x), read(&one_a));
    let rows = |t: &str| t.lines().skip(1).map(String::from).collect::<Vec<_>>();
    let (x, a, b) = (rows(&x), rows(&a), rows(&both_text));
    assert_eq!((b.len(), b.len()), (x.len(), a.len()));
    for ((b, x), a) in b.iter().zip(&x).zip(&a) {
        let a = a.split_once(',').unwrap().1;
        assert_eq!(*b, format!("{x},{a}"));
    }
    // Files of different terminal sets (an ARX of lags 1..2 beside a model of lags 1..5):
    // the rows are the times both predict, each column as its model alone gives it.
    let (mixed, arx_alone) = (dir.path().join("mixed.csv"), dir.path().join("arx.csv"));
    CRANE.ok(&strs(&predict(&[&arx, &sway], &mixed)));
    CRANE.ok(&strs(&predict(&[&arx], &arx_alone)));
    let by_k = |t: &str| -> std::collections::BTreeMap<String, String> {
        t.lines()
            .skip(1)
            .map(|l| {
                let (k, rest) = l.split_once(',').unwrap();
                (k.to_string(), rest.to_string())
            })
            .collect()
    };
    let (mixed, arx_alone, sway_alone) = (
        by_k(&read(&mixed)),
        by_k(&read(&arx_alone)),
        by_k(&read(&one_a)),
    );
    assert!(arx_alone.len() > sway_alone.len(), "the ARX starts earlier");
    assert_eq!(mixed.len(), sway_alone.len());
    for (k, row) in &mixed {
        assert_eq!(
            *row,
            format!("{},{}", arx_alone[k], sway_alone[k]),
            "k = {k}"
        );
    }
    // A coupled pair stored together predicts as before (jointly); with another file it
    // would give a second model of an output.
    let coupled = dir.path().join("coupled.csv");
    CRANE.ok(&strs(&predict(&[&pair], &coupled)));
    assert!(read(&coupled).starts_with("k,x_measured,x_predicted_7,alpha_measured,"));
    CRANE.fails_with(
        &strs(&predict(&[&pair, &sway], &coupled)),
        "a second sway model",
    );
    CRANE.fails_with(
        &strs(&predict(&[&sway, &sway], &both)),
        "a second sway model",
    );
    // Neither model file is ever the output.
    CRANE.fails_with(
        &strs(&predict(&[&pos, &sway], &sway)),
        "the same file as --model",
    );
    assert!(read(&sway).contains("crane-predictor-model"));
}

/// `fit --method frols` of `output` on `data` into `out`, with `extra` flags; its output.
fn frols_fit(data: &Path, output: &str, out: &Path, extra: &[&str]) -> String {
    let mut args = vec![
        "fit",
        "--data",
        s(data),
        "--output",
        output,
        "--method",
        "frols",
        "--out",
        s(out),
    ];
    args.extend_from_slice(extra);
    CRANE.ok(&args)
}

/// The `stored …` lines of a fit's printout.
fn stored_lines(printout: &str) -> Vec<&str> {
    printout
        .lines()
        .filter(|l| l.starts_with("stored "))
        .collect()
}

/// `export --format text` of the `output` model of `model`, without the newline.
fn exported(model: &Path, output: &str) -> String {
    CRANE
        .ok(&[
            "export",
            "--model",
            s(model),
            "--format",
            "text",
            "--output",
            output,
        ])
        .trim_end()
        .to_string()
}

#[test]
fn fit_frols_writes_the_library_baseline_that_every_subcommand_reads() {
    use crane_predictor::fit_frols_pair;
    use crane_predictor::{ModelFile, ModelKind, TerminalConfig};
    use mggp::narx::frols::{FrolsConfig, StopCriterion};
    let dir = tempfile::tempdir().unwrap();
    let (data, run) = small_set(dir.path());
    let train = training_runs(&data);
    // The file holds what the library fits on the training runs, bit for bit, with the
    // preset's terminals and `--coupled`.
    let pair = dir.path().join("pair.json");
    let printout = frols_fit(&data, "both", &pair, &["--coupled", "--wide"]);
    let file = ModelFile::load(&pair).unwrap();
    assert_eq!(file.kind, ModelKind::Frols);
    let terminals = TerminalConfig {
        coupling: crane_predictor::Coupling::Coupled,
        ..TerminalConfig::simulation()
    };
    assert_eq!(file.terminal_config, terminals);
    let expected = fit_frols_pair(&train, &terminals, &FrolsConfig::default()).unwrap();
    assert_eq!(file.models.len(), 2);
    for (stored, want) in file.models.iter().zip(&expected) {
        let m = &stored.model;
        assert_eq!(m.output(), want.output());
        assert_eq!(
            crane_predictor::export::text(m),
            crane_predictor::export::text(want)
        );
        let bits = |m: &crane_predictor::CraneModel| -> Vec<u64> {
            std::iter::once(m.bias())
                .chain(m.weights().iter().copied())
                .map(f64::to_bits)
                .collect()
        };
        assert_eq!(bits(m), bits(want));
    }
    // The printout names each model's terms and shows exactly what is stored.
    for output in ["position", "sway"] {
        assert!(
            printout.contains(&format!("{output} FROLS: ")),
            "{printout}"
        );
    }
    assert_eq!(
        stored_lines(&printout),
        [
            format!("stored {}", exported(&pair, "position")),
            format!("stored {}", exported(&pair, "sway")),
        ]
    );
    // predict, evaluate and export read it like any model file.
    let eval = CRANE.ok(&evaluate_args(&pair, &data, "10"));
    for output in ["position", "sway"] {
        assert!(
            eval.lines()
                .any(|l| l.starts_with(output) && l.ends_with(" 0/4")),
            "{eval}"
        );
    }
    let csv = dir.path().join("pred.csv");
    CRANE.ok(&[
        "predict",
        "--model",
        s(&pair),
        "--run",
        s(&run),
        "--out",
        s(&csv),
    ]);
    assert!(
        std::fs::read_to_string(&csv)
            .unwrap()
            .starts_with("k,x_measured,x_predicted_10,alpha_measured,alpha_predicted_10\n")
    );
    let c = CRANE.ok(&["export", "--model", s(&pair), "--format", "c"]);
    assert!(c.contains("crane_position("), "{c}");
    // The FROLS flags: degree 2 means no monomial of three factors, `cap` keeps the whole
    // path of 4 terms (the constant among them); uncoupled, one output is stored alone.
    let small = dir.path().join("small.json");
    frols_fit(
        &data,
        "sway",
        &small,
        &["--degree", "2", "--max-terms", "4", "--criterion", "cap"],
    );
    let file = ModelFile::load(&small).unwrap();
    assert_eq!(file.models.len(), 1);
    let m = &file.models[0].model;
    assert_eq!(m.output(), crane_predictor::Output::Sway);
    let config = FrolsConfig {
        degree: 2,
        max_terms: 4,
        criterion: StopCriterion::TermCap,
        ..FrolsConfig::default()
    };
    let [_, want] = fit_frols_pair(&train, &TerminalConfig::simulation(), &config).unwrap();
    assert_eq!(
        crane_predictor::export::text(m),
        crane_predictor::export::text(&want)
    );
    assert!((3..=4).contains(&m.genes().len()), "{}", m.genes().len());
    let ps = m.primitive_set();
    for g in m.genes() {
        let text = gp_core::text::to_infix(g, &ps);
        assert!(text.matches(" * ").count() <= 1, "{text}");
    }
    assert_eq!(
        file.settings["frols"],
        serde_json::to_value(&config).unwrap()
    );
    // Flags of another method are an error, and so is a bad FROLS setting.
    let out = dir.path().join("bad.json");
    for (extra, needle) in [
        (
            vec!["--method", "mggp", "--degree", "2"],
            "--simulation-window need --method frols",
        ),
        (
            vec!["--method", "arx", "--criterion", "bic"],
            "need --method frols",
        ),
        (
            vec!["--method", "mggp", "--score", "simulation"],
            "need --method frols",
        ),
        (
            vec!["--method", "frols", "--population", "10"],
            "--population needs --method mggp; --method frols does not use it",
        ),
        (
            vec!["--method", "arx", "--seed", "2", "--validation-runs", "1"],
            "--seed and --validation-runs need --method mggp",
        ),
        (vec!["--method", "frols", "--degree", "0"], "degree"),
        (vec!["--method", "frols", "--max-terms", "0"], "max_terms"),
    ] {
        let mut args = vec![
            "fit",
            "--data",
            s(&data),
            "--output",
            "sway",
            "--out",
            s(&out),
        ];
        args.extend(extra);
        CRANE.fails_with(&args, needle);
    }
    assert!(!out.exists());
}

#[test]
fn fit_method_arx_stores_the_paper_baseline_coupled_or_not() {
    use crane_predictor::{ModelFile, ModelKind};
    use crane_predictor::{arx_terminal_config, fit_arx_pair};
    use mggp::narx::{ArxConfig, Coupling};
    let dir = tempfile::tempdir().unwrap();
    let (data, _) = small_set(dir.path());
    let train = training_runs(&data);
    for (coupling, flags, output, stored) in [
        (Coupling::Uncoupled, vec![], "position", 1),
        (Coupling::Coupled, vec!["--coupled"], "sway", 2),
    ] {
        let out = dir.path().join("arx.json");
        let mut args = vec![
            "fit",
            "--data",
            s(&data),
            "--output",
            output,
            "--method",
            "arx",
            "--out",
            s(&out),
        ];
        args.extend(flags);
        let printout = CRANE.ok(&args);
        let file = ModelFile::load(&out).unwrap();
        assert_eq!(file.kind, ModelKind::Arx);
        let config = ArxConfig {
            coupling,
            ..ArxConfig::paper()
        };
        assert_eq!(file.terminal_config, arx_terminal_config(&config));
        assert_eq!(file.models.len(), stored);
        let pair = fit_arx_pair(&train, &config).unwrap();
        for m in &file.models {
            let want = pair
                .iter()
                .find(|w| w.output() == m.model.output())
                .unwrap();
            assert_eq!(
                crane_predictor::export::text(&m.model),
                crane_predictor::export::text(want)
            );
        }
        assert_eq!(stored_lines(&printout).len(), stored, "{printout}");
        assert_fits(&printout, 100);
    }
}

#[test]
fn evaluate_scores_files_of_different_lags_on_the_samples_all_predict() {
    use mggp::narx::{Metrics, MetricsSummary};
    let dir = tempfile::tempdir().unwrap();
    let (data, _) = small_set(dir.path());
    // An ARX position model (lags up to 2) beside a FROLS sway model (lags up to 5).
    let (arx, sway) = (dir.path().join("arx.json"), dir.path().join("sway.json"));
    CRANE.ok(&[
        "fit",
        "--data",
        s(&data),
        "--output",
        "position",
        "--method",
        "arx",
        "--out",
        s(&arx),
    ]);
    frols_fit(&data, "sway", &sway, &[]);
    let evaluate = |models: &[&Path]| {
        let mut a = vec!["evaluate".to_string()];
        for m in models {
            a.extend(["--model".into(), s(m).into()]);
        }
        a.extend(["--data", s(&data), "--steps", "10"].map(String::from));
        CRANE.ok(&strs(&a))
    };
    let row = |table: &str, output: &str| -> String {
        table
            .lines()
            .find(|l| l.starts_with(output))
            .unwrap_or_else(|| panic!("no {output} row in\n{table}"))
            .to_string()
    };
    let mixed = evaluate(&[&arx, &sway]);
    // Sway, of the longer lags, is scored on all its samples, as alone; position only on
    // the samples sway predicts too: as the columns `predict` writes for both files.
    assert_eq!(row(&mixed, "sway"), row(&evaluate(&[&sway]), "sway"));
    let position = row(&mixed, "position");
    assert_ne!(position, row(&evaluate(&[&arx]), "position"));
    let set = crane_model::DataSet::load(&data).unwrap();
    let per_run: Vec<Metrics> = set
        .test()
        .map(|run| {
            let csv = dir.path().join(format!("{}.pred.csv", run.name));
            CRANE.ok(&[
                "predict",
                "--model",
                s(&arx),
                "--model",
                s(&sway),
                "--run",
                s(&data.join(format!("{}.csv", run.name))),
                "--steps",
                "10",
                "--out",
                s(&csv),
            ]);
            let text = std::fs::read_to_string(&csv).unwrap();
            let mut lines = text.lines();
            assert!(
                lines
                    .next()
                    .unwrap()
                    .starts_with("k,x_measured,x_predicted_10,")
            );
            let (y, yhat): (Vec<f64>, Vec<f64>) = lines
                .map(|l| {
                    let f: Vec<f64> = l.split(',').map(|v| v.parse().unwrap()).collect();
                    (f[1], f[2])
                })
                .unzip();
            Metrics::of(&y, &yhat)
        })
        .collect();
    let theil = MetricsSummary::of(&per_run).mean.theil;
    assert!(
        position.contains(&format!("   {theil:.4e} ± ")),
        "{theil:.4e}: {position}"
    );
}

#[test]
fn fit_prints_the_models_it_stores_after_the_joint_polish() {
    let dir = tempfile::tempdir().unwrap();
    let (data, _) = small_set(dir.path());
    // A coupled pair: the stored models are the chosen ones after the joint polish.
    let pair = dir.path().join("pair.json");
    let wide = tiny_fit(
        &data,
        "both",
        &pair,
        &["--coupled", "--wide", "--seed", "4"],
    );
    assert_eq!(
        stored_lines(&wide),
        [
            format!("stored {}", exported(&pair, "position")),
            format!("stored {}", exported(&pair, "sway")),
        ],
        "{wide}"
    );
    // By default the lines fit the table's 100 columns; a coupled single model's file holds
    // its partner, printed too.
    let one = dir.path().join("one.json");
    let narrow = tiny_fit(&data, "sway", &one, &["--coupled"]);
    let lines = stored_lines(&narrow);
    assert_eq!(lines.len(), 2, "{narrow}");
    assert!(lines[0].starts_with("stored alpha(k) = "), "{narrow}");
    assert!(lines[1].starts_with("stored x(k) = "), "{narrow}");
    assert_fits(&narrow, 100);
}

/// Every option of every subcommand either is required (in the usage line) or says its
/// default in its help.
#[test]
fn every_option_shows_its_default() {
    let top = CRANE.ok(&["--help"]);
    let commands: Vec<&str> = top
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| !l.is_empty())
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .collect();
    assert!(commands.len() >= 7, "{top}");
    for command in commands {
        let help = CRANE.ok(&[command, "-h"]);
        let usage = help.lines().find(|l| l.starts_with("Usage:")).unwrap();
        let required: Vec<&str> = usage
            .split_whitespace()
            .filter(|w| w.starts_with("--"))
            .collect();
        // An option's entry: its line, and the description lines after it when clap puts
        // them on lines of their own.
        let mut entries: Vec<String> = Vec::new();
        for line in help
            .lines()
            .skip_while(|l| !l.starts_with("Options:"))
            .skip(1)
        {
            if line.trim_start().starts_with('-') {
                entries.push(line.to_string());
            } else if let Some(last) = entries.last_mut() {
                last.push_str(line);
            }
        }
        assert!(!entries.is_empty(), "{help}");
        for entry in entries {
            let flag = entry
                .split_whitespace()
                .find(|w| w.starts_with("--"))
                .unwrap()
                .trim_end_matches("...");
            if ["--help", "--version"].contains(&flag) || required.contains(&flag) {
                continue;
            }
            assert!(
                entry.to_lowercase().contains("default"),
                "{command} {flag}: no default in its help: {entry}"
            );
        }
    }
}
