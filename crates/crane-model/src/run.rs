//! Runs and data sets, and their files.
//!
//! # Run file format (`crane-model run 1`)
//!
//! A UTF-8 CSV file with a metadata header of `# key: value` comment lines:
//!
//! ```text
//! # crane-model run 1
//! # name: sim-train-01
//! # ts: 0.1
//! # l: 0.9
//! # m: 10
//! k,u,x,alpha,dx,dalpha
//! 0,12.5,0,0,0,0
//! 1,-3.25,0.0001,-0.00002,0.002,-0.0004
//! ```
//!
//! The first line is the format tag; `name`, `ts` (s), `l` (m) and `m` (kg) follow, each once,
//! in any order. The column header is `k,u,x,alpha` or `k,u,x,alpha,dx,dalpha`; `k` counts
//! samples from 0 (sample `k` is at time `k·ts`). Numbers are written with Rust's shortest
//! representation that parses back to the same `f64`, so a run round-trips bit for bit.
//! Every value must be finite and of magnitude at most [`MAX_MAGNITUDE`]; a run holds at most
//! [`MAX_SAMPLES`] samples. A complete file ends with a newline: a file that does not is
//! refused as cut short, since its last number may be a prefix of the one written.
//!
//!
//! Runs are grouped into data sets by [`crate::DataSet`] (`dataset.rs`).

use std::fmt::Write as _;
use std::fs;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Problem, Result, excerpt, excerpt_n};

/// Largest number of samples of a run, and of any generated signal: 10⁷ samples are 11.6
/// days at 0.1 s and 80 MB per series. Longer requests are refused with a clear error before
/// anything is allocated (`2^64 − 1` samples would otherwise overflow a capacity).
pub const MAX_SAMPLES: usize = 10_000_000;

/// Largest magnitude of any value in a run (and of `ts`, `l`, `m`). Crane data are forces of
/// at most some 10⁴ N, positions of metres and angles of radians; a value beyond 10⁹ is a
/// corrupt cell, and its products in a model's regressors (degree 4 and more) would leave
/// `f64`'s range long before a least-squares fit notices.
pub const MAX_MAGNITUDE: f64 = 1e9;

/// Format tag on the first line of a run file.
pub const RUN_FORMAT: &str = "crane-model run 1";
/// Format tag of a data set manifest.
pub const DATASET_FORMAT: &str = "crane-model data set 1";
/// File name of a data set manifest.
pub const MANIFEST: &str = "manifest.json";

/// One experiment: inputs and outputs sampled every `ts` seconds, with the rope length and
/// payload mass it was run at.
///
/// Sample `k` is at time `k·ts`; `u[k]` is held on `[k·ts, (k+1)·ts)`, so `x[k+1]` is the first
/// output that depends on it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Run {
    /// Name, also the file stem: ASCII letters, digits, `.`, `_` and `-`.
    pub name: String,
    /// Sample time in s.
    pub ts: f64,
    /// Rope length in m.
    pub l: f64,
    /// Payload mass in kg.
    pub m: f64,
    /// Inputs: force in N (simulation) or speed reference in m/s (stand).
    pub u: Vec<f64>,
    /// Trolley (bridge) position in m.
    pub x: Vec<f64>,
    /// Sway angle in rad.
    pub alpha: Vec<f64>,
    /// Trolley speed in m/s, when known (simulated runs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dx: Option<Vec<f64>>,
    /// Sway rate in rad/s, when known (simulated runs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dalpha: Option<Vec<f64>>,
}

/// Checks that `name` can be a file stem.
pub(crate) fn check_name(name: &str) -> Result<()> {
    let ok = !name.is_empty()
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'));
    if ok {
        Ok(())
    } else {
        Err(Error::invalid(
            "run name",
            format!(
                "non-empty ASCII letters, digits, '.', '_' or '-', not starting with '.', got {:?}",
                excerpt(name)
            ),
        ))
    }
}

