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
//! # Data set format (`crane-model data set 1`)
//!
//! A directory with `manifest.json` and one run file per run, `<run name>.csv`:
//!
//! ```json
//! { "format": "crane-model data set 1", "name": "simulation",
//!   "runs": [ { "name": "sim-train-01", "role": "train", "file": "sim-train-01.csv" } ] }
//! ```
//!
//! Each run may carry the FNV-1a 64 digest of its file's bytes (`"fnv1a64": "…"`, 16 hex
//! digits; [`DataSet::save`] writes it); [`DataSet::load`] checks it, so a run file that does
//! not belong to the manifest (edited, or from a concurrent writer) is an error, not a silent
//! mix.
//!
//! A data set is written as a whole: into a temporary folder next to the target, then renamed
//! into place (an existing set is first renamed aside, then removed), so a reader sees the old
//! set, the new one or, for an instant, none; never a mix. Temporary folders are removed on
//! every error path. A single file ([`write_atomic`]) goes to a temporary file in the same
//! directory, then is renamed over the target; a target that is not a regular file (a symlink,
//! a device, a directory) is refused rather than replaced.

use std::fmt::Write as _;
use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};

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

/// Writes `bytes` to `path` atomically: a temporary file in the same directory (created
/// fresh, never through an existing name), flushed to disk, then renamed over `path`, so
/// readers see the old file or the new one, never a part. The temporary file is removed on
/// every error path.
///
/// # Errors
/// [`Error::Invalid`] if `path` exists and is not a regular file (a symlink, a directory, a
/// device such as `/dev/null`: replacing it would destroy what it is); [`Error::Io`] naming
/// the file that failed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    check_output_file(path)?;
    let (dir, file_name) = split_target(path)?;
    remove_stale_temporaries(dir, &file_name);
    let (tmp, mut f) = create_temp_file(dir, &file_name)?;
    let guard = RemoveOnDrop::file(tmp.clone());
    let io = |source| Error::Io {
        path: tmp.clone(),
        source,
    };
    f.write_all(bytes).map_err(io)?;
    f.sync_all().map_err(io)?;
    drop(f);
    fs::rename(&tmp, path).map_err(|source| Error::Io {
        path: path.to_owned(),
        source,
    })?;
    guard.disarm();
    Ok(())
}

/// Refuses an existing `path` that is not a regular file (symlinks are not followed).
fn check_output_file(path: &Path) -> Result<()> {
    match fs::symlink_metadata(path) {
        Ok(meta) if meta.file_type().is_file() => Ok(()),
        Ok(meta) => Err(Error::invalid(
            "output path",
            format!(
                "a regular file or a new path, but {} is {}; refusing to replace it",
                path.display(),
                kind_of(&meta.file_type())
            ),
        )),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(source) => Err(Error::Io {
            path: path.to_owned(),
            source,
        }),
    }
}

fn kind_of(t: &fs::FileType) -> &'static str {
    if t.is_symlink() {
        "a symbolic link"
    } else if t.is_dir() {
        "a directory"
    } else if t.is_file() {
        "a regular file"
    } else {
        "a device, socket or pipe"
    }
}

/// The directory `path` lies in (`.` for a bare name) and its final component.
fn split_target(path: &Path) -> Result<(&Path, String)> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path.file_name().ok_or_else(|| {
        Error::invalid(
            "output path",
            format!("a path ending in a file name, got {}", path.display()),
        )
    })?;
    Ok((dir, name.to_string_lossy().into_owned()))
}

/// A fresh name `.<name>.<pid>-<n>.<tag>` in `dir`: unique per process and call, so
/// concurrent writers never share a temporary.
fn temp_name(dir: &Path, name: &str, tag: &str) -> PathBuf {
    use std::sync::atomic::{AtomicU64, Ordering};
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    dir.join(format!(".{name}.{}-{n}.{tag}", std::process::id()))
}

