//! The session recorder: one run, one MCAP file.
//!
//! Messages are JSON (message encoding `json`), each channel described by a JSON Schema (schema
//! encoding `jsonschema`), so Foxglove and the official MCAP tools open the file as it is.
//! Chunks are compressed ([`RecorderConfig::compression`]: zstd by default, as the MCAP
//! specification and Foxglove's own writers default to; lz4 or none) and carry their CRC-32
//! (unless [`RecorderConfig::chunk_crcs`] is off). Compression happens when a chunk closes, on the
//! recorder's thread.
//!
//! Durability: a chunk is closed (its header completed, its message index written and the write
//! buffer handed to the operating system) at the first of: a message whose log time is
//! [`RecorderConfig::chunk_log_period_s`] or more after the chunk's first message; the chunk
//! open for [`RecorderConfig::chunk_wall_period_s`] of wall-clock time; the chunk reaching
//! [`RecorderConfig::max_chunk_bytes`]. A killed process therefore loses at most the open chunk:
//! at most one period. (The data are in the OS page cache at each chunk boundary; only
//! [`Recorder::finish`] waits for the disk, so a power cut can lose more.) The wall-clock rule is
//! checked when a message is written and by [`Recorder::poll`]; a writer that can go quiet must
//! call `poll` ([`super::RecorderThread`] does).
//!
//! Cost: the caller's thread pays JSON serialisation and a copy into the chunk. The recorder is
//! meant to run on its own thread ([`super::RecorderThread`]), never in the 200 Hz loop.

use super::digits::{self, MAX_DIGITS, MIN_DIGITS, SignificantDigits};
use super::layout::FLOAT_DIGITS_KEY;
use super::{SessionError, SessionInfo};
use mcap::records::MessageHeader;
use mcap::{WriteOptions, Writer};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "json";
/// Schema encoding of every channel's schema.
pub const SCHEMA_ENCODING: &str = "jsonschema";

/// `[recorder]`: when chunks close, buffer and queue sizes. Defaults: `recorder.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecorderConfig {
    /// Most log time one chunk spans [s].
    pub chunk_log_period_s: f64,
    /// Most wall-clock time a chunk stays open [s].
    pub chunk_wall_period_s: f64,
    /// A chunk closes when it holds this many bytes [B].
    pub max_chunk_bytes: u64,
    /// Buffer in front of the file [B].
    pub write_buffer_bytes: usize,
    /// Capacity of the [`super::RecorderThread`] queue [records].
    pub queue_capacity_records: usize,
    /// CRC-32 of each chunk (and of the data section), which lets a reader reject a chunk
    /// damaged on disk; truncation is detected without it.
    pub chunk_crcs: bool,
    /// How chunks are compressed: `zstd`, `lz4` or `none`.
    pub compression: ChunkCompression,
    /// The compressor's level (0: the library's default; zstd 1–19, lz4 1–12).
    pub compression_level: u32,
    /// The executive records what the flight software derives (`/telemetry`) and the simulator's
    /// truth (`/truth`) every this many ticks; what it read and wrote (`/raw/inputs`,
    /// `/raw/outputs`) and every command every tick, so the derived frames of the other ticks
    /// are recomputed bit for bit by re-running the flight software ([`crate::executive::rerun`]).
    pub derived_every_ticks: u64,
    /// Significant digits of every float in those derived frames (0: in full), [`super::digits`].
    pub derived_float_digits: u8,
}

/// `recorder.compression`: the MCAP chunk compressions the official readers all open.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ChunkCompression {
    None,
    Zstd,
    Lz4,
}

impl ChunkCompression {
    /// The writer's setting.
    fn to_mcap(self) -> Option<mcap::Compression> {
        match self {
            ChunkCompression::None => None,
            ChunkCompression::Zstd => Some(mcap::Compression::Zstd),
            ChunkCompression::Lz4 => Some(mcap::Compression::Lz4),
        }
    }

