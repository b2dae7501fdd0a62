//! Who, when and with what configuration: the session's MCAP Metadata record.
//!
//! One record named [`SessionInfo::METADATA_NAME`], written first in the file (so a truncated
//! file keeps it). MCAP metadata is a string-to-string map; the entries are:
//!
//! | key                  | value                                                        |
//! |----------------------|--------------------------------------------------------------|
//! | `session_id`         | the id, as given                                             |
//! | `start_time_unix_ns` | decimal integer, ns since 1970-01-01 UTC                     |
//! | `config.<key>`       | the JSON text of one configuration summary value             |
//!
//! Readers ignore other keys, so a later recorder can add some.

use serde::Serialize;
use std::collections::BTreeMap;
use std::time::{SystemTime, UNIX_EPOCH};

/// The metadata of one session.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionInfo {
    pub session_id: String,
    /// Wall-clock start of the session [ns since the Unix epoch].
    pub start_time_unix_ns: u64,
    /// Configuration summary: key → any JSON value (a number, a string, a whole config table).
    pub config: BTreeMap<String, serde_json::Value>,
}

const KEY_ID: &str = "session_id";
const KEY_START: &str = "start_time_unix_ns";
const CONFIG_PREFIX: &str = "config.";

impl SessionInfo {
    /// Name of the MCAP Metadata record that holds it.
    pub const METADATA_NAME: &'static str = "iacs.session";

    /// A session starting now, with an empty configuration summary.
    pub fn new(session_id: impl Into<String>) -> Self {
        SessionInfo { session_id: session_id.into(), start_time_unix_ns: unix_now_ns(), config: BTreeMap::new() }
    }

    /// An id that does not repeat across runs on one machine: `<prefix>-<unix ms>-<pid>`.
    pub fn unique_id(prefix: &str) -> String {
        format!("{prefix}-{}-{}", unix_now_ns() / 1_000_000, std::process::id())
    }

    /// Adds one configuration summary entry (any serialisable value, e.g. a config struct).
    pub fn with_config(mut self, key: &str, value: &impl Serialize) -> Result<Self, serde_json::Error> {
        self.config.insert(key.to_string(), serde_json::to_value(value)?);
        Ok(self)
    }

    pub(crate) fn to_metadata(&self) -> mcap::records::Metadata {
        let mut metadata = BTreeMap::new();
        metadata.insert(KEY_ID.to_string(), self.session_id.clone());
        metadata.insert(KEY_START.to_string(), self.start_time_unix_ns.to_string());
        for (k, v) in &self.config {
            metadata.insert(format!("{CONFIG_PREFIX}{k}"), v.to_string());
        }
        mcap::records::Metadata { name: Self::METADATA_NAME.to_string(), metadata }
    }

    /// Reads it back from the record's map; the error says which entry is wrong.
    pub(crate) fn from_metadata(map: &BTreeMap<String, String>) -> Result<Self, String> {
        let session_id =
            map.get(KEY_ID).ok_or_else(|| format!("metadata `{}` has no `{KEY_ID}`", Self::METADATA_NAME))?;
        let start =
            map.get(KEY_START).ok_or_else(|| format!("metadata `{}` has no `{KEY_START}`", Self::METADATA_NAME))?;
        let start_time_unix_ns = start.parse::<u64>().map_err(|e| {
            format!("metadata `{}`: `{KEY_START}` = {start:?} is not an integer: {e}", Self::METADATA_NAME)
        })?;
        let mut config = BTreeMap::new();
        for (k, v) in map {
            if let Some(key) = k.strip_prefix(CONFIG_PREFIX) {
                let value = serde_json::from_str(v)
                    .map_err(|e| format!("metadata `{}`: `{k}` is not JSON: {e}", Self::METADATA_NAME))?;
                config.insert(key.to_string(), value);
            }
        }
        Ok(SessionInfo { session_id: session_id.clone(), start_time_unix_ns, config })
    }
}

fn unix_now_ns() -> u64 {
    // A clock before 1970 would be a broken machine; 0 then marks the start time as unknown.
    SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_nanos() as u64).unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metadata_round_trip_and_errors_name_the_entry() {
        let info = SessionInfo::new("batch-1")
            .with_config("control_period_s", &0.005)
            .and_then(|i| i.with_config("effects", &serde_json::json!({"cm_offset": true, "substeps": 1})))
            .unwrap();
        let md = info.to_metadata();
        println!("metadata record: {:?}", md.metadata);
        assert_eq!(md.metadata["config.control_period_s"], "0.005");
        assert_eq!(SessionInfo::from_metadata(&md.metadata).unwrap(), info);

        let mut bad = md.metadata.clone();
        bad.insert(KEY_START.into(), "yesterday".into());
        let e = SessionInfo::from_metadata(&bad).unwrap_err();
        println!("{e}");
        assert!(e.contains("start_time_unix_ns") && e.contains("yesterday"));
        let mut bad = md.metadata;
        bad.insert("config.x".into(), "{not json".into());
        assert!(SessionInfo::from_metadata(&bad).unwrap_err().contains("config.x"));
    }
}
