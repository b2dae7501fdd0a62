//! Recovering a session whose writer never finished (killed, crashed, disk full).
//!
//! Such a file is a valid MCAP data section cut off somewhere: whole chunks, then perhaps a
//! chunk still being written (its header still holds the writer's placeholder length, larger
//! than the file), or a record cut in the middle. The scan reads records from the start and
//! keeps each one that is whole and intact: a chunk only when all of it parses and its CRC-32
//! matches, so no message of a damaged chunk is ever handed out. It stops at the first record
//! that is cut off or damaged, or at the end of the data section.

use super::SessionError;
use super::layout::{ChannelInfo, ChunkRef, RECORD_PREFIX, Recovery, record_prefix};
use mcap::records::{self, Record, op};
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::Path;

#[derive(Clone)]
struct SchemaEntry {
    name: String,
    encoding: String,
    data: Vec<u8>,
}

/// What the intact records so far define and hold.
#[derive(Default)]
struct Found {
    schemas: HashMap<u16, SchemaEntry>,
    channels: BTreeMap<u16, records::Channel>,
    counts: BTreeMap<u16, u64>,
    time_range_ns: Option<(u64, u64)>,
    chunks: Vec<ChunkRef>,
    metadata: Vec<records::Metadata>,
    messages: u64,
}

/// One chunk's contents, kept only if the whole chunk is intact.
#[derive(Default)]
struct ChunkFound {
    schemas: Vec<(u16, SchemaEntry)>,
    channels: Vec<records::Channel>,
    counts: BTreeMap<u16, u64>,
    time_range_ns: Option<(u64, u64)>,
}

impl Found {
    fn add_schema(&mut self, id: u16, s: SchemaEntry) -> Result<(), String> {
        match self.schemas.get(&id) {
            Some(old) if old.name != s.name || old.encoding != s.encoding || old.data != s.data => {
                Err(format!("schema {id} redefined differently"))
            }
            Some(_) => Ok(()),
            None => {
                self.schemas.insert(id, s);
                Ok(())
            }
        }
    }

    fn add_channel(&mut self, c: records::Channel) -> Result<(), String> {
        if c.schema_id != 0 && !self.schemas.contains_key(&c.schema_id) {
            return Err(format!("channel `{}` refers to schema {}, not defined before it", c.topic, c.schema_id));
        }
        match self.channels.get(&c.id) {
            Some(old) if *old != c => Err(format!("channel {} redefined differently", c.id)),
            Some(_) => Ok(()),
            None => {
                self.channels.insert(c.id, c);
                Ok(())
            }
        }
    }

    /// Checks a chunk against what is known, then adds it. Nothing is added on error.
    fn commit(&mut self, chunk: ChunkFound, offset: u64, length: u64) -> Result<(), String> {
        // Definitions are few (one per channel): check on copies, keep them only if all is well.
        let (schemas, channels) = (self.schemas.clone(), self.channels.clone());
        let result = (|| {
            for (id, s) in chunk.schemas {
                self.add_schema(id, s)?;
            }
            for c in chunk.channels {
                self.add_channel(c)?;
            }
            match chunk.counts.keys().find(|id| !self.channels.contains_key(id)) {
                Some(id) => Err(format!("a message refers to channel {id}, not defined before it")),
                None => Ok(()),
            }
        })();
        if let Err(e) = result {
            (self.schemas, self.channels) = (schemas, channels);
            return Err(e);
        }
        for (id, n) in &chunk.counts {
            *self.counts.entry(*id).or_insert(0) += n;
            self.messages += n;
        }
        if let Some((lo, hi)) = chunk.time_range_ns {
            self.time_range_ns = Some(self.time_range_ns.map_or((lo, hi), |(a, b)| (a.min(lo), b.max(hi))));
        }
        self.chunks.push(ChunkRef { offset, length, channels: Some(chunk.counts.keys().copied().collect()) });
        Ok(())
    }
}

/// Parses one chunk record's body completely, CRC included.
fn scan_chunk(body: &[u8]) -> Result<ChunkFound, String> {
    let Record::Chunk { header, data } = mcap::parse_record(op::CHUNK, body).map_err(|e| e.to_string())? else {
        return Err("not a chunk".into());
    };
    let mut found = ChunkFound::default();
    for rec in mcap::read::ChunkReader::new(header, &data).map_err(|e| e.to_string())? {
        match rec.map_err(|e| e.to_string())? {
            Record::Schema { header, data } => found.schemas.push((
                header.id,
                SchemaEntry { name: header.name, encoding: header.encoding, data: data.into_owned() },
            )),
            Record::Channel(c) => found.channels.push(c),
            Record::Message { header, .. } => {
                *found.counts.entry(header.channel_id).or_insert(0) += 1;
                let t = header.log_time;
                found.time_range_ns = Some(found.time_range_ns.map_or((t, t), |(lo, hi)| (lo.min(t), hi.max(t))));
            }
            _ => {}
        }
    }
    Ok(found)
}

