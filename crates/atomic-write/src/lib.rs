//! # atomic-write
//!
//! Files and folders written so that a reader sees the old content or the new one, never a
//! part: the content goes into a fresh temporary next to the target (created with
//! `create_new`, never through an existing name), is flushed to disk, and one rename puts it
//! in place. The temporary is removed on every error path; the temporaries of writers that
//! were killed (`.<name>.<pid>-<n>.tmp` or `.old` of a process that no longer runs) are
//! removed by the next write of the same target.
//!
//! An existing target that is not a regular file (a symbolic link, a directory, a device such
//! as `/dev/null`) is refused rather than replaced: replacing a link would drop it, writing
//! through it would change another file.
//!
//! ```
//! let dir = tempfile::tempdir()?;
//! let path = dir.path().join("model.json");
//! atomic_write::write(&path, b"one")?;
//! atomic_write::write(&path, b"two")?;
//! assert_eq!(std::fs::read(&path)?, b"two");
//! let e = atomic_write::write(dir.path(), b"x").unwrap_err();
//! assert!(e.to_string().contains("is a directory; refusing to replace it"), "{e}");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! `crane-model` (run files, stand logs, data sets) and `narx` (model files, predictions,
//! exported code) both write through this crate: it is a crate of its own because they do not
//! depend on each other and must share the one implementation.
#![deny(missing_docs)]

use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// Why a write was refused or failed. Every message names the path.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The operating system refused to create, write, sync or rename a file.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder that failed (the temporary, or the target of the rename).
        path: PathBuf,
        /// What the operating system reported.
        #[source]
        source: std::io::Error,
    },
    /// The target exists and is not what the write may replace.
    #[error("invalid output path: {}", self.expected())]
    Refused {
        /// The target.
        path: PathBuf,
        /// What the write may replace: `a regular file` or `a directory`.
        replaces: &'static str,
        /// What the target is instead, e.g. `a symbolic link` ([`kind_of`]).
        what: &'static str,
    },
    /// The target does not end in a file name (`..`, `/`).
    #[error("invalid output path: {}", self.expected())]
    NoFileName {
        /// The target.
        path: PathBuf,
    },
}

impl Error {
    /// What a refused target should have been, and what it is, in words (the message without
    /// its `invalid output path:` prefix, for callers that name the path their own way);
    /// the operating system's error for [`Error::Io`].
    pub fn expected(&self) -> String {
        match self {
            Error::Io { source, .. } => source.to_string(),
            Error::Refused {
                path,
                replaces,
                what,
            } => format!(
                "{replaces} or a new path, but {} is {what}; refusing to replace it",
                path.display()
            ),
            Error::NoFileName { path } => {
                format!("a path ending in a file name, got {}", path.display())
            }
        }
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io {
        path: path.to_owned(),
        source,
    }
}

/// What a file type is, in words: `a symbolic link`, `a directory`, `a regular file` or
/// `a device, socket or pipe`.
pub fn kind_of(t: &fs::FileType) -> &'static str {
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

/// Writes `bytes` to `path` atomically: a fresh temporary file in the same directory, flushed
/// to disk, then renamed over `path`.
///
/// # Errors
/// [`Error::Refused`] if `path` exists and is not a regular file (symbolic links are not
/// followed); [`Error::NoFileName`] for a path without a file name; [`Error::Io`] naming the
/// file that failed (a missing folder, a full disk).
///
/// # Examples
/// ```
/// let dir = tempfile::tempdir()?;
/// let e = atomic_write::write(&dir.path().join("missing/x.csv"), b"x").unwrap_err();
/// assert!(matches!(e, atomic_write::Error::Io { .. }));
/// // A failed write leaves nothing behind.
/// assert_eq!(std::fs::read_dir(dir.path())?.count(), 0);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn write(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    refuse_unless(path, "a regular file", fs::FileType::is_file)?;
    let (dir, file_name) = split_target(path)?;
    remove_stale_temporaries(dir, &file_name);
    let (tmp, mut f) = create_temp_file(dir, &file_name)?;
    let guard = RemoveOnDrop::file(tmp.clone());
    f.write_all(bytes).map_err(io(&tmp))?;
    f.sync_all().map_err(io(&tmp))?;
    drop(f);
    fs::rename(&tmp, path).map_err(io(path))?;
    guard.disarm();
    Ok(())
}

