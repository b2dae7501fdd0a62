//! Time-indexed access to the topics of a session, for replay and plotting.
//!
//! [`SessionIndex`] opens a session through its summary: the chunk indexes give each chunk's
//! byte range, its earliest and latest log time and where each channel's message index is. A
//! lookup by time picks the chunk from those times, reads that channel's message index (a few
//! kB: the log times of its messages in the chunk) and decodes only the chunk that holds the
//! answer. A file without a summary (a recording still running, or killed) is opened by the
//! reader's recovery scan; each intact chunk's times then come from its header, and a channel's
//! message times from decoding the chunk.
//!
//! Times are seconds of log time, `log_time_ns / 1e9` ([`ns_to_s`]); a time given in seconds
//! selects exactly the messages whose `ns_to_s(log_time_ns)` compares so.
//!
//! Caches, all bounded except the message times: the log times of each (topic, chunk) once read
//! (8 bytes a message, kept while the index lives), the last few decoded chunks
//! ([`SessionIndexConfig::decoded_chunks`]; a seek and the play that follows read a chunk once),
//! and for range queries one column of values per (topic, field, chunk)
//! ([`SessionIndexConfig::column_cache_bytes`]), so a repeated query over an hour parses nothing.
//!
//! Messages of one topic are handed out in log-time order. Within a chunk they are sorted by log
//! time (file order among equal times); from chunk to chunk the recorder's clock does not go back,
//! and a topic whose log time does go back across chunks gets an error from the ordered reads
//! ([`SessionIndex::messages_between`], the replay cursor) instead of messages out of order. The
//! lookups ([`SessionIndex::first_at_or_after`], [`SessionIndex::last_at_or_before`]) and range
//! queries are correct in either case.

use super::SessionError;
use super::reader::{Completeness, RECORD_PREFIX, Session, for_each_chunk_message, read_summary, record_prefix};
use mcap::records::{Record, op};
use serde::Deserialize;
use serde::de::{self, DeserializeOwned, DeserializeSeed, Deserializer, IgnoredAny, MapAccess, SeqAccess, Visitor};
use shared::protocol::Bucket;
use std::cell::Cell;
use std::collections::{BTreeMap, HashMap, VecDeque};
use std::fmt;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::ops::Range;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, OnceLock};

/// Most buckets one range query may ask for (the link protocol allows 10 000; this bounds the
/// memory a caller can make the index allocate).
pub const MAX_BUCKETS: usize = 100_000;

/// Sizes of the index's caches.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SessionIndexConfig {
    /// Decoded chunks kept, least recently used dropped first. A replay cursor uses one at a
    /// time (two across a chunk boundary); several cursors on one index want more. Default 8:
    /// about 0.3 MB each for a second of 200 Hz telemetry.
    pub decoded_chunks: usize,
    /// Memory for the value columns of range queries [bytes]. Default 64 MiB: 8 bytes per
    /// message and field, so about ten fields of an hour of 200 Hz telemetry.
    pub column_cache_bytes: usize,
    /// Threads that decode chunks for a range query's uncached columns; 0: one per CPU, at most
    /// 8. Default 0.
    pub query_threads: usize,
}

impl Default for SessionIndexConfig {
    fn default() -> Self {
        SessionIndexConfig { decoded_chunks: 8, column_cache_bytes: 64 << 20, query_threads: 0 }
    }
}

impl SessionIndexConfig {
    pub fn validate(&self) -> Result<(), String> {
        if !(1..=1024).contains(&self.decoded_chunks) {
            return Err(format!("decoded_chunks must be within 1–1024, got {}", self.decoded_chunks));
        }
        if self.query_threads > 64 {
            return Err(format!("query_threads must be within 0–64 (0: one per CPU), got {}", self.query_threads));
        }
        Ok(())
    }
}

/// One message of a topic: its log time and its bytes (JSON for sessions of the recorder).
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub log_time_ns: u64,
    /// `ns_to_s(log_time_ns)`.
    pub t_s: f64,
    /// Shared with the index's cache: cloning a frame copies no message.
    pub data: Arc<[u8]>,
}

impl Frame {
    /// The message deserialised from JSON.
    pub fn decode<T: DeserializeOwned>(&self) -> serde_json::Result<T> {
        serde_json::from_slice(&self.data)
    }
}

/// What the index has read so far (for tests and benchmarks).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct IndexStats {
    /// Chunks read from the file and decoded.
    pub chunk_reads: u64,
    /// Message index records read.
    pub message_index_reads: u64,
    /// Memory held by cached range-query columns [bytes].
    pub column_cache_bytes: usize,
}

/// Log time in seconds.
pub fn ns_to_s(ns: u64) -> f64 {
    ns as f64 / 1e9
}

/// The earliest log time `n` with `ns_to_s(n) >= t_s`; `None` if none is (or `t_s` is NaN).
pub(crate) fn ns_at_or_after(t_s: f64) -> Option<u64> {
    if t_s.is_nan() || ns_to_s(u64::MAX) < t_s {
        return None;
    }
    // ns_to_s does not decrease, so the first n that passes is found by bisection (64 steps).
    let (mut lo, mut hi) = (0u64, u64::MAX);
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if ns_to_s(mid) >= t_s { hi = mid } else { lo = mid + 1 }
    }
    Some(lo)
}

/// The latest log time `n` with `ns_to_s(n) <= t_s`; `None` if none is (or `t_s` is NaN).
pub(crate) fn ns_at_or_before(t_s: f64) -> Option<u64> {
    if t_s.is_nan() || t_s < 0.0 {
        return None;
    }
    let (mut lo, mut hi) = (0u64, u64::MAX);
    while lo < hi {
        let mid = lo + (hi - lo) / 2 + 1;
        if ns_to_s(mid) <= t_s { lo = mid } else { hi = mid - 1 }
    }
    Some(lo)
}

/// One chunk: where it is, the log times it spans, where its message indexes are.
#[derive(Debug, Clone)]
struct Chunk {
    offset: u64,
    length: u64,
    start_ns: u64,
    end_ns: u64,
    /// Channel id → byte offset of its message index record (complete files; empty otherwise).
    message_index: BTreeMap<u16, u64>,
    /// Channels with messages in the chunk; `None` when the file does not say.
    channels: Option<Vec<u16>>,
}

/// One topic: the chunks that hold it, with bounds for searching them by time.
#[derive(Debug)]
struct Topic {
    channel: u16,
    name: String,
    /// Indexes into `SessionIndex::chunks`, in file order. "Positions" below index this.
    chunks: Vec<usize>,
    /// Largest chunk end time over positions `0..=p`: no message before `p` is later.
    max_end_ns: Vec<u64>,
    /// Smallest chunk start time over positions `p..`: no message from `p` on is earlier.
    min_start_ns: Vec<u64>,
    /// The topic's log times in each chunk, sorted (file order among equal times), once read.
    times: Vec<OnceLock<Arc<[u64]>>>,
    /// Earliest and latest log time, once looked up.
    range_ns: OnceLock<Option<(u64, u64)>>,
}

impl Topic {
    fn new(channel: u16, name: &str, chunks: &[Chunk]) -> Topic {
        let list: Vec<usize> = (0..chunks.len())
            .filter(|&i| chunks[i].channels.as_ref().is_none_or(|ids| ids.contains(&channel)))
            .collect();
        let mut max_end_ns = Vec::with_capacity(list.len());
        let mut running = 0u64;
        for &i in &list {
            running = running.max(chunks[i].end_ns);
            max_end_ns.push(running);
        }
        let mut min_start_ns = vec![0u64; list.len()];
        let mut running = u64::MAX;
        for (p, &i) in list.iter().enumerate().rev() {
            running = running.min(chunks[i].start_ns);
            min_start_ns[p] = running;
        }
        Topic {
            channel,
            name: name.into(),
            times: list.iter().map(|_| OnceLock::new()).collect(),
            chunks: list,
            max_end_ns,
            min_start_ns,
            range_ns: OnceLock::new(),
        }
    }

    /// Positions of the chunks that may hold messages with log time in `lo..=hi`.
    fn positions(&self, lo: u64, hi: u64) -> Range<usize> {
        let start = self.max_end_ns.partition_point(|&e| e < lo);
        let end = self.min_start_ns.partition_point(|&s| s <= hi);
        start..end.max(start)
    }
}

/// The messages of one chunk that fall in a time span: positions `a..b` of its times.
#[derive(Debug, Clone, Copy)]
struct Segment {
    pos: usize,
    a: usize,
    b: usize,
}

/// Range-query columns: values of one field per (topic, field, chunk position).
#[derive(Debug, Default)]
struct Columns {
    fields: HashMap<(usize, String), FieldColumns>,
    bytes: usize,
    clock: u64,
}

#[derive(Debug, Default)]
struct FieldColumns {
    /// Values aligned with the topic's times of that chunk; NaN where the message has none.
    chunks: HashMap<usize, Arc<[f64]>>,
    bytes: usize,
    last_used: u64,
}

impl Columns {
    fn get(&mut self, key: &(usize, String), pos: usize) -> Option<Arc<[f64]>> {
        self.clock += 1;
        let f = self.fields.get_mut(key)?;
        f.last_used = self.clock;
        f.chunks.get(&pos).cloned()
    }