/// Removes the temporaries (`.<name>.<pid>-<n>.tmp` or `.old`) that writers of `name` in
/// `dir` left when they were killed: those whose process no longer runs. Where processes
/// cannot be listed (no `/proc`), nothing is removed. Best effort: a failure here only leaves
/// the stray file.
fn remove_stale_temporaries(dir: &Path, name: &str) {
    let proc = Path::new("/proc");
    if !proc.join("self").exists() {
        return;
    }
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    let prefix = format!(".{name}.");
    for entry in entries.flatten() {
        let file = entry.file_name();
        let Some(rest) = file.to_str().and_then(|f| f.strip_prefix(&prefix)) else {
            continue;
        };
        let Some(id) = rest
            .strip_suffix(".tmp")
            .or_else(|| rest.strip_suffix(".old"))
        else {
            continue;
        };
        let Some((pid, n)) = id.split_once('-') else {
            continue;
        };
        let ours = pid.parse::<u32>().is_ok() && n.parse::<u64>().is_ok();
        if ours && !proc.join(pid).exists() {
            let p = entry.path();
            let _ = if entry.file_type().is_ok_and(|t| t.is_dir()) {
                fs::remove_dir_all(&p)
            } else {
                fs::remove_file(&p)
            };
        }
    }
}

/// Creates a new temporary file next to the target (`create_new`: an existing file or
/// symlink of that name is never opened).
fn create_temp_file(dir: &Path, name: &str) -> Result<(PathBuf, fs::File)> {
    loop {
        let tmp = temp_name(dir, name, "tmp");
        match fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
        {
            Ok(f) => return Ok((tmp, f)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(source) => return Err(Error::Io { path: tmp, source }),
        }
    }
}

/// Removes a temporary file or directory when dropped, unless disarmed: every early return
/// cleans up.
struct RemoveOnDrop {
    path: Option<PathBuf>,
    dir: bool,
}

impl RemoveOnDrop {
    fn file(path: PathBuf) -> Self {
        Self {
            path: Some(path),
            dir: false,
        }
    }

    fn dir(path: PathBuf) -> Self {
        Self {
            path: Some(path),
            dir: true,
        }
    }

    fn disarm(mut self) {
        self.path = None;
    }
}

impl Drop for RemoveOnDrop {
    fn drop(&mut self) {
        if let Some(p) = &self.path {
            // Best effort: the error that led here is the one to report.
            let _ = if self.dir {
                fs::remove_dir_all(p)
            } else {
                fs::remove_file(p)
            };
        }
    }
}

/// FNV-1a, 64 bit, of `bytes` as 16 lower-case hex digits: the run-file digest of a manifest.
fn digest(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// 1-based line and column of the first occurrence of `needle` in `text` after `from` (or
/// from the start), or (1, 1).
fn position_of(text: &str, from: &str, needle: &str) -> (usize, usize) {
    let start = text.find(from).unwrap_or(0);
    match text[start..].find(needle).map(|i| i + start) {
        Some(at) => {
            let before = &text[..at];
            let line = before.matches('\n').count() + 1;
            let line_start = before.rfind('\n').map_or(0, |i| i + 1);
            (line, before[line_start..].chars().count() + 1)
        }
        None => (1, 1),
    }
}

/// What a run is for in a data set.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// Used to identify models.
    Train,
    /// Held out to evaluate them.
    Test,
}

/// A run with its role.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    /// Train or test.
    pub role: Role,
    /// The run.
    pub run: Run,
}

/// A named set of runs with train/test roles; run names are unique.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DataSet {
    /// Name of the data set.
    pub name: String,
    /// The runs, in order.
    pub entries: Vec<Entry>,
}

#[derive(Serialize, Deserialize)]
struct Manifest {
    format: String,
    name: String,
    runs: Vec<ManifestRun>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ManifestRun {
    name: String,
    role: Role,
    file: String,
    /// FNV-1a 64 of the run file's bytes; absent in manifests written before it existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    fnv1a64: Option<String>,
}

impl DataSet {
    /// An empty data set.
    pub fn new(name: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            entries: Vec::new(),
        }
    }

    /// Adds a run.
    ///
    /// # Errors
    /// [`Error::Invalid`] if the run is invalid or its name is taken.
    pub fn push(&mut self, role: Role, run: Run) -> Result<()> {
        run.validate()?;
        if self.get(&run.name).is_some() {
            return Err(Error::invalid(
                "run name",
                format!("unique in the data set, {:?} is taken", run.name),
            ));
        }
        self.entries.push(Entry { role, run });
        Ok(())
    }