/// Writes the folder `target` as a whole: `fill` writes the content into a fresh temporary
/// folder next to `target`, which is then renamed into place. An existing folder at `target`
/// is renamed aside first (an empty one is removed) and removed once the new one is in place,
/// so a reader sees the old folder, the new one or (for an instant) none, never a mix; if the
/// final rename fails the old folder is put back. The temporary folder is removed on every
/// error path, including an error of `fill`. The parent folder is created if missing.
///
/// What an existing folder may hold is the caller's to check before: this function replaces
/// any directory (but no symbolic link, file or device).
///
/// # Errors
/// [`Error::Refused`] if `target` exists and is not a directory; [`Error::NoFileName`];
/// [`Error::Io`] naming the folder that failed; whatever `fill` returns.
///
/// # Examples
/// ```
/// let root = tempfile::tempdir()?;
/// let set = root.path().join("set");
/// for text in ["one", "two"] {
///     atomic_write::replace_dir(&set, |tmp| {
///         std::fs::write(tmp.join("a.txt"), text).map_err(|source| atomic_write::Error::Io {
///             path: tmp.join("a.txt"),
///             source,
///         })
///     })?;
/// }
/// assert_eq!(std::fs::read_to_string(set.join("a.txt"))?, "two");
/// assert_eq!(std::fs::read_dir(root.path())?.count(), 1);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn replace_dir<E: From<Error>>(
    target: &Path,
    fill: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    let exists = refuse_unless(target, "a directory", fs::FileType::is_dir)?;
    let (parent, name) = split_target(target)?;
    fs::create_dir_all(parent).map_err(io(parent))?;
    remove_stale_temporaries(parent, &name);
    let tmp = loop {
        let tmp = temp_name(parent, &name, "tmp");
        match fs::create_dir(&tmp) {
            Ok(()) => break tmp,
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(source) => return Err(Error::Io { path: tmp, source }.into()),
        }
    };
    let guard = RemoveOnDrop::dir(tmp.clone());
    fill(&tmp)?;
    // An empty directory (or none) is replaced by one rename; a full one is moved aside.
    let aside = if exists && fs::remove_dir(target).is_err() {
        let aside = temp_name(parent, &name, "old");
        match fs::rename(target, &aside) {
            Ok(()) => Some(aside),
            // Another writer moved it away meanwhile: nothing to keep.
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
            Err(source) => return Err(io(target)(source).into()),
        }
    } else {
        None
    };
    if let Err(source) = fs::rename(&tmp, target) {
        // Put the old folder back; if another writer's folder took its place meanwhile, the
        // old copy is not wanted either.
        if let Some(aside) = &aside
            && fs::rename(aside, target).is_err()
        {
            let _ = fs::remove_dir_all(aside);
        }
        return Err(io(target)(source).into());
    }
    guard.disarm();
    if let Some(aside) = aside {
        // The new folder is in place; a failure here only leaves the old copy behind.
        let _ = fs::remove_dir_all(aside);
    }
    Ok(())
}

/// Checks that the folder `dir` accepts a new file, by creating and removing an empty
/// temporary named as [`write()`] names the temporaries of a target `name` (so a probe that was
/// killed is cleaned up by the next write of `name`). Before a long computation, this finds
/// an unwritable output at once.
///
/// # Errors
/// What the operating system reported when creating the temporary.
///
/// # Examples
/// ```
/// let dir = tempfile::tempdir()?;
/// atomic_write::probe(dir.path(), "model.json")?;
/// assert_eq!(std::fs::read_dir(dir.path())?.count(), 0);
/// assert!(atomic_write::probe(&dir.path().join("missing"), "model.json").is_err());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn probe(dir: &Path, name: &str) -> std::io::Result<()> {
    // The counter of a probe is `u64::MAX`, which no write of this process reaches.
    let probe = dir.join(format!(".{name}.{}-{}.tmp", std::process::id(), u64::MAX));
    fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)?;
    let _ = fs::remove_file(&probe);
    Ok(())
}

