//! Data sets: named runs with train/test roles, and their folders.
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

use std::fs;
use std::io::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Problem, Result, excerpt};
use crate::run::{DATASET_FORMAT, MANIFEST, Run, check_name, read_text};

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
        check_dataset_target(dir)?;
        atomic_write::replace_dir(dir, |tmp| {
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
            write(&tmp.join(MANIFEST), json.as_bytes())
        })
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

/// Refuses a `dir` that [`DataSet::save`] must not replace: anything but a new path, an empty
/// directory or a data set.
fn check_dataset_target(dir: &Path) -> Result<()> {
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
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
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
            atomic_write::kind_of(&meta.file_type())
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
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::tests::run;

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
    fn duplicate_names_are_rejected() {
        let mut set = DataSet::new("s");
        set.push(Role::Train, run()).unwrap();
        assert!(set.push(Role::Test, run()).is_err());
    }
}
