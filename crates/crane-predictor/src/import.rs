//! A plain crane CSV (`t,u,x,alpha` with a header) as a [`crane_model::Run`]: columns chosen
//! by name, the sample time read from the time column (checked uniform) or given, the rope
//! length and payload mass given (a plain CSV does not hold them).
//!
//! Cells are read by [`narx::read_columns`] (every cell checked, errors naming
//! `file:line:column`); on top of it the series must fit a run file (magnitude at most
//! [`crane_model::MAX_MAGNITUDE`]) and the time stamps must be evenly spaced.

use std::path::Path;

use crane_model::Run;

use crate::error::PredictorError;

/// The default relative tolerance of the time steps: 0.1 % of the sample time. Time stamps
/// printed with four or more significant digits of the step pass; a missing, repeated or
/// out-of-order sample (a step of 2·ts, 0 or negative) is refused by any tolerance below
/// [`MAX_TS_TOLERANCE`].
pub const DEFAULT_TS_TOLERANCE: f64 = 1e-3;

/// The largest accepted relative tolerance (exclusive): below one half, a step of 0 or of two
/// sample times always fails the check, whatever the other steps.
pub const MAX_TS_TOLERANCE: f64 = 0.5;

/// Significant digits the sample time read from a time column is rounded to: it removes the
/// binary noise of differencing decimal time stamps (`0.09999999999999999` becomes `0.1`)
/// and changes the value by at most 5e-13 relative, far below any clock's resolution.
pub const TS_DIGITS: usize = 12;

/// Where a run's sample time comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum SampleTime {
    /// From a time column in s: the mean step `(t_last − t_first) / (n − 1)` (rounded to
    /// [`TS_DIGITS`] significant digits), once every step is within `tolerance · ts_med` of
    /// the median step `ts_med` (the median, so that one bad step cannot move the
    /// reference).
    Column {
        /// Name of the time column.
        name: String,
        /// Relative tolerance of each step, `0 ≤ tolerance <` [`MAX_TS_TOLERANCE`].
        tolerance: f64,
    },
    /// Given in s (no time column is read).
    Fixed(f64),
}

/// How to read a plain CSV into a run: the column names and what the file does not hold.
#[derive(Clone, Debug, PartialEq)]
pub struct CsvImport {
    /// Run name (also its file stem): ASCII letters, digits, `.`, `_` and `-`.
    pub name: String,
    /// Rope length in m.
    pub l: f64,
    /// Payload mass in kg.
    pub m: f64,
    /// The sample time.
    pub sample_time: SampleTime,
    /// Column of the input `u`.
    pub u: String,
    /// Column of the trolley position `x` (m).
    pub x: String,
    /// Column of the sway angle `alpha` (rad).
    pub alpha: String,
}

impl CsvImport {
    /// Columns `t,u,x,alpha`, the sample time from `t` within [`DEFAULT_TS_TOLERANCE`].
    pub fn new(name: impl Into<String>, l: f64, m: f64) -> CsvImport {
        CsvImport {
            name: name.into(),
            l,
            m,
            sample_time: SampleTime::Column {
                name: "t".into(),
                tolerance: DEFAULT_TS_TOLERANCE,
            },
            u: "u".into(),
            x: "x".into(),
            alpha: "alpha".into(),
        }
    }
}

