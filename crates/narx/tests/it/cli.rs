//! The built `narx` binary on plain CSV data: the real Cascaded Tanks measurements end to end
//! with a small budget, and clear errors for bad input.

use crate::util::{NARX, fixture, narx_fit, narx_fit_args};

#[test]
fn cascaded_tanks_fit_evaluate_predict_export() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("tanks.json");
    let data = fixture("cascaded-tanks/dataBenchmark.csv");
    let d = data.to_str().unwrap();
    let train = format!("{d}:0..800,u=uEst,y=yEst");
    let validation = format!("{d}:800..1024,u=uEst,y=yEst");
    let test = format!("{d},u=uVal,y=yVal");
    let m = model.to_str().unwrap();
    // The same small free-run fit at a given thread count, written to `out`.
    let fit = |threads: &str, out: &str| {
        NARX.ok(&[
            &["--threads", threads][..],
            &narx_fit(
                &train,
                &[
                    "--validation",
                    &validation,
                    "--lags",
                    "u=1..3",
                    "--lags",
                    "y=1..2",
                    "--functions",
                    "add,sub,mul,aq,sqrt",
                    "--objective",
                    "free-run",
                    "--choose",
                    "free-run",
                    "--population",
                    "30",
                    "--generations",
                    "4",
                    "--ts",
                    "4",
                    "--out",
                    out,
                ],
            ),
        ]
        .concat())
    };
    let table = fit("2", m);
    assert!(
        table.contains("y front") && table.contains("stored y(k) ="),
        "{table}"
    );
    let text = std::fs::read_to_string(&model).unwrap();
    assert!(text.contains("\"format\": \"narx-model\"") && text.contains("\"sample_time\": 4.0"));
    // Deterministic: the same seed at another thread count writes the same file.
    let again = dir.path().join("again.json");
    fit("1", again.to_str().unwrap());
    assert_eq!(text, std::fs::read_to_string(&again).unwrap());
    let scores = NARX.ok(&["evaluate", "--model", m, "--data", &test, "--skip", "50"]);
    let rms: f64 = scores
        .lines()
        .find_map(|l| l.strip_prefix("free-run RMS of y after 50 samples: "))
        .expect(&scores)
        .parse()
        .unwrap();
    // Far from a good model at this budget, but a working one: the output's spread is ~2 V.
    assert!(rms.is_finite() && rms < 1.5, "{scores}");
    let pred = dir.path().join("pred.csv");
    NARX.ok(&[
        "predict",
        "--model",
        m,
        "--data",
        &test,
        "--out",
        pred.to_str().unwrap(),
    ]);
    let csv = std::fs::read_to_string(&pred).unwrap();
    assert!(csv.starts_with("k,y,y_predicted\n"));
    assert_eq!(csv.lines().count(), 1 + 1024 - 3);
    let c = NARX.ok(&["export", "--model", m, "--format", "c", "--name", "tank"]);
    assert!(
        c.contains("double tank(const double t[TANK_NUM_TERMINALS])"),
        "{c}"
    );
    let rs = NARX.ok(&["export", "--model", m, "--format", "rust"]);
    assert!(rs.contains("pub fn narx_y(t: &[f64;"), "{rs}");
    let st = NARX.ok(&["export", "--model", m, "--format", "st"]);
    assert!(st.contains("FUNCTION_BLOCK NARX_Y"), "{st}");
    let eq = NARX.ok(&["export", "--model", m, "--format", "latex"]);
    assert!(eq.contains("y(k) = "), "{eq}");
    // An output that is an input is refused, and the model file is untouched.
    let e = NARX.fails(&["predict", "--model", m, "--data", &test, "--out", m]);
    assert!(e.contains("is one of the command's inputs"), "{e}");
    assert_eq!(text, std::fs::read_to_string(&model).unwrap());
}