impl Run {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.u.len()
    }

    /// Whether the run has no samples.
    pub fn is_empty(&self) -> bool {
        self.u.is_empty()
    }

    /// Checks the name, that `ts`, `l`, `m` are finite, > 0 and at most [`MAX_MAGNITUDE`],
    /// that all series have the same length, at most [`MAX_SAMPLES`], and that every value is
    /// finite and of magnitude at most [`MAX_MAGNITUDE`].
    ///
    /// # Errors
    /// [`Error::Invalid`] naming the first problem.
    pub fn validate(&self) -> Result<()> {
        check_name(&self.name)?;
        for (what, v) in [("ts", self.ts), ("l", self.l), ("m", self.m)] {
            if !(v.is_finite() && v > 0.0 && v <= MAX_MAGNITUDE) {
                return Err(Error::invalid(
                    format!("{what} of run {}", self.name),
                    format!("finite, > 0 and at most {MAX_MAGNITUDE:e}, got {v:e}"),
                ));
            }
        }
        let n = self.u.len();
        if n > MAX_SAMPLES {
            return Err(Error::invalid(
                format!("length of run {}", self.name),
                format!("at most MAX_SAMPLES = {MAX_SAMPLES} samples, got {n}"),
            ));
        }
        for (what, series) in self.series() {
            if series.len() != n {
                return Err(Error::invalid(
                    format!("series {what} of run {}", self.name),
                    format!("{n} samples like u, got {}", series.len()),
                ));
            }
            if let Some(k) = series
                .iter()
                .position(|v| !(v.is_finite() && v.abs() <= MAX_MAGNITUDE))
            {
                return Err(Error::invalid(
                    format!("series {what} of run {}", self.name),
                    format!(
                        "finite values of magnitude at most {MAX_MAGNITUDE:e}, got {:e} at sample {k}",
                        series[k]
                    ),
                ));
            }
        }
        if self.dx.is_some() != self.dalpha.is_some() {
            return Err(Error::invalid(
                format!("velocities of run {}", self.name),
                "both dx and dalpha or neither",
            ));
        }
        Ok(())
    }

    fn series(&self) -> Vec<(&'static str, &[f64])> {
        let mut s: Vec<(&'static str, &[f64])> =
            vec![("u", &self.u), ("x", &self.x), ("alpha", &self.alpha)];
        if let Some(dx) = &self.dx {
            s.push(("dx", dx));
        }
        if let Some(da) = &self.dalpha {
            s.push(("dalpha", da));
        }
        s
    }

    /// The run in the run file format.
    ///
    /// # Errors
    /// [`Error::Invalid`] if the run fails [`Run::validate`].
    pub fn to_csv(&self) -> Result<String> {
        self.validate()?;
        let mut out = String::with_capacity(64 + self.len() * 64);
        let _ = writeln!(out, "# {RUN_FORMAT}");
        let _ = writeln!(out, "# name: {}", self.name);
        let _ = writeln!(out, "# ts: {}", self.ts);
        let _ = writeln!(out, "# l: {}", self.l);
        let _ = writeln!(out, "# m: {}", self.m);
        let series = self.series();
        out.push('k');
        for (name, _) in &series {
            out.push(',');
            out.push_str(name);
        }
        out.push('\n');
        for k in 0..self.len() {
            let _ = write!(out, "{k}");
            for (_, s) in &series {
                // `Display` for f64 is the shortest string that parses back to the same value.
                let _ = write!(out, ",{}", s[k]);
            }
            out.push('\n');
        }
        Ok(out)
    }

    /// Parses a run file's text; `file` names it in errors.
    ///
    /// ```
    /// use crane_model::Run;
    /// let run = Run { name: "r".into(), ts: 0.1, l: 0.9, m: 10.0, u: vec![1.5, 0.1],
    ///                 x: vec![0.0, 1e-300], alpha: vec![0.0, -0.3], dx: None, dalpha: None };
    /// let text = run.to_csv()?;
    /// assert_eq!(Run::from_csv(&text, "r.csv")?, run);
    /// # Ok::<(), crane_model::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error::Parse`] naming the line and column of the first problem, or
    /// [`Error::Invalid`] if the parsed run fails [`Run::validate`].
    pub fn from_csv(text: &str, file: &str) -> Result<Self> {
        let err = |line: usize, column: usize, problem: Problem| {
            Error::parse(file, line, column, problem)
        };
        let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
        let Some((_, first)) = lines.next() else {
            return Err(err(
                1,
                1,
                Problem::Empty {
                    expected: format!("a `# {RUN_FORMAT}` line"),
                },
            ));
        };
        if first.trim_end() != format!("# {RUN_FORMAT}") {
            return Err(err(
                1,
                1,
                Problem::Malformed {
                    found: format!("{:?}", excerpt(first)),
                    expected: format!("`# {RUN_FORMAT}`"),
                },
            ));
        }
        // (value, line, 1-based character column of the value)
        let mut meta: [Option<(String, usize, usize)>; 4] = Default::default();
        const KEYS: [&str; 4] = ["name", "ts", "l", "m"];
        let mut header = None;
        for (no, line) in lines.by_ref() {
            let Some(rest) = line.strip_prefix('#') else {
                header = Some((no, line));
                break;
            };
            let Some((key, value)) = rest.split_once(':') else {
                return Err(err(
                    no,
                    1,
                    Problem::Malformed {
                        found: format!("{:?}", excerpt(line)),
                        expected: "a `# key: value` metadata line".into(),
                    },
                ));
            };
            // After the `#` and any spaces.
            let key_column = 2 + key.chars().take_while(|c| c.is_whitespace()).count();
            let key = key.trim();
            let Some(slot) = KEYS.iter().position(|k| *k == key) else {
                return Err(err(
                    no,
                    key_column,
                    Problem::Malformed {
                        found: format!("metadata key {:?}", excerpt(key)),
                        expected: "one of name, ts, l, m".into(),
                    },
                ));
            };
            if let Some((_, first_line, _)) = &meta[slot] {
                return Err(err(
                    no,
                    key_column,
                    Problem::Malformed {
                        found: format!("a second `{key}` line (the first is line {first_line})"),
                        expected: "each metadata key once".into(),
                    },
                ));
            }
            let value_at = line.len() - value.trim_start().len();
            let column = line[..value_at].chars().count() + 1;
            meta[slot] = Some((value.trim().to_owned(), no, column));
        }
        let Some((header_no, header)) = header else {
            return Err(err(
                text.lines().count().max(1),
                1,
                Problem::Empty {
                    expected: "a column header `k,u,x,alpha[,dx,dalpha]`".into(),
                },
            ));
        };
        const WHAT: [&str; 4] = [
            "run name",
            "sample time, s",
            "rope length, m",
            "payload mass, kg",
        ];
        for (slot, key) in KEYS.iter().enumerate() {
            if meta[slot].is_none() {
                return Err(err(
                    header_no,
                    1,
                    Problem::Malformed {
                        found: format!("no `# {key}:` line ({}) before the header", WHAT[slot]),
                        expected: "name, ts, l and m metadata".into(),
                    },
                ));
            }
        }
        let [name, ts, l, m] = meta.map(|v| v.expect("checked above"));
        if check_name(&name.0).is_err() {
            return Err(err(
                name.1,
                name.2,
                Problem::BadMetadata {
                    key: "name".into(),
                    value: excerpt(&name.0),
                    expected: "a run name: ASCII letters, digits, '.', '_' or '-', not \
                               starting with '.'"
                        .into(),
                },
            ));
        }
        let number = |key: &str, unit: &str, (raw, line, column): &(String, usize, usize)| {
            metadata_number(raw, key, unit).map_err(|problem| err(*line, *column, problem))
        };
        let ts = number("ts", "seconds", &ts)?;
        let l = number("l", "metres", &l)?;
        let m = number("m", "kilograms", &m)?;
        let columns: Vec<&str> = header.split(',').map(str::trim).collect();
        let with_velocities = match columns.as_slice() {
            ["k", "u", "x", "alpha"] => false,
            ["k", "u", "x", "alpha", "dx", "dalpha"] => true,
            _ => {
                return Err(err(
                    header_no,
                    1,
                    Problem::Malformed {
                        found: format!("header {:?}", excerpt(header)),
                        expected: "`k,u,x,alpha` or `k,u,x,alpha,dx,dalpha`".into(),
                    },
                ));
            }
        };
        // A file cut in the middle of its last line may end in a shorter number that parses;
        // only the missing final newline tells.
        let complete = text.ends_with('\n');
        let width = columns.len();
        let mut data: Vec<Vec<f64>> = vec![Vec::new(); width - 1];
        let mut lines = lines.peekable();
        while let Some((no, line)) = lines.next() {
            if !complete && lines.peek().is_none() {
                return Err(err(
                    no,
                    line.split(',').count(),
                    Problem::Truncated {
                        last: excerpt(line),
                    },
                ));
            }
            let mut count = 0;
            for (c, cell) in line.split(',').enumerate() {
                count += 1;
                if c >= width {
                    continue;
                }
                if c == 0 {
                    let expected = data[0].len();
                    if expected == MAX_SAMPLES {
                        return Err(err(
                            no,
                            1,
                            Problem::TooMany {
                                what: "samples (MAX_SAMPLES)".into(),
                                limit: MAX_SAMPLES,
                            },
                        ));
                    }
                    let found = cell.trim().parse::<usize>().ok();
                    if found != Some(expected) {
                        let why = match found {
                            Some(f) if f > expected => format!(
                                ": rows {expected}..{} are missing, or rows are out of order",
                                f - 1
                            ),
                            Some(_) => ": an earlier row repeats, or rows are out of order".into(),
                            None => String::new(),
                        };
                        return Err(err(
                            no,
                            1,
                            Problem::BadValue {
                                column: "k".into(),
                                cell: excerpt(cell),
                                expected: format!("sample index {expected}{why}"),
                            },
                        ));
                    }
                    continue;
                }
                let v = parse_value(cell).map_err(|expected| {
                    err(
                        no,
                        c + 1,
                        Problem::BadValue {
                            column: columns[c].to_owned(),
                            cell: excerpt(cell),
                            expected,
                        },
                    )
                })?;
                data[c - 1].push(v);
            }
            if count != width {
                return Err(err(
                    no,
                    count.min(width) + 1,
                    Problem::FieldCount {
                        found: count,
                        expected: width,
                    },
                ));
            }
        }
        let mut it = data.into_iter();
        let mut next = || it.next().expect("one series per column");
        let (u, x, alpha) = (next(), next(), next());
        let (dx, dalpha) = if with_velocities {
            (Some(next()), Some(next()))
        } else {
            (None, None)
        };
        let run = Self {
            name: name.0,
            ts,
            l,
            m,
            u,
            x,
            alpha,
            dx,
            dalpha,
        };
        run.validate()?;
        Ok(run)
    }

    /// Writes the run file `path` atomically.
    ///
    /// # Errors
    /// [`Error::Invalid`] for an invalid run, [`Error::Io`] if writing fails.
    pub fn save(&self, path: &Path) -> Result<()> {
        write_atomic(path, self.to_csv()?.as_bytes())
    }

    /// Reads a run file.
    ///
    /// # Errors
    /// [`Error::Io`] if it cannot be read, else as [`Run::from_csv`].
    pub fn load(path: &Path) -> Result<Self> {
        let text = read_text(path)?;
        Self::from_csv(&text, &path.display().to_string())
    }
}

