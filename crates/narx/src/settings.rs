//! Settings files layered over defaults: a JSON file names only the fields it changes.

use std::path::Path;

use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::error::Error;
use crate::files::read_text;

/// Layers the JSON settings file at `path` over `base`: objects merge key by key, anything
/// else replaces, so `{"identify": {"horizon": {"horizon": 30}}}` changes one field and keeps
/// the rest. Unknown fields are errors when `T` denies them.
///
/// # Errors
/// [`Error::Io`] when the file cannot be read, [`Error::InvalidSettings`]
/// naming the file for bad JSON or a field of the wrong shape.
///
/// # Examples
/// ```
/// use mggp::narx::identify::IdentifyConfig;
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("s.json");
/// std::fs::write(&path, r#"{"mggp": {"generations": 7}}"#).unwrap();
/// let c = narx::layer_file(&IdentifyConfig::default(), &path).unwrap();
/// assert_eq!(c.mggp.generations, 7);
/// assert_eq!(c.mggp.population_size, IdentifyConfig::default().mggp.population_size);
/// ```
pub fn layer_file<T: Serialize + DeserializeOwned>(base: &T, path: &Path) -> Result<T, Error> {
    let text = read_text(path)?;
    let bad = |e: serde_json::Error| Error::InvalidSettings {
        reason: format!("settings file {}: {e}", path.display()),
    };
    let layer: serde_json::Value = serde_json::from_str(&text).map_err(bad)?;
    let mut value = serde_json::to_value(base).map_err(bad)?;
    merge(&mut value, layer);
    serde_json::from_value(value).map_err(bad)
}

fn merge(base: &mut serde_json::Value, top: serde_json::Value) {
    match (base, top) {
        (serde_json::Value::Object(b), serde_json::Value::Object(t)) => {
            for (k, v) in t {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, top) => *slot = top,
    }
}
