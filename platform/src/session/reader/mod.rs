//! Reading a session back: through its summary when the file is complete, by recovery when not.
//!
//! A complete file (end magic, footer, summary) is opened from its summary alone: channels,
//! statistics, chunk and metadata indexes; nothing else is read until messages are asked for.
//! Any other file (a killed run has no summary or footer) is scanned record by record from the
//! start ([`super::recovery`]); the scan keeps every chunk that is whole and intact and stops at
//! the first damaged record. [`Session::completeness`] says which, and how much was recovered.
//!
//! Messages are read one chunk at a time (memory: one chunk), in the order they were written.

use super::info::SessionInfo;
use super::layout::{ChannelInfo, ChunkRef, Completeness, RECORD_PREFIX, record_prefix};
use super::{SessionError, recovery};
use mcap::records::{self, Record, op};
use mcap::sans_io::{SummaryReadEvent, SummaryReader, SummaryReaderOptions};
use serde::de::DeserializeOwned;
use std::borrow::Cow;
use std::collections::VecDeque;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// A session file, opened.
#[derive(Debug, Clone)]
pub struct Session {
    pub(super) path: PathBuf,
    pub(super) file_bytes: u64,
    /// Sorted by id.
    pub(super) channels: Vec<ChannelInfo>,
    pub(super) chunks: Vec<ChunkRef>,
    pub(super) time_range_ns: Option<(u64, u64)>,
    pub(super) metadata: Vec<records::Metadata>,
    pub(super) completeness: Completeness,
}

/// One message as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct RawMessage {
    pub channel_id: u16,
    /// Per-channel counter set by the recorder, from 0.
    pub sequence: u32,
    pub log_time_ns: u64,
    /// Offset of the chunk it came from (for error messages).
    pub chunk_offset: u64,
    /// The message bytes (JSON for sessions written by the recorder).
    pub data: Vec<u8>,
}

impl Session {
    /// Opens a session file: through its summary if it is complete, else by recovery.
    pub fn open(path: &Path) -> Result<Session, SessionError> {
        let mut file = File::open(path).map_err(|e| SessionError::io(path, "open the session file", e))?;
        let file_bytes = file.metadata().map_err(|e| SessionError::io(path, "read the session file's size", e))?.len();
        let mut magic = [0u8; 8];
        if file_bytes < magic.len() as u64 {
            return Err(SessionError::NotMcap {
                path: path.into(),
                detail: format!("{file_bytes} bytes, shorter than the 8-byte magic"),
            });
        }
        file.read_exact(&mut magic).map_err(|e| SessionError::io(path, "read the magic", e))?;
        if magic != mcap::MAGIC {
            return Err(SessionError::NotMcap { path: path.into(), detail: format!("starts with {magic:02x?}") });
        }
        match open_indexed(path, &mut file, file_bytes) {
            Ok(session) => Ok(session),
            Err(why) => {
                let r = recovery::scan(path, file, file_bytes, why)?;
                Ok(Session {
                    path: path.into(),
                    file_bytes,
                    channels: r.channels,
                    chunks: r.chunks,
                    time_range_ns: r.time_range_ns,
                    metadata: r.metadata,
                    completeness: Completeness::Recovered(r.recovery),
                })
            }
        }
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn file_bytes(&self) -> u64 {
        self.file_bytes
    }

    /// How the file was read, and for a recovered file how much.
    pub fn completeness(&self) -> &Completeness {
        &self.completeness
    }

    pub fn is_complete(&self) -> bool {
        self.completeness == Completeness::Indexed
    }

    /// The channels, by id.
    pub fn channels(&self) -> &[ChannelInfo] {
        &self.channels
    }

    pub fn channel(&self, topic: &str) -> Option<&ChannelInfo> {
        self.channels.iter().find(|c| c.topic == topic)
    }

    /// Messages of `topic` (None: no such topic).
    pub fn message_count(&self, topic: &str) -> Option<u64> {
        self.channel(topic).map(|c| c.message_count)
    }

    pub fn total_messages(&self) -> u64 {
        self.channels.iter().map(|c| c.message_count).sum()
    }

    /// Earliest and latest log time of any message [ns].
    pub fn time_range_ns(&self) -> Option<(u64, u64)> {
        self.time_range_ns
    }

    /// Every MCAP Metadata record (name and map), in file order.
    pub fn metadata(&self) -> &[records::Metadata] {
        &self.metadata
    }

    /// The recorder's session metadata ([`SessionInfo::METADATA_NAME`]).
    pub fn info(&self) -> Result<SessionInfo, SessionError> {
        let md = self.metadata.iter().find(|m| m.name == SessionInfo::METADATA_NAME).ok_or_else(|| {
            SessionError::Metadata {
                path: self.path.clone(),
                detail: format!(
                    "no `{}` metadata record (not written by the session recorder?)",
                    SessionInfo::METADATA_NAME
                ),
            }
        })?;
        SessionInfo::from_metadata(&md.metadata)
            .map_err(|detail| SessionError::Metadata { path: self.path.clone(), detail })
    }

    fn channel_or_err(&self, topic: &str) -> Result<&ChannelInfo, SessionError> {
        self.channel(topic).ok_or_else(|| SessionError::UnknownTopic {
            path: self.path.clone(),
            topic: topic.into(),
            available: self.channels.iter().map(|c| format!("`{}`", c.topic)).collect::<Vec<_>>().join(", "),
        })
    }

    /// The stored messages of `topic`, in the order written.
    pub fn raw_messages(&self, topic: &str) -> Result<RawMessages<'_>, SessionError> {
        let id = self.channel_or_err(topic)?.id;
        Ok(RawMessages::new(self, Some(id)))
    }

