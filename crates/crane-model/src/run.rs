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
//! Every value must be finite.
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
//! Files are written atomically: to a temporary file in the same directory, then renamed.

use std::fmt::Write as _;
use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Error, Problem, Result};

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
                "non-empty ASCII letters, digits, '.', '_' or '-', not starting with '.', got {name:?}"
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

    /// Checks the name, that `ts`, `l`, `m` are finite and > 0, that all series have the same
    /// length and that every value is finite.
    ///
    /// # Errors
    /// [`Error::Invalid`] naming the first problem.
    pub fn validate(&self) -> Result<()> {
        check_name(&self.name)?;
        for (what, v) in [("ts", self.ts), ("l", self.l), ("m", self.m)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::invalid(
                    format!("{what} of run {}", self.name),
                    format!("finite and > 0, got {v}"),
                ));
            }
        }
        let n = self.u.len();
        for (what, series) in self.series() {
            if series.len() != n {
                return Err(Error::invalid(
                    format!("series {what} of run {}", self.name),
                    format!("{n} samples like u, got {}", series.len()),
                ));
            }
            if let Some(k) = series.iter().position(|v| !v.is_finite()) {
                return Err(Error::invalid(
                    format!("series {what} of run {}", self.name),
                    format!("finite values, got {} at sample {k}", series[k]),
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
                    found: format!("{first:?}"),
                    expected: format!("`# {RUN_FORMAT}`"),
                },
            ));
        }
        let mut meta: [Option<String>; 4] = Default::default();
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
                        found: format!("{line:?}"),
                        expected: "a `# key: value` metadata line".into(),
                    },
                ));
            };
            let key = key.trim();
            let Some(slot) = KEYS.iter().position(|k| *k == key) else {
                return Err(err(
                    no,
                    1,
                    Problem::Malformed {
                        found: format!("metadata key {key:?}"),
                        expected: "one of name, ts, l, m".into(),
                    },
                ));
            };
            if meta[slot].is_some() {
                return Err(err(
                    no,
                    1,
                    Problem::Malformed {
                        found: format!("a second `{key}` line"),
                        expected: "each metadata key once".into(),
                    },
                ));
            }
            meta[slot] = Some(value.trim().to_owned());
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
        for (slot, key) in KEYS.iter().enumerate() {
            if meta[slot].is_none() {
                return Err(err(
                    header_no,
                    1,
                    Problem::Malformed {
                        found: format!("no `# {key}:` line before the header"),
                        expected: "name, ts, l and m metadata".into(),
                    },
                ));
            }
        }
        let [name, ts, l, m] = meta.map(Option::unwrap);
        let number = |s: &str, line: usize| -> Result<f64> {
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    err(
                        line,
                        1,
                        Problem::BadCell {
                            cell: s.to_owned(),
                            expected: "a finite number".into(),
                        },
                    )
                })
        };
        let (ts, l, m) = (number(&ts, 1)?, number(&l, 1)?, number(&m, 1)?);
        let columns: Vec<&str> = header.split(',').map(str::trim).collect();
        let with_velocities = match columns.as_slice() {
            ["k", "u", "x", "alpha"] => false,
            ["k", "u", "x", "alpha", "dx", "dalpha"] => true,
            _ => {
                return Err(err(
                    header_no,
                    1,
                    Problem::Malformed {
                        found: format!("header {header:?}"),
                        expected: "`k,u,x,alpha` or `k,u,x,alpha,dx,dalpha`".into(),
                    },
                ));
            }
        };
        let width = columns.len();
        let mut data: Vec<Vec<f64>> = vec![Vec::new(); width - 1];
        for (no, line) in lines {
            let mut count = 0;
            for (c, cell) in line.split(',').enumerate() {
                count += 1;
                if c >= width {
                    continue;
                }
                if c == 0 {
                    let expected = data[0].len();
                    if cell.trim().parse::<usize>().ok() != Some(expected) {
                        return Err(err(
                            no,
                            1,
                            Problem::BadCell {
                                cell: cell.to_owned(),
                                expected: format!("sample index {expected}"),
                            },
                        ));
                    }
                    continue;
                }
                let v = cell
                    .trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| {
                        err(
                            no,
                            c + 1,
                            Problem::BadCell {
                                cell: cell.to_owned(),
                                expected: "a finite number".into(),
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
        let (u, x, alpha) = (it.next().unwrap(), it.next().unwrap(), it.next().unwrap());
        let (dx, dalpha) = if with_velocities {
            (it.next(), it.next())
        } else {
            (None, None)
        };
        let run = Self {
            name,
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

/// Reads a whole UTF-8 file.
pub(crate) fn read_text(path: &Path) -> Result<String> {
    fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_owned(),
        source,
    })
}

/// Writes `bytes` to `path` atomically: a temporary file in the same directory, flushed to
/// disk, then renamed over `path`, so readers see the old file or the new one, never a part.
///
/// # Errors
/// [`Error::Io`] naming the file that failed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let io = |p: &Path| {
        let p = p.to_owned();
        move |source| Error::Io { path: p, source }
    };
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let file_name = path.file_name().ok_or_else(|| {
        Error::invalid(
            "output path",
            format!("a file path, got {}", path.display()),
        )
    })?;
    let tmp: PathBuf = dir.join(format!(
        ".{}.{}.tmp",
        file_name.to_string_lossy(),
        std::process::id()
    ));
    let mut f = fs::File::create(&tmp).map_err(io(&tmp))?;
    f.write_all(bytes).map_err(io(&tmp))?;
    f.sync_all().map_err(io(&tmp))?;
    drop(f);
    fs::rename(&tmp, path).map_err(|source| {
        let _ = fs::remove_file(&tmp);
        Error::Io {
            path: path.to_owned(),
            source,
        }
    })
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

    /// Writes the data set into directory `dir` (created if needed): the run files first,
    /// then the manifest, each atomically.
    ///
    /// # Errors
    /// [`Error::Invalid`] for an invalid data set, [`Error::Io`] if writing fails.
    pub fn save(&self, dir: &Path) -> Result<()> {
        self.validate()?;
        fs::create_dir_all(dir).map_err(|source| Error::Io {
            path: dir.to_owned(),
            source,
        })?;
        let mut runs = Vec::with_capacity(self.entries.len());
        for e in &self.entries {
            let file = format!("{}.csv", e.run.name);
            e.run.save(&dir.join(&file))?;
            runs.push(ManifestRun {
                name: e.run.name.clone(),
                role: e.role,
                file,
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
        write_atomic(&dir.join(MANIFEST), json.as_bytes())
    }

    /// Reads a data set written by [`DataSet::save`].
    ///
    /// # Errors
    /// [`Error::Io`] if a file cannot be read; [`Error::Parse`] for a bad manifest (unknown
    /// format, a run whose file names another run) or run file.
    pub fn load(dir: &Path) -> Result<Self> {
        let path = dir.join(MANIFEST);
        let file = path.display().to_string();
        let text = read_text(&path)?;
        let manifest: Manifest = serde_json::from_str(&text).map_err(|e| {
            Error::parse(
                &file,
                e.line().max(1),
                e.column().max(1),
                Problem::Malformed {
                    found: e.to_string(),
                    expected: format!("a `{DATASET_FORMAT}` manifest"),
                },
            )
        })?;
        if manifest.format != DATASET_FORMAT {
            return Err(Error::parse(
                &file,
                1,
                1,
                Problem::Malformed {
                    found: format!("format {:?}", manifest.format),
                    expected: format!("{DATASET_FORMAT:?}"),
                },
            ));
        }
        let mut set = Self::new(manifest.name);
        for r in manifest.runs {
            let run = Run::load(&dir.join(&r.file))?;
            if run.name != r.name {
                return Err(Error::parse(
                    &file,
                    1,
                    1,
                    Problem::Malformed {
                        found: format!("file {} holds run {:?}", r.file, run.name),
                        expected: format!("run {:?}", r.name),
                    },
                ));
            }
            set.push(r.role, run)?;
        }
        Ok(set)
    }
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
        check_err("# crane-model run 1\n# name: a\n# name: b\n", 3, 1);
        check_err("# crane-model run 1\n# colour: red\n", 2, 1);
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

    #[test]
    fn duplicate_names_are_rejected() {
        let mut set = DataSet::new("s");
        set.push(Role::Train, run()).unwrap();
        assert!(set.push(Role::Test, run()).is_err());
    }
}
