//! Replay of a recorded session to one client, and range queries, over the session index
//! (`session::index`, `session::replay`).

use crate::session::index::SessionIndex;
use crate::session::replay::ReplayCursor;
use crate::session::schema::topics;
use crate::shadow::recompute::{RecomputeSetup, Recomputed};
use shared::protocol::{Bucket, ReplayAction, ServerMessage};
use shared::shadow::ShadowFrame;
use shared::telemetry::Telemetry;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::SystemTime;

/// Sessions opened recently, so a replay and the range queries of its plots share one index
/// (and its caches). A file that changed since is opened again.
/// Shadows recomputed for sessions recorded without one are kept beside them, so that clients
/// replaying the same session share one computation.
#[derive(Default)]
pub struct IndexCache {
    entries: Mutex<Vec<CachedIndex>>,
    shadows: Mutex<Vec<CachedShadow>>,
}

/// A session file, its modification time when opened, and its index.
type CachedIndex = (PathBuf, Option<SystemTime>, Arc<SessionIndex>);

/// A session file, its modification time, the model and its recomputed shadow.
type CachedShadow = (PathBuf, Option<SystemTime>, crate::diagnosis::library::ModelSpec, Arc<Recomputed>);

/// How many session indexes stay open.
const CACHED_INDEXES: usize = 4;

/// How many recomputed shadows are kept (one of an hour's session holds ~14 400 frames).
const CACHED_SHADOWS: usize = 2;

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

    /// The shadow of `path` recomputed with `setup`'s model: the one being computed or kept, or
    /// a new computation.
    fn recomputed(&self, path: &Path, setup: RecomputeSetup) -> Result<Arc<Recomputed>, String> {
        let mtime = std::fs::metadata(path).and_then(|m| m.modified()).ok();
        let mut e = self.shadows.lock().unwrap_or_else(|p| p.into_inner());
        if let Some((_, _, _, r)) = e.iter().find(|(p, m, model, _)| p == path && *m == mtime && *model == setup.model)
        {
            return Ok(r.clone());
        }
        let model = setup.model.clone();
        let r = Recomputed::start(path.to_path_buf(), setup)
            .map_err(|e| format!("cannot start the shadow's recomputation: {e}"))?;
        e.push((path.to_path_buf(), mtime, model, r.clone()));
        if e.len() > CACHED_SHADOWS {
            e.remove(0);
        }
        Ok(r)
    }
}

/// Where a replay's shadow frames come from.
enum ShadowSource {
    /// The session's `/shadow` channel.
    Recorded,
    /// Recorded without one: computed afresh with the replaying platform's model.
    Recomputed(Arc<Recomputed>),
    /// Neither (no shadow recorded, and this platform runs none: `--no-shadow`).
    None,
}

pub struct ClientReplay {
    session: String,
    cursor: ReplayCursor,
    /// Rig time of the last shadow frame sent (`None`: none yet since open or seek).
    shadow_sent_t: Option<f64>,
    shadow: ShadowSource,
    /// The plotted span before the last seek [s]: the shadow frame sent at it carries the model's
    /// predictions over that span.
    backfill_s: f64,
    /// Whether the client has been told that the shadow could not be recomputed.
    problem_told: bool,
}

