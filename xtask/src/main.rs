//! `cargo xtask`: project automation that needs nothing but cargo.
//!
//! Commands:
//! - `ci`: the checks `.ci/run` performs (format, clippy, docs, tests), in the same order.

use std::process::{Command, ExitCode};

/// One automation command.
trait Task {
    fn run(&self) -> Result<(), String>;
}

/// `cargo xtask ci`: the same checks CI runs, stopping at the first failure.
struct Ci;

impl Task for Ci {
    fn run(&self) -> Result<(), String> {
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
            let status = cmd
                .status()
                .map_err(|e| format!("cannot start cargo: {e}"))?;
            if !status.success() {
                return Err(format!("step {name} failed ({status})"));
            }
        }
        Ok(())
    }
}

fn cargo() -> String {
    std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_string())
}

const USAGE: &str = "usage: cargo xtask <command>\n\ncommands:\n  ci    run the checks of .ci/run (fmt, clippy, docs, tests)";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let task: Box<dyn Task> = match args.first().map(String::as_str) {
        Some("ci") => Box::new(Ci),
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
    match task.run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::FAILURE
        }
    }
}