/// Reads the plain CSV file `path` into a run (not yet written: [`Run::save`] writes it
/// atomically).
///
/// The first time stamp is not stored: a run's sample `k` is at `k·ts`. Extra columns are
/// ignored; velocities are not read (the run has no `dx`, `dalpha`).
///
/// # Errors
/// [`PredictorError::InvalidSettings`] for `l`, `m`, a fixed sample time or a tolerance out of
/// range, or one column named for two series; the [`narx::read_columns`] errors; [`PredictorError::Csv`] naming the line and
/// column of a value beyond [`crane_model::MAX_MAGNITUDE`], of a time step off the sample
/// time, or a file with one data row and no fixed sample time; [`PredictorError::Crane`] for
/// a name that cannot be a file stem or a run longer than [`crane_model::MAX_SAMPLES`].
///
/// # Examples
/// ```
/// use crane_predictor::{CsvImport, import_csv};
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("log.csv");
/// std::fs::write(&path, "t,u,x,alpha\n5.0,1,0,0\n5.1,0.5,0.01,-0.002\n5.2,0,0.03,-0.004\n")
///     .unwrap();
/// let run = import_csv(&path, &CsvImport::new("log", 0.9, 10.0)).unwrap();
/// assert_eq!((run.ts, run.len(), run.alpha[2]), (0.1, 3, -0.004));
///
/// std::fs::write(&path, "t,u,x,alpha\n0,1,0,0\n0.1,0,0,0\n0.3,0,0,0\n0.4,0,0,0\n").unwrap();
/// let e = import_csv(&path, &CsvImport::new("log", 0.9, 10.0)).unwrap_err();
/// assert!(e.to_string().contains("log.csv:4:1: column `t`"), "{e}");
/// ```
pub fn import_csv(path: &Path, import: &CsvImport) -> Result<Run, PredictorError> {
    check_settings(import)?;
    let mut names = vec![import.u.as_str(), import.x.as_str(), import.alpha.as_str()];
    if let SampleTime::Column { name, .. } = &import.sample_time {
        names.push(name.as_str());
    }
    check_header(path, &names)?;
    let mut columns = narx::read_columns(path, &names, None)?.values;
    let csv_error = |name: &str, row: usize, message: String| {
        let (line, column) = locate(path, name, row);
        PredictorError::Csv {
            path: path.to_path_buf(),
            line,
            column,
            message,
        }
    };
    for (name, series) in names.iter().zip(&columns).take(3) {
        if let Some(row) = series
            .iter()
            .position(|v| v.abs() > crane_model::MAX_MAGNITUDE)
        {
            return Err(csv_error(
                name,
                row,
                format!(
                    "column `{name}`: {:e} exceeds the largest magnitude of a run file, {:e} \
                     (crane_model::MAX_MAGNITUDE)",
                    series[row],
                    crane_model::MAX_MAGNITUDE
                ),
            ));
        }
    }
    let ts = match &import.sample_time {
        SampleTime::Fixed(ts) => *ts,
        SampleTime::Column { name, tolerance } => {
            let t = columns.pop().expect("the time column was read last");
            sample_time(&t, *tolerance).map_err(|(row, message)| {
                csv_error(name, row, format!("column `{name}`: {message}"))
            })?
        }
    };
    let alpha = columns.pop().expect("three columns");
    let x = columns.pop().expect("three columns");
    let u = columns.pop().expect("three columns");
    let run = Run {
        name: import.name.clone(),
        ts,
        l: import.l,
        m: import.m,
        u,
        x,
        alpha,
        dx: None,
        dalpha: None,
    };
    run.validate()?;
    Ok(run)
}

/// A first line of numbers only (none of them a requested column name) is data, not the
/// required header: say so, rather than "no column `u`; the header has [\"0\", \"1.5\"]".
/// Other problems are left to [`narx::read_columns`].
fn check_header(path: &Path, names: &[&str]) -> Result<(), PredictorError> {
    use std::io::{BufRead as _, Read as _};
    let Ok(file) = std::fs::File::open(path) else {
        return Ok(());
    };
    // At most a few kB: a first line longer than that is no plain header of numbers anyway.
    let mut first = Vec::new();
    let _ = std::io::BufReader::new(file)
        .take(4096)
        .read_until(b'\n', &mut first);
    let first = String::from_utf8_lossy(&first);
    let fields: Vec<&str> = first.trim_end().split(',').map(str::trim).collect();
    // Columns may be named by numbers: then a numeric first line can be the header.
    let numeric = fields.iter().all(|f| f.parse::<f64>().is_ok())
        && !fields.iter().any(|f| names.contains(f));
    if numeric && !first.trim().is_empty() {
        return Err(PredictorError::Csv {
            path: path.to_path_buf(),
            line: 1,
            column: None,
            message: format!(
                "the first line holds numbers only: expected a header row naming the columns \
                 (`{}`)",
                names.join("`, `")
            ),
        });
    }
    Ok(())
}

