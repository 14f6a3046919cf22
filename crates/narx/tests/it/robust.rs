//! The `narx` binary on bad and hostile input: the bad-input corpus (kinds `narx-data` and
//! `narx-model`), outputs that would destroy an input or are no regular file, the documented
//! limit of every numeric flag, diverged predictions, names that would not compile. Small
//! and fast: no case runs an evolution.

use std::path::{Path, PathBuf};

use crate::util::{NARX, fixture, narx_fit, narx_fit_args, s, sine_data};

/// Runs `args`, expects a failure with one short error containing `want` and no panic.
#[track_caller]
fn fails_with(args: &[&str], want: &str) {
    let o = NARX.run(args);
    let e = String::from_utf8_lossy(&o.stderr);
    // The arguments, each shortened: some are 100 000 characters long.
    let args: Vec<String> = args.iter().map(|a| a.chars().take(80).collect()).collect();
    let e_short: String = e.chars().take(2000).collect();
    assert!(!o.status.success(), "{args:?} should fail");
    assert!(e.starts_with("error: "), "{args:?}: {e_short}");
    assert!(
        e.contains(want),
        "{args:?}:\n  got      {e_short}\n  expected {want}"
    );
    assert!(!e.contains("panicked"), "{e_short}");
    assert!(e.len() < 600, "{args:?}: {} bytes", e.len());
}

/// A model file `y(k) = bias + weight·y(k-1)` (input `u` at lag 1, unused).
fn model(dir: &Path, name: &str, bias: f64, weight: f64) -> PathBuf {
    let text = format!(
        r#"{{"format": "narx-model", "version": 1, "kind": "mggp",
  "spec": {{"inputs": [{{"name": "u", "latex": null, "lags": [1]}}],
            "outputs": [{{"name": "y", "latex": null, "lags": [1]}}],
            "constants": [], "coupling": "uncoupled"}},
  "models": [{{"output": "y", "genes": ["y(k-1)"], "bias": {bias:e}, "weights": [{weight:e}]}}]}}