    /// Keeps `col`, dropping the least recently used other fields to stay within `budget`; a
    /// column that does not fit even then is not kept.
    fn insert(&mut self, key: &(usize, String), pos: usize, col: Arc<[f64]>, budget: usize) {
        let bytes = col.len() * size_of::<f64>();
        while self.bytes + bytes > budget {
            let victim =
                self.fields.iter().filter(|(k, _)| *k != key).min_by_key(|(_, f)| f.last_used).map(|(k, _)| k.clone());
            let Some(victim) = victim else { return };
            if let Some(f) = self.fields.remove(&victim) {
                self.bytes -= f.bytes;
            }
        }
        self.clock += 1;
        let f = self.fields.entry(key.clone()).or_default();
        f.last_used = self.clock;
        if let Some(old) = f.chunks.insert(pos, col) {
            f.bytes -= old.len() * size_of::<f64>();
            self.bytes -= old.len() * size_of::<f64>();
        }
        f.bytes += bytes;
        self.bytes += bytes;
    }
}

/// (topic, chunk position).
type ChunkKey = (usize, usize);

/// One chunk's times of a topic and the values of a field aligned with them.
type Column = (Arc<[u64]>, Arc<[f64]>);

/// A session opened for access by time. Shareable between threads (`Arc<SessionIndex>`): the
/// caches are behind locks held only to look up or insert, never while reading the file.
#[derive(Debug)]
pub struct SessionIndex {
    session: Session,
    config: SessionIndexConfig,
    file: Mutex<File>,
    chunks: Vec<Chunk>,
    /// In the session's channel order.
    topics: Vec<Topic>,
    /// (topic, position) → the topic's frames of that chunk; most recently used last.
    decoded: Mutex<VecDeque<(ChunkKey, Arc<Vec<Frame>>)>>,
    columns: Mutex<Columns>,
    chunk_reads: AtomicU64,
    index_reads: AtomicU64,
}

/// A lock whose holder panicked still guards consistent data here (caches, a file position).
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// A query the index cannot answer as asked (bad argument, unknown field). The message says
/// what to ask instead.
fn query_error(path: &Path, detail: String) -> SessionError {
    SessionError::Metadata { path: path.into(), detail }
}

impl SessionIndex {
    pub fn open(path: &Path) -> Result<SessionIndex, SessionError> {
        Self::open_with(path, &SessionIndexConfig::default())
    }

    /// Opens `path`: through its summary when complete, else by the recovery scan. Reads only
    /// the summary (complete file) or each chunk's header (recovered file).
    pub fn open_with(path: &Path, config: &SessionIndexConfig) -> Result<SessionIndex, SessionError> {
        config.validate().map_err(|e| query_error(path, format!("session index configuration: {e}")))?;
        let session = Session::open(path)?;
        let mut file = File::open(path).map_err(|e| SessionError::io(path, "open the session file", e))?;
        let chunks = match session.completeness() {
            Completeness::Indexed => indexed_chunks(&session, &mut file)?,
            Completeness::Recovered(_) => recovered_chunks(&session, &mut file)?,
        };
        let topics = session.channels().iter().map(|c| Topic::new(c.id, &c.topic, &chunks)).collect();
        Ok(SessionIndex {
            session,
            config: config.clone(),
            file: Mutex::new(file),
            chunks,
            topics,
            decoded: Mutex::new(VecDeque::new()),
            columns: Mutex::new(Columns::default()),
            chunk_reads: AtomicU64::new(0),
            index_reads: AtomicU64::new(0),
        })
    }

    /// The session: channels, metadata, completeness.
    pub fn session(&self) -> &Session {
        &self.session
    }

    pub fn config(&self) -> &SessionIndexConfig {
        &self.config
    }

    pub fn stats(&self) -> IndexStats {
        IndexStats {
            chunk_reads: self.chunk_reads.load(Ordering::Relaxed),
            message_index_reads: self.index_reads.load(Ordering::Relaxed),
            column_cache_bytes: lock(&self.columns).bytes,
        }
    }

    fn path(&self) -> &Path {
        self.session.path()
    }

    pub(crate) fn topic_id(&self, topic: &str) -> Result<usize, SessionError> {
        self.topics.iter().position(|t| t.name == topic).ok_or_else(|| SessionError::UnknownTopic {
            path: self.path().into(),
            topic: topic.into(),
            available: self.topics.iter().map(|t| format!("`{}`", t.name)).collect::<Vec<_>>().join(", "),
        })
    }

    /// Earliest and latest log time of `topic` [ns]; `None` if it has no message.
    pub fn time_range_ns(&self, topic: &str) -> Result<Option<(u64, u64)>, SessionError> {
        self.range_ns(self.topic_id(topic)?)
    }

    /// Earliest and latest log time of `topic` [s]; `None` if it has no message.
    pub fn time_range_s(&self, topic: &str) -> Result<Option<(f64, f64)>, SessionError> {
        Ok(self.time_range_ns(topic)?.map(|(a, b)| (ns_to_s(a), ns_to_s(b))))
    }

    pub(crate) fn range_ns(&self, ti: usize) -> Result<Option<(u64, u64)>, SessionError> {
        if let Some(r) = self.topics[ti].range_ns.get() {
            return Ok(*r);
        }
        let first = self.locate_first(ti, 0)?.map(|(t, ..)| t);
        let last = self.locate_last(ti, u64::MAX)?.map(|(t, ..)| t);
        Ok(*self.topics[ti].range_ns.get_or_init(|| first.zip(last)))
    }

    fn finite(&self, name: &str, t_s: f64) -> Result<(), SessionError> {
        if t_s.is_finite() {
            Ok(())
        } else {
            Err(query_error(self.path(), format!("{name} must be finite, got {t_s}")))
        }
    }

    /// The first message of `topic` with log time >= `t_s` (file order among equal times).
    pub fn first_at_or_after(&self, topic: &str, t_s: f64) -> Result<Option<Frame>, SessionError> {
        self.finite("t_s", t_s)?;
        let ti = self.topic_id(topic)?;
        match ns_at_or_after(t_s) {
            Some(ns) => self.first_at_or_after_ns(ti, ns),
            None => Ok(None),
        }
    }

    /// The last message of `topic` with log time <= `t_s` (file order among equal times).
    pub fn last_at_or_before(&self, topic: &str, t_s: f64) -> Result<Option<Frame>, SessionError> {
        self.finite("t_s", t_s)?;
        let ti = self.topic_id(topic)?;
        match ns_at_or_before(t_s) {
            Some(ns) => self.last_at_or_before_ns(ti, ns),
            None => Ok(None),
        }
    }

    pub(crate) fn first_at_or_after_ns(&self, ti: usize, ns: u64) -> Result<Option<Frame>, SessionError> {
        match self.locate_first(ti, ns)? {
            Some((_, pos, j)) => Ok(Some(self.decoded(ti, pos)?[j].clone())),
            None => Ok(None),
        }
    }

    pub(crate) fn last_at_or_before_ns(&self, ti: usize, ns: u64) -> Result<Option<Frame>, SessionError> {
        match self.locate_last(ti, ns)? {
            Some((_, pos, j)) => Ok(Some(self.decoded(ti, pos)?[j].clone())),
            None => Ok(None),
        }
    }

    /// (log time, position, index in the chunk) of the first message at or after `ns`. Reads
    /// the times of the chunks that may hold it: one, unless chunks overlap in time or the
    /// first candidate holds only earlier messages of this topic.
    fn locate_first(&self, ti: usize, ns: u64) -> Result<Option<(u64, usize, usize)>, SessionError> {
        let t = &self.topics[ti];
        let mut best: Option<(u64, usize, usize)> = None;
        for pos in t.max_end_ns.partition_point(|&e| e < ns)..t.chunks.len() {
            // From here on no message is earlier than this chunk bound; equal ones come later in the file.
            if best.is_some_and(|(b, ..)| t.min_start_ns[pos] >= b) {
                break;
            }
            let times = self.chunk_times(ti, pos)?;
            let j = times.partition_point(|&x| x < ns);
            if j < times.len() && best.is_none_or(|(b, ..)| times[j] < b) {
                best = Some((times[j], pos, j));
            }
        }
        Ok(best)
    }

    /// (log time, position, index in the chunk) of the last message at or before `ns`.
    fn locate_last(&self, ti: usize, ns: u64) -> Result<Option<(u64, usize, usize)>, SessionError> {
        let t = &self.topics[ti];
        let mut best: Option<(u64, usize, usize)> = None;
        for pos in (0..t.min_start_ns.partition_point(|&s| s <= ns)).rev() {
            if best.is_some_and(|(b, ..)| t.max_end_ns[pos] <= b) {
                break;
            }
            let times = self.chunk_times(ti, pos)?;
            let j = times.partition_point(|&x| x <= ns);
            if j > 0 && best.is_none_or(|(b, ..)| times[j - 1] > b) {
                best = Some((times[j - 1], pos, j - 1));
            }
        }
        Ok(best)
    }

