//! The recorder on its own thread, fed through a bounded queue that never blocks the control loop.
//!
//! The loop hands over a [`Record`] with [`RecorderThread::record`] (or a [`RecordSender`] on
//! another thread): `try_send` into a `sync_channel` whose slots are allocated once, up front. A
//! full queue drops the record and counts it ([`RecorderThread::dropped`]); the loop never waits
//! on the disk. The thread serialises (for [`Payload::Message`]) and writes, and closes chunks by
//! the wall-clock rule while the queue is idle.

use super::SessionError;
use super::recorder::{ChannelId, Recorder, RecorderStats};
use serde::Serialize;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// What a record carries.
#[derive(Debug, Clone)]
pub enum Payload<M> {
    /// JSON already serialised by the sender.
    Json(Vec<u8>),
    /// A value the recorder thread serialises with serde_json. For an enum of message types,
    /// `#[serde(untagged)]` writes each variant as its inner value.
    Message(M),
}

/// One message for the recorder thread.
#[derive(Debug, Clone)]
pub struct Record<M = serde_json::Value> {
    pub channel: ChannelId,
    pub log_time_ns: u64,
    pub payload: Payload<M>,
}

/// A handle for other threads: sends like [`RecorderThread::record`], counts into the same total.
pub struct RecordSender<M> {
    tx: SyncSender<Record<M>>,
    dropped: Arc<AtomicU64>,
}

impl<M> Clone for RecordSender<M> {
    fn clone(&self) -> Self {
        RecordSender { tx: self.tx.clone(), dropped: self.dropped.clone() }
    }
}

impl<M> RecordSender<M> {
    /// Queues `rec` without waiting; false (and counted) if the queue is full or the recorder
    /// has stopped.
    pub fn record(&self, rec: Record<M>) -> bool {
        match self.tx.try_send(rec) {
            Ok(()) => true,
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
                false
            }
        }
    }

    /// Queues `rec`, waiting for room. For batch runs, where a complete record matters more
    /// than the pace; never call it from the real-time loop. False if the recorder has stopped.
    pub fn record_blocking(&self, mut rec: Record<M>) -> bool {
        // Yield rather than park while the queue is full: a parked sender costs the writer a
        // wake-up call per freed slot, which at batch rates is most of the time.
        loop {
            match self.tx.try_send(rec) {
                Ok(()) => return true,
                Err(TrySendError::Full(r)) => {
                    rec = r;
                    std::thread::yield_now();
                }
                Err(TrySendError::Disconnected(_)) => return false,
            }
        }
    }
}

/// A [`Recorder`] owned by a thread. Dropping it closes the queue, lets the thread write what is
/// queued, and finishes the file (an error then goes to stderr; [`RecorderThread::close`] returns
/// it instead).
pub struct RecorderThread<M: Send + 'static = serde_json::Value> {
    sender: Option<RecordSender<M>>,
    handle: Option<JoinHandle<Result<RecorderStats, SessionError>>>,
    path: PathBuf,
}

impl<M: Serialize + Send + 'static> RecorderThread<M> {
    /// Moves `recorder` (its channels already added) onto a new thread with a queue of
    /// `queue_capacity` records (e.g. [`super::RecorderConfig::queue_capacity_records`]).
    pub fn spawn(recorder: Recorder, queue_capacity: usize) -> Result<Self, SessionError> {
        let path = recorder.path().to_path_buf();
        let (tx, rx) = sync_channel(queue_capacity.max(1));
        let handle = std::thread::Builder::new()
            .name("session-recorder".into())
            .spawn(move || {
                crate::priority::below_the_loop(crate::priority::Background::Recorder);
                run(recorder, rx)
            })
            .map_err(|e| SessionError::io(&path, "start the recorder thread", e))?;
        Ok(RecorderThread {
            sender: Some(RecordSender { tx, dropped: Arc::new(AtomicU64::new(0)) }),
            handle: Some(handle),
            path,
        })
    }

    /// Queues `rec` without waiting; false (and counted as dropped) if the queue is full.
    pub fn record(&self, rec: Record<M>) -> bool {
        self.sender.as_ref().is_some_and(|s| s.record(rec))
    }

    /// A handle for another thread.
    pub fn sender(&self) -> Option<RecordSender<M>> {
        self.sender.clone()
    }

    /// Records dropped so far because the queue was full.
    pub fn dropped(&self) -> u64 {
        self.sender.as_ref().map_or(0, |s| s.dropped.load(Ordering::Relaxed))
    }

    /// Writes what is queued, finishes the file and returns its statistics. Senders still held
    /// elsewhere keep the thread waiting until they are dropped.
    pub fn close(mut self) -> Result<RecorderStats, SessionError> {
        self.shut_down()
    }

    fn shut_down(&mut self) -> Result<RecorderStats, SessionError> {
        let dropped = self.dropped();
        self.sender = None;
        let handle = self
            .handle
            .take()
            .ok_or_else(|| SessionError::Thread { path: self.path.clone(), detail: "was already closed".into() })?;
        let mut stats = handle
            .join()
            .map_err(|_| SessionError::Thread { path: self.path.clone(), detail: "panicked".into() })??;
        stats.dropped = dropped;
        Ok(stats)
    }
}

