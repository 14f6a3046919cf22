//! What the two command lines, `narx` and `crane-predictor`, do alike, in one place: the
//! worker threads, the limits of every number a flag gives, the export formats, reading a
//! model file so that every error names it, the front table and the FROLS flags.
//!
//! Both binaries are thin: each subcommand is a file (`commands/<name>.rs`) with its clap
//! arguments and an `exec` that parses, calls the library and prints. What they share is
//! this module; what they compute is library code (`narx::fit`, [`crate::evaluate`],
//! [`crate::predict`], and `crane-predictor`'s own functions).

mod export;
mod frols;
mod table;

pub use export::{ExportFormat, export_file};
pub use frols::{CriterionArg, FrolsFlags, MAX_TERMS, ScoreArg};
pub use table::{
    ColorChoice, Column, TABLE_WIDTH, TableStyle, cut, front_table, short_equation, stored_lines,
};

use std::path::Path;

use anyhow::{Context as _, Result, bail};

/// The most worker threads `--threads` starts: rayon starts every thread up front, and
/// 2^64 − 1 of them would never finish starting. Results do not depend on the number.
pub const MAX_THREADS: usize = 1024;

/// The largest number of steps ahead (`--steps`), horizon (`--horizon`) and skipped samples
/// (`--skip`): the pipeline's own limit on the horizon, so lags plus steps never overflow.
pub const MAX_STEPS: usize = mggp::narx::identify::MAX_HORIZON;

/// At most this many characters of a flag's text are quoted in an error.
pub const QUOTED_CHARS: usize = 40;

/// `--threads N`, a global flag of both command lines.
#[derive(Clone, Copy, Debug, Default, clap::Args)]
pub struct Threads {
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, global = true)]
    pub threads: Option<usize>,
}

impl Threads {
    /// Starts the global thread pool with the threads asked for (the default pool when none).
    ///
    /// # Errors
    /// A number outside `1..=`[`MAX_THREADS`], naming the flag, or a pool that cannot start.
    pub fn init(self) -> Result<()> {
        if let Some(n) = self.threads {
            if n == 0 || n > MAX_THREADS {
                bail!("--threads {n}: expected 1..{MAX_THREADS} threads");
            }
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build_global()
                .context("setting up the thread pool")?;
        }
        Ok(())
    }
}

/// A flag's help that ends in its default, `HELP [default: VALUE]`, the default read from its
/// one home (a configuration's `Default`), so the help never states another value than the
/// code uses. For flags whose value is `None` when not given (the flags layered over a
/// settings file), which clap's own `default_value` cannot describe.
///
/// # Examples
/// ```
/// let d = mggp::MggpConfig::default();
/// assert_eq!(narx::cli::with_default("Generations", d.generations), "Generations [default: 100]");
/// ```
pub fn with_default(help: &str, default: impl std::fmt::Display) -> String {
    format!("{help} [default: {default}]")
}

/// At most [`QUOTED_CHARS`] characters of a flag's text, the cut marked with `…`.
///
/// # Examples
/// ```
/// assert_eq!(narx::cli::short("free"), "free");
/// assert_eq!(narx::cli::short(&"q".repeat(100)).chars().count(), 41);
/// ```
pub fn short(text: &str) -> String {
    let mut s: String = text.chars().take(QUOTED_CHARS).collect();
    if text.chars().nth(QUOTED_CHARS).is_some() {
        s.push('…');
    }
    s
}

/// `value` of `flag` is at most `max`, a documented limit.
///
/// # Errors
/// `FLAG VALUE: expected at most MAX`.
pub fn check_at_most(flag: &str, value: usize, max: usize) -> Result<()> {
    if value > max {
        bail!("{flag} {value}: expected at most {max}");
    }
    Ok(())
}

/// A number of steps ahead of `flag`: 1 to [`MAX_STEPS`].
///
/// # Errors
/// 0 or more than [`MAX_STEPS`], naming the flag.
pub fn check_steps(flag: &str, steps: usize) -> Result<()> {
    if steps == 0 {
        bail!("{flag} 0: expected at least 1 step ahead");
    }
    check_at_most(flag, steps, MAX_STEPS)
}

/// `--steps` of `narx`: `free` (the free run, `None`) or a number of steps ahead in
/// `1..=`[`MAX_STEPS`].
///
/// # Errors
/// Anything else, quoted short.
///
/// # Examples
/// ```
/// use narx::cli::parse_steps;
/// assert_eq!(parse_steps("free").unwrap(), None);
/// assert_eq!(parse_steps(" 10 ").unwrap(), Some(10));
/// assert!(parse_steps("0").is_err() && parse_steps("Free").is_err());
/// ```
pub fn parse_steps(text: &str) -> Result<Option<usize>> {
    let t = text.trim();
    if t == "free" {
        return Ok(None);
    }
    let shown = short(t);
    t.parse::<usize>()
        .ok()
        .filter(|k| (1..=MAX_STEPS).contains(k))
        .map(Some)
        .with_context(|| format!("--steps {shown}: expected 1..={MAX_STEPS} steps ahead or `free`"))
}

/// An error that may or may not name the file it is about: the errors of loading a model
/// file (this crate's and `crane-predictor`'s).
pub trait NamesFile: std::error::Error + Send + Sync + 'static {
    /// Whether the message already names the file (an error about a field or the version
    /// carries no path of its own).
    fn names_file(&self) -> bool;
}