    /// The messages of `topic` with `t0_s <= t <= t1_s`, in log-time order, reading one chunk
    /// at a time through the decoded-chunk cache. Empty when `t1_s < t0_s`.
    pub fn messages_between(&self, topic: &str, t0_s: f64, t1_s: f64) -> Result<MessagesBetween<'_>, SessionError> {
        self.finite("t0_s", t0_s)?;
        self.finite("t1_s", t1_s)?;
        let ti = self.topic_id(topic)?;
        let span = ns_at_or_after(t0_s).zip(ns_at_or_before(t1_s)).filter(|(lo, hi)| lo <= hi);
        let (lo, hi, positions) = match span {
            Some((lo, hi)) => (lo, hi, self.topics[ti].positions(lo, hi)),
            None => (1, 0, 0..0),
        };
        Ok(MessagesBetween { index: self, ti, lo, hi, positions, current: None, previous: None, done: false })
    }

    /// How many messages of `topic` have `t0_s <= t <= t1_s` (from the message indexes, without
    /// decoding chunks, when the file is complete).
    pub fn count_between(&self, topic: &str, t0_s: f64, t1_s: f64) -> Result<u64, SessionError> {
        self.finite("t0_s", t0_s)?;
        self.finite("t1_s", t1_s)?;
        let ti = self.topic_id(topic)?;
        match ns_at_or_after(t0_s).zip(ns_at_or_before(t1_s)) {
            Some((lo, hi)) if lo <= hi => {
                Ok(self.segments(ti, lo, hi, false)?.iter().map(|s| (s.b - s.a) as u64).sum())
            }
            _ => Ok(0),
        }
    }

    /// The chunks' parts with messages in `lo..=hi`. With `ordered`, an error if the topic's log
    /// time goes back from one such part to the next.
    fn segments(&self, ti: usize, lo: u64, hi: u64, ordered: bool) -> Result<Vec<Segment>, SessionError> {
        let mut out = Vec::new();
        let mut previous: Option<(u64, usize)> = None;
        for pos in self.topics[ti].positions(lo, hi) {
            let times = self.chunk_times(ti, pos)?;
            let (a, b) = (times.partition_point(|&x| x < lo), times.partition_point(|&x| x <= hi));
            if a == b {
                continue;
            }
            if ordered {
                self.check_order(ti, previous, times[a], pos)?;
            }
            previous = Some((times[b - 1], pos));
            out.push(Segment { pos, a, b });
        }
        Ok(out)
    }

    fn check_order(
        &self,
        ti: usize,
        previous: Option<(u64, usize)>,
        first: u64,
        pos: usize,
    ) -> Result<(), SessionError> {
        let t = &self.topics[ti];
        match previous {
            Some((last, p)) if first < last => Err(SessionError::Unsupported {
                path: self.path().into(),
                offset: self.chunks[t.chunks[pos]].offset,
                detail: format!(
                    "the log time of topic `{}` goes back from {last} ns (chunk at byte offset {}) to {first} ns in \
                     this chunk; reading it in time order needs log times that do not decrease from chunk to chunk",
                    t.name, self.chunks[t.chunks[p]].offset
                ),
            }),
            _ => Ok(()),
        }
    }

    /// The messages with log time in `lo..=hi` (in time order), or, if there are more than
    /// `max`, `max` of them evenly spread over their order: the latest of each of `max` equal
    /// shares, so the last is the latest of all. Also returns
    /// how many were left out. Only the chunks that hold the chosen messages are decoded.
    pub(crate) fn frames_due(
        &self,
        ti: usize,
        lo: u64,
        hi: u64,
        max: usize,
    ) -> Result<(Vec<Frame>, u64), SessionError> {
        let segs = self.segments(ti, lo, hi, true)?;
        let n: u64 = segs.iter().map(|s| (s.b - s.a) as u64).sum();
        let max = max as u64;
        let mut frames = Vec::with_capacity(n.min(max) as usize);
        if n <= max {
            for s in &segs {
                frames.extend_from_slice(&self.decoded(ti, s.pos)?[s.a..s.b]);
            }
            return Ok((frames, 0));
        }
        let (mut si, mut base) = (0usize, 0u64);
        let mut current: Option<(usize, Arc<Vec<Frame>>)> = None;
        for k in 0..max {
            // The (k+1)-th of max evenly spaced ordinals, the last being n - 1.
            let ord = ((k as u128 + 1) * n as u128 / max as u128) as u64 - 1;
            while ord >= base + (segs[si].b - segs[si].a) as u64 {
                base += (segs[si].b - segs[si].a) as u64;
                si += 1;
            }
            let s = segs[si];
            let chunk = match &current {
                Some((pos, c)) if *pos == s.pos => c.clone(),
                _ => {
                    let c = self.decoded(ti, s.pos)?;
                    current = Some((s.pos, c.clone()));
                    c
                }
            };
            frames.push(chunk[s.a + (ord - base) as usize].clone());
        }
        Ok((frames, n - max))
    }

    /// The topic's sorted log times in the chunk at `pos`: from its message index if the file
    /// has one, else by decoding the chunk.
    fn chunk_times(&self, ti: usize, pos: usize) -> Result<Arc<[u64]>, SessionError> {
        let t = &self.topics[ti];
        if let Some(times) = t.times[pos].get() {
            return Ok(times.clone());
        }
        let chunk = &self.chunks[t.chunks[pos]];
        match chunk.message_index.get(&t.channel) {
            Some(&offset) => {
                let times: Arc<[u64]> = self.read_message_index(offset, t.channel)?.into();
                Ok(t.times[pos].get_or_init(|| times).clone())
            }
            None => {
                // Decoding fills in the times.
                self.decoded(ti, pos)?;
                t.times[pos].get().cloned().ok_or_else(|| query_error(self.path(), "chunk times not set".into()))
            }
        }
    }

    fn read_at(&self, offset: u64, buf: &mut [u8]) -> Result<(), SessionError> {
        let mut file = lock(&self.file);
        file.seek(SeekFrom::Start(offset))
            .and_then(|_| file.read_exact(buf))
            .map_err(|e| SessionError::io(self.path(), format!("read {} bytes at byte offset {offset}", buf.len()), e))
    }

    /// The log times of a message index record, sorted (by offset among equal times: file order).
    fn read_message_index(&self, offset: u64, channel: u16) -> Result<Vec<u64>, SessionError> {
        let path = self.path();
        let damaged = |detail: String| SessionError::Damaged { path: path.into(), offset, detail };
        let mut prefix = [0u8; RECORD_PREFIX as usize];
        self.read_at(offset, &mut prefix)?;
        let (opcode, len) = record_prefix(&prefix);
        let room = self.session.file_bytes().saturating_sub(offset + RECORD_PREFIX);
        if opcode != op::MESSAGE_INDEX || len > room {
            return Err(damaged(format!(
                "the chunk index points at opcode {opcode:#04x} of {len} bytes ({room} bytes follow), not a message index"
            )));
        }
        let mut body = vec![0u8; len as usize];
        self.read_at(offset + RECORD_PREFIX, &mut body)?;
        self.index_reads.fetch_add(1, Ordering::Relaxed);
        let index = match mcap::parse_record(op::MESSAGE_INDEX, &body) {
            Ok(Record::MessageIndex(mi)) if mi.channel_id == channel => mi,
            Ok(_) => return Err(damaged(format!("expected the message index of channel {channel}"))),
            Err(source) => {
                return Err(SessionError::McapAt {
                    path: path.into(),
                    action: "read message index".into(),
                    offset,
                    source,
                });
            }
        };
        let mut entries: Vec<(u64, u64)> = index.records.iter().map(|e| (e.log_time, e.offset)).collect();
        if !entries.is_sorted() {
            entries.sort_unstable();
        }
        Ok(entries.into_iter().map(|(t, _)| t).collect())
    }

    /// The topic's frames of the chunk at `pos`, through the cache of decoded chunks.
    fn decoded(&self, ti: usize, pos: usize) -> Result<Arc<Vec<Frame>>, SessionError> {
        let key = (ti, pos);
        {
            let mut cache = lock(&self.decoded);
            if let Some(i) = cache.iter().position(|(k, _)| *k == key)
                && let Some(entry) = cache.remove(i)
            {
                let frames = entry.1.clone();
                cache.push_back(entry);
                return Ok(frames);
            }
        }
        let t = &self.topics[ti];
        let chunk = &self.chunks[t.chunks[pos]];
        let record = read_chunk(self.path(), &mut lock(&self.file), chunk, self.session.file_bytes())?;
        let mut frames = Vec::new();
        for_each_chunk_message(self.path(), chunk.offset, &record, |h, data| {
            if h.channel_id == t.channel {
                frames.push(Frame { log_time_ns: h.log_time, t_s: ns_to_s(h.log_time), data: Arc::from(&*data) });
            }
            Ok(())
        })?;
        self.chunk_reads.fetch_add(1, Ordering::Relaxed);
        if !frames.is_sorted_by_key(|f| f.log_time_ns) {
            frames.sort_by_key(|f| f.log_time_ns);
        }
        self.check_times(ti, pos, frames.iter().map(|f| f.log_time_ns))?;
        let frames = Arc::new(frames);
        let mut cache = lock(&self.decoded);
        cache.push_back((key, frames.clone()));
        while cache.len() > self.config.decoded_chunks {
            cache.pop_front();
        }
        Ok(frames)
    }

    /// Records the times of a decoded chunk, or checks them against its message index.
    fn check_times(
        &self,
        ti: usize,
        pos: usize,
        decoded: impl ExactSizeIterator<Item = u64> + Clone,
    ) -> Result<(), SessionError> {
        let t = &self.topics[ti];
        let times = t.times[pos].get_or_init(|| decoded.clone().collect());
        if times.len() != decoded.len() || !times.iter().copied().eq(decoded.clone()) {
            return Err(SessionError::Damaged {
                path: self.path().into(),
                offset: self.chunks[t.chunks[pos]].offset,
                detail: format!(
                    "the message index of topic `{}` lists {} messages, the chunk holds {} (or at other times)",
                    t.name,
                    times.len(),
                    decoded.len()
                ),
            });
        }
        Ok(())
    }

    /// Min and max of one numeric field of `topic` per time bucket.
    ///
    /// `[t0_s, t1_s]` is cut into `buckets` of width `w = (t1_s - t0_s) / buckets`; a message at
    /// `t` (`t0_s <= t <= t1_s`) goes to bucket `floor((t - t0_s) / w)`, the last bucket also
    /// taking `t1_s`. `field_path` names the value in the message's JSON: object keys and array
    /// indexes joined by `.` (`attitude.euler_rad.0`, `wheel_speed_rad_s.2`, `health.tilt_rad`).
    /// Booleans count as 0 and 1; `null` (how NaN is stored, or an absent `Option`) and a
    /// message without the field are skipped. Only buckets holding a value are returned, in time
    /// order, each with its own bounds.
    ///
    /// The field is checked against the topic's first message: an unknown name is an error that
    /// lists the keys there are. Each message is parsed only as far as the field; the values are
    /// kept per chunk (bounded by `column_cache_bytes`), so repeating a query, or zooming into
    /// it, decodes nothing.
    pub fn range_minmax(
        &self,
        topic: &str,
        field_path: &str,
        t0_s: f64,
        t1_s: f64,
        buckets: usize,
    ) -> Result<Vec<Bucket>, SessionError> {
        let path = self.path();
        self.finite("t0_s", t0_s)?;
        self.finite("t1_s", t1_s)?;
        if t1_s <= t0_s {
            return Err(query_error(path, format!("t1_s ({t1_s}) must be after t0_s ({t0_s})")));
        }
        if !(1..=MAX_BUCKETS).contains(&buckets) {
            return Err(query_error(path, format!("buckets must be within 1–{MAX_BUCKETS}, got {buckets}")));
        }
        let ti = self.topic_id(topic)?;
        let field = FieldPath::parse(field_path).map_err(|e| query_error(path, e))?;
        let Some(first) = self.first_at_or_after_ns(ti, 0)? else { return Ok(Vec::new()) };
        let sample: serde_json::Value = first.decode().map_err(|e| {
            query_error(path, format!("the first message of topic `{topic}` is not JSON ({e}); no field to plot"))
        })?;
        field.check(&sample).map_err(|e| query_error(path, format!("topic `{topic}`: {e}")))?;
        let (Some(lo), Some(hi)) = (ns_at_or_after(t0_s), ns_at_or_before(t1_s)) else { return Ok(Vec::new()) };
        let w = (t1_s - t0_s) / buckets as f64;
        let mut acc = vec![(f64::INFINITY, f64::NEG_INFINITY, 0u64); buckets];
        for (times, values) in self.columns(ti, &field, self.topics[ti].positions(lo, hi))? {
            let (a, b) = (times.partition_point(|&x| x < lo), times.partition_point(|&x| x <= hi));
            for k in a..b {
                let v = values[k];
                if v.is_nan() {
                    continue;
                }
                let i = bucket_of(ns_to_s(times[k]), t0_s, w, buckets);
                let e = &mut acc[i];
                (e.0, e.1, e.2) = (e.0.min(v), e.1.max(v), e.2 + 1);
            }
        }
        Ok(acc
            .iter()
            .enumerate()
            .filter(|(_, e)| e.2 > 0)
            .map(|(i, e)| Bucket {
                t0_s: t0_s + i as f64 * w,
                t1_s: if i + 1 == buckets { t1_s } else { t0_s + (i + 1) as f64 * w },
                min: e.0,
                max: e.1,
                count: e.2,
            })
            .collect())
    }

    /// (times, values) of `field` for each chunk position, from the cache or decoded (in
    /// parallel) and cached.
    fn columns(&self, ti: usize, field: &FieldPath, positions: Range<usize>) -> Result<Vec<Column>, SessionError> {
        let key = (ti, field.text.clone());
        let mut cols: Vec<Option<Arc<[f64]>>> = {
            let mut cache = lock(&self.columns);
            positions.clone().map(|p| cache.get(&key, p)).collect()
        };
        let missing: Vec<usize> = positions.clone().filter(|p| cols[p - positions.start].is_none()).collect();
        let threads = match self.config.query_threads {
            0 => std::thread::available_parallelism().map_or(1, |n| n.get()).min(8),
            n => n,
        }
        .min(missing.len())
        .max(1);
        let computed = if threads == 1 {
            self.column_worker(ti, field, &missing)?
        } else {
            let per = missing.len().div_ceil(threads);
            std::thread::scope(|s| {
                let workers: Vec<_> =
                    missing.chunks(per).map(|part| s.spawn(move || self.column_worker(ti, field, part))).collect();
                let mut all = Vec::with_capacity(missing.len());
                for w in workers {
                    let part =
                        w.join().map_err(|_| query_error(self.path(), "a range-query thread panicked".into()))?;
                    all.extend(part?);
                }
                Ok::<_, SessionError>(all)
            })?
        };
        for (pos, times, values) in computed {
            self.check_times(ti, pos, times.iter().copied())?;
            let values: Arc<[f64]> = values.into();
            lock(&self.columns).insert(&key, pos, values.clone(), self.config.column_cache_bytes);
            cols[pos - positions.start] = Some(values);
        }
        positions
            .zip(cols)
            .map(|(pos, col)| match col {
                Some(col) => Ok((self.chunk_times(ti, pos)?, col)),
                None => Err(query_error(self.path(), format!("no column for chunk position {pos}"))),
            })
            .collect()
    }

    /// Decodes the chunks at `positions` on its own file handle and extracts `field` from the
    /// topic's messages: (position, sorted times, values aligned with them).
    #[allow(clippy::type_complexity)]
    fn column_worker(
        &self,
        ti: usize,
        field: &FieldPath,
        positions: &[usize],
    ) -> Result<Vec<(usize, Vec<u64>, Vec<f64>)>, SessionError> {
        let path = self.path();
        let t = &self.topics[ti];
        let mut out = Vec::with_capacity(positions.len());
        if positions.is_empty() {
            return Ok(out);
        }
        let mut file = File::open(path).map_err(|e| SessionError::io(path, "open the session file", e))?;
        for &pos in positions {
            let chunk = &self.chunks[t.chunks[pos]];
            let record = read_chunk(path, &mut file, chunk, self.session.file_bytes())?;
            let mut rows: Vec<(u64, f64)> = Vec::new();
            for_each_chunk_message(path, chunk.offset, &record, |h, data| {
                if h.channel_id == t.channel {
                    let v = field.extract(&data).map_err(|e| SessionError::Damaged {
                        path: path.into(),
                        offset: chunk.offset,
                        detail: format!("message of topic `{}` at log time {} ns is not JSON: {e}", t.name, h.log_time),
                    })?;
                    rows.push((h.log_time, v.unwrap_or(f64::NAN)));
                }
                Ok(())
            })?;
            self.chunk_reads.fetch_add(1, Ordering::Relaxed);
            if !rows.is_sorted_by_key(|r| r.0) {
                rows.sort_by_key(|r| r.0);
            }
            out.push((pos, rows.iter().map(|r| r.0).collect(), rows.iter().map(|r| r.1).collect()));
        }
        Ok(out)
    }
}

