//! What the command-line tests share: running the built `crane-predictor` binary, and tiny
//! data written for it.

use std::path::{Path, PathBuf};

pub use crate::bin::{Bin, fixture, ok_stderr, s};

/// The `crane-predictor` binary.
pub const CRANE: Bin = Bin::new(env!("CARGO_BIN_EXE_crane-predictor"));

/// The arguments of a `crane-predictor evaluate` of `model` on the data set `data`, `steps`
/// ahead.
pub fn evaluate_args<'a>(model: &'a Path, data: &'a Path, steps: &'a str) -> [&'a str; 7] {
    [
        "evaluate",
        "--model",
        s(model),
        "--data",
        s(data),
        "--steps",
        steps,
    ]
}

/// The arguments of a `crane-predictor predict` of `model` on the run file `run`, `steps`
/// ahead, into `out`.
pub fn predict_args<'a>(
    model: &'a Path,
    run: &'a Path,
    steps: &'a str,
    out: &'a Path,
) -> [&'a str; 9] {
    [
        "predict",
        "--model",
        s(model),
        "--run",
        s(run),
        "--steps",
        steps,
        "--out",
        s(out),
    ]
}

/// A small simulated data set (300 samples per run) in `dir/data`, and one of its test runs.
pub fn small_set(dir: &Path) -> (PathBuf, PathBuf) {
    let data = dir.join("data");
    CRANE.ok(&[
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

/// The training runs of the data set in `dir`.
pub fn training_runs(dir: &Path) -> Vec<crane_model::Run> {
    crane_model::DataSet::load(dir)
        .unwrap()
        .train()
        .cloned()
        .collect()
}

/// The arguments of a `crane-predictor fit` of `output` on `data` with a tiny budget (a
/// population of 12, one generation, a horizon of 5), into `out`.
pub fn tiny_fit_args<'a>(data: &'a Path, output: &'a str, out: &'a Path) -> Vec<&'a str> {
    vec![
        "fit",
        "--data",
        s(data),
        "--output",
        output,
        "--population",
        "12",
        "--generations",
        "1",
        "--horizon",
        "5",
        "--out",
        s(out),
    ]
}