"#
    );
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// The `narx-data` and `narx-model` cases of the bad-input corpus: each is refused with its
/// error, and a refused fit writes nothing.
#[test]
fn bad_input_corpus() {
    let dir = fixture("bad-inputs");
    let manifest = std::fs::read_to_string(dir.join("expected.tsv")).unwrap();
    let out = tempfile::tempdir().unwrap();
    let m = out.path().join("m.json");
    let mut failures = Vec::new();
    let (mut data_cases, mut model_cases) = (0, 0);
    for line in manifest.lines() {
        let f: Vec<&str> = line.split('\t').collect();
        let o = match f[0] {
            "narx-data" => {
                data_cases += 1;
                NARX.run_in(&dir, &narx_fit_args(f[1], "arx", &m))
            }
            "narx-model" => {
                model_cases += 1;
                NARX.run_in(&dir, &["export", "--model", f[1], "--format", "text"])
            }
            _ => continue,
        };
        let e = String::from_utf8_lossy(&o.stderr);
        if o.status.success() {
            failures.push(format!("{}: accepted", f[1]));
        } else if !e.contains(f[2]) || e.contains("panicked") {
            failures.push(format!("{}:\n  got      {e}  expected {}", f[1], f[2]));
        }
        assert!(e.len() < 600, "{}: {} bytes", f[1], e.len());
        assert!(!m.exists(), "{}: a model was written", f[1]);
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
    assert!(
        data_cases >= 10 && model_cases >= 10,
        "{data_cases}, {model_cases}"
    );
}

/// An output that is an input (by path, through `..`, a symbolic or a hard link), an existing
/// output that is no regular file, and a folder that does not exist are refused before any
/// file is read; the inputs stay as they were.
#[test]
fn outputs_never_destroy_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let train = sine_data(d, "train.csv", 30, 1.0);
    let m = model(d, "m.json", 0.0, 0.5);
    let settings = d.join("settings.json");
    std::fs::write(&settings, "{}").unwrap();
    std::fs::create_dir(d.join("sub")).unwrap();
    let before = std::fs::read(&train).unwrap();
    let fit = |out: &Path, want: &str| {
        fails_with(
            &narx_fit(
                &format!("{}:0..20", s(&train)),
                &[
                    "--validation",
                    &format!("{},y=y", s(&d.join("sub/../train.csv"))),
                    "--settings",
                    s(&settings),
                    "--out",
                    s(out),
                ],
            ),
            want,
        );
    };
    fit(&train, "the same file as --train");
    fit(&settings, "the same file as --settings");
    fit(&d.join("sub/../train.csv"), "the same file as --train");
    fit(d, "is a directory, expected a regular file or a new path");
    fit(&d.join("missing/m.json"), "does not exist");
    fit(&train.join("m.json"), "is not a directory");
    let predict = |out: &Path, want: &str| {
        fails_with(
            &[
                "predict",
                "--model",
                s(&m),
                "--data",
                s(&train),
                "--out",
                s(out),
            ],
            want,
        );
    };
    predict(&m, "the same file as --model");
    predict(&train, "the same file as --data");
    #[cfg(unix)]
    {
        let hard = d.join("hard.json");
        std::fs::hard_link(&m, &hard).unwrap();
        predict(&hard, "the same file as --model");
        let soft = d.join("soft.csv");
        std::os::unix::fs::symlink(&train, &soft).unwrap();
        predict(&soft, "the same file as --data");
        let dangling = d.join("dangling.csv");
        std::os::unix::fs::symlink(d.join("nowhere.csv"), &dangling).unwrap();
        predict(&dangling, "is a symbolic link");
        predict(Path::new("/dev/null"), "is a device, socket or pipe");
        assert!(std::fs::symlink_metadata(&dangling).unwrap().is_symlink());
    }
    assert_eq!(std::fs::read(&train).unwrap(), before);
    // The output is checked before the data: a missing data file is not reached.
    fails_with(
        &[
            "predict",
            "--model",
            s(&m),
            "--data",
            s(&d.join("absent.csv")),
            "--out",
            s(&m),
        ],
        "the same file as --model",
    );
    let leftovers: Vec<_> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

/// Every numeric flag has a documented limit and a clear error naming the flag; no case
/// panics, overflows or starts a fit.
#[test]
fn every_numeric_flag_is_bounded() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let train = sine_data(d, "train.csv", 30, 1.0);
    let m = model(d, "m.json", 0.0, 0.5);
    let out = d.join("out.json");
    let max = u64::MAX.to_string();
    let fit = |extra: &[&str], want: &str| {
        let mut args = narx_fit(s(&train), &["--out", s(&out)]);
        args.extend_from_slice(extra);
        fails_with(&args, want);
        assert!(!out.exists(), "{extra:?} wrote a model");
    };
    fit(
        &["--lags", "u=1..18446744073709551615"],
        "lags `1..18446744073709551615`: expected",
    );
    fit(&["--lags", "u=1..2000"], "at most 1000 of them");
    fit(&["--lags", &format!("y={max}")], "with lags 1..=10000");
    fit(&["--lags", "y=3..1"], "lags `3..1`");
    fit(&["--lags", "y=1,0"], "lags `1,0`");
    fit(
        &["--delay", "u=0"],
        "--delay u=0: expected a dead time of 1..=10000 samples",
    );
    fit(
        &["--delay", &format!("u={max}")],
        "expected a dead time of 1..=10000",
    );
    fit(&["--horizon", "0"], "horizon");
    fit(&["--horizon", &max], "expected in 1..=10000000");
    fit(&["--population", &max], "expected at most 1000000");
    fit(&["--generations", &max], "expected at most 1000000");
    fit(
        &["--skip", &max],
        "--skip 18446744073709551615 (or the settings' free_run_skip): expected at most 10000000",
    );
    fit(
        &["--ts", "0"],
        "--ts 0e0: expected a sample time, finite, > 0 and at most 1e9",
    );
    fit(&["--ts", "1e300"], "--ts 1e300: expected a sample time");
    fit(&["--ts", "nan"], "--ts NaN");
    fit(&["--method", "frols", "--degree", "9"], "degree");
    fit(
        &["--method", "frols", "--max-terms", &max],
        "--max-terms 18446744073709551615: expected at most 10000",
    );
    fit(
        &["--method", "frols", "--lags", "u=1..300", "--degree", "8"],
        "--degree 8: the 303 regressors of output y give more than 1000000 candidate terms",
    );
    fit(
        &["--train", &format!("{}:5..5", s(&train))],
        "row range `5..5` is empty",
    );
    fit(
        &["--train", &format!("{}:0..{max}", s(&train))],
        "is outside the 30 data rows",
    );
    fit(
        &[
            "--train",
            &format!("{}:0..99999999999999999999999", s(&train)),
        ],
        "row range `0..99999999999999999999999`: expected A..B",
    );
    fit(
        &["--train", &format!("{},u=u,u=y", s(&train))],
        "`u` is given twice",
    );
    fails_with(
        &["--threads", "0", "export", "--model", s(&m)],
        "--threads 0: expected 1..1024",
    );
    fails_with(
        &["--threads", &max, "export", "--model", s(&m)],
        "expected 1..1024 threads",
    );
    let p = d.join("p.csv");
    for steps in ["0", &max, "ten", "-1", "1.5"] {
        fails_with(
            &[
                "predict",
                "--model",
                s(&m),
                "--data",
                s(&train),
                &format!("--steps={steps}"),
                "--out",
                s(&p),
            ],
            "expected 1..=10000000 steps ahead or `free`",
        );
        fails_with(
            &[
                "evaluate",
                "--model",
                s(&m),
                "--data",
                s(&train),
                &format!("--steps={steps}"),
            ],
            "expected 1..=10000000 steps ahead or `free`",
        );
    }
    assert!(!p.exists());
    fails_with(
        &[
            "evaluate",
            "--model",
            s(&m),
            "--data",
            s(&train),
            "--skip",
            &max,
        ],
        "--skip 18446744073709551615: expected at most 10000000 samples",
    );
    // Steps beyond the data are an error, not an overflow or an empty table.
    fails_with(
        &[
            "evaluate",
            "--model",
            s(&m),
            "--data",
            s(&train),
            "--steps",
            "10000000",
        ],
        "",
    );
}