/// The bucket of a message at `t_s` (see [`SessionIndex::range_minmax`]).
pub(crate) fn bucket_of(t_s: f64, t0_s: f64, w: f64, buckets: usize) -> usize {
    // `as` saturates: a time a rounding step before t0_s goes to bucket 0.
    (((t_s - t0_s) / w).floor() as usize).min(buckets - 1)
}

/// Reads a whole chunk record.
fn read_chunk(path: &Path, file: &mut File, chunk: &Chunk, file_bytes: u64) -> Result<Vec<u8>, SessionError> {
    if chunk.offset.checked_add(chunk.length).is_none_or(|e| e > file_bytes) {
        return Err(SessionError::Damaged {
            path: path.into(),
            offset: chunk.offset,
            detail: format!("chunk of {} bytes runs past the end of the file ({file_bytes} bytes)", chunk.length),
        });
    }
    let mut buf = vec![0u8; chunk.length as usize];
    file.seek(SeekFrom::Start(chunk.offset))
        .and_then(|_| file.read_exact(&mut buf))
        .map_err(|e| SessionError::io(path, format!("read the chunk at byte offset {}", chunk.offset), e))?;
    Ok(buf)
}

/// Chunks of a complete file, from its chunk indexes.
fn indexed_chunks(session: &Session, file: &mut File) -> Result<Vec<Chunk>, SessionError> {
    let path = session.path();
    let summary = read_summary(file, session.file_bytes())
        .map_err(|source| SessionError::Mcap { path: path.into(), action: "read the summary".into(), source })?
        .ok_or_else(|| query_error(path, "the summary read when opening the file is gone (file replaced?)".into()))?;
    Ok(summary
        .chunk_indexes
        .iter()
        .map(|ci| Chunk {
            offset: ci.chunk_start_offset,
            length: ci.chunk_length,
            start_ns: ci.message_start_time,
            end_ns: ci.message_end_time,
            message_index: ci.message_index_offsets.clone(),
            channels: (!ci.message_index_offsets.is_empty())
                .then(|| ci.message_index_offsets.keys().copied().collect()),
        })
        .collect())
}

