//! `cargo xtask`: project automation that needs nothing but cargo.
//!
//! Commands:
//! - `reproduce`: rebuild the paper's tables and figures from the built-in plans
//!   (`--quick`, `--seed N`, `--out DIR`, `--only sim|stand`, `--threads N`).
//! - `study cascaded-tanks`: the Cascaded Tanks benchmark through the library's pipeline,
//!   writing its bench record (`--quick`, `--seeds 1,2,3`, `--out DIR`).
//! - `ci`: runs `.ci/run` (format, clippy, docs, tests, a quick reproduction).

mod paper;
mod plot;
mod reproduce;
mod study;

use std::process::{Command, ExitCode};

use anyhow::{Context, Result, bail};

/// `cargo xtask ci`: runs `.ci/run` itself, so the two cannot drift apart.
struct Ci;

impl Ci {
    fn run(&self) -> Result<()> {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .parent()
            .context("xtask lives in the workspace")?;
        let script = root.join(".ci/run");
        eprintln!("xtask ci: bash {}", script.display());
        let status = Command::new("bash")
            .arg(&script)
            .current_dir(root)
            .status()
            .context("cannot start bash")?;
        if !status.success() {
            bail!(".ci/run failed ({status})");
        }
        Ok(())
    }
}

const USAGE: &str = "usage: cargo xtask <command>\n\ncommands:\n  reproduce  rebuild the paper's tables and figures (see `cargo xtask reproduce --help`)\n  study      a benchmark study that writes its bench record (`study cascaded-tanks`)\n  ci         run .ci/run (fmt, clippy, docs, tests, quick reproduction)";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("reproduce") if args[1..].iter().any(|a| a == "-h" || a == "--help") => {
            println!("{}", reproduce::USAGE);
            return ExitCode::SUCCESS;
        }
        Some("reproduce") => reproduce::Reproduce::parse(&args[1..]).and_then(|r| r.run()),
        Some("study") if args[1..].iter().any(|a| a == "-h" || a == "--help") => {
            println!("{}", study::USAGE);
            return ExitCode::SUCCESS;
        }
        Some("study") => study::Study::parse(&args[1..]).and_then(|s| s.run()),
        Some("ci") => Ci.run(),
        Some("-h" | "--help") => {
            println!("{USAGE}");
            return ExitCode::SUCCESS;
        }
        Some(other) => {
            eprintln!("xtask: unknown command `{other}`\n\n{USAGE}");
            return ExitCode::from(2);
        }
        None => {
            eprintln!("{USAGE}");
            return ExitCode::from(2);
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: {e:#}");
            ExitCode::FAILURE
        }
    }
}