/// Runs too short for the lags and the horizon are named, and a fit without a usable run
/// stops before the evolution.
#[test]
fn short_runs_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let short = sine_data(d, "short.csv", 15, 1.0);
    let out = d.join("m.json");
    fails_with(
        &narx_fit(s(&short), &["--horizon", "20", "--out", s(&out)]),
        "every training run is too short for lags up to 3 and a horizon of 20 (at least 23 \
         samples needed): `",
    );
    assert!(!out.exists());
}

/// A prediction that diverges is reported, per run, with where it starts; the scores leave
/// those samples out and count them.
#[test]
fn diverged_predictions_are_reported() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let train = sine_data(d, "train.csv", 60, 1.0);
    // y(k) = 1 + 2·y(k-1) doubles every step of a free run: within a few steps it is more
    // than 10 data ranges from the data (mggp::narx's divergence bound), NaN from there on.
    // One step from measured data stays near the data.
    let m = model(d, "unstable.json", 1.0, 2.0);
    let p = d.join("p.csv");
    let o = NARX.run(&[
        "predict",
        "--model",
        s(&m),
        "--data",
        s(&train),
        "--out",
        s(&p),
    ]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{e}");
    assert!(
        e.contains("warning: ") && e.contains("the free-run prediction of y diverged at"),
        "{e}"
    );
    assert!(e.contains("(first at k = "), "{e}");
    let csv = std::fs::read_to_string(&p).unwrap();
    assert!(csv.contains(",NaN\n"), "{csv}");
    let o = NARX.run(&[
        "evaluate",
        "--model",
        s(&m),
        "--data",
        s(&train),
        "--steps",
        "1,free",
    ]);
    let e = String::from_utf8_lossy(&o.stderr);
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{e}");
    assert!(
        e.contains("the free-run prediction of y diverged (NaN or infinite) on 1 of 1 runs"),
        "{e}"
    );
    assert!(e.contains("first at k = "), "{e}");
    // The one-step prediction from measured data stays finite: no warning for it.
    assert!(!e.contains("the 1-step prediction"), "{e}");
    assert!(table.contains("    1   y"), "{table}");
}