#[test]
fn an_arx_over_the_same_lags_fits_and_scores() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("arx.json");
    let d = fixture("cascaded-tanks/dataBenchmark.csv");
    let d = d.to_str().unwrap();
    NARX.ok(&narx_fit_args(&format!("{d},u=uEst,y=yEst"), "arx", &model));
    let scores = NARX.ok(&[
        "evaluate",
        "--model",
        model.to_str().unwrap(),
        "--data",
        &format!("{d},u=uVal,y=yVal"),
        "--skip",
        "50",
        "--steps",
        "1,free",
    ]);
    assert!(scores.contains("free-run RMS of y"), "{scores}");
}

#[test]
fn bad_input_is_one_clear_error_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m.json");
    let o = out.to_str().unwrap();
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "u,y\n1,2\n2,3\n3,nan\n4,5\n").unwrap();
    let b = bad.to_str().unwrap();
    let short = dir.path().join("short.csv");
    std::fs::write(&short, "u,y\n1,2\n2,3\n").unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["--train".into(), b.to_string()],
            "bad.csv:4:2: column `y`: `nan` is not finite",
        ),
        (vec!["--train".into(), format!("{b},y=z")], "no column `z`"),
        (
            vec!["--train".into(), format!("{b},q=1")],
            "`q` is no channel",
        ),
        (
            vec!["--train".into(), format!("{}:0..99", short.display())],
            "outside the 2 data rows",
        ),
        (
            vec!["--train".into(), short.to_str().unwrap().into()],
            "not more than the largest lag 3",
        ),
        (
            vec![
                "--train".into(),
                b.to_string(),
                "--lags".into(),
                "u=0..2".into(),
            ],
            "lags `0..2`",
        ),
        (
            vec![
                "--train".into(),
                b.to_string(),
                "--functions".into(),
                "pow".into(),
            ],
            "unknown function `pow`",
        ),
        (
            vec![
                "--train".into(),
                b.to_string(),
                "--population".into(),
                u64::MAX.to_string(),
            ],
            "`population_size` is 18446744073709551615, expected at most 1000000",
        ),
        (
            vec![
                "--train".into(),
                b.to_string(),
                "--horizon".into(),
                u64::MAX.to_string(),
            ],
            "expected in 1..=10000000",
        ),
    ];
    // An output that is a data file is refused and the data stay as they were.
    let before = std::fs::read(&bad).unwrap();
    let e = NARX.fails(&narx_fit(b, &["--out", b]));
    assert!(e.contains("is one of the command's inputs"), "{e}");
    assert_eq!(before, std::fs::read(&bad).unwrap());
    for (extra, want) in cases {
        let mut args: Vec<&str> = vec!["fit", "--input", "u", "--output", "y", "--out", o];
        args.extend(extra.iter().map(String::as_str));
        let e = NARX.fails(&args);
        assert!(e.contains(want), "{args:?}: {e}");
        assert!(!out.exists(), "{args:?} wrote a model");
    }
}