/// Chunks kept by the recovery scan, with the log times from each chunk's header.
fn recovered_chunks(session: &Session, file: &mut File) -> Result<Vec<Chunk>, SessionError> {
    let path = session.path();
    // Opcode, length, then the chunk header's message start and end time.
    let mut head = [0u8; RECORD_PREFIX as usize + 16];
    let mut chunks = Vec::with_capacity(session.chunks.len());
    for c in &session.chunks {
        file.seek(SeekFrom::Start(c.offset))
            .and_then(|_| file.read_exact(&mut head))
            .map_err(|e| SessionError::io(path, format!("read the chunk header at byte offset {}", c.offset), e))?;
        if head[0] != op::CHUNK {
            return Err(SessionError::Damaged {
                path: path.into(),
                offset: c.offset,
                detail: format!("expected a chunk, found opcode {:#04x}", head[0]),
            });
        }
        let u64_at = |i: usize| {
            let mut b = [0u8; 8];
            b.copy_from_slice(&head[i..i + 8]);
            u64::from_le_bytes(b)
        };
        chunks.push(Chunk {
            offset: c.offset,
            length: c.length,
            start_ns: u64_at(9),
            end_ns: u64_at(17),
            message_index: BTreeMap::new(),
            channels: c.channels.clone(),
        });
    }
    Ok(chunks)
}

/// Iterator of [`SessionIndex::messages_between`]. Ends after an error.
pub struct MessagesBetween<'a> {
    index: &'a SessionIndex,
    ti: usize,
    lo: u64,
    hi: u64,
    positions: Range<usize>,
    /// The chunk being handed out and the part of it still to come.
    current: Option<(Arc<Vec<Frame>>, Range<usize>)>,
    /// Last time handed out and its chunk position (to check the order).
    previous: Option<(u64, usize)>,
    done: bool,
}

impl MessagesBetween<'_> {
    fn load_next(&mut self) -> Result<bool, SessionError> {
        while let Some(pos) = self.positions.next() {
            let times = self.index.chunk_times(self.ti, pos)?;
            let (a, b) = (times.partition_point(|&x| x < self.lo), times.partition_point(|&x| x <= self.hi));
            if a == b {
                continue;
            }
            self.index.check_order(self.ti, self.previous, times[a], pos)?;
            self.previous = Some((times[b - 1], pos));
            self.current = Some((self.index.decoded(self.ti, pos)?, a..b));
            return Ok(true);
        }
        Ok(false)
    }
}

impl Iterator for MessagesBetween<'_> {
    type Item = Result<Frame, SessionError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some((frames, rest)) = &mut self.current
                && let Some(i) = rest.next()
            {
                return Some(Ok(frames[i].clone()));
            }
            self.current = None;
            if self.done {
                return None;
            }
            match self.load_next() {
                Ok(true) => {}
                Ok(false) => {
                    self.done = true;
                    return None;
                }
                Err(e) => {
                    self.done = true;
                    return Some(Err(e));
                }
            }
        }
    }
}

/// A field of a JSON message: object keys and array indexes joined by `.`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct FieldPath {
    text: String,
    segments: Vec<PathSegment>,
}

#[derive(Debug, Clone, PartialEq)]
struct PathSegment {
    key: String,
    /// The key as an array index, if it is all digits.
    index: Option<usize>,
}

/// How many keys an error lists.
const KEYS_LISTED: usize = 12;

fn kind(v: &serde_json::Value) -> &'static str {
    match v {
        serde_json::Value::Null => "null",
        serde_json::Value::Bool(_) => "a boolean",
        serde_json::Value::Number(_) => "a number",
        serde_json::Value::String(_) => "a string",
        serde_json::Value::Array(_) => "an array",
        serde_json::Value::Object(_) => "an object",
    }
}

fn list_keys(m: &serde_json::Map<String, serde_json::Value>, prefix: &str) -> String {
    let mut keys: Vec<String> = m.keys().take(KEYS_LISTED).map(|k| format!("`{prefix}{k}`")).collect();
    if m.len() > KEYS_LISTED {
        keys.push(format!("… ({} in all)", m.len()));
    }
    keys.join(", ")
}

impl FieldPath {
    pub(crate) fn parse(text: &str) -> Result<FieldPath, String> {
        if text.is_empty() {
            return Err("the field is empty; name one, e.g. `attitude.euler_rad.0`".into());
        }
        let mut segments = Vec::new();
        for key in text.split('.') {
            if key.is_empty() {
                return Err(format!("field `{text}` has an empty name between dots"));
            }
            let index = key.bytes().all(|b| b.is_ascii_digit()).then(|| key.parse().ok()).flatten();
            segments.push(PathSegment { key: key.into(), index });
        }
        Ok(FieldPath { text: text.into(), segments })
    }

    /// Checks the path against a sample message: every key exists and the leaf is a number, a
    /// boolean or null. A `null` on the way (an `Option` that is `None` here) ends the check.
    pub(crate) fn check(&self, sample: &serde_json::Value) -> Result<(), String> {
        let mut cur = sample;
        for (depth, seg) in self.segments.iter().enumerate() {
            let at = self.segments[..depth].iter().map(|s| s.key.as_str()).collect::<Vec<_>>().join(".");
            let prefix = if at.is_empty() { String::new() } else { format!("{at}.") };
            cur = match cur {
                serde_json::Value::Object(m) => match m.get(&seg.key) {
                    Some(v) => v,
                    None if depth == 0 => {
                        return Err(format!("no field `{}`; the messages have {}", self.text, list_keys(m, "")));
                    }
                    None => {
                        return Err(format!(
                            "no field `{}`: `{at}` has no `{}`; it has {}",
                            self.text,
                            seg.key,
                            list_keys(m, &prefix)
                        ));
                    }
                },
                serde_json::Value::Array(a) => match seg.index {
                    Some(i) if i < a.len() => &a[i],
                    _ => {
                        return Err(format!(
                            "no field `{}`: `{at}` is an array of {}, `{}` is not one of its indexes 0–{}",
                            self.text,
                            a.len(),
                            seg.key,
                            a.len().saturating_sub(1)
                        ));
                    }
                },
                serde_json::Value::Null => return Ok(()),
                other => {
                    let at = if at.is_empty() { "the message".to_string() } else { format!("`{at}`") };
                    return Err(format!("no field `{}`: {at} is {}, with no fields", self.text, kind(other)));
                }
            };
        }
        match cur {
            serde_json::Value::Number(_) | serde_json::Value::Bool(_) | serde_json::Value::Null => Ok(()),
            serde_json::Value::Object(m) => {
                let prefix = format!("{}.", self.text);
                Err(format!(
                    "`{}` is an object, not a number; name one of its fields: {}",
                    self.text,
                    list_keys(m, &prefix)
                ))
            }
            serde_json::Value::Array(a) => Err(format!(
                "`{}` is an array of {}, not a number; add an index: `{}.0` … `{}.{}`",
                self.text,
                a.len(),
                self.text,
                self.text,
                a.len().saturating_sub(1)
            )),
            other => Err(format!("`{}` is {} ({other}), not a number", self.text, kind(other))),
        }
    }

    /// The field's value in one JSON message: `Some` for a number (a boolean is 0 or 1), `None`
    /// if the message lacks it or holds something else there. Parses only up to the field; the
    /// rest of the message is not read.
    pub(crate) fn extract(&self, json: &[u8]) -> serde_json::Result<Option<f64>> {
        let outcome = Cell::new(None);
        let mut de = serde_json::Deserializer::from_slice(json);
        match (Walk { path: &self.segments, outcome: &outcome }).deserialize(&mut de) {
            Ok(()) => Ok(None),
            Err(e) => match outcome.get() {
                Some(v) => Ok(v),
                None => Err(e),
            },
        }
    }
}

/// Walks a JSON value along a path. Once the answer is known it is put in `outcome` and the
/// walk stops the parse with an error (the caller then reads `outcome`), so the rest of the
/// message is never scanned.
struct Walk<'p, 'o> {
    path: &'p [PathSegment],
    outcome: &'o Cell<Option<Option<f64>>>,
}

impl Walk<'_, '_> {
    fn done<E: de::Error>(&self, v: Option<f64>) -> Result<(), E> {
        self.outcome.set(Some(v));
        Err(E::custom("field found"))
    }

    fn leaf<E: de::Error>(&self, v: f64) -> Result<(), E> {
        self.done(self.path.is_empty().then_some(v))
    }
}

