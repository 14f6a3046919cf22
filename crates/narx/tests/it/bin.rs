//! What the test binaries of `narx` and `crane-predictor` share: running a built binary, and
//! a model file made an older version (`crane-predictor`'s `tests/it/main.rs` includes this
//! file by path; a test binary runs only its own crate's binaries, so each names its binary
//! with [`Bin::new`]).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A built binary of the crate under test.
#[derive(Clone, Copy)]
pub struct Bin(&'static str);

impl Bin {
    /// The binary at `path` (`env!("CARGO_BIN_EXE_…")`).
    pub const fn new(path: &'static str) -> Bin {
        Bin(path)
    }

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
    // `narx`'s tests have their own, which also bounds the error's length.
    #[allow(dead_code)]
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

/// The JSON of `text` as a version-1 file: no `divergence_bounds` (nor the later
/// `divergence_factor`, nor any model's `origin`), version 1.
pub fn as_version_1(text: &str) -> String {
    let mut v: serde_json::Value = serde_json::from_str(text).unwrap();
    v.as_object_mut().unwrap().remove("divergence_bounds");
    v.as_object_mut().unwrap().remove("divergence_factor");
    if let Some(models) = v["models"].as_array_mut() {
        for m in models {
            m.as_object_mut().unwrap().remove("origin");
        }
    }
    if let Some(members) = v.get_mut("members").and_then(|m| m.as_array_mut()) {
        for m in members
            .iter_mut()
            .filter_map(|m| m.as_array_mut())
            .flatten()
        {
            m.as_object_mut().unwrap().remove("origin");
        }
    }
    v["version"] = 1.into();
    serde_json::to_string_pretty(&v).unwrap()
}