    /// The training runs, in order.
    pub fn train(&self) -> impl Iterator<Item = &Run> {
        self.with_role(Role::Train)
    }

    /// The test runs, in order.
    pub fn test(&self) -> impl Iterator<Item = &Run> {
        self.with_role(Role::Test)
    }

    /// The runs with `role`, in order.
    pub fn with_role(&self, role: Role) -> impl Iterator<Item = &Run> {
        self.entries
            .iter()
            .filter(move |e| e.role == role)
            .map(|e| &e.run)
    }

    /// The run named `name`.
    pub fn get(&self, name: &str) -> Option<&Entry> {
        self.entries.iter().find(|e| e.run.name == name)
    }

    /// Checks every run and that names are unique.
    ///
    /// # Errors
    /// [`Error::Invalid`] naming the first problem.
    pub fn validate(&self) -> Result<()> {
        for (i, e) in self.entries.iter().enumerate() {
            e.run.validate()?;
            if self.entries[..i].iter().any(|o| o.run.name == e.run.name) {
                return Err(Error::invalid(
                    "run name",
                    format!("unique in the data set, {:?} repeats", e.run.name),
                ));
            }
        }
        Ok(())
    }

    /// Writes the data set into directory `dir` as a whole: the run files and the manifest
    /// go into a fresh temporary folder next to `dir`, which is then renamed into place. An
    /// existing data set at `dir` is renamed aside first and removed once the new one is in
    /// place, so a reader sees the old set, the new one or (for an instant) none, never a mix;
    /// if the final rename fails the old set is put back. The temporary folder is removed on
    /// every error path.
    ///
    /// # Errors
    /// [`Error::Invalid`] for an invalid data set, or if `dir` exists and is not a directory
    /// (a symlink is refused too) or holds files other than a data set's (`manifest.json`,
    /// `*.csv`, which it would destroy); [`Error::Io`] if writing fails.
    pub fn save(&self, dir: &Path) -> Result<()> {
        self.validate()?;
        let exists = check_dataset_target(dir)?;
        let (parent, name) = split_target(dir)?;
        fs::create_dir_all(parent).map_err(|source| Error::Io {
            path: parent.to_owned(),
            source,
        })?;
        remove_stale_temporaries(parent, &name);
        let tmp = loop {
            let tmp = temp_name(parent, &name, "tmp");
            match fs::create_dir(&tmp) {
                Ok(()) => break tmp,
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(source) => return Err(Error::Io { path: tmp, source }),
            }
        };
        let guard = RemoveOnDrop::dir(tmp.clone());
        let write = |file: &Path, bytes: &[u8]| -> Result<()> {
            let io = |source| Error::Io {
                path: file.to_owned(),
                source,
            };
            let mut f = fs::File::create(file).map_err(io)?;
            f.write_all(bytes).map_err(io)?;
            f.sync_all().map_err(io)
        };
        let mut runs = Vec::with_capacity(self.entries.len());
        for e in &self.entries {
            let file = format!("{}.csv", e.run.name);
            let text = e.run.to_csv()?;
            write(&tmp.join(&file), text.as_bytes())?;
            runs.push(ManifestRun {
                name: e.run.name.clone(),
                role: e.role,
                file,
                fnv1a64: Some(digest(text.as_bytes())),
            });
        }
        let manifest = Manifest {
            format: DATASET_FORMAT.into(),
            name: self.name.clone(),
            runs,
        };
        let mut json =
            serde_json::to_string_pretty(&manifest).expect("a manifest always serialises");
        json.push('\n');
        write(&tmp.join(MANIFEST), json.as_bytes())?;
        let io = |path: &Path| {
            let path = path.to_owned();
            move |source| Error::Io { path, source }
        };
        // An empty directory (or none) is replaced by one rename; a data set is moved aside.
        let aside = if exists && fs::remove_dir(dir).is_err() {
            let aside = temp_name(parent, &name, "old");
            match fs::rename(dir, &aside) {
                Ok(()) => Some(aside),
                // Another writer moved it away meanwhile: nothing to keep.
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
                Err(source) => return Err(io(dir)(source)),
            }
        } else {
            None
        };
        if let Err(source) = fs::rename(&tmp, dir) {
            // Put the old set back; if another writer's set took its place meanwhile, the old
            // copy is not wanted either.
            if let Some(aside) = &aside
                && fs::rename(aside, dir).is_err()
            {
                let _ = fs::remove_dir_all(aside);
            }
            return Err(Error::Io {
                path: dir.to_owned(),
                source,
            });
        }
        guard.disarm();
        if let Some(aside) = aside {
            // The new set is in place; a failure here only leaves the old copy behind.
            let _ = fs::remove_dir_all(aside);
        }
        Ok(())
    }

