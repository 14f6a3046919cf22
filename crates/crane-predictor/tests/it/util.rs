//! What the command-line tests share: running the built `crane-predictor` binary, and tiny
//! data written for it.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A built binary of this crate.
#[derive(Clone, Copy)]
pub struct Bin(&'static str);

/// The `crane-predictor` binary.
pub const CRANE: Bin = Bin(env!("CARGO_BIN_EXE_crane-predictor"));

impl Bin {
    /// The binary as a command, logging warnings only (whatever `RUST_LOG` the tests see).
    pub fn command(self) -> Command {
        let mut c = Command::new(self.0);
        c.env("RUST_LOG", "warn");
        c
    }

    /// Runs it with `args`.
    pub fn run(self, args: &[&str]) -> Output {
        self.command().args(args).output().expect("the binary runs")
    }

    /// Runs it with `args` in the folder `dir`.
    pub fn run_in(self, dir: &Path, args: &[&str]) -> Output {
        self.command()
            .args(args)
            .current_dir(dir)
            .output()
            .expect("the binary runs")
    }

    /// Runs it and expects success; its standard output.
    #[track_caller]
    pub fn ok(self, args: &[&str]) -> String {
        let o = self.run(args);
        assert!(
            o.status.success(),
            "{args:?} failed:\n{}",
            String::from_utf8_lossy(&o.stderr)
        );
        String::from_utf8(o.stdout).unwrap()
    }

    /// Runs it and expects a failure with an error; its standard error.
    #[track_caller]
    pub fn fails(self, args: &[&str]) -> String {
        let o = self.run(args);
        assert!(!o.status.success(), "{args:?} should fail");
        let err = String::from_utf8(o.stderr).unwrap();
        assert!(err.starts_with("error"), "{err}");
        err
    }

    /// Fails with one clear error (no panic) whose text contains `needle`.
    #[track_caller]
    pub fn fails_with(self, args: &[&str], needle: &str) {
        let e = self.fails(args);
        assert!(e.contains(needle), "{args:?}: expected {needle:?} in\n{e}");
        assert!(!e.contains("panicked"), "{e}");
    }
}

/// Expects a finished run to have succeeded; its standard error.
#[track_caller]
pub fn ok_stderr(o: Output) -> String {
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{e}");
    e
}

/// A path as an argument (the tests' paths are UTF-8).
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A file or folder of the workspace's `fixtures/`.
pub fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures")
        .join(name)
}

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
