//! What the command-line tests share: running the built `narx` binary, and tiny data written
//! for it.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A built binary of this crate.
#[derive(Clone, Copy)]
pub struct Bin(&'static str);

/// The `narx` binary.
pub const NARX: Bin = Bin(env!("CARGO_BIN_EXE_narx"));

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

/// A data file `dir/name` of `n` rows, `y(k) = 0.8·y(k-1) + 0.3·u(k-1)` with a sine input
/// of amplitude `amplitude`.
pub fn sine_data(dir: &Path, name: &str, n: usize, amplitude: f64) -> PathBuf {
    let mut text = String::from("u,y\n");
    let mut y = 0.0f64;
    for k in 0..n {
        let u = amplitude * (k as f64 * 0.7).sin();
        text += &format!("{u},{y}\n");
        y = 0.8 * y + 0.3 * u;
    }
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// The arguments of a `narx fit` of `y` from `u` on `train`, then `rest`.
pub fn narx_fit<'a>(train: &'a str, rest: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec!["fit", "--input", "u", "--output", "y", "--train", train];
    args.extend_from_slice(rest);
    args
}

/// The arguments of a `narx fit` of `y` from `u` on `train` by `method` (`arx` or `frols`:
/// no evolution, fast), into `out`.
pub fn narx_fit_args<'a>(train: &'a str, method: &'a str, out: &'a Path) -> Vec<&'a str> {
    narx_fit(train, &["--method", method, "--out", s(out)])
}
