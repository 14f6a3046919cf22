//! A synthetic polynomial NARX record as CSV, for measuring `narx fit` at any length
//! (`docs/bench-records/2026-12-24-isa-independent-ls.md`): one input `u` and one output `y`,
//!
//! `y(k) = 0.5 y(k−1) − 0.2 y(k−2) + 0.1 y(k−3) + 0.4 u(k−1) + 0.2 u(k−2)·y(k−1)
//!         − 0.1 u(k−3)² + 0.05 e(k)`,
//!
//! with `u` uniform in `[−1, 1)` held for 1–8 samples (a random-step excitation) and `e`
//! uniform in `[−1, 1)`, both drawn from the workspace's ChaCha8 stream
//! `gp_core::rng::stream(2026, &[])`, so the same length gives the same file on every
//! machine. The terms use lags 1..3 of `u` and `y`, the regressors of
//! `narx fit --lags u=1..3 --lags y=1..3`.
//!
//! ```sh
//! cargo run --release -p benches --bin narx_record -- 1000000 > record.csv
//! ```

use std::io::{BufWriter, Write};

use gp_core::rng::stream;
use rand::RngExt;

fn main() -> std::io::Result<()> {
    let samples: usize = match std::env::args().nth(1).map(|a| a.parse()) {
        Some(Ok(n)) if n >= 4 => n,
        _ => {
            eprintln!("usage: narx_record SAMPLES (at least 4) > record.csv");
            std::process::exit(2);
        }
    };
    let mut rng = stream(2026, &[]);
    let mut u = vec![0.0f64; samples];
    let mut k = 0;
    while k < samples {
        let level: f64 = rng.random_range(-1.0..1.0);
        let hold = rng.random_range(1..=8usize);
        for v in u.iter_mut().skip(k).take(hold) {
            *v = level;
        }
        k += hold;
    }
    let mut y = vec![0.0f64; samples];
    for k in 3..samples {
        let e: f64 = rng.random_range(-1.0..1.0);
        y[k] = 0.5 * y[k - 1] - 0.2 * y[k - 2]
            + 0.1 * y[k - 3]
            + 0.4 * u[k - 1]
            + 0.2 * u[k - 2] * y[k - 1]
            - 0.1 * u[k - 3] * u[k - 3]
            + 0.05 * e;
    }
    let mut out = BufWriter::new(std::io::stdout().lock());
    writeln!(out, "u,y")?;
    for (a, b) in u.iter().zip(&y) {
        // `{}` prints the shortest representation that reads back to the same f64.
        writeln!(out, "{a},{b}")?;
    }
    out.flush()
}
