//! The `crane-predictor` command-line tool: simulate or import crane runs, fit prediction
//! models, predict, evaluate and export them (see `docs/CLI.md`).
//!
//! Each subcommand is a file of `commands/` with its clap arguments and an `exec` that
//! parses, calls the library (`crane_predictor::fit`, `crane_predictor::score`, the import
//! and export functions) and prints; what it shares with `narx` is `narx::cli`.

mod commands;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "crane-predictor",
    version,
    about = "Identify overhead-crane prediction models by multi-gene genetic programming"
)]
struct Cli {
    #[command(flatten)]
    threads: narx::cli::Threads,
    /// Log more (default: info; -v: debug, -vv: trace); RUST_LOG overrides.
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    verbose: u8,
    #[command(subcommand)]
    command: Command,
}

// Parsed once per process: the size of the largest variant does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
enum Command {
    /// Simulate a paper plan into a data set directory.
    Simulate(commands::simulate::Args),
    /// Convert a raw stand (PLC/encoder) log into a run file.
    StandImport(commands::stand_import::Args),
    /// Convert a plain CSV with a header (columns t,u,x,alpha by default) into a run file.
    Import(commands::import::Args),
    /// Fit models on the training runs of a data set.
    Fit(commands::fit::Args),
    /// Write the k-step-ahead prediction of a run as CSV.
    Predict(commands::predict::Args),
    /// The k-step-ahead metrics table on the test runs of a data set.
    Evaluate(commands::evaluate::Args),
    /// Export a model as equations or code.
    Export(commands::export::Args),
}

fn main() {
    let cli = Cli::parse();
    let level = match cli.verbose {
        0 => "info",
        1 => "debug",
        _ => "trace",
    };
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(level));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .init();
    let result = cli.threads.init().and_then(|()| match cli.command {
        Command::Simulate(args) => commands::simulate::exec(args),
        Command::StandImport(args) => commands::stand_import::exec(args),
        Command::Import(args) => commands::import::exec(args),
        Command::Fit(args) => commands::fit::exec(args),
        Command::Predict(args) => commands::predict::exec(args),
        Command::Evaluate(args) => commands::evaluate::exec(args),
        Command::Export(args) => commands::export::exec(args),
    });
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