    /// Reads a data set written by [`DataSet::save`].
    ///
    /// A run's file must be `<run name>.csv` in the same directory and, when the manifest
    /// records a digest, match it. If reading fails and the manifest has changed meanwhile (a
    /// concurrent [`DataSet::save`] swapped the set), the new set is read, up to three times.
    ///
    /// # Errors
    /// [`Error::Io`] if a file cannot be read; [`Error::Parse`] naming the manifest's line for
    /// a bad manifest (unknown format, a bad run name, a file other than `<name>.csv`, a run
    /// whose file names another run, a repeated name, a digest mismatch) or naming the run
    /// file's line and column for a bad run file.
    pub fn load(dir: &Path) -> Result<Self> {
        let path = dir.join(MANIFEST);
        let mut attempt = 1;
        loop {
            let text = read_text(&path)?;
            match Self::load_with(dir, &path, &text) {
                Ok(set) => return Ok(set),
                // The manifest changed while the runs were read: a concurrent save swapped the
                // set. Read the new one (the digests make a mix an error, never a result).
                Err(_)
                    if attempt < LOAD_ATTEMPTS
                        && fs::read(&path).ok().as_deref() != Some(text.as_bytes()) =>
                {
                    attempt += 1;
                }
                Err(e) => return Err(e),
            }
        }
    }

    fn load_with(dir: &Path, path: &Path, text: &str) -> Result<Self> {
        let file = path.display().to_string();
        let manifest: Manifest = serde_json::from_str(text).map_err(|e| {
            Error::parse(
                &file,
                e.line().max(1),
                e.column().max(1),
                Problem::Malformed {
                    found: crate::error::json_message(&e),
                    expected: format!("a `{DATASET_FORMAT}` manifest"),
                },
            )
        })?;
        if manifest.format != DATASET_FORMAT {
            let (line, column) = position_of(text, "", "\"format\"");
            return Err(Error::parse(
                &file,
                line,
                column,
                Problem::Malformed {
                    found: format!("format {:?}", excerpt(&manifest.format)),
                    expected: format!("{DATASET_FORMAT:?}"),
                },
            ));
        }
        let mut set = Self::new(manifest.name);
        for r in manifest.runs {
            let (line, column) = position_of(text, "\"runs\"", &format!("{:?}", r.name));
            let bad = |found: String, expected: String| {
                Error::parse(&file, line, column, Problem::Malformed { found, expected })
            };
            if check_name(&r.name).is_err() {
                return Err(bad(
                    format!("run name {:?}", excerpt(&r.name)),
                    "ASCII letters, digits, '.', '_' or '-', not starting with '.'".into(),
                ));
            }
            let expected_file = format!("{}.csv", r.name);
            if r.file != expected_file {
                return Err(bad(
                    format!("file {:?} for run {:?}", excerpt(&r.file), r.name),
                    format!("{expected_file:?} in the data set's directory"),
                ));
            }
            if set.get(&r.name).is_some() {
                return Err(bad(
                    format!("a second run named {:?}", r.name),
                    "unique run names".into(),
                ));
            }
            let run_path = dir.join(&r.file);
            let run_text = read_text(&run_path)?;
            if let Some(want) = &r.fnv1a64
                && *want != digest(run_text.as_bytes())
            {
                return Err(bad(
                    format!(
                        "{} with FNV-1a digest {}, the manifest records {:?}",
                        r.file,
                        digest(run_text.as_bytes()),
                        excerpt(want)
                    ),
                    format!(
                        "{DIGEST_EXPECTED} (it was edited, or the set is being replaced; \
                         remove the run's `fnv1a64` line to accept an edit)"
                    ),
                ));
            }
            let run = Run::from_csv(&run_text, &run_path.display().to_string())?;
            if run.name != r.name {
                return Err(bad(
                    format!("file {} holds run {:?}", r.file, excerpt(&run.name)),
                    format!("run {:?}", r.name),
                ));
            }
            set.push(r.role, run)?;
        }
        Ok(set)
    }
}