fn opcode_name(opcode: u8) -> String {
    match opcode {
        op::HEADER => "header".into(),
        op::FOOTER => "footer".into(),
        op::SCHEMA => "schema".into(),
        op::CHANNEL => "channel".into(),
        op::MESSAGE => "message".into(),
        op::CHUNK => "chunk".into(),
        op::MESSAGE_INDEX => "message index".into(),
        op::CHUNK_INDEX => "chunk index".into(),
        op::ATTACHMENT => "attachment".into(),
        op::ATTACHMENT_INDEX => "attachment index".into(),
        op::STATISTICS => "statistics".into(),
        op::METADATA => "metadata".into(),
        op::METADATA_INDEX => "metadata index".into(),
        op::SUMMARY_OFFSET => "summary offset".into(),
        op::DATA_END => "data end".into(),
        other => format!("opcode {other:#04x}"),
    }
}

/// What the scan recovered, for the reader to open the session with.
pub(super) struct Scanned {
    /// Sorted by id.
    pub channels: Vec<ChannelInfo>,
    pub chunks: Vec<ChunkRef>,
    pub time_range_ns: Option<(u64, u64)>,
    pub metadata: Vec<records::Metadata>,
    pub recovery: Recovery,
}

/// Scans `file` (whose first 8 bytes are the magic) and keeps every intact record.
pub(super) fn scan(
    path: &Path,
    file: File,
    file_bytes: u64,
    summary_unavailable: String,
) -> Result<Scanned, SessionError> {
    let io_err = |e, pos: u64| SessionError::io(path, format!("read the record at byte offset {pos}"), e);
    let mut r = BufReader::with_capacity(1 << 20, file);
    let mut pos = mcap::MAGIC.len() as u64;
    r.seek(SeekFrom::Start(pos)).map_err(|e| io_err(e, pos))?;
    let mut found = Found::default();
    let mut body = Vec::new();
    let reason = loop {
        let remaining = file_bytes - pos;
        if remaining == 0 {
            break "the file ends after an intact record, with no data-end record, summary or footer: the writer did \
                   not finish"
                .to_string();
        }
        if remaining < RECORD_PREFIX {
            break format!("{remaining} bytes left: a record cut off in its opcode and length");
        }
        let mut prefix = [0u8; RECORD_PREFIX as usize];
        r.read_exact(&mut prefix).map_err(|e| io_err(e, pos))?;
        let (opcode, len) = record_prefix(&prefix);
        let room = remaining - RECORD_PREFIX;
        if len > room {
            // The mcap writer puts a chunk's real length in only when it closes the chunk.
            let open =
                if opcode == op::CHUNK && len == u64::MAX { " (the chunk the writer still had open)" } else { "" };
            break format!(
                "{} record of {len} bytes, but only {room} bytes follow: cut off{open}",
                opcode_name(opcode)
            );
        }
        body.resize(len as usize, 0);
        r.read_exact(&mut body).map_err(|e| io_err(e, pos))?;
        let end = pos + RECORD_PREFIX + len;
        match opcode {
            op::CHUNK => {
                if let Err(detail) = scan_chunk(&body).and_then(|c| found.commit(c, pos, RECORD_PREFIX + len)) {
                    break format!("damaged chunk: {detail}");
                }
            }
            op::MESSAGE => {
                return Err(SessionError::Unsupported {
                    path: path.into(),
                    offset: pos,
                    detail: "a message outside any chunk".into(),
                });
            }
            op::DATA_END | op::FOOTER => {
                pos = end;
                break format!(
                    "end of the data section ({} record); the summary after it is missing or damaged",
                    opcode_name(opcode)
                );
            }
            _ => {
                let kept = match mcap::parse_record(opcode, &body) {
                    Ok(Record::Schema { header, data }) => found.add_schema(
                        header.id,
                        SchemaEntry { name: header.name, encoding: header.encoding, data: data.into_owned() },
                    ),
                    Ok(Record::Channel(c)) => found.add_channel(c),
                    Ok(Record::Metadata(m)) => {
                        found.metadata.push(m);
                        Ok(())
                    }
                    Ok(_) => Ok(()),
                    Err(e) => Err(e.to_string()),
                };
                if let Err(detail) = kept {
                    break format!("damaged {} record: {detail}", opcode_name(opcode));
                }
            }
        }
        pos = end;
    };
    let channels = found
        .channels
        .values()
        .map(|c| {
            let schema = found.schemas.get(&c.schema_id).map(|s| (s.name.as_str(), s.encoding.as_str(), &*s.data));
            let count = found.counts.get(&c.id).copied().unwrap_or(0);
            ChannelInfo::new(c.id, &c.topic, &c.message_encoding, schema, count, &c.metadata)
        })
        .collect();
    let recovery = Recovery {
        summary_unavailable,
        file_bytes,
        valid_bytes: pos,
        chunks: found.chunks.len(),
        messages: found.messages,
        reason,
    };
    Ok(Scanned {
        channels,
        chunks: found.chunks,
        time_range_ns: found.time_range_ns,
        metadata: found.metadata,
        recovery,
    })
}

#[cfg(test)]
mod tests;
