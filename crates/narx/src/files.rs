//! Reading and writing the application's files: versioned JSON formats checked before
//! anything else is read, and atomic writes through the workspace's one writer
//! (`atomic-write`).

use std::path::Path;

use serde::de::DeserializeOwned;

use crate::error::{Error, invalid};

/// A versioned JSON file format: the `format` tag its files carry and the versions this build
/// reads (`oldest..=current`; it writes `current`). Both model files (the generic one,
/// [`crate::NarxModelFile`], and `crane-predictor`'s crane model file) are read through it,
/// so a file of another kind or version gets that error first, not a list of unknown fields.
///
/// # Examples
/// ```
/// use narx::FileFormat;
/// let f = FileFormat { name: "demo", oldest: 1, current: 2 };
/// let (version, v): (u32, serde_json::Value) =
///     f.parse(r#"{"format": "demo", "version": 1, "x": 3}"#, "d.json".as_ref()).unwrap();
/// assert_eq!((version, v["x"].as_u64()), (1, Some(3)));
/// let e = f.parse::<serde_json::Value>(r#"{"format": "demo", "version": 3}"#, "d.json".as_ref());
/// assert!(e.unwrap_err().to_string().contains("format version 3, this build reads versions up to 2"));
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FileFormat {
    /// The `format` field of every file.
    pub name: &'static str,
    /// The oldest version this build reads.
    pub oldest: u32,
    /// The version this build writes, the newest it reads.
    pub current: u32,
}

impl FileFormat {
    /// Parses `text`, the contents of the file `path`: its `format` and `version` first,
    /// then the whole file as `T`. Returns the version found.
    ///
    /// # Errors
    /// [`Error::ModelJson`] naming `path` and serde's line and column for malformed JSON or
    /// a field of the wrong shape; [`Error::InvalidField`] for another `format` or a missing
    /// version; [`Error::UnsupportedVersion`] for a version outside `oldest..=current`.
    pub fn parse<T: DeserializeOwned>(&self, text: &str, path: &Path) -> Result<(u32, T), Error> {
        let json_err = |e: serde_json::Error| Error::ModelJson {
            path: path.to_path_buf(),
            message: e.to_string(),
        };
        let value: serde_json::Value = serde_json::from_str(text).map_err(json_err)?;
        let found = self.check(&value)?;
        match serde_json::from_value(value) {
            Ok(f) => Ok((found, f)),
            // A value has no positions: the text is parsed again for the line and column.
            Err(e) => Err(json_err(serde_json::from_str::<T>(text).err().unwrap_or(e))),
        }
    }

    /// The version of a file whose `format` is this one, one of `oldest..=current`.
    fn check(&self, value: &serde_json::Value) -> Result<u32, Error> {
        let format = self.name;
        match value.get("format").and_then(|f| f.as_str()) {
            Some(f) if f == format => {}
            Some(other) => {
                return Err(invalid("format", format!("`{other}`, expected `{format}`")));
            }
            None => return Err(invalid("format", format!("missing, expected `{format}`"))),
        }
        let found = value
            .get("version")
            .and_then(serde_json::Value::as_u64)
            .ok_or_else(|| invalid("version", "missing or not a non-negative integer"))?;
        match u32::try_from(found) {
            Ok(v) if (self.oldest..=self.current).contains(&v) => Ok(v),
            _ => Err(Error::UnsupportedVersion {
                found: u32::try_from(found).unwrap_or(u32::MAX),
                supported: self.current,
            }),
        }
    }

    /// Refuses a field that a file of `version` has although it was added in version
    /// `added` (such a file was written by hand or by another tool: the field would have
    /// been unknown to the build that wrote `version`).
    ///
    /// # Errors
    /// [`Error::InvalidField`] naming `field` when `present` and `version < added`.
    ///
    /// # Examples
    /// ```
    /// use narx::FileFormat;
    /// let e = FileFormat::refuse_before("members", true, 2, 3).unwrap_err();
    /// assert!(e.to_string().contains("not a field of format version 2 (added in version 3)"));
    /// assert!(FileFormat::refuse_before("members", false, 2, 3).is_ok());
    /// ```
    pub fn refuse_before(
        field: &str,
        present: bool,
        version: u32,
        added: u32,
    ) -> Result<(), Error> {
        if present && version < added {
            return Err(invalid(
                field,
                format!("not a field of format version {version} (added in version {added})"),
            ));
        }
        Ok(())
    }
}