/// The `expected` text of a digest mismatch.
const DIGEST_EXPECTED: &str = "the run file the manifest was written with";

/// How often [`DataSet::load`] reads a set whose manifest changes under it.
const LOAD_ATTEMPTS: usize = 3;

/// Whether `dir` exists, refusing one that [`DataSet::save`] must not replace.
fn check_dataset_target(dir: &Path) -> Result<bool> {
    let refuse = |why: String| {
        Err(Error::invalid(
            "data set directory",
            format!(
                "a new path, an empty directory or a data set, but {why}; refusing to replace it"
            ),
        ))
    };
    let meta = match fs::symlink_metadata(dir) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(false),
        Err(source) => {
            return Err(Error::Io {
                path: dir.to_owned(),
                source,
            });
        }
    };
    if !meta.file_type().is_dir() {
        return refuse(format!(
            "{} is {}",
            dir.display(),
            kind_of(&meta.file_type())
        ));
    }
    let entries = fs::read_dir(dir).map_err(|source| Error::Io {
        path: dir.to_owned(),
        source,
    })?;
    for entry in entries {
        let entry = entry.map_err(|source| Error::Io {
            path: dir.to_owned(),
            source,
        })?;
        let name = entry.file_name();
        let name = name.to_string_lossy();
        let is_file = entry.file_type().is_ok_and(|t| t.is_file());
        if !(is_file && (name == MANIFEST || name.ends_with(".csv"))) {
            return refuse(format!(
                "{} holds {:?}, which is not part of a data set",
                dir.display(),
                excerpt(&name)
            ));
        }
    }
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run() -> Run {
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

    #[cfg(unix)]
    #[test]
    fn outputs_that_are_not_regular_files_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("target.csv");
        fs::write(&target, "keep").unwrap();
        let link = dir.path().join("link.csv");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        let e = write_atomic(&link, b"new").unwrap_err();
        assert!(
            e.to_string().contains("is a symbolic link; refusing"),
            "{e}"
        );
        assert_eq!(fs::read_to_string(&target).unwrap(), "keep");
        let e = write_atomic(Path::new("/dev/null"), b"new").unwrap_err();
        assert!(e.to_string().contains("a device"), "{e}");
        let e = write_atomic(dir.path(), b"new").unwrap_err();
        assert!(e.to_string().contains("a directory"), "{e}");
        // A failed write leaves no temporary behind.
        let missing = dir.path().join("no-such-dir").join("x.csv");
        assert!(write_atomic(&missing, b"x").is_err());
        write_atomic(&target, b"new").unwrap();
        let mut names: Vec<_> = fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        names.sort();
        assert_eq!(names, ["link.csv", "target.csv"]);
        assert_eq!(fs::read_to_string(&target).unwrap(), "new");
    }

    #[cfg(unix)]
    #[test]
    fn data_sets_are_replaced_whole() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("set");
        let mut one = DataSet::new("one");
        one.push(Role::Train, run()).unwrap();
        one.save(&dir).unwrap();
        let mut two = DataSet::new("two");
        let mut r = run();
        r.name = "b-2".into();
        two.push(Role::Test, r).unwrap();
        two.save(&dir).unwrap();
        assert_eq!(DataSet::load(&dir).unwrap(), two);
        // The old run file went with the old set; no temporaries are left.
        let names = |p: &Path| {
            let mut v: Vec<String> = fs::read_dir(p)
                .unwrap()
                .map(|e| e.unwrap().file_name().into_string().unwrap())
                .collect();
            v.sort();
            v
        };
        assert_eq!(names(&dir), ["b-2.csv", MANIFEST]);
        assert_eq!(names(root.path()), ["set"]);
        // A folder with other files, a file and a symlink are not replaced.
        fs::write(dir.join("notes.txt"), "mine").unwrap();
        let e = one.save(&dir).unwrap_err();
        assert!(
            e.to_string()
                .contains("\"notes.txt\", which is not part of a data set"),
            "{e}"
        );
        assert_eq!(names(root.path()), ["set"]);
        let file = root.path().join("file");
        fs::write(&file, "x").unwrap();
        assert!(
            one.save(&file)
                .unwrap_err()
                .to_string()
                .contains("a regular file")
        );
        let link = root.path().join("link");
        std::os::unix::fs::symlink(&dir, &link).unwrap();
        assert!(
            one.save(&link)
                .unwrap_err()
                .to_string()
                .contains("a symbolic link")
        );
        // A failing run (invalid) writes nothing at all.
        let mut bad = DataSet::new("bad");
        bad.entries.push(Entry {
            role: Role::Train,
            run: Run { ts: -1.0, ..run() },
        });
        assert!(bad.save(&root.path().join("new")).is_err());
        assert_eq!(names(root.path()), ["file", "link", "set"]);
    }

    #[test]
    fn stale_temporaries_of_dead_writers_are_removed() {
        let root = tempfile::tempdir().unwrap();
        // pid 0 is never a user process; our own pid is alive.
        let dead = root.path().join(".set.0-3.tmp");
        let live = root
            .path()
            .join(format!(".set.{}-999.tmp", std::process::id()));
        let other = root.path().join(".set.notes");
        for d in [&dead, &live] {
            fs::create_dir(d).unwrap();
            fs::write(d.join("a.csv"), "x").unwrap();
        }
        fs::write(&other, "keep").unwrap();
        let mut set = DataSet::new("s");
        set.push(Role::Train, run()).unwrap();
        set.save(&root.path().join("set")).unwrap();
        assert!(!dead.exists() || !Path::new("/proc/self").exists());
        assert!(live.exists() && other.exists());
    }

    /// Writers replacing one set while a reader loads it: every load that succeeds is one
    /// whole set, never a mix, and no temporaries are left.
    #[test]
    fn concurrent_writers_and_readers_never_mix_sets() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("set");
        let make = |k: usize| {
            let mut set = DataSet::new(format!("set-{k}"));
            for j in 0..3 {
                let mut r = run();
                r.name = format!("r{j}");
                r.u = vec![k as f64; 3];
                set.push(Role::Train, r).unwrap();
            }
            set
        };
        make(0).save(&dir).unwrap();
        let finished = std::sync::atomic::AtomicUsize::new(0);
        std::thread::scope(|scope| {
            for k in 1..=3 {
                let (dir, set, finished) = (&dir, make(k), &finished);
                scope.spawn(move || {
                    for _ in 0..20 {
                        // A writer may lose a race to another (its rename finds the folder
                        // taken): an error, not a mix.
                        let _ = set.save(dir);
                    }
                    finished.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                });
            }
            scope.spawn(|| {
                let mut loaded = 0;
                // Read for as long as the writers write.
                while finished.load(std::sync::atomic::Ordering::SeqCst) < 3 {
                    if let Ok(set) = DataSet::load(&dir) {
                        let k = set.entries[0].run.u[0];
                        assert!(
                            set.entries
                                .iter()
                                .all(|e| e.run.u[0].to_bits() == k.to_bits()),
                            "a mixed set"
                        );
                        assert_eq!(set.name, format!("set-{k}"));
                        loaded += 1;
                    }
                }
                // Most reads find a whole set (the folder is absent only between two renames).
                assert!(loaded > 0, "no load succeeded");
            });
        });
        assert!(DataSet::load(&dir).is_ok());
        let mut names: Vec<String> = fs::read_dir(root.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        names.sort();
        assert_eq!(names, ["set"]);
    }

    #[test]
    fn a_run_file_from_another_set_is_detected() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("set");
        let mut set = DataSet::new("s");
        set.push(Role::Train, run()).unwrap();
        set.save(&dir).unwrap();
        let mut other = run();
        other.u[0] = 7.0;
        fs::write(dir.join("a-1.csv"), other.to_csv().unwrap()).unwrap();
        let e = DataSet::load(&dir).unwrap_err();
        assert!(e.to_string().contains("the manifest records"), "{e}");
        assert!(matches!(e, Error::Parse { line: 6, .. }), "{e}");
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

    #[test]
    fn duplicate_names_are_rejected() {
        let mut set = DataSet::new("s");
        set.push(Role::Train, run()).unwrap();
        assert!(set.push(Role::Test, run()).is_err());
    }
}