impl ClientReplay {
    /// Opens `path` for replay, paused at its start. A session recorded without a shadow gets one
    /// recomputed with `recompute`'s model, if this platform runs a shadow.
    pub fn open(cache: &IndexCache, path: &Path, recompute: Option<RecomputeSetup>) -> Result<ClientReplay, String> {
        let index = cache.open(path)?;
        // A `platform run` session has no `/shadow` topic; a `--no-shadow` serve's has no message.
        let recorded = matches!(index.time_range_s(topics::SHADOW), Ok(Some(_)));
        let shadow = match recompute {
            _ if recorded => ShadowSource::Recorded,
            Some(setup) => ShadowSource::Recomputed(cache.recomputed(path, setup)?),
            None => ShadowSource::None,
        };
        let cursor = ReplayCursor::new(index, topics::TELEMETRY).map_err(|e| e.to_string())?;
        Ok(ClientReplay {
            session: String::new(),
            cursor,
            shadow_sent_t: None,
            shadow,
            backfill_s: 0.0,
            problem_told: false,
        })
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
            ReplayAction::Seek { t_s, window_s } => {
                self.cursor.seek(*t_s).map_err(|e| e.to_string())?;
                self.shadow_sent_t = None;
                self.backfill_s = *window_s;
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

/// Prediction samples the frame at a seek carries over the plotted span before it, at most: a
/// minute of the 10 Hz series whole, longer spans evenly thinned (the ground station draws at
/// most 1200 points a line; ~0.3 MB of JSON).
const MAX_BACKFILL_SAMPLES: usize = 600;

impl ClientReplay {
    /// The recorded shadow frames (docs/shadow.md) up to the replay position not sent yet: after
    /// an open or a seek, the one at or before the position (after a seek, carrying the model's
    /// predictions over the plotted span before it); then each one the clock passes.
    pub fn shadow_frames(&mut self) -> Vec<ShadowFrame> {
        let now = self.cursor.position_s();
        if self.shadow_sent_t.is_none()
            && self.backfill_s > 0.0
            && let Some(f) = self.backfilled(now)
        {
            self.shadow_sent_t = Some(f.t_s);
            return vec![f];
        }
        let mut frames: Vec<ShadowFrame> = match self.shadow_sent_t {
            None => self.frame_at_or_before(now).into_iter().collect(),
            Some(t) => self.frames_between(t, now),
        };
        // At high replay speeds the newest few (a fast replay thins them as it thins telemetry).
        frames.drain(..frames.len().saturating_sub(MAX_SHADOW_FRAMES_PER_STEP));
        if let Some(f) = frames.last() {
            self.shadow_sent_t = Some(f.t_s);
        } else if self.shadow_sent_t.is_none() && !self.recomputing() {
            // Nothing recorded before the position: start from it. (A shadow still being
            // recomputed may yet reach it: it is asked again.)
            self.shadow_sent_t = Some(now);
        }
        frames
    }
}

impl ClientReplay {
    /// Once: why this replay has no (or only part of a) shadow, when its recomputation failed.
    pub fn shadow_problem(&mut self) -> Option<String> {
        let ShadowSource::Recomputed(r) = &self.shadow else { return None };
        if self.problem_told || !r.is_done() {
            return None;
        }
        let e = r.error()?;
        self.problem_told = true;
        Some(format!(
            "replay: the shadow model could not be recomputed for {} ({} frames computed): {e}",
            self.session,
            r.len()
        ))
    }

    /// The last shadow frame at or before `now`, its series replaced by the predictions of every
    /// frame over the `backfill_s` before it (thinned to [`MAX_BACKFILL_SAMPLES`]).
    fn backfilled(&self, now: f64) -> Option<ShadowFrame> {
        let t0 = (now - self.backfill_s).max(0.0);
        let frames = self.frames_between(t0, now);
        let samples: Vec<_> = frames.iter().flat_map(|f| f.series.iter()).filter(|s| s.t_s > t0).cloned().collect();
        let mut last = frames.into_iter().last()?;
        let n = samples.len();
        last.series = if n > MAX_BACKFILL_SAMPLES {
            // Evenly thinned, the newest kept.
            (0..MAX_BACKFILL_SAMPLES)
                .map(|i| samples[n - 1 - (MAX_BACKFILL_SAMPLES - 1 - i) * n / MAX_BACKFILL_SAMPLES].clone())
                .collect()
        } else {
            samples
        };
        Some(last)
    }

    /// The shadow frame at or before `t_s`, recorded or recomputed.
    fn frame_at_or_before(&self, t_s: f64) -> Option<ShadowFrame> {
        match &self.shadow {
            ShadowSource::None => None,
            ShadowSource::Recorded => {
                self.cursor.index().last_at_or_before(topics::SHADOW, t_s).ok().flatten().and_then(|f| f.decode().ok())
            }
            ShadowSource::Recomputed(r) => r.at_or_before(t_s),
        }
    }

    /// The shadow frames with `after_s < t <= upto_s`, recorded or recomputed, in time order.
    fn frames_between(&self, after_s: f64, upto_s: f64) -> Vec<ShadowFrame> {
        if upto_s <= after_s {
            return Vec::new();
        }
        match &self.shadow {
            ShadowSource::None => Vec::new(),
            // Strictly after: a microsecond past it (log times are whole ns).
            ShadowSource::Recorded => {
                match self.cursor.index().messages_between(topics::SHADOW, after_s + 1e-6, upto_s) {
                    Ok(m) => m.filter_map(|f| f.ok().and_then(|f| f.decode().ok())).collect(),
                    Err(_) => Vec::new(),
                }
            }
            ShadowSource::Recomputed(r) => r.between(after_s, upto_s),
        }
    }

    fn recomputing(&self) -> bool {
        matches!(&self.shadow, ShadowSource::Recomputed(r) if !r.is_done())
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