impl<'de> DeserializeSeed<'de> for Walk<'_, '_> {
    type Value = ();
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for Walk<'_, '_> {
    type Value = ();

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a JSON value")
    }
    fn visit_bool<E: de::Error>(self, v: bool) -> Result<(), E> {
        self.leaf(if v { 1.0 } else { 0.0 })
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<(), E> {
        self.leaf(v as f64)
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<(), E> {
        self.leaf(v as f64)
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<(), E> {
        self.leaf(v)
    }
    fn visit_str<E: de::Error>(self, _: &str) -> Result<(), E> {
        self.done(None)
    }
    fn visit_unit<E: de::Error>(self) -> Result<(), E> {
        self.done(None)
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        let Some((seg, rest)) = self.path.split_first() else { return self.done(None) };
        while let Some(hit) = map.next_key_seed(KeyIs(&seg.key))? {
            if hit {
                return map.next_value_seed(Walk { path: rest, outcome: self.outcome });
            }
            map.next_value::<IgnoredAny>()?;
        }
        self.done(None)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        let Some((seg, rest)) = self.path.split_first() else { return self.done(None) };
        let Some(index) = seg.index else { return self.done(None) };
        for _ in 0..index {
            if seq.next_element::<IgnoredAny>()?.is_none() {
                return self.done(None);
            }
        }
        match seq.next_element_seed(Walk { path: rest, outcome: self.outcome })? {
            Some(()) => Ok(()),
            None => self.done(None),
        }
    }
}

/// Compares an object key with `self.0` without allocating.
struct KeyIs<'k>(&'k str);

impl<'de> DeserializeSeed<'de> for KeyIs<'_> {
    type Value = bool;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<bool, D::Error> {
        d.deserialize_str(self)
    }
}

impl<'de> Visitor<'de> for KeyIs<'_> {
    type Value = bool;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("an object key")
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<bool, E> {
        Ok(v == self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::replay::synthetic_telemetry;
    use crate::session::test_util::TempDir;
    use crate::session::{Recorder, RecorderConfig, SessionInfo};
    use schemars::JsonSchema;
    use serde::Serialize;

    const TICK_NS: u64 = 5_000_000;

    #[derive(Serialize, JsonSchema)]
    struct Sample {
        tick: u64,
        x: f64,
        v: [f64; 3],
    }

    fn sample(tick: u64) -> Sample {
        let x = ((tick * 7919) % 1000) as f64 / 100.0 - 5.0;
        Sample { tick, x, v: [x * 2.0, -x, tick as f64] }
    }

    /// Quarter-second chunks (50 ticks at 200 Hz), never closed by the wall clock.
    fn short_chunks() -> RecorderConfig {
        RecorderConfig { chunk_log_period_s: 0.25, chunk_wall_period_s: 3600.0, ..RecorderConfig::default() }
    }

    /// `/a` every tick and `/sparse` every 60th (absent from some chunks), ticks `0..ticks`.
    fn write_two_topics(path: &Path, ticks: u64) {
        let mut rec = Recorder::create_with(path, SessionInfo::new("index-test"), &short_chunks()).unwrap();
        let a = rec.add_channel_for::<Sample>("/a").unwrap();
        let sparse = rec.add_channel_for::<Sample>("/sparse").unwrap();
        for tick in 0..ticks {
            rec.write(a, tick * TICK_NS, &sample(tick)).unwrap();
            if tick % 60 == 0 {
                rec.write(sparse, tick * TICK_NS, &sample(tick)).unwrap();
            }
        }
        rec.finish().unwrap();
    }

    /// (log time, tick) of every message of `topic` in file order, by the plain reader.
    fn scan(path: &Path, topic: &str) -> Vec<(u64, u64)> {
        let s = Session::open(path).unwrap();
        s.messages(topic).unwrap().map(|m| m.unwrap()).map(|(t, v)| (t, v["tick"].as_u64().unwrap())).collect()
    }

    /// First in time order at or after `t_s`; file order among equal times.
    fn brute_first(all: &[(u64, u64)], t_s: f64) -> Option<(u64, u64)> {
        let best = all.iter().filter(|(l, _)| ns_to_s(*l) >= t_s).map(|m| m.0).min()?;
        all.iter().find(|m| m.0 == best).copied()
    }

    /// Last in time order at or before `t_s`; file order among equal times.
    fn brute_last(all: &[(u64, u64)], t_s: f64) -> Option<(u64, u64)> {
        let best = all.iter().filter(|(l, _)| ns_to_s(*l) <= t_s).map(|m| m.0).max()?;
        all.iter().rev().find(|m| m.0 == best).copied()
    }

    fn tick_of(f: &Frame) -> (u64, u64) {
        let v: serde_json::Value = f.decode().unwrap();
        (f.log_time_ns, v["tick"].as_u64().unwrap())
    }

    fn prev(x: f64) -> f64 {
        if x > 0.0 { f64::from_bits(x.to_bits() - 1) } else { -f64::MIN_POSITIVE }
    }
    fn next(x: f64) -> f64 {
        if x > 0.0 { f64::from_bits(x.to_bits() + 1) } else { f64::MIN_POSITIVE }
    }

    /// Every message time, one float either side of it and the nominal tick time, plus times
    /// outside the session: both lookups agree with the brute-force scan. Returns the count.
    fn check_lookups(index: &SessionIndex, path: &Path, topic: &str, ticks: u64) -> usize {
        let all = scan(path, topic);
        let mut times = vec![-1.0, 0.0, 1e6];
        for k in 0..ticks {
            let t = ns_to_s(k * TICK_NS);
            times.extend([t, prev(t), next(t), k as f64 * 0.005]);
        }
        for &t in &times {
            let first = index.first_at_or_after(topic, t).unwrap().map(|f| tick_of(&f));
            assert_eq!(first, brute_first(&all, t), "first_at_or_after({t}) of {topic}");
            let last = index.last_at_or_before(topic, t).unwrap().map(|f| tick_of(&f));
            assert_eq!(last, brute_last(&all, t), "last_at_or_before({t}) of {topic}");
        }
        times.len()
    }

    #[test]
    fn lookups_are_exact_at_chunk_boundaries() {
        let dir = TempDir::new("index-lookup");
        let path = dir.path().join("s.mcap");
        write_two_topics(&path, 1000);
        let index = SessionIndex::open(&path).unwrap();
        let chunks = index.session().chunks.len();
        println!(
            "{chunks} chunks; /a {:?} s, /sparse {:?} s; /sparse is in {} chunks",
            index.time_range_s("/a").unwrap(),
            index.time_range_s("/sparse").unwrap(),
            index.topics[1].chunks.len()
        );
        assert_eq!(chunks, 20);
        assert_eq!(index.time_range_s("/a").unwrap(), Some((0.0, ns_to_s(999 * TICK_NS))));
        assert_eq!(index.time_range_s("/sparse").unwrap(), Some((0.0, ns_to_s(960 * TICK_NS))));
        assert!(index.topics[1].chunks.len() < chunks, "some chunks hold no /sparse message");
        for topic in ["/a", "/sparse"] {
            let n = check_lookups(&index, &path, topic, 1000);
            println!("{topic}: {n} times looked up both ways, all as the scan; {:?}", index.stats());
        }

        // Each lookup at a chunk's first message reads that chunk's message index and decodes
        // that chunk, nothing else; one float earlier finds the same message, from the cache.
        let cfg = SessionIndexConfig { decoded_chunks: 1, ..SessionIndexConfig::default() };
        let index = SessionIndex::open_with(&path, &cfg).unwrap();
        for k in 1..20u64 {
            let t = ns_to_s(50 * k * TICK_NS);
            let before = index.stats();
            let f = index.first_at_or_after("/a", t).unwrap().unwrap();
            let mid = index.stats();
            let g = index.first_at_or_after("/a", prev(t)).unwrap().unwrap();
            let h = index.last_at_or_before("/a", prev(t)).unwrap().unwrap();
            let after = index.stats();
            assert_eq!((tick_of(&f).1, tick_of(&g).1, tick_of(&h).1), (50 * k, 50 * k, 50 * k - 1));
            assert_eq!(
                (mid.chunk_reads - before.chunk_reads, mid.message_index_reads - before.message_index_reads),
                (1, 1)
            );
            // The message before the boundary is in the previous chunk: its index and chunk.
            assert_eq!(after.chunk_reads - mid.chunk_reads, 1);
            if k == 1 || k == 19 {
                println!(
                    "boundary {k} at {t} s: first_at_or_after -> tick {}, from {} chunk read; last_at_or_before({}) -> tick {}",
                    tick_of(&f).1,
                    mid.chunk_reads - before.chunk_reads,
                    prev(t),
                    tick_of(&h).1
                );
            }
        }
    }

    #[test]
    fn messages_between_matches_a_scan() {
        let dir = TempDir::new("index-between");
        let path = dir.path().join("s.mcap");
        write_two_topics(&path, 1000);
        let index = SessionIndex::open(&path).unwrap();
        let windows = [
            (0.0, 4.995),
            (-5.0, 100.0),
            (0.25, 0.5),
            (prev(0.25), prev(0.5)),
            (next(0.25), 0.5),
            (0.2475, 0.2475),
            (1.0001, 1.0004),
            (3.0, 2.0),
            (1.2, 3.7),
            (4.9, 50.0),
        ];
        for topic in ["/a", "/sparse"] {
            let all = scan(&path, topic);
            for (t0, t1) in windows {
                let got: Vec<(u64, u64)> =
                    index.messages_between(topic, t0, t1).unwrap().map(|f| tick_of(&f.unwrap())).collect();
                let expected: Vec<(u64, u64)> =
                    all.iter().filter(|(l, _)| ns_to_s(*l) >= t0 && ns_to_s(*l) <= t1).copied().collect();
                println!(
                    "{topic} [{t0}, {t1}]: {} messages (scan {}), ticks {:?}..{:?}",
                    got.len(),
                    expected.len(),
                    got.first().map(|m| m.1),
                    got.last().map(|m| m.1)
                );
                assert_eq!(got, expected);
                assert_eq!(index.count_between(topic, t0, t1).unwrap(), expected.len() as u64);
            }
        }
        assert_eq!(index.count_between("/a", 0.25, 0.5).unwrap(), 51);
        let e = index.messages_between("/a", f64::NAN, 1.0).err().unwrap().to_string();
        let f = index.first_at_or_after("/a", f64::INFINITY).unwrap_err().to_string();
        let g = index.first_at_or_after("/b", 1.0).unwrap_err().to_string();
        println!("{e}\n{f}\n{g}");
        assert!(e.contains("t0_s must be finite") && f.contains("t_s must be finite"));
        assert!(g.contains("no topic `/b`") && g.contains("`/a`, `/sparse`"));
    }

    /// A reading and a cache of the decoded chunk: seek, then read on, decodes each chunk once.
    #[test]
    fn a_chunk_is_decoded_once_for_a_lookup_and_the_reads_after_it() {
        let dir = TempDir::new("index-cache");
        let path = dir.path().join("s.mcap");
        write_two_topics(&path, 1000);
        let index = SessionIndex::open(&path).unwrap();
        let f = index.first_at_or_after("/a", 1.3).unwrap().unwrap();
        let after_seek = index.stats();
        let n = index.messages_between("/a", 1.3, 1.49).unwrap().count();
        let after_read = index.stats();
        let m = index.messages_between("/a", 1.3, 1.75).unwrap().count();
        let after_more = index.stats();
        println!(
            "seek to 1.3 s -> {} s: {} chunk read; {n} messages to 1.49 s: {} more; {m} to 1.75 s: {} more",
            f.t_s,
            after_seek.chunk_reads,
            after_read.chunk_reads - after_seek.chunk_reads,
            after_more.chunk_reads - after_read.chunk_reads
        );
        // 1.3–1.49 s lies in the chunk of 1.25–1.495 s; 1.75 s is the first message of a third chunk.
        assert_eq!((after_seek.chunk_reads, after_read.chunk_reads, after_more.chunk_reads), (1, 1, 3));
        assert_eq!((n, m), (39, 91));
    }

    /// A recording that was killed (no summary) is indexed from the recovery scan and answers
    /// the same as the plain reader does for what was recovered.
    #[test]
    fn a_killed_recording_is_indexed_by_recovery() {
        let dir = TempDir::new("index-recovered");
        let full = dir.path().join("full.mcap");
        write_two_topics(&full, 1000);
        let bytes = std::fs::read(&full).unwrap();
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let c12 = &summary.chunk_indexes[12];
        let cut = dir.path().join("cut.mcap");
        std::fs::write(&cut, &bytes[..(c12.chunk_start_offset + c12.chunk_length / 2) as usize]).unwrap();
        let index = SessionIndex::open(&cut).unwrap();
        let Completeness::Recovered(r) = index.session().completeness() else { panic!("must be recovered") };
        println!(
            "cut in chunk 12: {} chunks, {} messages recovered; /a {:?} s; stopped: {}",
            r.chunks,
            r.messages,
            index.time_range_s("/a").unwrap(),
            r.reason
        );
        assert_eq!(r.chunks, 12);
        assert_eq!(index.time_range_s("/a").unwrap(), Some((0.0, ns_to_s(599 * TICK_NS))));
        for topic in ["/a", "/sparse"] {
            let n = check_lookups(&index, &cut, topic, 1000);
            println!("{topic}: {n} lookups as the scan; {:?}", index.stats());
        }
        assert_eq!(index.stats().message_index_reads, 0, "a recovered file has no chunk index to find them");
        assert_eq!(index.count_between("/a", 0.25, 10.0).unwrap(), 550);
        let b = index.range_minmax("/a", "x", 0.0, 3.0, 3).unwrap();
        println!("range of x over the recovered 3 s: {b:?}");
        assert_eq!(b.iter().map(|b| b.count).collect::<Vec<_>>(), vec![200, 200, 200]);
    }

    /// The value at `path` (dot-separated) in a parsed message, as the range query counts it.
    fn brute_value(v: &serde_json::Value, path: &str) -> Option<f64> {
        let pointer = format!("/{}", path.replace('.', "/"));
        match v.pointer(&pointer)? {
            serde_json::Value::Bool(b) => Some(if *b { 1.0 } else { 0.0 }),
            other => other.as_f64(),
        }
    }

    fn brute_minmax(all: &[(u64, serde_json::Value)], field: &str, t0: f64, t1: f64, n: usize) -> Vec<Bucket> {
        let w = (t1 - t0) / n as f64;
        let mut acc: Vec<Option<(f64, f64, u64)>> = vec![None; n];
        for (l, v) in all {
            let t = ns_to_s(*l);
            let Some(x) = brute_value(v, field) else { continue };
            if t < t0 || t > t1 {
                continue;
            }
            let i = bucket_of(t, t0, w, n);
            let e = acc[i].get_or_insert((x, x, 0));
            *e = (e.0.min(x), e.1.max(x), e.2 + 1);
        }
        acc.iter()
            .enumerate()
            .filter_map(|(i, e)| {
                e.map(|(min, max, count)| Bucket {
                    t0_s: t0 + i as f64 * w,
                    t1_s: if i + 1 == n { t1 } else { t0 + (i + 1) as f64 * w },
                    min,
                    max,
                    count,
                })
            })
            .collect()
    }

    fn write_telemetry(path: &Path, ticks: u64) {
        let cfg = RecorderConfig { chunk_wall_period_s: 3600.0, ..RecorderConfig::default() };
        let mut rec = Recorder::create_with(path, SessionInfo::new("range-test"), &cfg).unwrap();
        let ch = rec.add_channel_for::<shared::telemetry::Telemetry>("/telemetry").unwrap();
        for tick in 0..ticks {
            rec.write(ch, tick * TICK_NS, &synthetic_telemetry(tick)).unwrap();
        }
        rec.finish().unwrap();
    }

    #[test]
    fn range_minmax_matches_a_brute_force_scan() {
        let dir = TempDir::new("index-range");
        let path = dir.path().join("s.mcap");
        write_telemetry(&path, 3000);
        let all: Vec<(u64, serde_json::Value)> =
            Session::open(&path).unwrap().messages("/telemetry").unwrap().map(Result::unwrap).collect();
        let index = SessionIndex::open(&path).unwrap();
        let fields = [
            "attitude.euler_rad.0",
            "wheel_speed_rad_s.2",
            "health.tilt_rad",
            "health.tilt_interlock",
            "moi.condition_number",
            "moi.sigma.4",
            "commands.valves.3",
            "truth.attitude.omega_rad_s.1",
            "seq",
        ];
        let windows = [(0.0, 14.995, 1000), (2.5, 7.5, 7), (0.0, 15.0, 1), (10.0, 20.0, 3), (20.0, 30.0, 5)];
        for field in fields {
            for (t0, t1, n) in windows {
                let got = index.range_minmax("/telemetry", field, t0, t1, n).unwrap();
                let expected = brute_minmax(&all, field, t0, t1, n);
                let total: u64 = got.iter().map(|b| b.count).sum();
                if n <= 7 || field == "health.tilt_rad" {
                    println!(
                        "`{field}` [{t0}, {t1}] in {n}: {} buckets, {total} values; first {:?}",
                        got.len(),
                        got.first().map(|b| (b.t0_s, b.t1_s, b.min, b.max, b.count))
                    );
                }
                assert_eq!(got, expected, "`{field}` over [{t0}, {t1}] in {n} buckets");
            }
        }
        // Nulls are skipped: condition_number is None on every third tick, sigma on every fifth.
        let total = |f: &str| index.range_minmax("/telemetry", f, 0.0, 15.0, 1).unwrap()[0].count;
        assert_eq!((total("moi.condition_number"), total("moi.sigma.4"), total("seq")), (2000, 2400, 3000));

        // Repeating a query decodes nothing: the columns are cached.
        let before = index.stats();
        let again = index.range_minmax("/telemetry", "health.tilt_rad", 0.0, 14.995, 1000).unwrap();
        let after = index.stats();
        println!(
            "repeated query: {} chunk reads, column cache {} B",
            after.chunk_reads - before.chunk_reads,
            after.column_cache_bytes
        );
        assert_eq!(after.chunk_reads, before.chunk_reads);
        assert_eq!(again, brute_minmax(&all, "health.tilt_rad", 0.0, 14.995, 1000));
        // 9 fields of 3000 values: 216 000 bytes.
        assert_eq!(after.column_cache_bytes, 9 * 3000 * 8);

        // A cache too small for one field: still right, decoded again each time.
        let tiny = SessionIndexConfig { column_cache_bytes: 1000, query_threads: 1, ..SessionIndexConfig::default() };
        let index = SessionIndex::open_with(&path, &tiny).unwrap();
        for _ in 0..2 {
            let got = index.range_minmax("/telemetry", "attitude.euler_rad.2", 0.0, 14.995, 50).unwrap();
            assert_eq!(got, brute_minmax(&all, "attitude.euler_rad.2", 0.0, 14.995, 50));
        }
        println!("1000-byte column cache: {:?} after two queries", index.stats());
        assert!(index.stats().column_cache_bytes <= 1000);
        assert!(index.stats().chunk_reads >= 2 * 15);
    }

    #[test]
    fn range_minmax_errors_name_the_field() {
        let dir = TempDir::new("index-range-errors");
        let path = dir.path().join("s.mcap");
        write_telemetry(&path, 400);
        let index = SessionIndex::open(&path).unwrap();
        let err = |field: &str, t0: f64, t1: f64, n: usize| {
            let e = index.range_minmax("/telemetry", field, t0, t1, n).unwrap_err().to_string();
            println!("{field:?} [{t0}, {t1}] {n}: {e}");
            e
        };
        let e = err("attitud", 0.0, 1.0, 10);
        assert!(e.contains("no field `attitud`") && e.contains("in all") && e.contains("`attitude`"), "{e}");
        let e = err("attitude.euler", 0.0, 1.0, 10);
        assert!(e.contains("`attitude` has no `euler`") && e.contains("`attitude.euler_rad`"), "{e}");
        let e = err("attitude.euler_rad.3", 0.0, 1.0, 10);
        assert!(e.contains("array of 3") && e.contains("0–2"), "{e}");
        let e = err("attitude", 0.0, 1.0, 10);
        assert!(e.contains("is an object") && e.contains("`attitude.q`"), "{e}");
        let e = err("wheel_speed_rad_s", 0.0, 1.0, 10);
        assert!(e.contains("add an index: `wheel_speed_rad_s.0` … `wheel_speed_rad_s.3`"), "{e}");
        let e = err("mode", 0.0, 1.0, 10);
        assert!(e.contains("`mode` is a string") && e.contains("not a number"), "{e}");
        let e = err("seq.x", 0.0, 1.0, 10);
        assert!(e.contains("`seq` is a number, with no fields"), "{e}");
        assert!(err("a..b", 0.0, 1.0, 10).contains("empty name between dots"));
        assert!(err("", 0.0, 1.0, 10).contains("the field is empty"));
        assert!(err("seq", f64::NAN, 1.0, 10).contains("t0_s must be finite"));
        assert!(err("seq", 1.0, 1.0, 10).contains("t1_s (1) must be after t0_s (1)"));
        assert!(err("seq", 0.0, 1.0, 0).contains("buckets must be within 1–100000, got 0"));
        assert!(err("seq", 0.0, 1.0, MAX_BUCKETS + 1).contains("buckets must be within"));
        let e = index.range_minmax("/telemetr", "seq", 0.0, 1.0, 10).unwrap_err().to_string();
        assert!(e.contains("no topic `/telemetr`") && e.contains("`/telemetry`"), "{e}");
        // `moi.sigma` is null in the first message (an Option that is None at tick 0), so a path
        // through it cannot be checked there: it is accepted, and a wrong one just has no values.
        assert_eq!(index.range_minmax("/telemetry", "moi.sigma.9", 0.0, 1.0, 2).unwrap(), vec![]);
        assert_eq!(index.range_minmax("/telemetry", "moi.sigma.8", 0.0, 1.0, 1).unwrap()[0].count, 160);
        let e = SessionIndex::open_with(&path, &SessionIndexConfig { decoded_chunks: 0, ..Default::default() })
            .unwrap_err()
            .to_string();
        println!("{e}");
        assert!(e.contains("decoded_chunks must be within 1–1024, got 0"));
    }

    /// Log time that goes back across chunks (a file not written with a monotonic clock):
    /// lookups and range queries stay right, reads in time order refuse instead of misordering.
    #[test]
    fn log_time_going_back_across_chunks() {
        let dir = TempDir::new("index-backwards");
        let path = dir.path().join("s.mcap");
        let mut rec = Recorder::create_with(&path, SessionInfo::new("backwards"), &short_chunks()).unwrap();
        let a = rec.add_channel_for::<Sample>("/a").unwrap();
        // Ticks 0-99 at times 0-99, 100-149 at times 25-74, 150-199 at times 100-149. An earlier
        // time does not close a chunk, so the chunks are ticks 0-49, 50-149 (times 25-99, out of
        // order inside) and 150-199.
        let time_of = |tick: u64| match tick {
            0..100 => tick,
            100..150 => tick - 75,
            _ => tick - 50,
        };
        for tick in 0..200 {
            rec.write(a, time_of(tick) * TICK_NS, &sample(tick)).unwrap();
        }
        rec.finish().unwrap();
        let index = SessionIndex::open(&path).unwrap();
        println!("{} chunks; /a {:?} s", index.session().chunks.len(), index.time_range_s("/a").unwrap());
        assert_eq!(index.session().chunks.len(), 3);
        let n = check_lookups(&index, &path, "/a", 150);
        let f = index.first_at_or_after("/a", ns_to_s(25 * TICK_NS)).unwrap().unwrap();
        let l = index.last_at_or_before("/a", ns_to_s(25 * TICK_NS)).unwrap().unwrap();
        println!(
            "{n} lookups as the scan; at 25 ticks: first -> tick {}, last -> tick {}",
            tick_of(&f).1,
            tick_of(&l).1
        );
        assert_eq!((tick_of(&f).1, tick_of(&l).1), (25, 100));
        assert_eq!(index.count_between("/a", 0.0, 1.0).unwrap(), 200);
        let e = index.messages_between("/a", 0.0, 1.0).unwrap().find_map(Result::err).unwrap().to_string();
        println!("{e}");
        assert!(e.contains("goes back from 245000000 ns") && e.contains("to 125000000 ns"), "{e}");
        assert_eq!(index.messages_between("/a", 0.5, 0.7).unwrap().map(Result::unwrap).count(), 41);
        let all: Vec<(u64, serde_json::Value)> =
            Session::open(&path).unwrap().messages("/a").unwrap().map(Result::unwrap).collect();
        let got = index.range_minmax("/a", "x", 0.0, 0.75, 6).unwrap();
        println!("range of x: {:?}", got.iter().map(|b| (b.min, b.max, b.count)).collect::<Vec<_>>());
        assert_eq!(got, brute_minmax(&all, "x", 0.0, 0.75, 6));
    }

    #[test]
    fn time_conversions_round_trip() {
        for ns in [0u64, 1, 4_999_999, 5_000_000, 1_000_000_000, 3_600_000_000_000, 1_776_000_000_123_456_789] {
            let t = ns_to_s(ns);
            let (a, b) = (ns_at_or_after(t).unwrap(), ns_at_or_before(t).unwrap());
            assert!(a <= ns && ns <= b && ns_to_s(a) == t && ns_to_s(b) == t);
            assert!(a == 0 || ns_to_s(a - 1) < t);
            assert!(ns_to_s(b + 1) > t);
            if ns > 0 {
                println!("{ns} ns -> {t} s -> [{a}, {b}] ns");
            }
        }
        assert_eq!((ns_at_or_after(-3.0), ns_at_or_before(-3.0)), (Some(0), None));
        assert_eq!((ns_at_or_after(1e30), ns_at_or_before(1e30)), (None, Some(u64::MAX)));
        assert_eq!((ns_at_or_after(f64::NAN), ns_at_or_before(f64::NAN)), (None, None));
    }

    #[test]
    fn field_extraction_agrees_with_serde_json_value() {
        let t = serde_json::to_vec(&synthetic_telemetry(4321)).unwrap();
        let v: serde_json::Value = serde_json::from_slice(&t).unwrap();
        for field in
            ["seq", "t_s", "attitude.q.0", "health.tilt_rad", "truth.bearing_stop", "moi.sigma.8", "timing.overruns"]
        {
            let got = FieldPath::parse(field).unwrap().extract(&t).unwrap();
            println!("{field} = {got:?}");
            assert_eq!(got, brute_value(&v, field));
        }
        // Absent, not a number, beyond an array: no value; broken JSON: an error.
        for field in ["nope", "mode", "attitude.q.9", "attitude.q.x", "attitude", "seq.x"] {
            assert_eq!(FieldPath::parse(field).unwrap().extract(&t).unwrap(), None, "{field}");
        }
        assert!(FieldPath::parse("seq").unwrap().extract(b"{\"t_s\": [1, 2").is_err());
        assert_eq!(FieldPath::parse("k.0").unwrap().extract(br#"{"k": {"0": 7.5}}"#).unwrap(), Some(7.5));
        assert_eq!(FieldPath::parse("k").unwrap().extract(br#"{"k\u0020": 1, "k": -2}"#).unwrap(), Some(-2.0));
    }
}