fn check_settings(import: &CsvImport) -> Result<(), PredictorError> {
    let max = crane_model::MAX_MAGNITUDE;
    let mut checks = vec![
        ("rope length l (m)", import.l),
        ("payload mass m (kg)", import.m),
    ];
    if let SampleTime::Fixed(ts) = import.sample_time {
        checks.push(("sample time ts (s)", ts));
    }
    for (what, v) in checks {
        if !(v.is_finite() && v > 0.0 && v <= max) {
            return Err(PredictorError::InvalidSettings {
                reason: format!("{what} {v:e}: expected a finite number > 0 and at most {max:e}"),
            });
        }
    }
    // One column for two series is a slip (`--x-column u`), not a model of anything.
    let mut columns = vec![("u", &import.u), ("x", &import.x), ("alpha", &import.alpha)];
    if let SampleTime::Column { name, .. } = &import.sample_time {
        columns.push(("t", name));
    }
    for (i, (a, name)) in columns.iter().enumerate() {
        if let Some((b, _)) = columns[i + 1..].iter().find(|(_, n)| n == name) {
            return Err(PredictorError::InvalidSettings {
                reason: format!(
                    "{a} and {b} are both read from column `{name}`: expected a column of its \
                     own for each"
                ),
            });
        }
    }
    if let SampleTime::Column { tolerance, .. } = import.sample_time
        && !(0.0..MAX_TS_TOLERANCE).contains(&tolerance)
    {
        return Err(PredictorError::InvalidSettings {
            reason: format!(
                "time-step tolerance {tolerance:e}: expected a relative tolerance in \
                 [0, {MAX_TS_TOLERANCE})"
            ),
        });
    }
    Ok(())
}

/// The sample time of the time stamps `t` (see [`SampleTime::Column`]), or the 0-based data
/// row at fault and what is wrong.
fn sample_time(t: &[f64], tolerance: f64) -> Result<f64, (usize, String)> {
    if t.len() < 2 {
        return Err((
            0,
            "one data row: at least two time stamps are needed to read the sample time (give \
             the sample time instead)"
                .into(),
        ));
    }
    let steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let mut sorted = steps.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    for (i, &step) in steps.iter().enumerate() {
        // Also catches a median ≤ 0: no step is then within the tolerance of it.
        if !(median > 0.0 && (step - median).abs() <= tolerance * median) {
            let (row, before) = (i + 1, t[i]);
            let why = if step <= 0.0 {
                "the time stamps must increase: a repeated or out-of-order sample?".to_string()
            } else {
                format!(
                    "a missing sample or a jump? (relative tolerance {tolerance:e}; if the \
                     clock jitters, give a larger tolerance or the sample time)"
                )
            };
            return Err((
                row,
                format!(
                    "time {} is {} s after the previous row's {before}, expected the sample \
                     time {} s (the median step): {why}",
                    t[row],
                    six_digits(step),
                    six_digits(median)
                ),
            ));
        }
    }
    let mean = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
    let rounded: f64 = format!("{mean:.prec$e}", prec = TS_DIGITS - 1)
        .parse()
        .expect("a formatted f64 parses");
    Ok(rounded)
}

/// `x` rounded to 6 significant digits, for messages (`0.20000000000000107` reads `0.2`).
fn six_digits(x: f64) -> f64 {
    format!("{x:.5e}").parse().unwrap_or(x)
}