/// Names that would not compile are refused by the library, through the command line:
/// reserved function names per language, and a run constant whose identifier is a keyword.
#[test]
fn names_that_would_not_compile_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let m = model(d, "m.json", 0.0, 0.5);
    for (format, name, want) in [
        (
            "rust",
            "fn",
            "--name: cannot export the model: function name `fn` is a reserved word in Rust",
        ),
        ("c", "double", "a reserved word in C"),
        ("c", "sqrtf", "a reserved word in C"),
        ("st", "End_Var", "a reserved word in Structured Text"),
        ("c", "a b", "is not an identifier"),
        ("c", &"n".repeat(64), "64 characters, expected at most 63"),
    ] {
        fails_with(
            &[
                "export",
                "--model",
                s(&m),
                "--format",
                format,
                "--name",
                name,
            ],
            want,
        );
    }
    fails_with(
        &["export", "--model", s(&m), "--format", "pdf"],
        "--format pdf: expected text",
    );
    let o = NARX.run(&["export", "--model", s(&m), "--format", "c", "--name", "fn"]);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("double fn(const double t["));
    // A run constant named `int` reads as the C identifier `int`.
    let text = std::fs::read_to_string(&m)
        .unwrap()
        .replace(
            r#""constants": []"#,
            r#""constants": [{"name": "int", "latex": null}]"#,
        )
        .replace(r#""genes": ["y(k-1)"]"#, r#""genes": ["y(k-1) * int"]"#);
    let c = d.join("constant.json");
    std::fs::write(&c, text).unwrap();
    fails_with(
        &["export", "--model", s(&c), "--format", "c"],
        "the model of y: cannot export the model: terminal `int` is written as `int`, a reserved \
         word in C",
    );
    let o = NARX.run(&["export", "--model", s(&c), "--format", "rust"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A flag of 100 000 characters gives an error that quotes a short excerpt of it.
#[test]
fn long_flag_texts_are_quoted_short() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let train = sine_data(d, "train.csv", 30, 1.0);
    let m = model(d, "m.json", 0.0, 0.5);
    let out = d.join("out.json");
    let long = "q".repeat(100_000);
    let fit = |extra: &[&str], want: &str| {
        let mut args = vec!["fit", "--input", "u", "--output", "y", "--out", s(&out)];
        args.extend_from_slice(extra);
        fails_with(&args, want);
    };
    let with_train = |flag: &str, value: String| {
        vec!["--train".to_string(), s(&train).into(), flag.into(), value]
    };
    for (args, want) in [
        (
            with_train("--lags", format!("{long}=1")),
            "is neither an --input nor an --output",
        ),
        (with_train("--lags", format!("y={long}")), "lags `qqqq"),
        (
            with_train("--delay", format!("{long}=1")),
            "is not an --input",
        ),
        (
            with_train("--functions", long.clone()),
            "unknown function `qqqq",
        ),
        (
            vec!["--train".into(), format!("{},u={long}", s(&train))],
            "no column `qqqq",
        ),
        (
            vec!["--train".into(), format!("{},{long}=1", s(&train))],
            "is no channel or run constant",
        ),
        (
            vec!["--train".into(), format!("{}:{long}..1", s(&train))],
            "row range `qqqq",
        ),
    ] {
        fit(&args.iter().map(String::as_str).collect::<Vec<_>>(), want);
    }
    fails_with(
        &["export", "--model", s(&m), "--format", &long],
        "--format qqqq",
    );
    fails_with(
        &["export", "--model", s(&m), "--format", "c", "--name", &long],
        "function name: 100000 characters, expected at most 63",
    );
    fails_with(
        &[
            "export",
            "--model",
            s(&m),
            "--format",
            "c",
            "--name",
            &format!("a-{long}"),
        ],
        "is not an identifier",
    );
}
