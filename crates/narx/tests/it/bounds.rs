//! Divergence bounds from the training data in the generic model file and the `narx`
//! command line: files round-trip them, version-1 files (without them) still load and fall
//! back to the run's own range, fits store the training runs' range, and
//! `predict`/`evaluate` report a divergence that the predicted run's own range would hide.

use std::path::Path;

use narx::{NARX_FORMAT_VERSION, NarxModelFile};

use crate::bin::as_version_1;
use crate::util::{NARX, narx_fit_args, ok_stderr, s, sine_data};

#[test]
fn narx_files_round_trip_their_bounds_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let train = sine_data(dir.path(), "train.csv", 80, 1.0);
    let m = dir.path().join("m.json");
    ok_stderr(NARX.run(&narx_fit_args(s(&train), "arx", &m)));
    let text = std::fs::read_to_string(&m).unwrap();
    assert!(
        text.contains(&format!("\"version\": {NARX_FORMAT_VERSION}")),
        "{text}"
    );
    let file = NarxModelFile::from_json(&text).unwrap();
    assert_eq!(file.to_json().unwrap(), text);
    let b = file.divergence_bounds.clone().unwrap();
    assert_eq!(file.predictor().unwrap().divergence_bounds(), Some(&b));
}

#[test]
fn version_1_files_load_without_bounds_and_predict_as_before() {
    let dir = tempfile::tempdir().unwrap();
    // The file the `narx` binary writes, made version 1, loads through the CLI and
    // predicts what the version-2 file predicts within the training range.
    let train = sine_data(dir.path(), "train.csv", 80, 1.0);
    let m2 = dir.path().join("m2.json");
    ok_stderr(NARX.run(&narx_fit_args(s(&train), "arx", &m2)));
    let m1 = dir.path().join("m1.json");
    std::fs::write(&m1, as_version_1(&std::fs::read_to_string(&m2).unwrap())).unwrap();
    assert!(
        NarxModelFile::load(&m1)
            .unwrap()
            .divergence_bounds
            .is_none()
    );
    let (p1, p2) = (dir.path().join("p1.csv"), dir.path().join("p2.csv"));
    let e1 = ok_stderr(NARX.run(&[
        "predict",
        "--model",
        s(&m1),
        "--data",
        s(&train),
        "--out",
        s(&p1),
    ]));
    assert!(
        e1.contains("has no divergence bounds (a format-version-1 file)"),
        "{e1}"
    );
    let e2 = ok_stderr(NARX.run(&[
        "predict",
        "--model",
        s(&m2),
        "--data",
        s(&train),
        "--out",
        s(&p2),
    ]));
    assert!(!e2.contains("no divergence bounds"), "{e2}");
    assert_eq!(
        std::fs::read_to_string(&p1).unwrap(),
        std::fs::read_to_string(&p2).unwrap()
    );
}

/// The `y` column of a file written by [`data`].
fn y_column(path: &Path) -> Vec<f64> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
        .collect()
}

#[test]
fn narx_fit_stores_the_training_range_and_evaluate_judges_by_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let train = sine_data(d, "train.csv", 120, 1.0);
    // The same system driven 100 times harder: the right model follows it out of the
    // training range, far beyond 10 training ranges.
    let test = sine_data(d, "test.csv", 120, 100.0);
    for method in ["arx", "frols"] {
        let m = d.join(format!("{method}.json"));
        ok_stderr(NARX.run(&narx_fit_args(s(&train), method, &m)));
        // The stored bounds are the training data's range, computed here independently.
        let y = y_column(&train);
        let lo = y.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = y.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let file = NarxModelFile::load(&m).unwrap();
        let b = file.divergence_bounds.clone().unwrap().outputs()[0];
        assert_eq!(
            b.midpoint.to_bits(),
            (0.5 * (lo + hi)).to_bits(),
            "{method}"
        );
        assert_eq!(
            b.half_range.to_bits(),
            (0.5 * (hi - lo)).to_bits(),
            "{method}"
        );

        // The file's bounds: the free run of the test data diverges, said on standard error.
        let o = NARX.run(&[
            "evaluate",
            "--model",
            s(&m),
            "--data",
            s(&test),
            "--steps",
            "free",
        ]);
        let e = ok_stderr(o);
        assert!(
            e.contains("the free-run prediction of y diverged (NaN or infinite) on 1 of 1 runs"),
            "{method}: {e}"
        );
        let p = d.join("p.csv");
        let e = ok_stderr(NARX.run(&[
            "predict",
            "--model",
            s(&m),
            "--data",
            s(&test),
            "--out",
            s(&p),
        ]));
        assert!(
            e.contains("the free-run prediction of y diverged at"),
            "{method}: {e}"
        );

        // The same models without bounds (a version-1 file): the test run's own range hides
        // it, every sample is scored.
        let old = d.join("old.json");
        std::fs::write(&old, as_version_1(&std::fs::read_to_string(&m).unwrap())).unwrap();
        let o = NARX.run(&[
            "evaluate",
            "--model",
            s(&old),
            "--data",
            s(&test),
            "--steps",
            "free",
        ]);
        let table = String::from_utf8_lossy(&o.stdout).into_owned();
        let e = ok_stderr(o);
        assert!(!e.contains("diverged"), "{method}: {e}");
        let row = table.lines().find(|l| l.starts_with(" free")).unwrap();
        assert!(row.ends_with(" 0"), "{method}: {table}");
    }
}