/// A data cell: a finite number of magnitude at most [`MAX_MAGNITUDE`], or what was expected.
pub(crate) fn parse_value(cell: &str) -> std::result::Result<f64, String> {
    match cell.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v.abs() <= MAX_MAGNITUDE => Ok(v),
        Ok(v) if v.is_finite() => Err(format!(
            "a number of magnitude at most {MAX_MAGNITUDE:e} (MAX_MAGNITUDE)"
        )),
        Ok(_) => Err("a finite number (NaN and infinities are refused)".into()),
        Err(_) => Err("a number".into()),
    }
}

/// A numeric metadata value in `unit`: finite, > 0, at most [`MAX_MAGNITUDE`]. The error says
/// what is wrong with the value, e.g. a unit after the number.
pub(crate) fn metadata_number(
    raw: &str,
    key: &str,
    unit: &str,
) -> std::result::Result<f64, Problem> {
    let bad = |expected: String| Problem::BadMetadata {
        key: key.to_owned(),
        value: excerpt(raw),
        expected,
    };
    match raw.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= MAX_MAGNITUDE => Ok(v),
        Ok(v) => Err(bad(format!(
            "a number of {unit} > 0 and at most {MAX_MAGNITUDE:e} (got {v:e})"
        ))),
        Err(_) => {
            let first = raw.split_whitespace().next().unwrap_or_default();
            Err(bad(match first.parse::<f64>() {
                Ok(_) => format!(
                    "a plain number of {unit}: remove the text after the number \
                     (write `# {key}: {}`)",
                    excerpt_n(first, 24)
                ),
                Err(_) if raw.is_empty() => format!("a number of {unit} (the value is empty)"),
                Err(_) => format!("a number of {unit}"),
            }))
        }
    }
}