    /// The stored messages of every channel, in the order written.
    pub fn all_raw_messages(&self) -> RawMessages<'_> {
        RawMessages::new(self, None)
    }

    /// The messages of `topic` as (log time [ns], JSON value).
    pub fn messages(
        &self,
        topic: &str,
    ) -> Result<impl Iterator<Item = Result<(u64, serde_json::Value), SessionError>> + '_, SessionError> {
        self.messages_as::<serde_json::Value>(topic)
    }

    /// The messages of `topic` deserialised into `T`, as (log time [ns], value). A message that
    /// does not fit `T` is an error naming its index, log time and chunk.
    pub fn messages_as<T: DeserializeOwned>(
        &self,
        topic: &str,
    ) -> Result<impl Iterator<Item = Result<(u64, T), SessionError>> + '_, SessionError> {
        let raw = self.raw_messages(topic)?;
        let topic = topic.to_string();
        Ok(raw.enumerate().map(move |(index, m)| {
            let m = m?;
            serde_json::from_slice(&m.data).map(|v| (m.log_time_ns, v)).map_err(|source| SessionError::Decode {
                path: self.path.clone(),
                topic: topic.clone(),
                index: index as u64,
                log_time_ns: m.log_time_ns,
                chunk_offset: m.chunk_offset,
                source,
            })
        }))
    }
}

/// Iterator over stored messages, one chunk in memory at a time. After an error it ends.
pub struct RawMessages<'s> {
    session: &'s Session,
    channel: Option<u16>,
    file: Option<File>,
    next_chunk: usize,
    pending: VecDeque<RawMessage>,
    buf: Vec<u8>,
    done: bool,
}

impl<'s> RawMessages<'s> {
    fn new(session: &'s Session, channel: Option<u16>) -> Self {
        RawMessages {
            session,
            channel,
            file: None,
            next_chunk: 0,
            pending: VecDeque::new(),
            buf: Vec::new(),
            done: false,
        }
    }