/// `fit --method frols` writes a `frols` model file that evaluate, predict and export use
/// unchanged; its stored one-step MSE (the selection's least squares) is the predictor's
/// one-step error on the training rows, recomputed here from the `predict` CSV.
#[test]
fn a_frols_model_fits_scores_and_matches_its_least_squares() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("frols.json");
    let m = model.to_str().unwrap();
    let d = fixture("cascaded-tanks/dataBenchmark.csv");
    let d = d.to_str().unwrap();
    let train = format!("{d}:0..800,u=uEst,y=yEst");
    let fit = |threads: &str, out: &str, extra: &[&str]| {
        let mut args = [
            &["--threads", threads][..],
            &narx_fit(
                &train,
                &[
                    "--lags",
                    "u=1..3",
                    "--lags",
                    "y=1..2",
                    "--method",
                    "frols",
                    "--max-terms",
                    "12",
                    "--criterion",
                    "bic",
                    "--out",
                    out,
                ],
            ),
        ]
        .concat();
        args.extend_from_slice(extra);
        NARX.ok(&args)
    };
    let table = fit("2", m, &[]);
    // Degree 3 over u(k-1..3), y(k-1..2) and the constant: C(5 + 3, 3) = 56 candidates.
    assert!(table.contains("of 56 candidate terms kept"), "{table}");
    assert!(table.contains("stored y(k) ="), "{table}");
    let file = narx::NarxModelFile::load(&model).unwrap();
    assert_eq!(file.kind, narx::ModelKind::Frols);
    let stored = &file.models[0];
    // Every kept term is a gene, except the constant, which is the bias.
    let terms = stored.metrics["terms"] as usize;
    let genes = stored.model.genes().len();
    assert!((1..=12).contains(&terms), "{terms}");
    assert!(
        genes == terms || genes + 1 == terms,
        "{genes} genes, {terms} terms"
    );
    // The same file at one thread.
    let again = dir.path().join("again.json");
    fit("1", again.to_str().unwrap(), &[]);
    assert_eq!(
        std::fs::read_to_string(&model).unwrap(),
        std::fs::read_to_string(&again).unwrap()
    );
    // One-step predictions of the training rows reproduce the stored least-squares MSE.
    let pred = dir.path().join("pred.csv");
    NARX.ok(&[
        "predict",
        "--model",
        m,
        "--data",
        &train,
        "--steps",
        "1",
        "--out",
        pred.to_str().unwrap(),
    ]);
    let csv = std::fs::read_to_string(&pred).unwrap();
    let errors: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').skip(1).map(|x| x.parse().unwrap()).collect();
            v[0] - v[1]
        })
        .collect();
    assert_eq!(errors.len(), 800 - 3);
    let mse = errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64;
    let ls = stored.metrics["one_step_mse"];
    assert!(
        (mse - ls).abs() <= 1e-9 * ls,
        "predictor {mse} vs selection {ls}"
    );
    // A working model of the held-out measurements (the output spans about 2 V).
    let test = format!("{d},u=uVal,y=yVal");
    let scores = NARX.ok(&["evaluate", "--model", m, "--data", &test, "--skip", "50"]);
    let rms: f64 = scores
        .lines()
        .find_map(|l| l.strip_prefix("free-run RMS of y after 50 samples: "))
        .expect(&scores)
        .parse()
        .unwrap();
    assert!(rms.is_finite() && rms < 1.5, "{scores}");
    let eq = NARX.ok(&["export", "--model", m]);
    assert!(eq.contains("y(k) = "), "{eq}");
    // The polish never raises the horizon cost it reports.
    let polished = dir.path().join("polished.json");
    let out = fit(
        "2",
        polished.to_str().unwrap(),
        &["--polish", "--horizon", "5"],
    );
    let line = out
        .lines()
        .find_map(|l| l.strip_prefix("polish: horizon cost "))
        .expect(&out);
    let (before, after) = line.split_once(" -> ").unwrap();
    let (before, after): (f64, f64) = (before.parse().unwrap(), after.parse().unwrap());
    assert!(after <= before && after.is_finite(), "{line}");
}

#[test]
fn frols_settings_are_checked_and_refused_for_other_methods() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m.json");
    let o = out.to_str().unwrap();
    let d = fixture("cascaded-tanks/dataBenchmark.csv");
    let train = format!("{},u=uEst,y=yEst", d.to_str().unwrap());
    let cases: [(&[&str], &str); 9] = [
        (&["--method", "frols", "--degree", "0"], "degree = 0"),
        (&["--method", "frols", "--max-terms", "0"], "max_terms"),
        (
            &["--degree", "2"],
            "need --method frols or --frols-candidate",
        ),
        (
            &["--method", "arx", "--polish"],
            "--polish needs --method frols",
        ),
        (&["--polish"], "--polish needs --method frols"),
        (
            &["--frols-hybrids", "1"],
            "--frols-hybrids 1 needs --frols-candidate",
        ),
        (
            &["--method", "arx", "--frols-candidate"],
            "needs --method mggp",
        ),
        (
            &["--frols-candidate", "--frols-hybrids", "101"],
            "expected at most 100",
        ),
        (
            &["--polish-iterations", "100001"],
            "expected at most 100000",
        ),
    ];
    for (extra, want) in cases {
        let mut args = narx_fit(&train, &["--out", o]);
        args.extend_from_slice(extra);
        let e = NARX.fails(&args);
        assert!(e.contains(want), "{args:?}: {e}");
        assert!(!out.exists(), "{args:?} wrote a model");
    }
}

