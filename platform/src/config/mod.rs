//! Reading the TOML config files: one [`load_toml`] / [`parse_toml`], one [`ConfigError`], and
//! the value checks every section shares ([`check`]).
//!
//! Every config of the platform (the rig, the link, the flight software's fragments, the
//! diagnosis) goes through here, so that they are strict the same way: unknown keys, wrong
//! types and missing keys are `toml`'s own errors (which name the line and the key; every
//! struct is `#[serde(deny_unknown_fields)]`), values out of range are [`ConfigError::Invalid`]
//! naming the key, and an error of a file names the file.
//!
//! It is a folder of its own, not part of `sim/` or `fsw/`, because both (and `link/`,
//! `diagnosis/`) read config files and none of them should depend on another for it.

pub mod check;
#[cfg(test)]
mod tests;

use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};

/// What can go wrong with a config file.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read (the I/O error is the source).
    #[error("{}: cannot read", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// TOML syntax, a wrong type, a missing or an unknown key: `toml`'s message, which names the
    /// line and the key.
    #[error("{0}")]
    Toml(String),
    /// A value out of range or inconsistent with another; the message names the key.
    #[error("{0}")]
    Invalid(String),
    /// One of the above in the file `path`.
    #[error("{}: {error}", path.display())]
    InFile { path: PathBuf, error: Box<ConfigError> },
}

/// `ConfigError::Invalid(format!(…))`.
macro_rules! invalid {
    ($($arg:tt)*) => {
        $crate::config::ConfigError::Invalid(format!($($arg)*))
    };
}
pub(crate) use invalid;

/// A file that names its base: `extends = "nominal"` (the config compiled in, `builtin`) or
/// `extends = "PATH"` (relative to the file), then only the keys that differ. The base's tables
/// are merged key by key with the file's (an array or a value replaces the base's whole), so a
/// rig that differs from the nominal one by its centre of mass is three lines, not a copy that
/// drifts from it. Bases may extend bases, at most [`MAX_EXTENDS`] deep. A file without
/// `extends` is returned as it is.
pub fn resolve_extends(text: &str, dir: &Path, builtin: &str) -> Result<String, ConfigError> {
    resolve_at(text, dir, builtin, 0)
}

/// How deep `extends` may chain (a loop of files ends here with an error).
pub const MAX_EXTENDS: usize = 8;

fn resolve_at(text: &str, dir: &Path, builtin: &str, depth: usize) -> Result<String, ConfigError> {
    let mut table: toml::Table = parse_toml(text)?;
    let Some(base) = table.remove("extends") else { return Ok(text.to_string()) };
    let Some(base) = base.as_str() else {
        return Err(invalid!("extends must be a string (\"nominal\" or a file path), got {base}"));
    };
    if depth >= MAX_EXTENDS {
        return Err(invalid!("extends = \"{base}\": more than {MAX_EXTENDS} files deep (a loop?)"));
    }
    let base_text = if base == "nominal" {
        resolve_at(builtin, dir, builtin, depth + 1)?
    } else {
        let path = dir.join(base);
        let t = std::fs::read_to_string(&path).map_err(|source| ConfigError::Read { path: path.clone(), source })?;
        let parent = path.parent().unwrap_or(dir).to_path_buf();
        // An error is named by the innermost file it is in.
        resolve_at(&t, &parent, builtin, depth + 1).map_err(|e| match e {
            e @ (ConfigError::InFile { .. } | ConfigError::Read { .. }) => e,
            e => ConfigError::InFile { path: path.clone(), error: Box::new(e) },
        })?
    };
    let mut merged: toml::Table = parse_toml(&base_text)?;
    merge(&mut merged, table);
    toml::to_string(&merged).map_err(|e| invalid!("extends = \"{base}\": cannot merge: {e}"))
}

/// Puts `over`'s keys into `base`: tables merge, anything else replaces.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// Deserialises `text`; the error is `toml`'s message without its trailing newline.
pub fn parse_toml<T: DeserializeOwned>(text: &str) -> Result<T, ConfigError> {
    toml::from_str(text).map_err(|e| ConfigError::Toml(e.to_string().trim_end().to_string()))
}

/// Reads `path` and hands its text to `parse` (the config's own parse-and-validate); an error
/// names the file.
pub fn load_toml<T>(path: &Path, parse: impl FnOnce(&str) -> Result<T, ConfigError>) -> Result<T, ConfigError> {
    let text =
        std::fs::read_to_string(path).map_err(|source| ConfigError::Read { path: path.to_path_buf(), source })?;
    parse(&text).map_err(|e| ConfigError::InFile { path: path.to_path_buf(), error: Box::new(e) })
}

/// [`load_toml`] for a config whose files may say `extends` ([`resolve_extends`]).
pub fn load_toml_extending<T>(
    path: &Path,
    builtin: &str,
    parse: impl FnOnce(&str) -> Result<T, ConfigError>,
) -> Result<T, ConfigError> {
    let in_file = |e| ConfigError::InFile { path: path.to_path_buf(), error: Box::new(e) };
    let text =
        std::fs::read_to_string(path).map_err(|source| ConfigError::Read { path: path.to_path_buf(), source })?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let text = resolve_extends(&text, dir, builtin).map_err(in_file)?;
    parse(&text).map_err(in_file)
}