/// The line and 1-based column of data row `row` (0-based) in column `name`, read as
/// [`narx::read_columns`] reads the file (blank lines skipped, quoted fields may span
/// lines), so the position is exact. Only called on an error path.
fn locate(path: &Path, name: &str, row: usize) -> (u64, Option<usize>) {
    let Ok(bytes) = std::fs::read(path) else {
        return (0, None);
    };
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(bytes.as_slice());
    let column = reader
        .headers()
        .ok()
        .and_then(|h| h.iter().position(|c| c == name))
        .map(|i| i + 1);
    let line = reader
        .records()
        .nth(row)
        .and_then(|r| r.ok())
        .and_then(|r| r.position().map(|p| p.line()))
        .unwrap_or(0);
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(text: &str) -> (tempfile::TempDir, std::path::PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("log.csv");
        std::fs::write(&path, text).unwrap();
        (dir, path)
    }

    fn import(text: &str, settings: &CsvImport) -> Result<Run, String> {
        let (_d, p) = file(text);
        import_csv(&p, settings).map_err(|e| e.to_string())
    }

    #[test]
    fn reads_named_columns_in_any_order_with_extra_ones() {
        let text = "\"alpha\",pos,extra,force,time\r\n0,0,a,1,10\r\n\r\n-1e-3,0.5,b,2,10.25\r\n\
                    -2e-3,1,c,3,10.5\r\n";
        let settings = CsvImport {
            sample_time: SampleTime::Column {
                name: "time".into(),
                tolerance: 0.0,
            },
            u: "force".into(),
            x: "pos".into(),
            ..CsvImport::new("r-1", 0.5, 2.0)
        };
        let run = import(text, &settings).unwrap();
        assert_eq!(run.u, [1.0, 2.0, 3.0]);
        assert_eq!(run.x, [0.0, 0.5, 1.0]);
        assert_eq!(run.alpha, [0.0, -1e-3, -2e-3]);
        assert_eq!((run.ts, run.l, run.m), (0.25, 0.5, 2.0));
        assert_eq!(run.name, "r-1");
        assert!(run.dx.is_none() && run.dalpha.is_none());
    }

    #[test]
    fn a_fixed_sample_time_reads_no_time_column() {
        let settings = CsvImport {
            sample_time: SampleTime::Fixed(0.05),
            ..CsvImport::new("r", 1.0, 1.0)
        };
        let run = import("u,x,alpha\n1,2,3\n", &settings).unwrap();
        assert_eq!((run.ts, run.len()), (0.05, 1));
    }

    #[test]
    fn decimal_time_stamps_give_a_clean_sample_time() {
        // Time stamps k·0.1 computed in binary and written in full, as a logger would.
        let mut text = String::from("t,u,x,alpha\n");
        for k in 0..1000 {
            text += &format!("{},0,0,0\n", 3.7 + k as f64 * 0.1);
        }
        let run = import(&text, &CsvImport::new("r", 1.0, 1.0)).unwrap();
        assert_eq!(run.ts.to_bits(), 0.1f64.to_bits(), "{}", run.ts);
    }

    /// Each bad file's error names the file, the line and the column, and what is wrong.
    #[test]
    fn bad_files_name_line_and_column() {
        let default = CsvImport::new("r", 1.0, 1.0);
        let cases = [
            // A missing sample (line 4 is 0.2 s after line 3).
            (
                "t,u,x,alpha\n0,0,0,0\n0.1,0,0,0\n0.3,0,0,0\n0.4,0,0,0\n",
                "log.csv:4:1: column `t`: time 0.3 is 0.2 s after the previous row's 0.1, expected the \
                 sample time 0.1 s",
            ),
            // A repeated sample, after a blank line (lines count as in the file).
            (
                "u,x,alpha,t\n0,0,0,0\n\n0,0,0,1\n0,0,0,1\n0,0,0,2\n",
                "log.csv:5:4: column `t`: time 1 is 0 s after the previous row's 1",
            ),
            (
                "t,u,x,alpha\n0,0,0,0\n",
                "log.csv:2:1: column `t`: one data row",
            ),
            (
                "t,u,x,alpha\n3,0,0,0\n2,0,0,0\n1,0,0,0\n",
                "log.csv:3:1: column `t`: time 2 is -1 s after",
            ),
            (
                "t,u,x,alpha\n0,0,0,0\n1,0,2e9,0\n",
                "log.csv:3:3: column `x`: 2e9 exceeds the largest magnitude of a run file",
            ),
            ("t,u,x\n0,0,0\n", "no column `alpha`"),
            (
                "0,1,0,0\n0.1,0,0,0\n",
                "log.csv:1: the first line holds numbers only: expected a header row naming the \
                 columns (`u`, `x`, `alpha`, `t`)",
            ),
            (
                "t,u,x,alpha\n0,0,0,0\n1,0,nan,0\n",
                "log.csv:3:3: column `x`",
            ),
        ];
        for (text, want) in cases {
            let e = import(text, &default).unwrap_err();
            assert!(e.contains(want), "{text:?}:\n{e}\nexpected {want:?}");
        }
    }

    #[test]
    fn settings_out_of_range_are_refused() {
        let text = "t,u,x,alpha\n0,0,0,0\n1,0,0,0\n";
        for (settings, want) in [
            (CsvImport::new("r", 0.0, 1.0), "rope length l (m) 0e0"),
            (
                CsvImport::new("r", 1.0, f64::NAN),
                "payload mass m (kg) NaN",
            ),
            (
                CsvImport {
                    sample_time: SampleTime::Fixed(-0.1),
                    ..CsvImport::new("r", 1.0, 1.0)
                },
                "sample time ts (s) -1e-1",
            ),
            (
                CsvImport {
                    sample_time: SampleTime::Column {
                        name: "t".into(),
                        tolerance: 0.5,
                    },
                    ..CsvImport::new("r", 1.0, 1.0)
                },
                "tolerance 5e-1",
            ),
            (CsvImport::new("a/b", 1.0, 1.0), "run name"),
            (
                CsvImport {
                    alpha: "t".into(),
                    ..CsvImport::new("r", 1.0, 1.0)
                },
                "alpha and t are both read from column `t`",
            ),
        ] {
            let e = import(text, &settings).unwrap_err();
            assert!(e.contains(want), "{e}");
        }
    }

    proptest::proptest! {
        /// Evenly spaced time stamps with jitter below the tolerance give the mean step; one
        /// dropped or repeated sample anywhere is refused at its line, whatever the
        /// tolerance below one half.
        #[test]
        fn uniform_time_is_read_and_a_gap_or_repeat_is_refused(
            n in 3usize..60,
            ts in 1e-3f64..10.0,
            t0 in -100.0f64..100.0,
            jitter in proptest::collection::vec(-1.0f64..1.0, 60),
            tolerance in 1e-6f64..0.49,
            at in 0usize..60,
            repeat in proptest::bool::ANY,
        ) {
            let stamps: Vec<f64> = (0..n)
                .map(|k| t0 + k as f64 * ts + jitter[k] * 0.2 * tolerance * ts)
                .collect();
            let write = |t: &[f64]| {
                let mut s = String::from("t,u,x,alpha\n");
                for v in t {
                    s += &format!("{v},0,0,0\n");
                }
                s
            };
            let settings = CsvImport {
                sample_time: SampleTime::Column { name: "t".into(), tolerance },
                ..CsvImport::new("r", 1.0, 1.0)
            };
            let run = import(&write(&stamps), &settings).unwrap();
            let mean = (stamps[n - 1] - stamps[0]) / (n - 1) as f64;
            proptest::prop_assert!((run.ts - mean).abs() <= 1e-11 * mean);
            // Drop (or repeat) sample `at`, not the first or the last (a shorter but even
            // file), and keep at least three steps so the median is a true step.
            proptest::prop_assume!(n >= 5);
            let at = 1 + at % (n - 2);
            let mut bad = stamps.clone();
            if repeat {
                bad[at] = bad[at - 1];
            } else {
                bad.remove(at);
            }
            // Header + 1-based rows: row `at` is line `at + 2`; a dropped sample shows at the
            // row that now follows the gap, which is also row `at`.
            let e = import(&write(&bad), &settings).unwrap_err();
            // For a repeat the first bad step is the repeat itself (the double step after
            // it comes later).
            let line = format!("log.csv:{}:1: column `t`", at + 2);
            proptest::prop_assert!(e.contains(&line), "{}", e);
        }
    }
}