impl<M: Send + 'static> Drop for RecorderThread<M> {
    fn drop(&mut self) {
        self.sender = None;
        if let Some(handle) = self.handle.take() {
            match handle.join() {
                Ok(Ok(_)) => {}
                Ok(Err(e)) => eprintln!("session recorder: {e}"),
                Err(_) => eprintln!("session recorder: {}: the recorder thread panicked", self.path.display()),
            }
        }
    }
}

/// The thread: write each record; between records, close chunks by the wall-clock rule.
///
/// A record the recorder refuses (unknown channel, a value serde_json cannot write) is counted
/// and skipped. A failure of the file itself stops the writing (the queue is still drained, so
/// senders never block) and is returned at the end.
fn run<M: Serialize>(mut recorder: Recorder, rx: Receiver<Record<M>>) -> Result<RecorderStats, SessionError> {
    // Wake at least this often with no chunk open, to notice a closed queue promptly.
    const IDLE_WAKE: Duration = Duration::from_secs(1);
    let mut failure: Option<SessionError> = None;
    let mut rejected = 0u64;
    let mut first_rejection: Option<String> = None;
    let mut handle = |recorder: &mut Recorder, rec: Record<M>, failure: &mut Option<SessionError>| {
        if failure.is_some() {
            return;
        }
        let result = match &rec.payload {
            Payload::Json(bytes) => recorder.write_json(rec.channel, rec.log_time_ns, bytes),
            Payload::Message(m) => recorder.write(rec.channel, rec.log_time_ns, m),
        };
        match result {
            Ok(()) => {}
            Err(e @ (SessionError::UnknownChannel { .. } | SessionError::Serialize { .. })) => {
                rejected += 1;
                first_rejection.get_or_insert_with(|| e.to_string());
            }
            Err(e) => *failure = Some(e),
        }
    };
    loop {
        let wait = recorder.wall_deadline().map_or(IDLE_WAKE, |d| d.saturating_duration_since(Instant::now()));
        match rx.recv_timeout(wait) {
            Ok(rec) => {
                handle(&mut recorder, rec, &mut failure);
                // Drain what is queued without re-arming the timeout: the writes apply the
                // wall-clock rule themselves.
                while let Ok(rec) = rx.try_recv() {
                    handle(&mut recorder, rec, &mut failure);
                }
            }
            Err(RecvTimeoutError::Timeout) => {
                if failure.is_none() {
                    failure = recorder.poll().err();
                }
            }
            Err(RecvTimeoutError::Disconnected) => break,
        }
    }
    match failure {
        Some(e) => Err(e),
        None => recorder.finish().map(|stats| RecorderStats { rejected, first_rejection, ..stats }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::test_util::*;
    use crate::session::{RecorderConfig, Session};
    use serde::Serialize;

    /// The control loop's message types, one enum; untagged so each writes as itself.
    #[derive(Debug, Clone, Serialize)]
    #[serde(untagged)]
    enum Telemetry {
        Attitude(Attitude),
        Wheels(Wheels),
    }

    fn recorder(dir: &TempDir) -> (Recorder, [ChannelId; 3]) {
        let mut rec = Recorder::create(&dir.path().join("s.mcap"), sample_info()).unwrap();
        let ch = [
            rec.add_channel_for::<Attitude>(TOPICS[0]).unwrap(),
            rec.add_channel_for::<Wheels>(TOPICS[1]).unwrap(),
            rec.add_channel_for::<Event>(TOPICS[2]).unwrap(),
        ];
        (rec, ch)
    }

    /// Typed messages, pre-serialised JSON and a record for a channel that does not exist, from
    /// two threads; everything accepted is in the file, the bad record is counted, not fatal.
    #[test]
    fn records_from_two_threads_reach_the_file() {
        let dir = TempDir::new("thread");
        let (rec, ch) = recorder(&dir);
        let thread = RecorderThread::<Telemetry>::spawn(rec, RecorderConfig::default().queue_capacity_records).unwrap();
        let other = thread.sender().unwrap();
        let events = std::thread::spawn(move || {
            for tick in (0..1000).step_by(10) {
                let json = serde_json::to_vec(&event(tick)).unwrap();
                assert!(other.record_blocking(Record {
                    channel: ch[2],
                    log_time_ns: tick * TICK_NS,
                    payload: Payload::Json(json)
                }));
            }
        });
        for tick in 0..1000 {
            let t = tick * TICK_NS;
            for rec in [
                Record {
                    channel: ch[0],
                    log_time_ns: t,
                    payload: Payload::Message(Telemetry::Attitude(attitude(tick))),
                },
                Record { channel: ch[1], log_time_ns: t, payload: Payload::Message(Telemetry::Wheels(wheels(tick))) },
            ] {
                thread.sender().unwrap().record_blocking(rec);
            }
        }
        thread.record(Record { channel: ChannelId(9), log_time_ns: 0, payload: Payload::Json(b"{}".to_vec()) });
        events.join().unwrap();
        let stats = thread.close().unwrap();
        println!("{stats:?}");
        assert_eq!((stats.messages, stats.dropped, stats.rejected), (2100, 0, 1));
        assert!(stats.first_rejection.unwrap().contains("channel with id 9"));
        let s = Session::open(&stats.path).unwrap();
        assert!(s.is_complete());
        assert_eq!([0, 1, 2].map(|i| s.message_count(TOPICS[i]).unwrap()), [1000, 1000, 100]);
        let w: Vec<(u64, Wheels)> = s.messages_as(TOPICS[1]).unwrap().map(Result::unwrap).collect();
        assert!(w.iter().enumerate().all(|(i, (t, m))| *t == i as u64 * TICK_NS && *m == wheels(i as u64)));
    }

    /// A queue of 8 flooded without waiting: the sender never blocks; what it was told was
    /// queued is exactly what the file holds, the rest is counted as dropped.
    #[test]
    fn a_full_queue_drops_and_counts() {
        let dir = TempDir::new("drops");
        let (rec, ch) = recorder(&dir);
        let thread = RecorderThread::<Attitude>::spawn(rec, 8).unwrap();
        let total = 50_000u64;
        let mut accepted = 0u64;
        for tick in 0..total {
            let rec = Record { channel: ch[0], log_time_ns: tick * TICK_NS, payload: Payload::Message(attitude(tick)) };
            accepted += u64::from(thread.record(rec));
        }
        let dropped = thread.dropped();
        let stats = thread.close().unwrap();
        println!("{total} offered to a queue of 8: {accepted} written, {dropped} dropped");
        assert_eq!(accepted + dropped, total);
        assert_eq!((stats.messages, stats.dropped), (accepted, dropped));
        let s = Session::open(&stats.path).unwrap();
        assert_eq!(s.message_count(TOPICS[0]), Some(accepted));
        // What got through is in order, each message intact.
        let ticks: Vec<u64> = s.messages_as::<Attitude>(TOPICS[0]).unwrap().map(|m| m.unwrap().1.tick).collect();
        assert!(ticks.windows(2).all(|w| w[0] < w[1]));
    }

    /// Dropping the thread handle finishes the file.
    #[test]
    fn drop_finishes_the_file() {
        let dir = TempDir::new("thread-drop");
        let (rec, ch) = recorder(&dir);
        let path = rec.path().to_path_buf();
        {
            let thread = RecorderThread::<Attitude>::spawn(rec, 64).unwrap();
            let sender = thread.sender().unwrap();
            for tick in 0..10 {
                sender.record_blocking(Record {
                    channel: ch[0],
                    log_time_ns: tick,
                    payload: Payload::Message(attitude(tick)),
                });
            }
        }
        let s = Session::open(&path).unwrap();
        println!("after drop: complete = {}, {} messages", s.is_complete(), s.total_messages());
        assert!(s.is_complete());
        assert_eq!(s.message_count(TOPICS[0]), Some(10));
    }
}