/// `--frols-candidate`: the FROLS model, polished on the free run like the front, competes in
/// the choice; with a tiny evolution it is the chosen model, and it is the model `--method
/// frols --polish` writes with the same objective and LM budget.
#[test]
fn the_frols_candidate_joins_the_front_of_a_generic_fit() {
    let dir = tempfile::tempdir().unwrap();
    let d = fixture("cascaded-tanks/dataBenchmark.csv");
    let train = format!("{}:0..1024,u=uEst,y=yEst", d.to_str().unwrap());
    let common = [
        "--lags",
        "u=1..5",
        "--lags",
        "y=1..2",
        "--objective",
        "free-run",
        "--choose",
        "free-run",
    ];
    let mggp = dir.path().join("mggp.json");
    let mut args = narx_fit(&train, &common);
    args.extend_from_slice(&[
        "--population",
        "12",
        "--generations",
        "2",
        "--frols-candidate",
        "--frols-hybrids",
        "1",
        "--out",
        mggp.to_str().unwrap(),
    ]);
    let printed = NARX.ok(&args);
    let frols = dir.path().join("frols.json");
    let mut args = narx_fit(&train, &common);
    args.extend_from_slice(&[
        "--method",
        "frols",
        "--polish",
        "--out",
        frols.to_str().unwrap(),
    ]);
    let polish = NARX.ok(&args);
    assert!(polish.contains("polish: horizon cost"), "{polish}");
    let read = |p: &std::path::Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    let (m, f) = (read(&mggp), read(&frols));
    assert_eq!(m["settings"]["frols_hybrids"], 1, "{}", m["settings"]);
    let genes = |v: &serde_json::Value| v["models"][0]["genes"].as_array().unwrap().len();
    // The chosen model has the FROLS model's terms (or more, a hybrid): no evolved member of
    // two generations of 12 comes near a 30-term polynomial on the free run.
    assert!(genes(&m) >= genes(&f), "{printed}");
    let test = format!("{},u=uVal,y=yVal", d.to_str().unwrap());
    let rms = |p: &std::path::Path| -> f64 {
        let out = NARX.ok(&[
            "evaluate",
            "--model",
            p.to_str().unwrap(),
            "--data",
            &test,
            "--skip",
            "50",
        ]);
        out.lines()
            .find_map(|l| l.strip_prefix("free-run RMS of y after 50 samples: "))
            .expect(&out)
            .parse()
            .unwrap()
    };
    let (rm, rf) = (rms(&mggp), rms(&frols));
    assert!(
        rm.is_finite() && rf.is_finite() && rf < 0.6,
        "MGGP {rm}, FROLS {rf}"
    );
}

/// The rows `k → predicted value` of a `narx predict` CSV of one output.
fn predicted(path: &std::path::Path) -> std::collections::BTreeMap<usize, f64> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[0].parse().unwrap(), f[2].parse().unwrap())
        })
        .collect()
}

