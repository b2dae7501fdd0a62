//! Replay of a recorded session to one client, and range queries, over the session index
//! (`session::index`, `session::replay`).

use crate::session::index::SessionIndex;
use crate::session::replay::ReplayCursor;
use crate::session::schema::topics;
use shared::protocol::{Bucket, ReplayAction, ServerMessage};
use shared::shadow::ShadowFrame;
use shared::telemetry::Telemetry;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::SystemTime;

/// Sessions opened recently, so a replay and the range queries of its plots share one index
/// (and its caches). A file that changed since is opened again.
#[derive(Default)]
pub struct IndexCache {
    entries: Mutex<Vec<CachedIndex>>,
}

/// A session file, its modification time when opened, and its index.
type CachedIndex = (PathBuf, Option<SystemTime>, Arc<SessionIndex>);

/// How many session indexes stay open.
const CACHED_INDEXES: usize = 4;

impl IndexCache {
    pub fn open(&self, path: &Path) -> Result<Arc<SessionIndex>, String> {
        let mtime = std::fs::metadata(path).and_then(|m| m.modified()).ok();
        {
            let e = self.entries.lock().unwrap_or_else(|p| p.into_inner());
            if let Some((_, _, i)) = e.iter().find(|(p, m, _)| p == path && *m == mtime) {
                return Ok(i.clone());
            }
        }
        let index = Arc::new(SessionIndex::open(path).map_err(|e| e.to_string())?);
        let mut e = self.entries.lock().unwrap_or_else(|p| p.into_inner());
        e.retain(|(p, _, _)| p != path);
        e.push((path.to_path_buf(), mtime, index.clone()));
        if e.len() > CACHED_INDEXES {
            e.remove(0);
        }
        Ok(index)
    }
}

pub struct ClientReplay {
    session: String,
    cursor: ReplayCursor,
    /// Rig time of the last recorded shadow frame sent (`None`: none yet since open or seek);
    /// sessions recorded without a shadow have no `/shadow` topic and send none.
    shadow_sent_t: Option<f64>,
}

impl ClientReplay {
    /// Opens `path` for replay, paused at its start.
    pub fn open(cache: &IndexCache, path: &Path) -> Result<ClientReplay, String> {
        let index = cache.open(path)?;
        let cursor = ReplayCursor::new(index, topics::TELEMETRY).map_err(|e| e.to_string())?;
        Ok(ClientReplay { session: String::new(), cursor, shadow_sent_t: None })
    }

    pub fn named(mut self, session: String) -> ClientReplay {
        self.session = session;
        self
    }

    pub fn state(&self, session: &str) -> ServerMessage {
        ServerMessage::Replay {
            session: session.to_string(),
            playing: self.cursor.is_playing(),
            speed: self.cursor.speed(),
            t_s: self.cursor.position_s(),
            duration_s: self.cursor.duration_s(),
        }
    }

    pub fn control(&mut self, a: &ReplayAction) -> Result<ServerMessage, String> {
        match a {
            ReplayAction::Play => self.cursor.play(),
            ReplayAction::Pause => self.cursor.pause(),
            ReplayAction::Speed { factor } => self.cursor.set_speed(*factor).map_err(|e| e.to_string())?,
            ReplayAction::Seek { t_s } => {
                self.cursor.seek(*t_s).map_err(|e| e.to_string())?;
                self.shadow_sent_t = None;
            }
        }
        Ok(self.state(&self.session))
    }

    /// The frame at the replay position (shown after a seek, also when paused).
    pub fn current(&self) -> Option<Telemetry> {
        self.cursor.current_frame().ok().flatten().and_then(|f| f.decode().ok())
    }

    /// The state of this replay under its own name.
    pub fn current_state(&self) -> ServerMessage {
        self.state(&self.session)
    }

    pub fn is_playing(&self) -> bool {
        self.cursor.is_playing()
    }

    /// The frames due after `wall_dt_s` of wall time, at most `max` (evenly spread over the
    /// span the clock passed, the last the newest).
    pub fn advance(&mut self, wall_dt_s: f64, max: usize) -> Vec<Telemetry> {
        match self.cursor.advance(wall_dt_s, max) {
            Ok(a) => a.frames.iter().filter_map(|f| f.decode().ok()).collect(),
            Err(_) => Vec::new(),
        }
    }
}

/// Recorded shadow frames sent per replay step at most (4 Hz recorded: 4 s of rig time).
const MAX_SHADOW_FRAMES_PER_STEP: usize = 16;

impl ClientReplay {
    /// The recorded shadow frames (docs/shadow.md) up to the replay position not sent yet: after
    /// an open or a seek, the one at or before the position; then each one the clock passes.
    pub fn shadow_frames(&mut self) -> Vec<ShadowFrame> {
        let index = self.cursor.index().clone();
        let now = self.cursor.position_s();
        let frames: Vec<ShadowFrame> = match self.shadow_sent_t {
            None => index
                .last_at_or_before(topics::SHADOW, now)
                .ok()
                .flatten()
                .and_then(|f| f.decode().ok())
                .into_iter()
                .collect(),
            // Strictly after the last one sent: a microsecond past it (log times are whole ns).
            Some(t) if now > t => match index.messages_between(topics::SHADOW, t + 1e-6, now) {
                Ok(m) => m.filter_map(|f| f.ok().and_then(|f| f.decode().ok())).collect(),
                Err(_) => Vec::new(),
            },
            Some(_) => Vec::new(),
        };
        let mut frames = frames;
        // At high replay speeds the newest few (a fast replay thins them as it thins telemetry).
        frames.drain(..frames.len().saturating_sub(MAX_SHADOW_FRAMES_PER_STEP));
        if let Some(f) = frames.last() {
            self.shadow_sent_t = Some(f.t_s);
        } else if self.shadow_sent_t.is_none() {
            // Nothing recorded before the position: start from it.
            self.shadow_sent_t = Some(now);
        }
        frames
    }
}

/// Min/max per bucket of a telemetry field of the session at `path`.
pub fn range(
    cache: &IndexCache,
    path: &Path,
    field: &str,
    t0_s: f64,
    t1_s: f64,
    buckets: u32,
) -> Result<Vec<Bucket>, String> {
    let index = cache.open(path)?;
    index.range_minmax(topics::TELEMETRY, field, t0_s, t1_s, buckets as usize).map_err(|e| e.to_string())
}
