//! Output paths that never destroy an input: the checks both command lines (`crane-predictor`
//! and `narx`) run on every output file before any work.
//!
//! [`check_output`] refuses an output that is one of the command's inputs (the same file after
//! resolving links, hard links too on Unix), an existing output that is not a regular file
//! (a symbolic link, a directory, a device such as `/dev/null`), and a folder that does not
//! exist or does not accept a new file, so that a long fit never ends in an unwritable output.
//! [`same_file`] is the comparison it uses.

use std::path::{Path, PathBuf};

/// Why an output path is refused. Every message names the flag and the path.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OutputError {
    /// The output is one of the command's inputs.
    #[error(
        "{flag} {} is one of the command's inputs, the same file as {input_flag} {}; refusing \
         to write over it",
        out.display(),
        input.display()
    )]
    SameAsInput {
        /// The output's flag, e.g. `--out`.
        flag: String,
        /// The output path.
        out: PathBuf,
        /// The input's flag, e.g. `--model`.
        input_flag: String,
        /// The input path.
        input: PathBuf,
    },
    /// The output exists and is not a regular file.
    #[error(
        "{flag} {} is {what}, expected a regular file or a new path; refusing to replace it",
        out.display()
    )]
    NotRegularFile {
        /// The output's flag.
        flag: String,
        /// The output path.
        out: PathBuf,
        /// What it is instead, in words.
        what: &'static str,
    },
    /// The output's metadata cannot be read (other than because it does not exist).
    #[error("{flag} {}", out.display())]
    Unreadable {
        /// The output's flag.
        flag: String,
        /// The output path.
        out: PathBuf,
        /// What the operating system reported.
        #[source]
        source: std::io::Error,
    },
    /// The output path does not end in a file name (`..`, `/`).
    #[error("{flag} {}: expected a path ending in a file name", out.display())]
    NoFileName {
        /// The output's flag.
        flag: String,
        /// The output path.
        out: PathBuf,
    },
    /// The output's folder exists but is not a directory.
    #[error("{flag} {}: {} is not a directory", out.display(), dir.display())]
    FolderNotDirectory {
        /// The output's flag.
        flag: String,
        /// The output path.
        out: PathBuf,
        /// Its folder.
        dir: PathBuf,
    },
    /// The output's folder does not exist or cannot be read.
    #[error(
        "{flag} {}: the folder {} does not exist or cannot be read",
        out.display(),
        dir.display()
    )]
    FolderMissing {
        /// The output's flag.
        flag: String,
        /// The output path.
        out: PathBuf,
        /// Its folder.
        dir: PathBuf,
        /// What the operating system reported.
        #[source]
        source: std::io::Error,
    },
    /// The output's folder does not accept a new file (permissions, read-only file system).
    #[error("{flag} {}: cannot create a file in {}", out.display(), dir.display())]
    NotWritable {
        /// The output's flag.
        flag: String,
        /// The output path.
        out: PathBuf,
        /// Its folder.
        dir: PathBuf,
        /// What the operating system reported.
        #[source]
        source: std::io::Error,
    },
}