    /// Highest level the compressor takes.
    fn max_level(self) -> u32 {
        match self {
            ChunkCompression::None => 0,
            ChunkCompression::Zstd => 19,
            ChunkCompression::Lz4 => 12,
        }
    }
}

impl RecorderConfig {
    /// The defaults, `recorder.toml`, compiled in.
    pub const DEFAULT_TOML: &'static str = include_str!("../recorder.toml");

    /// Parses a `[recorder]` table (the whole TOML document holding it) and validates it.
    pub fn from_toml(text: &str) -> Result<Self, String> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Doc {
            recorder: RecorderConfig,
        }
        let doc: Doc = toml::from_str(text).map_err(|e| format!("[recorder]: {e}"))?;
        doc.recorder.validate()?;
        Ok(doc.recorder)
    }

    /// Every value in range; the error names the key.
    pub fn validate(&self) -> Result<(), String> {
        // Sub-millisecond chunks would be mostly index; over an hour defeats recovery.
        for (key, v) in
            [("chunk_log_period_s", self.chunk_log_period_s), ("chunk_wall_period_s", self.chunk_wall_period_s)]
        {
            if !(v.is_finite() && (1e-3..=3600.0).contains(&v)) {
                return Err(format!("recorder.{key} = {v}: must be between 0.001 and 3600 s"));
            }
        }
        if !(1024..=(1 << 32)).contains(&self.max_chunk_bytes) {
            return Err(format!(
                "recorder.max_chunk_bytes = {}: must be between 1 KiB and 4 GiB",
                self.max_chunk_bytes
            ));
        }
        if !(512..=(1 << 28)).contains(&self.write_buffer_bytes) {
            return Err(format!(
                "recorder.write_buffer_bytes = {}: must be between 512 B and 256 MiB",
                self.write_buffer_bytes
            ));
        }
        if !(1..=(1 << 24)).contains(&self.queue_capacity_records) {
            return Err(format!(
                "recorder.queue_capacity_records = {}: must be between 1 and 16777216",
                self.queue_capacity_records
            ));
        }
        if !(1..=200).contains(&self.derived_every_ticks) {
            return Err(format!(
                "recorder.derived_every_ticks = {}: must be between 1 (every tick) and 200",
                self.derived_every_ticks
            ));
        }
        if self.derived_float_digits != 0 && SignificantDigits::new(self.derived_float_digits).is_none() {
            return Err(format!(
                "recorder.derived_float_digits = {}: must be 0 (in full) or between {MIN_DIGITS} and {MAX_DIGITS}",
                self.derived_float_digits
            ));
        }
        // (Without compression the level is not used.)
        if self.compression != ChunkCompression::None && self.compression_level > self.compression.max_level() {
            return Err(format!(
                "recorder.compression_level = {}: {:?} takes 0 (its default) to {}",
                self.compression_level,
                self.compression,
                self.compression.max_level()
            ));
        }
        Ok(())
    }
}

impl Default for RecorderConfig {
    fn default() -> Self {
        // Compiled in and checked by `recorder_toml_loads_and_validates`.
        Self::from_toml(Self::DEFAULT_TOML).expect("recorder.toml is valid")
    }
}

/// A channel of one [`Recorder`] (its index in the order channels were added).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ChannelId(pub(crate) u16);