impl NamesFile for crate::Error {
    fn names_file(&self) -> bool {
        crate::Error::names_file(self)
    }
}

/// Reads the model file `path` with `load`; every error names the file (the path is added
/// before an error that does not name it).
///
/// # Errors
/// `load`'s error, naming `path`.
pub fn load_model<T, E: NamesFile>(
    path: &Path,
    load: impl FnOnce(&Path) -> Result<T, E>,
) -> Result<T> {
    load(path).map_err(|e| {
        if e.names_file() {
            e.into()
        } else {
            anyhow::Error::new(e).context(path.display().to_string())
        }
    })
}

/// Says on standard error that the model file `path` has no divergence bounds (a
/// format-version-1 file), so its predictions are judged against the range of each run
/// predicted.
pub fn note_without_bounds(path: &Path) {
    eprintln!(
        "note: {} has no divergence bounds (a format-version-1 file): a prediction is judged \
         against {} times the range of the run it predicts, not of the training runs; fit \
         again to store them",
        path.display(),
        mggp::narx::DEFAULT_DIVERGENCE_FACTOR
    );
}

/// Names the runs too short for lags up to `lags` and a horizon of `horizon` (they give no
/// start of the horizon objective): a warning on standard error for each set with some
/// (ending in `unused`, what the tool does with them), and an error when every run of a set
/// is too short. `sets` are (what, runs) with each run as (its name as the message shows it,
/// its number of samples), e.g. `("training", ...)`; a set without runs is no error.
///
/// # Errors
/// When every run of a set with runs is too short: the set, the lags, the horizon, the
/// samples needed and (at most five of) the runs' names.
pub fn check_run_lengths(
    sets: &[(&str, Vec<(String, usize)>)],
    lags: usize,
    horizon: usize,
    unused: &str,
) -> Result<()> {
    let needed = lags.saturating_add(horizon);
    for (what, runs) in sets {
        let short: Vec<&(String, usize)> = runs.iter().filter(|r| r.1 < needed).collect();
        if short.is_empty() {
            continue;
        }
        let names = listed(
            short
                .iter()
                .map(|(name, len)| format!("{name} ({len} samples)")),
        );
        if short.len() == runs.len() {
            bail!(
                "every {what} run is too short for lags up to {lags} and a horizon of \
                 {horizon} (at least {needed} samples needed): {names}"
            );
        }
        eprintln!(
            "warning: {} {what} run(s) too short for lags up to {lags} and a horizon of \
             {horizon} (at least {needed} samples) {unused}: {names}",
            short.len()
        );
    }
    Ok(())
}

/// At most five of `items`, comma-separated, then `and N more`: a message stays short
/// whatever the data.
///
/// # Examples
/// ```
/// let s = narx::cli::listed((1..8).map(|i| i.to_string()));
/// assert_eq!(s, "1, 2, 3, 4, 5 and 2 more");
/// ```
pub fn listed(items: impl ExactSizeIterator<Item = String>) -> String {
    const SHOWN: usize = 5;
    let n = items.len();
    let mut s = items.take(SHOWN).collect::<Vec<_>>().join(", ");
    if n > SHOWN {
        s += &format!(" and {} more", n - SHOWN);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn runs(lens: &[usize]) -> Vec<(String, usize)> {
        lens.iter()
            .enumerate()
            .map(|(i, &n)| (format!("r{i}"), n))
            .collect()
    }

    #[test]
    fn every_short_run_of_a_set_is_an_error_naming_at_most_five() {
        let e = check_run_lengths(&[("training", runs(&[3; 7]))], 2, 3, "are not used")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "every training run is too short for lags up to 2 and a horizon of 3 (at least 5 \
             samples needed): r0 (3 samples), r1 (3 samples), r2 (3 samples), r3 (3 samples), \
             r4 (3 samples) and 2 more"
        );
    }

    #[test]
    fn some_short_runs_or_none_pass() {
        let sets = [("training", runs(&[4, 5, 100])), ("validation", runs(&[]))];
        check_run_lengths(&sets, 2, 3, "are not used").unwrap();
        // The sum saturates: no run is long enough, and the message says so.
        let e = check_run_lengths(&[("validation", runs(&[9]))], usize::MAX, 1, "x")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("every validation run"), "{e}");
        assert!(
            e.contains(&format!("at least {} samples", usize::MAX)),
            "{e}"
        );
    }

    #[test]
    fn steps_parse_and_are_bounded() {
        assert_eq!(parse_steps("free").unwrap(), None);
        assert_eq!(parse_steps(" 10 ").unwrap(), Some(10));
        assert_eq!(parse_steps("10000000").unwrap(), Some(MAX_STEPS));
        for bad in ["0", "10000001", "", "1.5", "-1", "Free", "1e3"] {
            let e = parse_steps(bad).unwrap_err().to_string();
            assert!(
                e.contains("expected 1..=10000000 steps ahead or `free`"),
                "{e}"
            );
        }
        assert!(check_steps("--steps", 0).is_err());
        assert!(check_steps("--steps", MAX_STEPS + 1).is_err());
        check_steps("--steps", MAX_STEPS).unwrap();
    }

    #[test]
    fn bad_thread_counts_are_refused_before_any_pool_starts() {
        for n in [0, MAX_THREADS + 1, usize::MAX] {
            let e = Threads { threads: Some(n) }.init().unwrap_err().to_string();
            assert_eq!(e, format!("--threads {n}: expected 1..1024 threads"));
        }
        Threads::default().init().unwrap();
    }
}
