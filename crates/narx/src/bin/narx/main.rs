//! The `narx` command-line tool: identify, evaluate, predict and export symbolic NARX models
//! of any system from plain CSV input/output data (see `docs/CLI.md`).
//!
//! Each subcommand is a file of `commands/` with its clap arguments and an `exec` that
//! parses, calls the library (`narx::fit`, `narx::evaluate`, `narx::predict`,
//! `narx::cli::export_file`) and prints; `flags.rs` reads what the `fit` flags mean.

mod commands;
mod flags;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "narx",
    version,
    about = "Identify symbolic NARX models of any system from CSV input/output data by \
             multi-gene genetic programming",
    long_about = "Identify symbolic NARX models of any system from CSV input/output data by \
                  multi-gene genetic programming.\n\nA data argument (DATA) is \
                  `FILE[:A..B][,NAME=COLUMN|NAME=VALUE ...]`: a CSV file with a header, \
                  optionally only its data rows A..B (0-based, end exclusive), with channel NAME \
                  read from COLUMN (default: the column named like the channel) and run constant \
                  NAME set to VALUE. Example: `--train tanks.csv:0..800,u=uEst,y=yEst`."
)]
struct Cli {
    #[command(flatten)]
    threads: narx::cli::Threads,
    #[command(subcommand)]
    command: Command,
}

// Parsed once per process: the size of the largest variant does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
enum Command {
    /// Identify one model per output from training (and validation) data.
    Fit(commands::fit::Args),
    /// Metrics of a model on data: k-step-ahead and free-run (simulation).
    Evaluate(commands::evaluate::Args),
    /// Write the k-step-ahead (or free-run) prediction of data as CSV.
    Predict(commands::predict::Args),
    /// Residual tests of a model on data: the one-step residuals' correlations with
    /// themselves and the inputs (linear and Billings' nonlinear tests), which pass.
    Resid(commands::resid::Args),
    /// Print a model's equations, or its one-step function as C, Rust or Structured Text.
    Export(commands::export::Args),
}

fn main() {
    let cli = Cli::parse();
    let result = cli.threads.init().and_then(|()| match cli.command {
        Command::Fit(args) => commands::fit::exec(args),
        Command::Evaluate(args) => commands::evaluate::exec(args),
        Command::Predict(args) => commands::predict::exec(args),
        Command::Resid(args) => commands::resid::exec(args),
        Command::Export(args) => commands::export::exec(args),
    });
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