impl ChannelId {
    /// Position in the order the channels were added, from 0.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// What a finished session holds.
#[derive(Debug, Clone, PartialEq)]
pub struct RecorderStats {
    pub path: PathBuf,
    /// Messages written.
    pub messages: u64,
    /// Chunks closed.
    pub chunks: u64,
    /// File size at the end [B].
    pub file_bytes: u64,
    /// First and last log time written [ns].
    pub log_time_range_ns: Option<(u64, u64)>,
    /// Records the [`super::RecorderThread`] dropped because its queue was full (0 for a bare
    /// [`Recorder`]).
    pub dropped: u64,
    /// Records the [`super::RecorderThread`] skipped because the recorder refused them (an
    /// unknown channel, a value serde_json cannot write), and the first such error.
    pub rejected: u64,
    pub first_rejection: Option<String>,
}

struct ChannelSlot {
    mcap_id: u16,
    topic: String,
    sequence: u32,
    /// Floats rounded to these significant digits; `None`: in full.
    digits: Option<SignificantDigits>,
}

/// The chunk being filled.
struct OpenChunk {
    /// Log time of its first message.
    first_log_ns: Option<u64>,
    opened_at: Instant,
    bytes: u64,
}

/// Size of a message record besides its data: opcode, length, channel id, sequence, two times.
const MESSAGE_RECORD_OVERHEAD: u64 = 1 + 8 + 2 + 4 + 8 + 8;

/// Writes one session file. See the module documentation for the guarantees.
///
/// Dropping it without [`Recorder::finish`] still completes the file, ignoring errors.
pub struct Recorder {
    path: PathBuf,
    writer: Writer<BufWriter<File>>,
    channels: Vec<ChannelSlot>,
    /// Reused serialisation buffer: no allocation per message once warm.
    scratch: Vec<u8>,
    open: Option<OpenChunk>,
    log_period_ns: u64,
    wall_period: Duration,
    max_chunk_bytes: u64,
    messages: u64,
    chunks: u64,
    log_range_ns: Option<(u64, u64)>,
    derived_digits: Option<SignificantDigits>,
}

impl Recorder {
    /// Creates (or replaces) `path` with the default [`RecorderConfig`].
    pub fn create(path: &Path, metadata: SessionInfo) -> Result<Recorder, SessionError> {
        Self::create_with(path, metadata, &RecorderConfig::default())
    }