    fn load(&mut self, chunk: &ChunkRef) -> Result<(), SessionError> {
        let path = &self.session.path;
        let file = match &mut self.file {
            Some(f) => f,
            None => self.file.insert(File::open(path).map_err(|e| SessionError::io(path, "open the session file", e))?),
        };
        let damaged = |detail: String| SessionError::Damaged { path: path.clone(), offset: chunk.offset, detail };
        let len = usize::try_from(chunk.length).map_err(|_| damaged(format!("chunk of {} bytes", chunk.length)))?;
        if chunk.length < RECORD_PREFIX {
            return Err(damaged(format!("chunk record of {len} bytes is shorter than its prefix")));
        }
        self.buf.resize(len, 0);
        file.seek(SeekFrom::Start(chunk.offset))
            .and_then(|_| file.read_exact(&mut self.buf))
            .map_err(|e| SessionError::io(path, format!("read the chunk at byte offset {}", chunk.offset), e))?;
        // The chunk's CRC is checked at its end, before anything of it is handed out.
        let mut found = Vec::new();
        for_each_chunk_message(path, chunk.offset, &self.buf, |header, data| {
            if self.channel.is_none_or(|c| c == header.channel_id) {
                found.push(RawMessage {
                    channel_id: header.channel_id,
                    sequence: header.sequence,
                    log_time_ns: header.log_time,
                    chunk_offset: chunk.offset,
                    data: data.into_owned(),
                });
            }
            Ok(())
        })?;
        self.pending.extend(found);
        Ok(())
    }
}

impl Iterator for RawMessages<'_> {
    type Item = Result<RawMessage, SessionError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(m) = self.pending.pop_front() {
                return Some(Ok(m));
            }
            if self.done {
                return None;
            }
            let session = self.session;
            let wanted = |c: &ChunkRef| match (self.channel, &c.channels) {
                (Some(id), Some(ids)) => ids.contains(&id),
                _ => true,
            };
            let Some(i) = (self.next_chunk..session.chunks.len()).find(|&i| wanted(&session.chunks[i])) else {
                self.done = true;
                return None;
            };
            self.next_chunk = i + 1;
            if let Err(e) = self.load(&session.chunks[i]) {
                self.done = true;
                return Some(Err(e));
            }
        }
    }
}