/// The whole text of `path`.
///
/// # Errors
/// [`Error::Io`] naming `path`.
pub fn read_text(path: &Path) -> Result<String, Error> {
    std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Writes `bytes` to `path` atomically through the workspace's one writer,
/// [`atomic_write::write`]: a fresh temporary file in the same directory, flushed to disk,
/// then renamed over `path`, so readers see the old file or the new one, never a partial
/// one; the temporary is removed on every error path. An existing `path` that is not a
/// regular file (a symbolic link, a directory, a device such as `/dev/null`) is refused, not
/// replaced.
///
/// # Errors
/// [`Error::Write`] naming the file that failed or was refused.
///
/// # Examples
/// ```
/// use narx::write_atomic;
/// let dir = tempfile::tempdir()?;
/// let path = dir.path().join("out.txt");
/// write_atomic(&path, b"one")?;
/// write_atomic(&path, b"two")?;
/// assert_eq!(std::fs::read(&path)?, b"two");
/// // A directory is refused, not replaced, and no temporary is left behind.
/// let err = write_atomic(dir.path(), b"x").unwrap_err().to_string();
/// assert!(err.contains("is a directory"), "{err}");
/// assert_eq!(std::fs::read_dir(dir.path())?.count(), 1);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    Ok(atomic_write::write(path, bytes)?)
}

impl FileFormat {
    /// The divergence factor a file of `version` predicts with: `stored` from version
    /// `since` on (where it must be given), [`mggp::narx::DEFAULT_DIVERGENCE_FACTOR`] for an
    /// older file (which predicted with it, having no field for another).
    ///
    /// # Errors
    /// [`Error::InvalidField`] naming `divergence_factor`: a factor that is not finite and
    /// `> 0`, missing from a file of version `since` or later, or given in an older one.
    ///
    /// # Examples
    /// ```
    /// use narx::FileFormat;
    /// assert_eq!(FileFormat::divergence_factor(None, 2, 3).unwrap(), 10.0);
    /// assert_eq!(FileFormat::divergence_factor(Some(4.0), 3, 3).unwrap(), 4.0);
    /// assert!(FileFormat::divergence_factor(Some(-1.0), 3, 3).is_err());
    /// assert!(FileFormat::divergence_factor(None, 3, 3).is_err());
    /// ```
    pub fn divergence_factor(stored: Option<f64>, version: u32, since: u32) -> Result<f64, Error> {
        Self::refuse_before("divergence_factor", stored.is_some(), version, since)?;
        match stored {
            None if version < since => Ok(mggp::narx::DEFAULT_DIVERGENCE_FACTOR),
            None => Err(invalid(
                "divergence_factor",
                format!(
                    "missing, expected the factor the models predict with (format version {version})"
                ),
            )),
            Some(f) if f.is_finite() && f > 0.0 => Ok(f),
            Some(f) => Err(invalid(
                "divergence_factor",
                format!("{f}, expected a finite factor > 0"),
            )),
        }
    }

    /// Folds the top-level `seed` of a file of `version` into its `settings`, where the seed
    /// has been stored once since version `since` (at the JSON pointer `pointer`, e.g.
    /// `/mggp/seed`): an older file's seed is kept (inserted when the settings lack it, and
    /// must agree with them when they have it); a newer file has no top-level seed.
    ///
    /// # Errors
    /// [`Error::InvalidField`] naming `seed`: a top-level seed in a file of version `since`
    /// or later, one that disagrees with the settings' seed, or settings with no room for it
    /// (a value that is no object on the pointer's path).
    ///
    /// # Examples
    /// ```
    /// use narx::FileFormat;
    /// let mut settings = serde_json::json!({"mggp": {"population_size": 9}});
    /// FileFormat::fold_seed(&mut settings, "/mggp/seed", Some(7), 3, 4).unwrap();
    /// assert_eq!(settings["mggp"]["seed"], 7);
    /// assert!(FileFormat::fold_seed(&mut settings, "/mggp/seed", Some(8), 3, 4).is_err());
    /// assert!(FileFormat::fold_seed(&mut settings, "/mggp/seed", Some(7), 4, 4).is_err());
    /// ```
    pub fn fold_seed(
        settings: &mut serde_json::Value,
        pointer: &str,
        seed: Option<u64>,
        version: u32,
        since: u32,
    ) -> Result<(), Error> {
        let Some(seed) = seed else {
            return Ok(());
        };
        if version >= since {
            return Err(invalid(
                "seed",
                format!(
                    "not a field of format version {version} (the seed is stored once, in \
                     `settings`, from version {since})"
                ),
            ));
        }
        if let Some(found) = settings.pointer(pointer) {
            return match found.as_u64() {
                Some(s) if s == seed => Ok(()),
                _ => Err(invalid(
                    "seed",
                    format!("{seed}, but `settings{pointer}` is {found}: a file stores one seed"),
                )),
            };
        }
        let mut slot = settings;
        for key in pointer.trim_start_matches('/').split('/') {
            if slot.is_null() {
                *slot = serde_json::Value::Object(Default::default());
            }
            let Some(map) = slot.as_object_mut() else {
                return Err(invalid(
                    "seed",
                    format!("{seed}, and `settings` has no room for it at `{pointer}`"),
                ));
            };
            slot = map.entry(key).or_insert(serde_json::Value::Null);
        }
        *slot = seed.into();
        Ok(())
    }

    /// The seed stored at `pointer` of `settings` (see [`FileFormat::fold_seed`]), if any.
    pub fn seed(settings: &serde_json::Value, pointer: &str) -> Option<u64> {
        settings
            .pointer(pointer)
            .and_then(serde_json::Value::as_u64)
    }
}