/// `fit --ensemble-lags` identifies one model per lag set of the grid; the file's k-step
/// prediction is, sample by sample, the median of the predictions of the same fits made one
/// by one at those lags (k-step values do not depend on where the free run starts). Export
/// writes every member; a bad grid is one clear error and writes nothing.
#[test]
fn a_lag_grid_ensemble_predicts_the_median_of_its_members() {
    let dir = tempfile::tempdir().unwrap();
    let d = fixture("cascaded-tanks/dataBenchmark.csv");
    let d = d.to_str().unwrap();
    let train = format!("{d}:0..800,u=uEst,y=yEst");
    let test = format!("{d},u=uVal,y=yVal");
    let frols = |lags_u: &str, lags_y: &str, out: &std::path::Path, extra: &[&str]| {
        let mut args = narx_fit(
            &train,
            &[
                "--lags",
                lags_u,
                "--lags",
                lags_y,
                "--method",
                "frols",
                "--degree",
                "2",
                "--max-terms",
                "8",
                "--out",
                out.to_str().unwrap(),
            ],
        );
        args.extend_from_slice(extra);
        NARX.ok(&args)
    };
    let model = dir.path().join("ensemble.json");
    let grid = ["--ensemble-lags", "u=2..3", "--ensemble-lags", "y=1..2"];
    let table = frols("u=1..3", "y=1..2", &model, &grid);
    assert!(
        table.contains("ensemble member 4 of 4: lags u [1, 2, 3], y [1, 2]"),
        "{table}"
    );
    assert!(
        table.contains("ensemble of 4 members: training free-run RMS of y"),
        "{table}"
    );
    let file = narx::NarxModelFile::load(&model).unwrap();
    assert_eq!(file.members.len(), 3);
    assert_eq!(file.spec.inputs()[0].lags, vec![1, 2, 3]);
    let predict = |model: &std::path::Path, out: &std::path::Path| {
        NARX.ok(&[
            "predict",
            "--model",
            model.to_str().unwrap(),
            "--data",
            &test,
            "--steps",
            "5",
            "--out",
            out.to_str().unwrap(),
        ]);
        predicted(out)
    };
    let ensemble = predict(&model, &dir.path().join("ensemble.csv"));
    let mut singles = Vec::new();
    for (i, (u, y)) in [
        ("u=1..2", "y=1..1"),
        ("u=1..2", "y=1..2"),
        ("u=1..3", "y=1..1"),
        ("u=1..3", "y=1..2"),
    ]
    .into_iter()
    .enumerate()
    {
        let m = dir.path().join(format!("m{i}.json"));
        frols(u, y, &m, &[]);
        singles.push(predict(&m, &dir.path().join(format!("m{i}.csv"))));
    }
    assert_eq!(ensemble.len(), 1024 - 3 - 4);
    for (k, v) in &ensemble {
        let mut at: Vec<f64> = singles.iter().map(|s| s[k]).collect();
        at.sort_by(f64::total_cmp);
        let median = 0.5 * (at[1] + at[2]);
        assert!(
            (v - median).abs() <= 1e-12 * median.abs().max(1.0),
            "k = {k}: {v} vs {median}"
        );
    }
    let m = model.to_str().unwrap();
    let text = NARX.ok(&["export", "--model", m]);
    assert!(text.starts_with("median ensemble of 4 members"), "{text}");
    assert!(text.contains("member 4 of 4:"), "{text}");
    let c = NARX.ok(&["export", "--model", m, "--format", "c"]);
    assert!(c.starts_with("/* median ensemble of 4 members"), "{c}");
    assert!(c.contains("narx_y_1(") && c.contains("narx_y_4("), "{c}");
    // Bad grids: nothing is written.
    let out = dir.path().join("bad.json");
    for (extra, want) in [
        (vec!["--ensemble-lags", "u=0..2"], "u=0..2 (3 lags)"),
        (vec!["--ensemble-lags", "u=2..9"], "u=2..9 (3 lags)"),
        (vec!["--ensemble-lags", "w=1..2"], "`w`"),
        (vec!["--ensemble-lags", "u=two"], "`two` is not a lag count"),
        (
            vec!["--ensemble-lags", "u=1", "--method", "arx"],
            "--ensemble-lags needs --method mggp or frols",
        ),
    ] {
        let mut args = narx_fit(
            &train,
            &["--lags", "u=1..3", "--out", out.to_str().unwrap()],
        );
        args.extend_from_slice(&extra);
        let e = NARX.fails(&args);
        assert!(e.contains(want), "{extra:?}: {e}");
        assert!(!out.exists());
    }
}

