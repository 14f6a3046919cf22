//! `narx predict`: the k-step-ahead (or free-run) prediction of data as CSV.

use std::path::PathBuf;

use anyhow::Result;
use narx::cli::parse_steps;
use narx::{DataArg, check_output, write_atomic};

/// The arguments of `narx predict`.
#[derive(clap::Args)]
pub struct Args {
    /// Model file.
    #[arg(long)]
    model: PathBuf,
    /// The data to predict.
    #[arg(long, value_name = "DATA")]
    data: String,
    /// Steps ahead, or `free` for the free run.
    #[arg(long, default_value = "free")]
    steps: String,
    /// CSV file to write.
    #[arg(long)]
    out: PathBuf,
}

/// Checks every flag, and the output against the inputs, before a file is read; writes the
/// prediction and says on standard error where it diverged.
pub fn exec(args: Args) -> Result<()> {
    let k = parse_steps(&args.steps)?;
    let data = DataArg::parse(&args.data)?;
    check_output(
        "--out",
        &args.out,
        &[("--model", &args.model), ("--data", data.path.as_path())],
    )?;
    let file = super::load_model(&args.model)?;
    let run = data.load(&file.spec)?;
    let prediction = narx::predict(&file, &run, k)?;
    write_atomic(&args.out, &prediction.csv)?;
    // A diverged prediction is NaN in the file; say so rather than leave it to be found.
    let what = k.map_or("free-run".to_string(), |k| format!("{k}-step"));
    for d in &prediction.diverged {
        eprintln!(
            "warning: {}: the {what} prediction of {} diverged at {} of {} samples (first at \
             k = {}); they are NaN or inf in {}",
            run.name,
            file.spec.outputs()[d.output].name,
            d.samples,
            d.of,
            d.first,
            args.out.display()
        );
    }
    super::note_without_bounds(&args.model, &file);
    eprintln!("wrote {}", args.out.display());
    Ok(())
}