    /// Creates (or replaces) `path`: MCAP header and the session's Metadata record, handed to the
    /// operating system before this returns.
    pub fn create_with(path: &Path, metadata: SessionInfo, config: &RecorderConfig) -> Result<Recorder, SessionError> {
        config.validate().map_err(SessionError::Config)?;
        let file = File::create(path).map_err(|e| SessionError::io(path, "create the session file", e))?;
        let options = WriteOptions::new()
            .compression(config.compression.to_mcap())
            .compression_level(config.compression_level)
            // Chunks are closed by this recorder's rules, not by mcap's size target.
            .chunk_size(None)
            // zstd on this thread. mcap's default starts a zstd worker per physical core, which
            // then competes with the control loop and the recorder itself for the cores.
            .compression_threads(0)
            .calculate_chunk_crcs(config.chunk_crcs)
            .calculate_data_section_crc(config.chunk_crcs)
            .library(format!("iacs-platform/{} ({})", env!("CARGO_PKG_VERSION"), mcap::LIBRARY_IDENTIFIER));
        let mcap_err =
            |action: &str, source| SessionError::Mcap { path: path.to_path_buf(), action: action.into(), source };
        let mut writer = Writer::with_options(BufWriter::with_capacity(config.write_buffer_bytes, file), options)
            .map_err(|e| mcap_err("write the MCAP header", e))?;
        writer.write_metadata(&metadata.to_metadata()).map_err(|e| mcap_err("write the session metadata", e))?;
        writer.flush().map_err(|e| mcap_err("flush the session metadata", e))?;
        Ok(Recorder {
            path: path.to_path_buf(),
            writer,
            channels: Vec::new(),
            scratch: Vec::with_capacity(4096),
            open: None,
            log_period_ns: (config.chunk_log_period_s * 1e9).round() as u64,
            wall_period: Duration::from_secs_f64(config.chunk_wall_period_s),
            max_chunk_bytes: config.max_chunk_bytes,
            messages: 0,
            chunks: 0,
            log_range_ns: None,
            derived_digits: SignificantDigits::new(config.derived_float_digits),
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Adds a channel: `topic` (unique in the session), its schema's name and its JSON Schema.
    pub fn add_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        json_schema: &serde_json::Value,
    ) -> Result<ChannelId, SessionError> {
        self.add_channel_with(topic, schema_name, json_schema, None)
    }

    fn add_channel_with(
        &mut self,
        topic: &str,
        schema_name: &str,
        json_schema: &serde_json::Value,
        digits: Option<SignificantDigits>,
    ) -> Result<ChannelId, SessionError> {
        if self.channels.iter().any(|c| c.topic == topic) {
            return Err(SessionError::DuplicateTopic { path: self.path.clone(), topic: topic.into() });
        }
        let index = u16::try_from(self.channels.len()).map_err(|_| SessionError::Mcap {
            path: self.path.clone(),
            action: format!("add channel `{topic}`"),
            source: mcap::McapError::TooManyChannels,
        })?;
        let schema = serde_json::to_vec(json_schema).map_err(|source| SessionError::Serialize {
            path: self.path.clone(),
            topic: topic.into(),
            source,
        })?;
        let mcap_err = |source| SessionError::Mcap {
            path: self.path.clone(),
            action: format!("add channel `{topic}` (schema `{schema_name}`)"),
            source,
        };
        let schema_id = self.writer.add_schema(schema_name, SCHEMA_ENCODING, &schema).map_err(mcap_err)?;
        // A reader learns from the channel how its floats were written (`ChannelInfo::float_digits`).
        let metadata: BTreeMap<String, String> =
            digits.map(|d| (FLOAT_DIGITS_KEY.to_string(), d.digits().to_string())).into_iter().collect();
        let mcap_id = self.writer.add_channel(schema_id, topic, MESSAGE_ENCODING, &metadata).map_err(mcap_err)?;
        self.channels.push(ChannelSlot { mcap_id, topic: topic.into(), sequence: 0, digits });
        // The schema and channel records went into the open chunk.
        let bytes = schema.len() as u64 + topic.len() as u64 + schema_name.len() as u64 + 64;
        self.open.get_or_insert_with(|| OpenChunk { first_log_ns: None, opened_at: Instant::now(), bytes: 0 }).bytes +=
            bytes;
        Ok(ChannelId(index))
    }

    /// Adds a channel whose schema `schemars` derives from `T`.
    pub fn add_channel_for<T: schemars::JsonSchema>(&mut self, topic: &str) -> Result<ChannelId, SessionError> {
        let schema = schemars::schema_for!(T);
        self.add_channel(topic, &T::schema_name(), schema.as_value())
    }

    /// Adds a channel of derived frames: like [`Self::add_channel_for`], its floats written to
    /// `recorder.derived_float_digits` significant digits (in full where that is 0).
    pub fn add_derived_channel_for<T: schemars::JsonSchema>(&mut self, topic: &str) -> Result<ChannelId, SessionError> {
        let schema = schemars::schema_for!(T);
        self.add_channel_with(topic, &T::schema_name(), schema.as_value(), self.derived_digits)
    }

    /// Serialises `msg` to JSON and writes it. Non-finite floats become JSON `null`.
    pub fn write<T: Serialize + ?Sized>(
        &mut self,
        ch: ChannelId,
        log_time_ns: u64,
        msg: &T,
    ) -> Result<(), SessionError> {
        let mut buf = std::mem::take(&mut self.scratch);
        buf.clear();
        let written = match self.channels.get(ch.index()).and_then(|c| c.digits) {
            Some(d) => digits::to_writer(&mut buf, msg, d),
            None => serde_json::to_writer(&mut buf, msg),
        };
        let result = match written {
            Ok(()) => self.write_json(ch, log_time_ns, &buf),
            Err(source) => Err(SessionError::Serialize {
                path: self.path.clone(),
                topic: self.channels.get(ch.index()).map(|c| c.topic.clone()).unwrap_or_default(),
                source,
            }),
        };
        self.scratch = buf;
        result
    }

    /// Writes a message already serialised to JSON (not checked: the caller vouches for it).
    pub fn write_json(&mut self, ch: ChannelId, log_time_ns: u64, json: &[u8]) -> Result<(), SessionError> {
        if ch.index() >= self.channels.len() {
            return Err(SessionError::UnknownChannel {
                path: self.path.clone(),
                channel: ch.0,
                count: self.channels.len(),
            });
        }
        let now = Instant::now();
        if let Some(open) = &self.open {
            // Log time counts from the chunk's first message; an earlier one (several producers
            // slightly out of step) does not close the chunk.
            let log_span = open.first_log_ns.map_or(0, |t0| log_time_ns.saturating_sub(t0));
            if log_span >= self.log_period_ns
                || now.saturating_duration_since(open.opened_at) >= self.wall_period
                || open.bytes >= self.max_chunk_bytes
            {
                self.flush()?;
            }
        }
        let slot = &mut self.channels[ch.index()];
        let header = MessageHeader {
            channel_id: slot.mcap_id,
            sequence: slot.sequence,
            log_time: log_time_ns,
            publish_time: log_time_ns,
        };
        if let Err(source) = self.writer.write_to_known_channel(&header, json) {
            return Err(SessionError::Mcap {
                path: self.path.clone(),
                action: format!(
                    "write message {} of topic `{}` (log time {log_time_ns} ns)",
                    slot.sequence, slot.topic
                ),
                source,
            });
        }
        slot.sequence = slot.sequence.wrapping_add(1);
        self.messages += 1;
        self.log_range_ns = Some(widen(self.log_range_ns, log_time_ns));
        let open = self.open.get_or_insert(OpenChunk { first_log_ns: None, opened_at: now, bytes: 0 });
        open.first_log_ns.get_or_insert(log_time_ns);
        open.bytes += MESSAGE_RECORD_OVERHEAD + json.len() as u64;
        Ok(())
    }

    /// Closes the open chunk, if any, and hands everything written to the operating system.
    pub fn flush(&mut self) -> Result<(), SessionError> {
        self.writer.flush().map_err(|source| SessionError::Mcap {
            path: self.path.clone(),
            action: format!("close chunk {} (after {} messages)", self.chunks, self.messages),
            source,
        })?;
        if self.open.take().is_some() {
            self.chunks += 1;
        }
        Ok(())
    }

    /// When the open chunk must close by the wall-clock rule (`None`: no chunk open).
    pub fn wall_deadline(&self) -> Option<Instant> {
        self.open.as_ref().map(|o| o.opened_at + self.wall_period)
    }

    /// Applies the wall-clock rule now; true if it closed a chunk. Call it when no message has
    /// come for a while.
    pub fn poll(&mut self) -> Result<bool, SessionError> {
        match self.wall_deadline() {
            Some(deadline) if Instant::now() >= deadline => self.flush().map(|()| true),
            _ => Ok(false),
        }
    }

    /// Messages written so far.
    pub fn messages(&self) -> u64 {
        self.messages
    }

    /// Closes the last chunk, writes the summary (schemas, channels, statistics, chunk and
    /// metadata indexes) and the footer, and waits until the file is on disk.
    pub fn finish(self) -> Result<RecorderStats, SessionError> {
        let Recorder { path, mut writer, open, mut chunks, messages, log_range_ns, .. } = self;
        writer.finish().map_err(|source| SessionError::Mcap {
            path: path.clone(),
            action: "write the summary and footer".into(),
            source,
        })?;
        if open.is_some() {
            chunks += 1;
        }
        let file = writer
            .into_inner()
            .into_inner()
            .map_err(|e| SessionError::io(&path, "write the end of the session file", e.into_error()))?;
        file.sync_all().map_err(|e| SessionError::io(&path, "sync the session file to disk", e))?;
        let file_bytes = file.metadata().map_err(|e| SessionError::io(&path, "read the session file's size", e))?.len();
        Ok(RecorderStats {
            path,
            messages,
            chunks,
            file_bytes,
            log_time_range_ns: log_range_ns,
            dropped: 0,
            rejected: 0,
            first_rejection: None,
        })
    }
}

fn widen(range: Option<(u64, u64)>, t: u64) -> (u64, u64) {
    range.map_or((t, t), |(lo, hi)| (lo.min(t), hi.max(t)))
}

#[cfg(test)]
mod tests;