/// The Cascaded Tanks protocol (train on the whole estimation record, free run of the test
/// record scored after its 50-sample initialisation window): the 15-member median ensemble
/// of simulation-error FROLS models over `u(k-1..2..6)`, `y(k-1..1..3)` simulates the test
/// record below every published black-box figure (GRU 0.396 V), with nothing chosen on the
/// test record. Measured 0.3465 V; the single model at the largest lags gives 0.4025 V.
#[test]
fn the_cascaded_tanks_ensemble_is_below_the_published_black_box_figures() {
    let dir = tempfile::tempdir().unwrap();
    let d = fixture("cascaded-tanks/dataBenchmark.csv");
    let d = d.to_str().unwrap();
    let train = format!("{d}:0..1024,u=uEst,y=yEst");
    let test = format!("{d},u=uVal,y=yVal");
    let model = dir.path().join("ensemble.json");
    let m = model.to_str().unwrap();
    let fit = |extra: &[&str]| {
        let mut args = narx_fit(
            &train,
            &[
                "--method",
                "frols",
                "--score",
                "simulation",
                "--criterion",
                "aic",
                "--polish",
                "--objective",
                "free-run",
                "--lags",
                "u=1..6",
                "--lags",
                "y=1..3",
                "--ts",
                "4",
                "--out",
                m,
            ],
        );
        args.extend_from_slice(extra);
        NARX.ok(&args);
        let scores = NARX.ok(&["evaluate", "--model", m, "--data", &test, "--skip", "50"]);
        scores
            .lines()
            .find_map(|l| l.strip_prefix("free-run RMS of y after 50 samples: "))
            .expect(&scores)
            .parse::<f64>()
            .unwrap()
    };
    let single = fit(&[]);
    let ensemble = fit(&["--ensemble-lags", "u=2..6", "--ensemble-lags", "y=1..3"]);
    assert!(ensemble < 0.39, "ensemble {ensemble} V");
    assert!(
        ensemble < single,
        "ensemble {ensemble} V, single {single} V"
    );
}

/// One layering rule for both command lines: the defaults, the settings file over them, the
/// flags given over both. The model file records the settings the fit ran with.
#[test]
fn flags_are_layered_over_the_settings_file_over_the_defaults() {
    let dir = tempfile::tempdir().unwrap();
    let train = crate::util::sine_data(dir.path(), "train.csv", 80, 1.0);
    let settings = dir.path().join("s.json");
    std::fs::write(
        &settings,
        r#"{"mggp": {"population_size": 50, "generations": 1}, "polish_iterations": 3}"#,
    )
    .unwrap();
    let out = dir.path().join("m.json");
    let train = train.to_str().unwrap();
    NARX.ok(&narx_fit(
        train,
        &[
            "--settings",
            settings.to_str().unwrap(),
            "--population",
            "12",
            "--horizon",
            "5",
            "--out",
            out.to_str().unwrap(),
        ],
    ));
    let file = narx::NarxModelFile::load(&out).unwrap();
    let s = &file.settings;
    // The flag over the file, the file over the default, the default where neither speaks.
    assert_eq!(s["mggp"]["population_size"], 12);
    assert_eq!(s["mggp"]["generations"], 1);
    assert_eq!(s["polish_iterations"], 3);
    assert_eq!(s["horizon"]["horizon"], 5);
    let defaults = mggp::narx::identify::IdentifyConfig::default();
    assert_eq!(file.seed(), Some(defaults.mggp.seed));
    assert_eq!(s["refine_per_generation"], defaults.refine_per_generation);
    assert_eq!(
        file.divergence_factor.to_bits(),
        defaults.horizon.divergence_factor.to_bits()
    );
}

/// The defaults docs/CLI.md gives in its table of `narx fit`'s options are the ones the
/// binary's help shows, which it reads from their one home (`IdentifyConfig::default()`).
#[test]
fn the_documented_defaults_are_the_binarys() {
    let help = NARX.ok(&["fit", "-h"]);
    let shown = |flag: &str| -> Option<String> {
        let entry: String = help
            .lines()
            .skip_while(|l| !l.trim_start().starts_with(&format!("{flag} ")))
            .take(2)
            .collect();
        let at = entry.find("[default: ")? + "[default: ".len();
        Some(entry[at..].split(']').next()?.to_string())
    };
    let docs = std::fs::read_to_string(crate::util::fixture("../docs/CLI.md")).unwrap();
    let table: Vec<&str> = docs
        .lines()
        .skip_while(|l| !l.starts_with("### Method, objective, choice"))
        .filter(|l| l.starts_with("| `--"))
        .take_while(|l| !l.is_empty())
        .collect();
    let mut checked = 0;
    for row in table {
        let cells: Vec<&str> = row.split(" | ").collect();
        let flags: Vec<&str> = cells[0]
            .trim_start_matches("| ")
            .split(", ")
            .map(|f| f.trim_matches('`').split(' ').next().unwrap())
            .collect();
        let defaults: Vec<&str> = cells[1].split(", ").map(|d| d.trim_matches('`')).collect();
        for (flag, documented) in flags.iter().zip(defaults) {
            if let Some(code) = shown(flag) {
                assert_eq!(
                    documented,
                    code.trim(),
                    "{flag}: docs/CLI.md says {documented}"
                );
                checked += 1;
            }
        }
    }
    assert!(checked >= 8, "only {checked} defaults compared");
}