/// Checks before any work that the output `out` (given as `flag`) can be written and would
/// destroy no input:
/// - it is not one of `inputs` (`(flag, path)` pairs; the same file after resolving
///   symbolic links, hard links too on Unix, see [`same_file`]), nor a file that does not
///   exist yet but has the same resolved path;
/// - if it exists, it is a regular file: a symbolic link is refused rather than followed or
///   replaced (either would surprise: writing through it changes another file, replacing it
///   drops the link), and so is a directory or a device such as `/dev/null`;
/// - its folder exists and accepts a new file (probed by creating and removing an empty
///   temporary named as [`atomic_write::write`] names its own, [`atomic_write::probe`], so
///   a killed probe is cleaned up by the next write).
///
/// # Errors
/// An [`OutputError`] naming `flag`, `out` and, for a clash, the input.
///
/// # Examples
/// ```
/// use narx::check_output;
/// let dir = tempfile::tempdir()?;
/// let model = dir.path().join("model.json");
/// std::fs::write(&model, "{}")?;
/// let e = check_output("--out", &model, &[("--model", &model)]).unwrap_err();
/// assert!(e.to_string().contains("the same file as --model"), "{e}");
/// let e = check_output("--out", dir.path(), &[]).unwrap_err();
/// assert!(e.to_string().contains("is a directory"), "{e}");
/// check_output("--out", &dir.path().join("new.csv"), &[("--model", &model)])?;
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn check_output(flag: &str, out: &Path, inputs: &[(&str, &Path)]) -> Result<(), OutputError> {
    let flag_s = || flag.to_string();
    for (input_flag, input) in inputs {
        if same_file(out, input) {
            return Err(OutputError::SameAsInput {
                flag: flag_s(),
                out: out.to_path_buf(),
                input_flag: (*input_flag).to_string(),
                input: input.to_path_buf(),
            });
        }
    }
    match std::fs::symlink_metadata(out) {
        Ok(meta) if meta.file_type().is_file() => {}
        Ok(meta) => {
            let t = meta.file_type();
            let what = if t.is_symlink() {
                "a symbolic link (give the file it points to, or a new path)"
            } else if t.is_dir() {
                "a directory"
            } else {
                "a device, socket or pipe"
            };
            return Err(OutputError::NotRegularFile {
                flag: flag_s(),
                out: out.to_path_buf(),
                what,
            });
        }
        // A folder that is a file is reported below, naming it.
        Err(e)
            if matches!(
                e.kind(),
                std::io::ErrorKind::NotFound | std::io::ErrorKind::NotADirectory
            ) => {}
        Err(source) => {
            return Err(OutputError::Unreadable {
                flag: flag_s(),
                out: out.to_path_buf(),
                source,
            });
        }
    }
    let Some(name) = out.file_name() else {
        return Err(OutputError::NoFileName {
            flag: flag_s(),
            out: out.to_path_buf(),
        });
    };
    let dir = folder_of(out);
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => {}
        Ok(_) => {
            return Err(OutputError::FolderNotDirectory {
                flag: flag_s(),
                out: out.to_path_buf(),
                dir: dir.to_path_buf(),
            });
        }
        Err(source) => {
            return Err(OutputError::FolderMissing {
                flag: flag_s(),
                out: out.to_path_buf(),
                dir: dir.to_path_buf(),
                source,
            });
        }
    }
    atomic_write::probe(dir, &name.to_string_lossy()).map_err(|source| {
        OutputError::NotWritable {
            flag: flag_s(),
            out: out.to_path_buf(),
            dir: dir.to_path_buf(),
            source,
        }
    })?;
    Ok(())
}

/// Whether `a` and `b` name the same file: after resolving links (and, on Unix, by device
/// and inode, which also catches hard links); for paths that do not exist yet, the same
/// resolved folder and file name.
///
/// # Examples
/// ```
/// use narx::same_file;
/// let dir = tempfile::tempdir()?;
/// let a = dir.path().join("a.csv");
/// std::fs::write(&a, "x")?;
/// std::fs::create_dir(dir.path().join("sub"))?;
/// assert!(same_file(&a, &dir.path().join("sub/../a.csv")));
/// assert!(!same_file(&a, &dir.path().join("b.csv")));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt as _;
        if let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return ma.dev() == mb.dev() && ma.ino() == mb.ino();
        }
    }
    match (resolved(a), resolved(b)) {
        (Some(x), Some(y)) => x == y,
        _ => false,
    }
}

