//! `cargo xtask`: project automation that needs nothing but cargo.
//!
//! Commands:
//! - `reproduce`: rebuild the paper's tables and figures from the built-in plans
//!   (`--quick`, `--seed N`, `--out DIR`, `--only sim|stand`, `--threads N`).
//! - `ci`: the checks `.ci/run` performs (format, clippy, docs, tests), in the same order.

mod paper;
mod plot;
mod reproduce;

use std::process::{Command, ExitCode};

use anyhow::{Context, Result, bail};

/// `cargo xtask ci`: the same checks CI runs, stopping at the first failure.
struct Ci;

impl Ci {
    fn run(&self) -> Result<()> {
        let steps: [(&str, &[&str]); 4] = [
            ("format", &["fmt", "--all", "--", "--check"]),
            (
                "clippy",
                &[
                    "clippy",
                    "--workspace",
                    "--all-targets",
                    "--",
                    "-D",
                    "warnings",
                ],
            ),
            ("docs", &["doc", "--workspace", "--no-deps"]),
            ("tests", &["test", "--workspace"]),
        ];
        for (name, args) in steps {
            eprintln!("xtask ci: {name}: cargo {}", args.join(" "));
            let mut cmd = Command::new(cargo());
            cmd.args(args);
            if name == "docs" {
                cmd.env("RUSTDOCFLAGS", "-D warnings");
            }
            let status = cmd.status().context("cannot start cargo")?;
            if !status.success() {
                bail!("step {name} failed ({status})");
            }
        }
        Ok(())
    }
}

fn cargo() -> String {
    std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_string())
}

const USAGE: &str = "usage: cargo xtask <command>\n\ncommands:\n  reproduce  rebuild the paper's tables and figures (see `cargo xtask reproduce --help`)\n  ci         run the checks of .ci/run (fmt, clippy, docs, tests)";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("reproduce") if args[1..].iter().any(|a| a == "-h" || a == "--help") => {
            println!("{}", reproduce::USAGE);
            return ExitCode::SUCCESS;
        }
        Some("reproduce") => reproduce::Reproduce::parse(&args[1..]).and_then(|r| r.run()),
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
