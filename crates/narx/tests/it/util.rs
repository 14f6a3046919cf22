//! What the command-line tests share: running the built `narx` binary, and tiny data written
//! for it.

use std::path::{Path, PathBuf};

pub use crate::bin::{Bin, fixture, ok_stderr, s};

/// The `narx` binary.
pub const NARX: Bin = Bin::new(env!("CARGO_BIN_EXE_narx"));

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
