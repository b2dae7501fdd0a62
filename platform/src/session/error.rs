//! What can go wrong with a session file, said with the file and the byte offset.

use std::path::PathBuf;
use thiserror::Error;

/// An error of the recorder, the reader or the exporter. Every variant names the file; those
/// about the file's contents name the byte offset of the record concerned.
#[derive(Debug, Error)]
pub enum SessionError {
    #[error("{path}: cannot {action}: {source}")]
    Io {
        path: PathBuf,
        /// What was being done, e.g. "create the session file".
        action: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: {action}: {source}")]
    Mcap {
        path: PathBuf,
        action: String,
        #[source]
        source: mcap::McapError,
    },
    #[error("{path}: {action} at byte offset {offset}: {source}")]
    McapAt {
        path: PathBuf,
        action: String,
        offset: u64,
        #[source]
        source: mcap::McapError,
    },
    #[error("{path} is not an MCAP file: {detail}")]
    NotMcap { path: PathBuf, detail: String },
    #[error("{path}: record at byte offset {offset}: {detail}")]
    Damaged { path: PathBuf, offset: u64, detail: String },
    #[error("{path}: record at byte offset {offset}: {detail} (not supported by the session reader)")]
    Unsupported { path: PathBuf, offset: u64, detail: String },
    #[error("{path}: no channel with id {channel} (this recorder has {count} channels)")]
    UnknownChannel { path: PathBuf, channel: u16, count: usize },
    #[error("{path}: no topic `{topic}`; the session has: {available}")]
    UnknownTopic { path: PathBuf, topic: String, available: String },
    #[error("{path}: topic `{topic}` was added twice")]
    DuplicateTopic { path: PathBuf, topic: String },
    #[error("{path}: cannot serialise a message for topic `{topic}` to JSON: {source}")]
    Serialize {
        path: PathBuf,
        topic: String,
        #[source]
        source: serde_json::Error,
    },
    #[error(
        "{path}: message {index} of topic `{topic}` (log time {log_time_ns} ns, chunk at byte offset \
         {chunk_offset}) does not decode: {source}"
    )]
    Decode {
        path: PathBuf,
        topic: String,
        index: u64,
        log_time_ns: u64,
        chunk_offset: u64,
        #[source]
        source: serde_json::Error,
    },
    #[error("{path}: {detail}")]
    Metadata { path: PathBuf, detail: String },
    #[error("{path}: CSV: {source}")]
    Csv {
        path: PathBuf,
        #[source]
        source: csv::Error,
    },
    #[error("recorder configuration: {0}")]
    Config(String),
    #[error("{path}: the recorder thread {detail}")]
    Thread { path: PathBuf, detail: String },
}

impl SessionError {
    pub(crate) fn io(path: &std::path::Path, action: impl Into<String>, source: std::io::Error) -> Self {
        SessionError::Io { path: path.to_path_buf(), action: action.into(), source }
    }
}