/// The folder a file `p` is in (`.` for a bare file name).
fn folder_of(p: &Path) -> &Path {
    match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// `p` with links resolved: the whole path if it exists, else its resolved folder joined
/// with its file name.
fn resolved(p: &Path) -> Option<PathBuf> {
    if let Ok(c) = std::fs::canonicalize(p) {
        return Some(c);
    }
    Some(
        std::fs::canonicalize(folder_of(p))
            .ok()?
            .join(p.file_name()?),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_file_resolves_links_and_new_paths() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.json");
        std::fs::write(&a, "x").unwrap();
        let sub = dir.path().join("sub");
        std::fs::create_dir(&sub).unwrap();
        assert!(same_file(&a, &sub.join("../a.json")));
        assert!(!same_file(&a, &dir.path().join("b.json")));
        let new = dir.path().join("new.json");
        assert!(same_file(&new, &sub.join("../new.json")));
        assert!(!same_file(&new, &dir.path().join("other.json")));
        #[cfg(unix)]
        {
            let hard = dir.path().join("hard.json");
            std::fs::hard_link(&a, &hard).unwrap();
            assert!(same_file(&a, &hard));
            let soft = dir.path().join("soft.json");
            std::os::unix::fs::symlink(&a, &soft).unwrap();
            assert!(same_file(&soft, &a));
        }
    }

    /// Every refusal names the flag and the path, leaves the input as it was and leaves no
    /// probe file behind.
    #[test]
    fn refusals_name_the_flag_and_leave_nothing_behind() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("data.csv");
        std::fs::write(&input, "u,y\n1,2\n").unwrap();
        std::fs::create_dir(dir.path().join("sub")).unwrap();
        let inputs = [("--train", input.as_path())];
        let check = |out: &Path, want: &str| {
            let e = check_output("--out", out, &inputs).unwrap_err();
            // The message and its causes, as the binaries print them.
            let mut shown = e.to_string();
            let mut cause = std::error::Error::source(&e);
            while let Some(c) = cause {
                shown += &format!(": {c}");
                cause = c.source();
            }
            assert!(shown.starts_with("--out "), "{shown}");
            assert!(shown.contains(want), "{shown} lacks {want}");
        };
        check(&input, "the same file as --train");
        check(
            &dir.path().join("sub/../data.csv"),
            "the same file as --train",
        );
        check(dir.path(), "is a directory");
        check(&dir.path().join("missing/m.json"), "does not exist");
        check(&input.join("m.json"), "is not a directory");
        check(Path::new("/"), "is a directory");
        #[cfg(unix)]
        {
            let hard = dir.path().join("hard.csv");
            std::fs::hard_link(&input, &hard).unwrap();
            check(&hard, "the same file as --train");
            let link = dir.path().join("link.json");
            std::os::unix::fs::symlink(dir.path().join("elsewhere.json"), &link).unwrap();
            check(&link, "a symbolic link");
            check(Path::new("/dev/null"), "a device, socket or pipe");
        }
        assert_eq!(std::fs::read(&input).unwrap(), b"u,y\n1,2\n");
        check_output("--out", &dir.path().join("m.json"), &inputs).unwrap();
        // An existing regular file that is no input may be replaced.
        std::fs::write(dir.path().join("old.json"), "x").unwrap();
        check_output("--out", &dir.path().join("old.json"), &inputs).unwrap();
        let mut left: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".tmp"))
            .collect();
        left.sort();
        assert!(left.is_empty(), "{left:?}");
    }

    /// A folder that refuses new files is found before any work (not as root, which may
    /// write anywhere).
    #[cfg(unix)]
    #[test]
    fn an_unwritable_folder_is_found_before_any_work() {
        use std::os::unix::fs::PermissionsExt as _;
        let dir = tempfile::tempdir().unwrap();
        let ro = dir.path().join("ro");
        std::fs::create_dir(&ro).unwrap();
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
        let probe = ro.join(".probe");
        if std::fs::write(&probe, "").is_ok() {
            let _ = std::fs::remove_file(&probe);
            return; // running as root: permissions do not stop a write
        }
        let e = check_output("--out", &ro.join("m.json"), &[]).unwrap_err();
        assert!(e.to_string().contains("cannot create a file in"), "{e}");
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
}