/// Whether `path` exists, refusing an existing one whose type (symbolic links not followed)
/// fails `allowed`; `replaces` says what may be replaced.
fn refuse_unless(
    path: &Path,
    replaces: &'static str,
    allowed: impl Fn(&fs::FileType) -> bool,
) -> Result<bool, Error> {
    match fs::symlink_metadata(path) {
        Ok(meta) if allowed(&meta.file_type()) => Ok(true),
        Ok(meta) => Err(Error::Refused {
            path: path.to_owned(),
            replaces,
            what: kind_of(&meta.file_type()),
        }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
        Err(source) => Err(Error::Io {
            path: path.to_owned(),
            source,
        }),
    }
}

/// The directory `path` lies in (`.` for a bare name) and its final component.
fn split_target(path: &Path) -> Result<(&Path, String), Error> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path.file_name().ok_or_else(|| Error::NoFileName {
        path: path.to_owned(),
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
fn create_temp_file(dir: &Path, name: &str) -> Result<(PathBuf, fs::File), Error> {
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

#[cfg(test)]
mod tests {
    use super::*;

    fn names(p: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(p)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        v.sort();
        v
    }

    #[cfg(unix)]
    #[test]
    fn targets_that_are_not_regular_files_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("target.csv");
        fs::write(&target, "keep").unwrap();
        let link = dir.path().join("link.csv");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        let e = write(&link, b"new").unwrap_err();
        assert!(
            e.to_string().contains("is a symbolic link; refusing"),
            "{e}"
        );
        assert_eq!(fs::read_to_string(&target).unwrap(), "keep");
        let e = write(Path::new("/dev/null"), b"new").unwrap_err();
        assert!(e.to_string().contains("a device"), "{e}");
        let e = write(dir.path(), b"new").unwrap_err();
        assert!(e.to_string().contains("a directory"), "{e}");
        assert!(matches!(
            write(Path::new("/"), b"x"),
            Err(Error::Refused { .. } | Error::NoFileName { .. })
        ));
        // A failed write leaves no temporary behind.
        let missing = dir.path().join("no-such-dir").join("x.csv");
        assert!(write(&missing, b"x").is_err());
        write(&target, b"new").unwrap();
        assert_eq!(names(dir.path()), ["link.csv", "target.csv"]);
        assert_eq!(fs::read_to_string(&target).unwrap(), "new");
    }

    #[test]
    fn a_failing_fill_leaves_the_old_folder_and_no_temporary() {
        let root = tempfile::tempdir().unwrap();
        let set = root.path().join("set");
        replace_dir::<Error>(&set, |tmp| fs::write(tmp.join("a"), "old").map_err(io(tmp))).unwrap();
        let e = replace_dir::<Error>(&set, |tmp| {
            fs::write(tmp.join("b"), "new").map_err(io(tmp))?;
            Err(Error::NoFileName { path: tmp.into() })
        });
        assert!(e.is_err());
        assert_eq!(names(root.path()), ["set"]);
        assert_eq!(names(&set), ["a"]);
        // A file is not a folder to replace.
        let file = root.path().join("file");
        fs::write(&file, "x").unwrap();
        let e = replace_dir::<Error>(&file, |_| Ok(())).unwrap_err();
        assert!(e.to_string().contains("a directory or a new path"), "{e}");
    }

    #[test]
    fn stale_temporaries_of_dead_writers_are_removed() {
        let root = tempfile::tempdir().unwrap();
        // pid 0 is never a user process; our own pid is alive.
        let dead = root.path().join(".set.0-3.tmp");
        let dead_file = root.path().join(".set.0-4.old");
        let live = root
            .path()
            .join(format!(".set.{}-999.tmp", std::process::id()));
        let other = root.path().join(".set.notes");
        for d in [&dead, &live] {
            fs::create_dir(d).unwrap();
            fs::write(d.join("a.csv"), "x").unwrap();
        }
        fs::write(&dead_file, "x").unwrap();
        fs::write(&other, "keep").unwrap();
        write(&root.path().join("set"), b"x").unwrap();
        let procs = Path::new("/proc/self").exists();
        assert!(!procs || !(dead.exists() || dead_file.exists()));
        assert!(live.exists() && other.exists());
    }
}