/// `NAME=#K` picks a column by its 0-based index where the header names only the first
/// column of a block; an index beyond the header is one clear error.
#[test]
fn columns_are_picked_by_index() {
    let dir = tempfile::tempdir().unwrap();
    let mut text = String::from("\"u\",,\"y\",\n");
    let (mut y, mut y2) = (0.0f64, 0.0f64);
    for k in 0..200 {
        let (u, u2) = ((k as f64 * 0.7).sin(), (k as f64 * 0.3).cos());
        text += &format!("{u},{u2},{y},{y2}\n");
        y = 0.8 * y + 0.3 * u;
        y2 = 0.8 * y2 + 0.3 * u2;
    }
    let data = dir.path().join("block.csv");
    std::fs::write(&data, text).unwrap();
    let d = crate::util::s(&data);
    let model = dir.path().join("m.json");
    // The second realisation: input in unnamed column #1, output in column #3 (header "").
    NARX.ok(&narx_fit_args(&format!("{d},u=#1,y=#3"), "arx", &model));
    let scores = NARX.ok(&[
        "evaluate",
        "--model",
        crate::util::s(&model),
        "--data",
        &format!("{d},u=#1,y=#3"),
        "--steps",
        "free",
    ]);
    let rms: f64 = scores
        .lines()
        .find_map(|l| l.strip_prefix("free-run RMS of y after 0 samples: "))
        .expect(&scores)
        .parse()
        .unwrap();
    assert!(rms < 1e-9, "{scores}");
    NARX.fails_with(
        &narx_fit_args(&format!("{d},u=#1,y=#4"), "arx", &model),
        "column #4 is out of range: the header has 4 columns, #0 to #3",
    );
    NARX.fails_with(
        &narx_fit_args(&format!("{d},u=#x,y=#3"), "arx", &model),
        "expected #K with K a 0-based column index",
    );
}

/// `--preset free-run` is the documented free-run recipe's flags: the same model file.
#[test]
fn the_free_run_preset_is_the_documented_recipe() {
    let dir = tempfile::tempdir().unwrap();
    let d = fixture("cascaded-tanks/dataBenchmark.csv");
    let train = format!("{}:0..400,u=uEst,y=yEst", crate::util::s(&d));
    let (a, b) = (dir.path().join("a.json"), dir.path().join("b.json"));
    let budget = [
        "--population",
        "16",
        "--generations",
        "2",
        "--lags",
        "u=1..3",
    ];
    let mut preset = vec!["--preset", "free-run", "--out", crate::util::s(&a)];
    preset.extend(budget);
    NARX.ok(&narx_fit(&train, &preset));
    let mut flags = vec![
        "--functions",
        "add,sub,mul,aq,sqrt",
        "--objective",
        "free-run",
        "--choose",
        "free-run",
        "--frols-candidate",
        "--out",
        crate::util::s(&b),
    ];
    flags.extend(budget);
    NARX.ok(&narx_fit(&train, &flags));
    assert_eq!(
        std::fs::read_to_string(&a).unwrap(),
        std::fs::read_to_string(&b).unwrap()
    );
    NARX.fails_with(
        &narx_fit(
            &train,
            &[
                "--preset",
                "free-run",
                "--method",
                "arx",
                "--out",
                crate::util::s(&a),
            ],
        ),
        "--preset needs --method mggp",
    );
}
