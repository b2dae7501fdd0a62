//! Recorded sessions: every run in one MCAP file, read back, exported.
//!
//! - [`recorder`]: [`Recorder`] writes the file (JSON messages, JSON Schema per channel, session
//!   metadata), closing a chunk at least every second of log time and of wall time.
//! - [`thread`]: [`RecorderThread`] owns a recorder on its own thread behind a bounded queue; the
//!   control loop hands it records without ever waiting.
//! - [`reader`]: [`Session`] opens a file through its summary, or [`recovery`] scans a file whose
//!   writer was killed and keeps every intact chunk.
//! - [`export`]: [`export_csv`], one CSV per channel.
//! - [`index`]: [`SessionIndex`], a session opened for access by time: lookups, spans, min/max
//!   range queries for plots.
//! - [`replay`]: [`ReplayCursor`], play / pause / speed / seek over one topic of an index.
//!   The benchmarks of recording and replay are in [`crate::bench`] (`platform bench`).
//! - [`schema`]: the topics a session has and the message each carries.
//!
//! The file format and the CSV columns are described in `docs/sessions.md`.

pub mod digits;
pub mod error;
pub mod export;
pub mod index;
pub mod info;
pub mod layout;
pub mod reader;
pub mod recorder;
pub mod recovery;
pub mod replay;
pub mod sample;
pub mod schema;
pub mod thread;

pub use error::SessionError;
pub use export::export_csv;
pub use index::{Frame, IndexStats, MessagesBetween, SessionIndex, SessionIndexConfig};
pub use info::SessionInfo;
pub use layout::{ChannelInfo, Completeness, Recovery};
pub use reader::{RawMessage, Session};
pub use recorder::{ChannelId, ChunkCompression, Recorder, RecorderConfig, RecorderStats};
pub use replay::{Advance, ReplayCursor, ReplayError};
pub use thread::{Payload, Record, RecordSender, RecorderThread};

/// Temporary folders and a sample session for the tests of this module.
#[cfg(test)]
pub(crate) mod test_util {
    pub use super::sample::{Attitude, TICK_NS, attitude, sample_info};
    use super::{ChannelId, Recorder, RecorderConfig, RecorderStats};
    use schemars::JsonSchema;
    use serde::{Deserialize, Serialize};
    use std::path::{Path, PathBuf};
    use std::sync::atomic::{AtomicU32, Ordering};

    /// A fresh folder under the system's temp dir, removed on drop.
    pub struct TempDir(PathBuf);

    impl TempDir {
        pub fn new(name: &str) -> TempDir {
            static N: AtomicU32 = AtomicU32::new(0);
            let n = N.fetch_add(1, Ordering::Relaxed);
            let dir = std::env::temp_dir().join(format!("iacs-session-{name}-{}-{n}", std::process::id()));
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir_all(&dir).unwrap();
            TempDir(dir)
        }
        pub fn path(&self) -> &Path {
            &self.0
        }
    }

    impl Drop for TempDir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    /// `/fsw/wheels`, every tick.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
    pub struct Wheels {
        pub tick: u64,
        pub speed_rad_s: [f64; 4],
        pub mode: String,
    }

    /// `/link/events`, every 10th tick.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
    pub struct Event {
        pub tick: u64,
        pub text: String,
    }

    pub const TOPICS: [&str; 3] = ["/fsw/attitude", "/fsw/wheels", "/link/events"];

    pub fn wheels(tick: u64) -> Wheels {
        Wheels { tick, speed_rad_s: [tick as f64, 1.5, -2.5, 1e-7], mode: format!("mode-{}", tick % 3) }
    }
    pub fn event(tick: u64) -> Event {
        Event { tick, text: format!("event at \"{tick}\", ok") }
    }

    /// Writes `ticks` ticks of the three sample channels.
    pub fn write_sample(path: &Path, cfg: &RecorderConfig, ticks: u64) -> RecorderStats {
        let mut rec = Recorder::create_with(path, sample_info(), cfg).unwrap();
        let ch: Vec<ChannelId> = vec![
            rec.add_channel_for::<Attitude>(TOPICS[0]).unwrap(),
            rec.add_channel_for::<Wheels>(TOPICS[1]).unwrap(),
            rec.add_channel_for::<Event>(TOPICS[2]).unwrap(),
        ];
        for tick in 0..ticks {
            let t = tick * TICK_NS;
            rec.write(ch[0], t, &attitude(tick)).unwrap();
            rec.write(ch[1], t, &wheels(tick)).unwrap();
            if tick % 10 == 0 {
                rec.write(ch[2], t, &event(tick)).unwrap();
            }
        }
        rec.finish().unwrap()
    }

    /// Messages of each topic in `ticks` ticks.
    pub fn expected_counts(ticks: u64) -> [u64; 3] {
        [ticks, ticks, ticks.div_ceil(10)]
    }
}