/// Reads a whole UTF-8 file.
pub(crate) fn read_text(path: &Path) -> Result<String> {
    fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_owned(),
        source,
    })
}

/// Writes `bytes` to `path` atomically ([`atomic_write::write`], the workspace's one
/// implementation): a temporary file in the same directory (created fresh, never through an
/// existing name), flushed to disk, then renamed over `path`, so readers see the old file or
/// the new one, never a part. The temporary file is removed on every error path.
///
/// # Errors
/// [`Error::Invalid`] if `path` exists and is not a regular file (a symlink, a directory, a
/// device such as `/dev/null`: replacing it would destroy what it is); [`Error::Io`] naming
/// the file that failed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    Ok(atomic_write::write(path, bytes)?)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A run of three samples with extreme values, for the tests of this module and of
    /// `dataset`.
    pub(crate) fn run() -> Run {
        Run {
            name: "a-1".into(),
            ts: 0.1,
            l: 0.9,
            m: 10.0,
            u: vec![0.1, -2.5, 1e-310],
            x: vec![0.0, 1.0 / 3.0, -0.0],
            alpha: vec![f64::MIN_POSITIVE, 2.0, 123456789.0],
            dx: None,
            dalpha: None,
        }
    }

    fn check_err(text: &str, line: usize, column: usize) {
        match Run::from_csv(text, "f.csv") {
            Err(Error::Parse {
                line: l, column: c, ..
            }) => assert_eq!((l, c), (line, column), "{text}"),
            other => panic!("expected a parse error for {text:?}, got {other:?}"),
        }
    }

    #[test]
    fn bad_run_files_name_line_and_column() {
        let head = "# crane-model run 1\n# name: a\n# ts: 0.1\n# l: 1\n# m: 2\n";
        check_err("", 1, 1);
        check_err("# other format\n", 1, 1);
        check_err(head, 5, 1);
        check_err(&format!("{head}k,u,x\n"), 6, 1);
        check_err(&format!("{head}k,u,x,alpha\n0,1,2,oops\n"), 7, 4);
        check_err(&format!("{head}k,u,x,alpha\n0,1,2,NaN\n"), 7, 4);
        check_err(&format!("{head}k,u,x,alpha\n0,1,2,inf\n"), 7, 4);
        check_err(&format!("{head}k,u,x,alpha\n0,1,2\n"), 7, 4);
        check_err(&format!("{head}k,u,x,alpha\n0,1,2,3,4\n"), 7, 5);
        check_err(&format!("{head}k,u,x,alpha\n1,1,2,3\n"), 7, 1);
        check_err(
            "# crane-model run 1\n# name: a\n# ts: 0.1\n# l: 1\nk,u,x,alpha\n",
            5,
            1,
        );
        check_err("# crane-model run 1\n# name: a\n# name: b\n", 3, 3);
        check_err("# crane-model run 1\n# colour: red\n", 2, 3);
    }

    /// Parsing `text` fails at `line:column` with a message containing `message`.
    #[track_caller]
    fn check_message(text: &str, line: usize, column: usize, message: &str) {
        match Run::from_csv(text, "f.csv") {
            Err(e @ Error::Parse { .. }) => {
                let Error::Parse {
                    line: l, column: c, ..
                } = &e
                else {
                    unreachable!()
                };
                let shown = e.to_string();
                assert_eq!((*l, *c), (line, column), "{shown}");
                assert!(
                    shown.starts_with(&format!("f.csv:{line}:{column}: ")),
                    "{shown}"
                );
                assert!(shown.contains(message), "{shown:?} lacks {message:?}");
            }
            other => panic!("expected a parse error for {text:?}, got {other:?}"),
        }
    }

    #[test]
    fn diagnoses_say_what_is_wrong() {
        let head = "# crane-model run 1\n# name: a\n# ts: 0.1\n# l: 1\n# m: 2\nk,u,x,alpha\n";
        check_message(
            "# crane-model run 1\n# name: a\n# ts: 0.1\n# l: 0.9 m\n# m: 2\nk,u,x,alpha\n",
            4,
            6,
            "metadata `l`: `0.9 m` is not a plain number of metres: remove the text after the \
             number (write `# l: 0.9`)",
        );
        check_message(
            "# crane-model run 1\n# name: a\n# ts: -1\n# l: 1\n# m: 2\nk,u,x,alpha\n",
            3,
            7,
            "metadata `ts`: `-1` is not a number of seconds > 0",
        );
        check_message(
            "# crane-model run 1\n# name: a b\n# ts: 1\n# l: 1\n# m: 2\nk,u,x,alpha\n",
            2,
            9,
            "metadata `name`: `a b` is not a run name",
        );
        check_message(
            "# crane-model run 1\n# name: a\n# ts: 0.1\n# m: 2\nk,u,x,alpha\n",
            5,
            1,
            "no `# l:` line (rope length, m)",
        );
        check_message(
            &format!("{head}0,1,2,NaN\n"),
            7,
            4,
            "column `alpha`: `NaN` is not a finite number",
        );
        check_message(
            &format!("{head}0,1,1e308,0\n"),
            7,
            3,
            "column `x`: `1e308` is not a number of magnitude at most 1e9",
        );
        check_message(
            &format!("{head}0,1,2,3\n1,1,2,3.14"),
            8,
            4,
            "`1,1,2,3.14` has no final newline",
        );
        check_message(
            &format!("{head}0,1,2,3\n2,1,2,3\n1,1,2,3\n"),
            8,
            1,
            "column `k`: `2` is not sample index 1: rows 1..1 are missing, or rows are out of order",
        );
        check_message(
            &format!("{head}0,1,2,3\n0,1,2,3\n"),
            8,
            1,
            "an earlier row repeats",
        );
        // A 1 MB cell is quoted by an excerpt only.
        let long = "9".repeat(1_000_000);
        let e = Run::from_csv(&format!("{head}0,1,2,x{long}\n"), "f.csv").unwrap_err();
        assert!(e.to_string().len() < 300, "{}", e.to_string().len());
        let e = Run::from_csv(&format!("# {long}\n"), "f.csv").unwrap_err();
        assert!(e.to_string().len() < 300);
    }

    #[test]
    fn round_trip_is_bit_exact() {
        let r = run();
        let back = Run::from_csv(&r.to_csv().unwrap(), "x").unwrap();
        for (a, b) in r.x.iter().chain(&r.u).zip(back.x.iter().chain(&back.u)) {
            assert_eq!(a.to_bits(), b.to_bits());
        }
    }

    #[test]
    fn invalid_runs_are_not_written() {
        let mut r = run();
        r.x[1] = f64::NAN;
        assert!(r.to_csv().is_err());
        let mut r = run();
        r.alpha.pop();
        assert!(r.validate().is_err());
        let mut r = run();
        r.name = "../evil".into();
        assert!(r.validate().is_err());
        let mut r = run();
        r.dx = Some(vec![0.0; 3]);
        assert!(r.validate().is_err());
    }

    /// Large and tiny values are quoted in the short exponent form: a 1e300 rope length or
    /// sample is not written out as 301 digits.
    #[test]
    fn invalid_values_are_quoted_short() {
        let shown = |r: &Run| r.validate().unwrap_err().to_string();
        let mut r = run();
        r.l = 1e300;
        let e = shown(&r);
        assert!(e.ends_with("finite, > 0 and at most 1e9, got 1e300"), "{e}");
        let mut r = run();
        r.ts = -2.5e-7;
        assert!(shown(&r).ends_with("got -2.5e-7"), "{}", shown(&r));
        let mut r = run();
        r.m = f64::NAN;
        assert!(shown(&r).ends_with("got NaN"), "{}", shown(&r));
        let mut r = run();
        r.alpha[2] = -f64::MAX;
        let e = shown(&r);
        assert!(
            e.ends_with("got -1.7976931348623157e308 at sample 2"),
            "{e}"
        );
        assert!(e.len() < 200, "{e}");
        let mut r = run();
        r.u[0] = f64::INFINITY;
        assert!(shown(&r).ends_with("got inf at sample 0"), "{}", shown(&r));
        // The metadata parser quotes the value it refuses the same way.
        let p = metadata_number("1e300", "l", "metres").unwrap_err();
        let e = format!("{p:?}");
        assert!(e.contains("(got 1e300)"), "{e}");
    }
}