/// Hands each message of a chunk record to `f`, in file order. `record` is the whole record as
/// read from byte offset `offset` of `path` (opcode and length included). The chunk's CRC is
/// checked when its end is reached, so `f` may have seen messages of a chunk that then fails:
/// callers keep nothing of a chunk that returns an error. An error of `f` stops the walk.
pub(super) fn for_each_chunk_message(
    path: &Path,
    offset: u64,
    record: &[u8],
    mut f: impl FnMut(&records::MessageHeader, Cow<'_, [u8]>) -> Result<(), SessionError>,
) -> Result<(), SessionError> {
    let damaged = |detail: String| SessionError::Damaged { path: path.into(), offset, detail };
    if (record.len() as u64) < RECORD_PREFIX {
        return Err(damaged(format!("chunk record of {} bytes is shorter than its prefix", record.len())));
    }
    let (opcode, body_len) = record_prefix(record);
    let expected = record.len() as u64 - RECORD_PREFIX;
    if opcode != op::CHUNK || body_len != expected {
        return Err(damaged(format!(
            "expected a chunk record of {expected} bytes, found opcode {opcode:#04x} of {body_len} bytes"
        )));
    }
    let mcap_err = |source| SessionError::McapAt { path: path.into(), action: "read chunk".into(), offset, source };
    let Record::Chunk { header, data } =
        mcap::parse_record(op::CHUNK, &record[RECORD_PREFIX as usize..]).map_err(mcap_err)?
    else {
        return Err(damaged("not a chunk".into()));
    };
    for rec in mcap::read::ChunkReader::new(header, &data).map_err(mcap_err)? {
        if let Record::Message { header, data } = rec.map_err(mcap_err)? {
            f(&header, data)?;
        }
    }
    Ok(())
}

/// The summary route. Err: why it cannot be used (the caller then recovers).
fn open_indexed(path: &Path, file: &mut File, file_bytes: u64) -> Result<Session, String> {
    // Magic, footer record (9 + 20 bytes), magic.
    const FOOTER_AND_MAGICS: u64 = 8 + 9 + 20 + 8;
    if file_bytes < FOOTER_AND_MAGICS {
        return Err(format!("{file_bytes} bytes: too short to hold a footer"));
    }
    let mut end = [0u8; 8];
    file.seek(SeekFrom::Start(file_bytes - 8))
        .and_then(|_| file.read_exact(&mut end))
        .map_err(|e| format!("cannot read the end magic: {e}"))?;
    if end != mcap::MAGIC {
        return Err("no end magic: the writer did not finish (killed, or still writing)".into());
    }
    let summary = read_summary(file, file_bytes).map_err(|e| format!("summary unreadable: {e}"))?;
    let summary = summary.ok_or("the file has no summary section")?;
    let stats = summary.stats.as_ref().ok_or("the summary has no statistics record")?;
    if stats.message_count > 0 && summary.chunk_indexes.is_empty() {
        return Err("the summary indexes no chunks".into());
    }
    let mut chunks = Vec::with_capacity(summary.chunk_indexes.len());
    for ci in &summary.chunk_indexes {
        if ci.chunk_start_offset.checked_add(ci.chunk_length).is_none_or(|e| e > file_bytes) {
            return Err(format!("chunk index points past the end of the file (offset {})", ci.chunk_start_offset));
        }
        let channels =
            (!ci.message_index_offsets.is_empty()).then(|| ci.message_index_offsets.keys().copied().collect());
        chunks.push(ChunkRef { offset: ci.chunk_start_offset, length: ci.chunk_length, channels });
    }
    let mut channels: Vec<ChannelInfo> = summary
        .channels
        .values()
        .map(|c| {
            let schema = c.schema.as_deref().map(|s| (s.name.as_str(), s.encoding.as_str(), &*s.data));
            let count = stats.channel_message_counts.get(&c.id).copied().unwrap_or(0);
            ChannelInfo::new(c.id, &c.topic, &c.message_encoding, schema, count, &c.metadata)
        })
        .collect();
    channels.sort_by_key(|c| c.id);
    let mut metadata = Vec::with_capacity(summary.metadata_indexes.len());
    for mi in &summary.metadata_indexes {
        metadata.push(read_metadata(file, file_bytes, mi)?);
    }
    Ok(Session {
        path: path.into(),
        file_bytes,
        channels,
        chunks,
        time_range_ns: (stats.message_count > 0).then_some((stats.message_start_time, stats.message_end_time)),
        metadata,
        completeness: Completeness::Indexed,
    })
}

pub(super) fn read_summary(file: &mut File, file_bytes: u64) -> mcap::McapResult<Option<mcap::Summary>> {
    let mut reader = SummaryReader::new_with_options(SummaryReaderOptions::default().with_file_size(file_bytes));
    while let Some(event) = reader.next_event() {
        match event? {
            SummaryReadEvent::ReadRequest(n) => {
                let got = file.read(reader.insert(n))?;
                reader.notify_read(got);
            }
            SummaryReadEvent::SeekRequest(to) => {
                let pos = file.seek(to)?;
                reader.notify_seeked(pos);
            }
        }
    }
    Ok(reader.finish())
}

fn read_metadata(file: &mut File, file_bytes: u64, mi: &records::MetadataIndex) -> Result<records::Metadata, String> {
    let bad = |d: String| format!("metadata `{}` at byte offset {}: {d}", mi.name, mi.offset);
    if mi.length < RECORD_PREFIX || mi.offset.checked_add(mi.length).is_none_or(|e| e > file_bytes) {
        return Err(bad(format!("index length {} does not fit the file", mi.length)));
    }
    let mut buf = vec![0u8; mi.length as usize];
    file.seek(SeekFrom::Start(mi.offset)).and_then(|_| file.read_exact(&mut buf)).map_err(|e| bad(e.to_string()))?;
    let (opcode, body_len) = record_prefix(&buf);
    if opcode != op::METADATA || body_len != mi.length - RECORD_PREFIX {
        return Err(bad(format!("index points at opcode {opcode:#04x} of {body_len} bytes")));
    }
    match mcap::parse_record(op::METADATA, &buf[RECORD_PREFIX as usize..]) {
        Ok(Record::Metadata(m)) => Ok(m),
        Ok(_) => Err(bad("not a metadata record".into())),
        Err(e) => Err(bad(e.to_string())),
    }
}

#[cfg(test)]
mod tests;
