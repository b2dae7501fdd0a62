//! The pieces of a session file the reader keeps, whichever way it was opened (through the
//! summary, [`super::reader`], or by the recovery scan, [`super::recovery`]): its channels, where
//! its chunks are, how complete it is, and the 9-byte prefix every MCAP record starts with.

use super::digits::SignificantDigits;
use std::collections::BTreeMap;

/// Channel metadata key: the significant digits of the channel's floats.
pub const FLOAT_DIGITS_KEY: &str = "float_digits";

/// One channel of a session.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelInfo {
    /// The MCAP channel id.
    pub id: u16,
    pub topic: String,
    /// `json` for sessions written by the recorder.
    pub message_encoding: String,
    pub schema_name: String,
    /// `jsonschema` for sessions written by the recorder.
    pub schema_encoding: String,
    /// The schema's text.
    pub schema: String,
    /// Messages of this channel in the file (in the recovered part, for a recovered file).
    pub message_count: u64,
    /// The channel record's metadata (the recorder writes `float_digits` on channels it
    /// rounds, [`super::digits`]).
    pub metadata: BTreeMap<String, String>,
}

impl ChannelInfo {
    /// A channel as the summary or the recovery scan found it. `schema`: its schema's name,
    /// encoding and text, where the channel has one (empty strings where not); the text is
    /// taken as UTF-8, bad bytes replaced.
    pub(crate) fn new(
        id: u16,
        topic: &str,
        message_encoding: &str,
        schema: Option<(&str, &str, &[u8])>,
        message_count: u64,
        metadata: &BTreeMap<String, String>,
    ) -> ChannelInfo {
        let (schema_name, schema_encoding, schema) = match schema {
            Some((name, encoding, data)) => (name.into(), encoding.into(), String::from_utf8_lossy(data).into_owned()),
            None => Default::default(),
        };
        ChannelInfo {
            id,
            topic: topic.into(),
            message_encoding: message_encoding.into(),
            schema_name,
            schema_encoding,
            schema,
            message_count,
            metadata: metadata.clone(),
        }
    }

    /// The significant digits its floats were written with; `None`: in full (shortest
    /// round-trip text), as every session before the recorder rounded derived frames.
    pub fn float_digits(&self) -> Option<SignificantDigits> {
        self.metadata.get(FLOAT_DIGITS_KEY).and_then(|v| v.parse().ok()).and_then(SignificantDigits::new)
    }

    /// The schema parsed as JSON (a JSON Schema for sessions written by the recorder).
    pub fn json_schema(&self) -> Option<serde_json::Value> {
        serde_json::from_str(&self.schema).ok()
    }
}

/// How the file was read.
#[derive(Debug, Clone, PartialEq)]
pub enum Completeness {
    /// Complete file, opened through its summary.
    Indexed,
    /// No usable summary: what the linear scan recovered.
    Recovered(Recovery),
}

/// What the linear scan of an incomplete file found.
#[derive(Debug, Clone, PartialEq)]
pub struct Recovery {
    /// Why the summary could not be used.
    pub summary_unavailable: String,
    pub file_bytes: u64,
    /// Bytes from the start of the file to the end of the last intact record: where the scan
    /// stopped.
    pub valid_bytes: u64,
    /// Intact chunks kept.
    pub chunks: usize,
    /// Messages in those chunks.
    pub messages: u64,
    /// Why it stopped there.
    pub reason: String,
}

/// One stored chunk: where it is and which channels have messages in it.
#[derive(Debug, Clone)]
pub(crate) struct ChunkRef {
    /// Offset of the chunk record (its opcode) and the record's whole length.
    pub offset: u64,
    pub length: u64,
    /// Channel ids with messages in the chunk; `None` when the file does not say.
    pub channels: Option<Vec<u16>>,
}

/// Length of the opcode and record length in front of every record.
pub(crate) const RECORD_PREFIX: u64 = 9;

/// Opcode and body length of the record starting at `buf[0]` (`buf` holds at least 9 bytes).
pub(crate) fn record_prefix(buf: &[u8]) -> (u8, u64) {
    let mut len = [0u8; 8];
    len.copy_from_slice(&buf[1..9]);
    (buf[0], u64::from_le_bytes(len))
}
