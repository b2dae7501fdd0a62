//! Replaying one topic of a recorded session: play, pause, speed, seek.
//!
//! [`ReplayCursor`] keeps a replay clock over a [`SessionIndex`] topic (`/telemetry` for the
//! link's replay). Its position runs from the topic's first to its last log time, at `speed`
//! times the wall clock while playing; the caller drives it with [`ReplayCursor::advance`],
//! passing the wall time since its last call, and gets the messages whose log time the clock
//! passed, each exactly once. A cap on frames per call (a client's rate) keeps the latest ones,
//! evenly spread, and counts the rest. At the end the cursor pauses.
//!
//! [`bench_replay`] measures writing, opening, seeking and range queries on a synthetic session.

use super::index::{Frame, SessionIndex, ns_at_or_after, ns_at_or_before, ns_to_s};
use super::{Recorder, SessionError, SessionInfo};
use shared::mode::Mode;
use shared::telemetry::{ActuatorCommands, AttitudeEstimate, Health, LoopTiming, MoiEstimate, Telemetry, TruthFrame};
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;
use thiserror::Error;

/// Slowest replay speed (the link protocol's `ReplayAction::Speed` range).
pub const MIN_SPEED: f64 = 0.1;
/// Fastest replay speed.
pub const MAX_SPEED: f64 = 100.0;

/// A replay request refused (nothing changed), or the session failing underneath.
#[derive(Debug, Error)]
pub enum ReplayError {
    #[error("replay speed must be within {MIN_SPEED}–{MAX_SPEED} times real time, got {0}")]
    Speed(f64),
    #[error("seek time must be a finite number of seconds, got {0}")]
    SeekTime(f64),
    #[error("the wall-clock step must be a finite number of seconds >= 0, got {0}")]
    WallStep(f64),
    #[error("max_frames must be at least 1")]
    MaxFrames,
    #[error(transparent)]
    Session(#[from] SessionError),
}

/// What one [`ReplayCursor::advance`] hands out.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Advance {
    /// In log-time order.
    pub frames: Vec<Frame>,
    /// Messages the clock passed that the `max_frames` cap left out.
    pub skipped: u64,
    /// The clock reached the end in this step; the cursor is now paused.
    pub ended: bool,
}

/// A replay clock over one topic. Starts paused at the topic's first message, speed 1.
#[derive(Debug, Clone)]
pub struct ReplayCursor {
    index: Arc<SessionIndex>,
    topic: String,
    ti: usize,
    /// First and last log time of the topic; `None`: no messages.
    range_ns: Option<(u64, u64)>,
    /// The replay clock [s of log time].
    position_s: f64,
    /// Log time of the first message not handed out yet.
    next_ns: u64,
    speed: f64,
    playing: bool,
}

impl ReplayCursor {
    pub fn new(index: Arc<SessionIndex>, topic: &str) -> Result<ReplayCursor, SessionError> {
        let ti = index.topic_id(topic)?;
        let range_ns = index.range_ns(ti)?;
        let start = range_ns.map_or(0, |r| r.0);
        Ok(ReplayCursor {
            index,
            topic: topic.into(),
            ti,
            range_ns,
            position_s: ns_to_s(start),
            next_ns: start,
            speed: 1.0,
            playing: false,
        })
    }

    pub fn index(&self) -> &Arc<SessionIndex> {
        &self.index
    }

    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// Log time of the topic's first message [s] (0 with no messages).
    pub fn start_s(&self) -> f64 {
        ns_to_s(self.range_ns.map_or(0, |r| r.0))
    }

    /// Log time of the topic's last message [s] (0 with no messages).
    pub fn end_s(&self) -> f64 {
        ns_to_s(self.range_ns.map_or(0, |r| r.1))
    }

    pub fn duration_s(&self) -> f64 {
        self.end_s() - self.start_s()
    }

    /// The replay clock [s of log time], within `start_s()..=end_s()`.
    pub fn position_s(&self) -> f64 {
        self.position_s
    }

    pub fn speed(&self) -> f64 {
        self.speed
    }

    pub fn is_playing(&self) -> bool {
        self.playing
    }

    pub fn is_at_end(&self) -> bool {
        self.position_s >= self.end_s()
    }

    /// Starts the clock. At the end, starts again from the beginning. A topic without messages
    /// stays paused.
    pub fn play(&mut self) {
        let Some((start, _)) = self.range_ns else { return };
        if self.is_at_end() {
            self.position_s = ns_to_s(start);
            self.next_ns = start;
        }
        self.playing = true;
    }

    pub fn pause(&mut self) {
        self.playing = false;
    }

    /// Replay speed, `MIN_SPEED..=MAX_SPEED` times the wall clock; anything else is refused.
    pub fn set_speed(&mut self, factor: f64) -> Result<(), ReplayError> {
        if !(MIN_SPEED..=MAX_SPEED).contains(&factor) {
            return Err(ReplayError::Speed(factor));
        }
        self.speed = factor;
        Ok(())
    }

    /// Moves the clock to `t_s`, clamped to the topic's time range; playing or paused stays as
    /// it was. The next `advance` starts with the message at `t_s` (if one is exactly there).
    /// Refuses a non-finite time. Reads nothing: [`ReplayCursor::current_frame`] gets the frame
    /// to show.
    pub fn seek(&mut self, t_s: f64) -> Result<(), ReplayError> {
        if !t_s.is_finite() {
            return Err(ReplayError::SeekTime(t_s));
        }
        self.position_s = t_s.clamp(self.start_s(), self.end_s());
        self.next_ns = ns_at_or_after(self.position_s).unwrap_or(u64::MAX);
        Ok(())
    }

    /// Moves the clock on by `wall_dt_s * speed` (if playing) and returns the messages it
    /// passed: log time from where the last call ended (or the seek point) up to and including
    /// the new position. If there are more than `max_frames`, `max_frames` of them evenly spread
    /// (the latest of each of `max_frames` equal shares, so the last is the latest passed), and
    /// the number left out. Reaching the end hands out the last
    /// message and pauses. On an error nothing changes.
    pub fn advance(&mut self, wall_dt_s: f64, max_frames: usize) -> Result<Advance, ReplayError> {
        if !(wall_dt_s.is_finite() && wall_dt_s >= 0.0) {
            return Err(ReplayError::WallStep(wall_dt_s));
        }
        if max_frames == 0 {
            return Err(ReplayError::MaxFrames);
        }
        let Some((_, end_ns)) = self.range_ns else { return Ok(Advance::default()) };
        if !self.playing {
            return Ok(Advance::default());
        }
        let end_s = ns_to_s(end_ns);
        let target = self.position_s + wall_dt_s * self.speed;
        let ended = target >= end_s;
        let (target, upto) = if ended { (end_s, end_ns) } else { (target, ns_at_or_before(target).unwrap_or(0)) };
        let mut out = Advance { ended, ..Advance::default() };
        if upto >= self.next_ns {
            (out.frames, out.skipped) = self.index.frames_due(self.ti, self.next_ns, upto, max_frames)?;
            self.next_ns = upto.saturating_add(1);
        }
        self.position_s = target;
        if ended {
            self.playing = false;
        }
        Ok(out)
    }

    /// The frame to show at the current position: the last message at or before it (`None`
    /// only for a topic without messages).
    pub fn current_frame(&self) -> Result<Option<Frame>, SessionError> {
        match ns_at_or_before(self.position_s) {
            Some(ns) => match self.index.last_at_or_before_ns(self.ti, ns)? {
                Some(f) => Ok(Some(f)),
                None => self.index.first_at_or_after_ns(self.ti, 0),
            },
            None => self.index.first_at_or_after_ns(self.ti, 0),
        }
    }
}

/// A deterministic number in [-1, 1) from (tick, k): the "noise" of the synthetic frames.
fn noise(tick: u64, k: u64) -> f64 {
    let mut x = tick.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ k.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x ^= x >> 31;
    x = x.wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^= x >> 29;
    (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
}

/// A telemetry frame at `tick` (200 Hz) with every field varying: slow oscillations plus noise,
/// options that come and go, a mode that changes every minute. About 1.5 kB of JSON.
pub(crate) fn synthetic_telemetry(tick: u64) -> Telemetry {
    let t = tick as f64 * 0.005;
    let n = |k: u64| noise(tick, k);
    let estimate = |k: u64, scale: f64| {
        let euler_rad = [
            0.1 * (0.05 * t).sin() + scale * n(k),
            0.05 * (0.031 * t).cos() + scale * n(k + 1),
            (0.01 * t).sin() * 3.0 + scale * n(k + 2),
        ];
        let q = shared::attitude::quat_from_euler(&shared::attitude::Euler321 {
            phi: euler_rad[0],
            theta: euler_rad[1],
            psi: euler_rad[2],
        });
        AttitudeEstimate {
            q: [q.w, q.i, q.j, q.k],
            euler_rad,
            omega_rad_s: [
                0.005 * (0.05 * t).cos() + scale * n(k + 3),
                -0.0016 * (0.031 * t).sin() + scale * n(k + 4),
                0.03 * (0.01 * t).cos() + scale * n(k + 5),
            ],
        }
    };
    let four = |k: u64, base: f64, amp: f64| std::array::from_fn::<f64, 4, _>(|u| base + amp * n(k + u as u64));
    Telemetry {
        seq: tick,
        t_s: t,
        mode: Mode::ALL[(tick / 12_000) as usize % Mode::ALL.len()],
        attitude: estimate(10, 1e-4),
        attitude_dmu: estimate(20, 1e-3),
        attitude_mekf: estimate(30, 2e-4),
        target_q: [1.0, 0.0, 0.0, 0.0],
        wheel_speed_rad_s: std::array::from_fn(|u| 300.0 * (0.002 * t + u as f64).sin() + n(40 + u as u64)),
        gamma_rad: four(50, 0.0, 0.3),
        gamma_dot_rad_s: four(60, 0.0, 0.05),
        commands: ActuatorCommands {
            wheel_torque_n_m: four(70, 0.0, 0.01),
            wheel_accel_rad_s2: four(80, 0.0, 2.0),
            gimbal_rate_rad_s: four(90, 0.0, 0.1),
            gimbal_lock: [tick.is_multiple_of(7), false, true, tick.is_multiple_of(3)],
            valves: std::array::from_fn(|v| (tick >> v) & 1 == 1),
            torque_demand_n_m: [0.01 * n(100), 0.01 * n(101), 0.01 * n(102)],
        },
        supply_pressure_pa: 2.0e7 - t * 1000.0 + 100.0 * n(110),
        regulated_pressure_pa: 5.0e5 + 50.0 * n(111),
        moi: MoiEstimate {
            running: tick % 2000 < 1000,
            x: std::array::from_fn(|k| 1.0 + 0.01 * n(120 + k as u64)),
            sigma: (!tick.is_multiple_of(5)).then(|| std::array::from_fn(|k| 1e-3 * (1.0 + n(130 + k as u64)))),
            condition_number: (!tick.is_multiple_of(3)).then(|| 50.0 + 10.0 * n(140)),
            samples: tick / 2,
        },
        health: Health {
            tilt_rad: 0.02 * (0.05 * t).sin().abs() + 1e-3 * n(150),
            tilt_interlock: tick % 4000 < 10,
            wheel_overspeed: false,
            gimbal_travel: tick.is_multiple_of(999),
            low_supply_pressure: false,
            overridden: [false, tick.is_multiple_of(2), false, false],
            sun_present: (0.01 * t).sin() > 0.0,
            dmu_bad_frames: tick / 10_000,
            singularity_measure: 0.5 + 0.4 * n(160),
        },
        timing: LoopTiming { tick_s: 1e-4 * (1.0 + n(170)), jitter_s: 1e-5 * n(171), overruns: tick / 100_000 },
        truth: Some(TruthFrame {
            attitude: estimate(200, 0.0),
            gamma_rad: four(210, 0.0, 0.3),
            gamma_dot_rad_s: four(220, 0.0, 0.05),
            wheel_speed_rad_s: four(230, 300.0, 1.0),
            supply_pressure_pa: 2.0e7 - t * 1000.0,
            regulated_pressure_pa: 5.0e5,
            bearing_stop: false,
        }),
        // Sequence, momentum and gains as a frame at rest has them.
        ..Default::default()
    }
}

/// Free bytes on the file system of `dir`, from `df` (None if it cannot be asked).
fn free_bytes(dir: &Path) -> Option<u64> {
    let out = std::process::Command::new("df").arg("-Pk").arg(dir).output().ok()?;
    let text = String::from_utf8(out.stdout).ok()?;
    let kib: u64 = text.lines().nth(1)?.split_whitespace().nth(3)?.parse().ok()?;
    Some(kib * 1024)
}

/// A failure of the benchmark as a session error (a refused replay request should not happen).
fn bench_error(path: &Path, e: impl std::fmt::Display) -> SessionError {
    SessionError::Metadata { path: path.into(), detail: format!("benchmark: {e}") }
}

fn median_max(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    let median = if v.is_empty() { f64::NAN } else { v[v.len() / 2] };
    (median, v.last().copied().unwrap_or(f64::NAN))
}

/// Writes a synthetic session of 200 Hz [`Telemetry`] into `dir` (one hour; ten minutes if `df`
/// reports less than 5 GB free there, or cannot be asked), measures writing it, opening it,
/// 100 random seeks, a 100x replay and whole-span range queries, deletes it and returns the
/// report (also printed line by line). Times are wall-clock on this machine, file in the page
/// cache (it was just written).
pub fn bench_replay(dir: &Path) -> Result<String, SessionError> {
    let mut report = String::new();
    let mut say = |line: String| {
        println!("{line}");
        report.push_str(&line);
        report.push('\n');
    };
    const HOUR_S: u64 = 3600;
    const FREE_NEEDED: u64 = 5_000_000_000;
    let duration_s = match free_bytes(dir) {
        Some(free) if free >= FREE_NEEDED => {
            say(format!("{:.1} GB free in {}: one hour of telemetry", free as f64 / 1e9, dir.display()));
            HOUR_S
        }
        Some(free) => {
            say(format!("only {:.1} GB free in {}: scaled down to 10 minutes", free as f64 / 1e9, dir.display()));
            600
        }
        None => {
            say(format!("free space in {} unknown (`df` failed): scaled down to 10 minutes", dir.display()));
            600
        }
    };
    let path = dir.join(format!("bench-replay-{}.mcap", std::process::id()));
    let result = bench_file(&path, duration_s, &mut say);
    let removed = std::fs::remove_file(&path);
    result?;
    removed.map_err(|e| SessionError::io(&path, "delete the benchmark session", e))?;
    say(format!("deleted {}", path.display()));
    Ok(report)
}

fn bench_file(path: &Path, duration_s: u64, say: &mut dyn FnMut(String)) -> Result<(), SessionError> {
    use rand::{Rng, SeedableRng};
    const TOPIC: &str = "/telemetry";
    const TICK_NS: u64 = 5_000_000;
    let frames = duration_s * 200;

    let t = Instant::now();
    let mut rec = Recorder::create(path, SessionInfo::new("bench-replay"))?;
    let ch = rec.add_channel_for::<Telemetry>(TOPIC)?;
    for tick in 0..frames {
        rec.write(ch, tick * TICK_NS, &synthetic_telemetry(tick))?;
    }
    let stats = rec.finish()?;
    let write_s = t.elapsed().as_secs_f64();
    say(format!(
        "write: {frames} frames ({duration_s} s at 200 Hz), {:.0} MB, {} chunks, {:.0} B/frame, in {write_s:.1} s \
         ({:.0} frames/s, {:.0} MB/s)",
        stats.file_bytes as f64 / 1e6,
        stats.chunks,
        stats.file_bytes as f64 / frames as f64,
        frames as f64 / write_s,
        stats.file_bytes as f64 / 1e6 / write_s
    ));

    let t = Instant::now();
    let index = Arc::new(SessionIndex::open(path)?);
    let first_open_s = t.elapsed().as_secs_f64();
    let mut opens = Vec::new();
    for _ in 0..5 {
        let t = Instant::now();
        SessionIndex::open(path)?;
        opens.push(t.elapsed().as_secs_f64());
    }
    let (open_median, open_max) = median_max(opens);
    say(format!(
        "open: first {:.1} ms, then median {:.1} ms, max {:.1} ms of 5 (complete: {})",
        first_open_s * 1e3,
        open_median * 1e3,
        open_max * 1e3,
        index.session().is_complete()
    ));

    let mut cursor = ReplayCursor::new(index.clone(), TOPIC)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(20260415);
    let before = index.stats();
    let (mut seeks, mut seek_plays) = (Vec::new(), Vec::new());
    let mut worst_offset_s: f64 = 0.0;
    for _ in 0..100 {
        let target = rng.random_range(cursor.start_s()..cursor.end_s());
        let t = Instant::now();
        cursor.seek(target).map_err(|e| bench_error(path, e))?;
        let frame = cursor.current_frame()?;
        seeks.push(t.elapsed().as_secs_f64());
        let frame = frame.ok_or_else(|| bench_error(path, "no frame at a seek"))?;
        worst_offset_s = worst_offset_s.max(target - frame.t_s);
        cursor.play();
        let t = Instant::now();
        let step = cursor.advance(0.05, 10).map_err(|e| bench_error(path, e))?;
        seek_plays.push(t.elapsed().as_secs_f64());
        cursor.pause();
        let _ = step;
    }
    let after = index.stats();
    let (seek_median, seek_max) = median_max(seeks);
    let (play_median, play_max) = median_max(seek_plays);
    say(format!(
        "seek (seek + current_frame, 100 random times): median {:.2} ms, max {:.2} ms; {} chunks decoded, {} \
         message indexes read; frame at most {:.4} s before the target",
        seek_median * 1e3,
        seek_max * 1e3,
        after.chunk_reads - before.chunk_reads,
        after.message_index_reads - before.message_index_reads,
        worst_offset_s
    ));
    say(format!(
        "first advance after a seek (50 ms at 1x, 10 frames): median {:.3} ms, max {:.3} ms",
        play_median * 1e3,
        play_max * 1e3
    ));

    // 100x, 20 Hz calls capped at 10 frames, 200 calls: 1000 s of log time.
    cursor.seek(0.0).map_err(|e| bench_error(path, e))?;
    cursor.set_speed(100.0).map_err(|e| bench_error(path, e))?;
    cursor.play();
    let before = index.stats();
    let (mut delivered, mut skipped) = (0u64, 0u64);
    let t = Instant::now();
    for _ in 0..200 {
        let step = cursor.advance(0.05, 10).map_err(|e| bench_error(path, e))?;
        delivered += step.frames.len() as u64;
        skipped += step.skipped;
    }
    let replay_s = t.elapsed().as_secs_f64();
    say(format!(
        "replay at 100x: 200 advances of 50 ms (max 10 frames) in {:.1} ms ({:.3} ms each), {delivered} frames \
         handed out, {skipped} skipped, position {:.1} s, {} chunks decoded",
        replay_s * 1e3,
        replay_s * 1e3 / 200.0,
        cursor.position_s(),
        index.stats().chunk_reads - before.chunk_reads
    ));

    let (t0, t1) = (cursor.start_s(), cursor.end_s());
    for (field, label) in
        [("attitude.euler_rad.0", "cold"), ("attitude.euler_rad.0", "cached"), ("health.tilt_rad", "cold")]
    {
        let t = Instant::now();
        let buckets = index.range_minmax(TOPIC, field, t0, t1, 1000)?;
        let took = t.elapsed().as_secs_f64();
        let counted: u64 = buckets.iter().map(|b| b.count).sum();
        say(format!(
            "range query `{field}` over {:.0} s, 1000 buckets ({label}): {:.1} ms, {} buckets, {counted} values \
             (of {frames}); column cache {:.1} MB",
            t1 - t0,
            took * 1e3,
            buckets.len(),
            index.stats().column_cache_bytes as f64 / 1e6
        ));
    }

    // Parse cost per message: the whole message as a serde_json::Value vs the path extractor.
    let sample: Vec<Frame> = index.messages_between(TOPIC, 0.0, 50.0)?.collect::<Result<_, _>>()?;
    let t = Instant::now();
    let mut sum = 0.0;
    for f in &sample {
        let v: serde_json::Value = f.decode().map_err(|e| bench_error(path, e))?;
        sum += v["health"]["tilt_rad"].as_f64().unwrap_or(0.0);
    }
    let value_us = t.elapsed().as_secs_f64() * 1e6 / sample.len() as f64;
    let mut sums = Vec::new();
    for field in ["attitude.euler_rad.0", "health.tilt_rad"] {
        let fp = super::index::FieldPath::parse(field).map_err(|e| bench_error(path, e))?;
        let t = Instant::now();
        let mut s = 0.0;
        for f in &sample {
            s += fp.extract(&f.data).ok().flatten().unwrap_or(0.0);
        }
        sums.push((field, t.elapsed().as_secs_f64() * 1e6 / sample.len() as f64, s));
    }
    say(format!(
        "parse per message ({} messages): whole serde_json::Value {value_us:.2} µs; path extractor: {}",
        sample.len(),
        sums.iter().map(|(f, us, _)| format!("`{f}` {us:.2} µs")).collect::<Vec<_>>().join(", ")
    ));
    let tilt = sums.iter().find(|(f, ..)| *f == "health.tilt_rad").map_or(f64::NAN, |r| r.2);
    if tilt != sum {
        return Err(bench_error(
            path,
            format!("the extractor's sum of health.tilt_rad {tilt} differs from Value's {sum}"),
        ));
    }

    // A recording that never finished: cut the file into its summary (no end magic), so the
    // index must come from the recovery scan of the whole file.
    drop(cursor);
    drop(index);
    let file = std::fs::OpenOptions::new().write(true).open(path).map_err(|e| bench_error(path, e))?;
    file.set_len(stats.file_bytes - 100).map_err(|e| bench_error(path, e))?;
    drop(file);
    let t = Instant::now();
    let index = Arc::new(SessionIndex::open(path)?);
    let open_s = t.elapsed().as_secs_f64();
    let mut cursor = ReplayCursor::new(index.clone(), TOPIC)?;
    let mut seeks = Vec::new();
    for _ in 0..100 {
        let target = rng.random_range(cursor.start_s()..cursor.end_s());
        let t = Instant::now();
        cursor.seek(target).map_err(|e| bench_error(path, e))?;
        cursor.current_frame()?;
        seeks.push(t.elapsed().as_secs_f64());
    }
    let (seek_median, seek_max) = median_max(seeks);
    say(format!(
        "without a summary (file cut 100 bytes short): open by recovery scan {:.0} ms (complete: {}, {} messages \
         of {TOPIC}); seek median {:.2} ms, max {:.2} ms",
        open_s * 1e3,
        index.session().is_complete(),
        index.session().message_count(TOPIC).unwrap_or(0),
        seek_median * 1e3,
        seek_max * 1e3
    ));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::test_util::TempDir;
    use crate::session::{RecorderConfig, SessionIndexConfig};
    use schemars::JsonSchema;
    use serde::{Deserialize, Serialize};

    const TICK_NS: u64 = 5_000_000;

    #[derive(Serialize, Deserialize, JsonSchema)]
    struct Tick {
        tick: u64,
    }

    /// `ticks` messages on `/telemetry` at 200 Hz, one-second chunks.
    fn cursor_on(dir: &TempDir, ticks: u64) -> ReplayCursor {
        let path = dir.path().join("s.mcap");
        let cfg = RecorderConfig { chunk_wall_period_s: 3600.0, ..RecorderConfig::default() };
        let mut rec = Recorder::create_with(&path, SessionInfo::new("replay-test"), &cfg).unwrap();
        let ch = rec.add_channel_for::<Tick>("/telemetry").unwrap();
        for tick in 0..ticks {
            rec.write(ch, tick * TICK_NS, &Tick { tick }).unwrap();
        }
        rec.finish().unwrap();
        let index = SessionIndex::open_with(&path, &SessionIndexConfig::default()).unwrap();
        ReplayCursor::new(Arc::new(index), "/telemetry").unwrap()
    }

    fn ticks(frames: &[Frame]) -> Vec<u64> {
        frames.iter().map(|f| f.decode::<Tick>().unwrap().tick).collect()
    }

    #[test]
    fn plays_at_speed_pauses_and_stops_at_the_end() {
        let dir = TempDir::new("replay-play");
        let mut c = cursor_on(&dir, 1000);
        println!("duration {} s, at {} s, playing {}", c.duration_s(), c.position_s(), c.is_playing());
        assert_eq!((c.start_s(), c.end_s(), c.position_s(), c.is_playing()), (0.0, 4.995, 0.0, false));
        // Paused: time does not move.
        assert_eq!(c.advance(1.0, 1000).unwrap(), Advance::default());
        c.play();
        let mut seen = Vec::new();
        // 1x: 0.1 s of wall time passes 0.1 s of log time: ticks 0..=20, then 21..=40.
        let a = c.advance(0.1, 1000).unwrap();
        let b = c.advance(0.1, 1000).unwrap();
        println!("1x: {} then {} frames, at {} s", a.frames.len(), b.frames.len(), c.position_s());
        assert_eq!((ticks(&a.frames), ticks(&b.frames)), ((0..=20).collect(), (21..=40).collect()));
        seen.extend(ticks(&a.frames).into_iter().chain(ticks(&b.frames)));
        c.pause();
        assert!(c.advance(5.0, 1000).unwrap().frames.is_empty());
        c.play();
        c.set_speed(10.0).unwrap();
        let d = c.advance(0.1, 1000).unwrap();
        println!("10x: {} frames in 0.1 s, at {} s", d.frames.len(), c.position_s());
        assert_eq!(ticks(&d.frames), (41..=240).collect::<Vec<_>>());
        seen.extend(ticks(&d.frames));
        c.set_speed(0.1).unwrap();
        let e = c.advance(0.1, 1000).unwrap();
        println!("0.1x: {} frames in 0.1 s, at {} s", e.frames.len(), c.position_s());
        assert_eq!(ticks(&e.frames), vec![241, 242]);
        seen.extend(ticks(&e.frames));
        // To the end at 100x in steps of 0.02 s (2 s of log time, 400 frames each).
        c.set_speed(100.0).unwrap();
        let mut steps = 0;
        loop {
            let s = c.advance(0.02, 1000).unwrap();
            steps += 1;
            assert_eq!(s.skipped, 0);
            seen.extend(ticks(&s.frames));
            if s.ended {
                break;
            }
            assert!(c.is_playing());
        }
        println!(
            "100x to the end: {steps} steps, {} frames in all, at {} s, playing {}",
            seen.len(),
            c.position_s(),
            c.is_playing()
        );
        assert_eq!(seen, (0..1000).collect::<Vec<_>>(), "every frame exactly once, in order");
        assert_eq!((c.position_s(), c.is_playing(), c.is_at_end()), (4.995, false, true));
        assert!(c.advance(1.0, 1000).unwrap().frames.is_empty());
        // Play at the end starts over.
        c.play();
        assert_eq!(ticks(&c.advance(0.0, 10).unwrap().frames), vec![0]);
    }

    #[test]
    fn the_cap_keeps_the_latest_frames_evenly_spread() {
        let dir = TempDir::new("replay-cap");
        let mut c = cursor_on(&dir, 6000);
        c.set_speed(100.0).unwrap();
        c.play();
        let before = c.index().stats();
        // 0.1 s at 100x: 10 s of log time, ticks 0..=2000.
        let a = c.advance(0.1, 10).unwrap();
        let decoded = c.index().stats().chunk_reads - before.chunk_reads;
        println!(
            "0.1 s at 100x, at most 10: ticks {:?}, {} skipped, {decoded} chunks decoded",
            ticks(&a.frames),
            a.skipped
        );
        // The latest of each tenth of the 2001 frames: 0–199 → 199, 200–399 → 399, …, → 2000.
        assert_eq!(ticks(&a.frames), vec![199, 399, 599, 799, 999, 1199, 1399, 1599, 1799, 2000]);
        assert_eq!(a.skipped, 2001 - 10);
        assert!(decoded <= 10, "only the chunks of the chosen frames are decoded");
        let b = c.advance(0.05, 3).unwrap();
        println!("then 0.05 s, at most 3: ticks {:?}, {} skipped", ticks(&b.frames), b.skipped);
        // Ticks 2001–3000 in thirds of 333.3: 2001–2333, 2334–2666, 2667–3000.
        assert_eq!(ticks(&b.frames), vec![2333, 2666, 3000]);
        assert_eq!(b.skipped, 997);
    }

    #[test]
    fn seek_clamps_and_shows_the_frame_at_the_time() {
        let dir = TempDir::new("replay-seek");
        let mut c = cursor_on(&dir, 1000);
        let before = c.index().stats();
        c.seek(2.5).unwrap();
        assert_eq!(c.index().stats(), before, "seek reads nothing");
        let shown = c.current_frame().unwrap().unwrap();
        c.play();
        let first = c.advance(0.0, 100).unwrap();
        let next = c.advance(0.01, 100).unwrap();
        println!(
            "seek 2.5: shows tick {}, then advance(0) -> {:?}, advance(0.01) -> {:?}; {} chunk read",
            shown.decode::<Tick>().unwrap().tick,
            ticks(&first.frames),
            ticks(&next.frames),
            c.index().stats().chunk_reads - before.chunk_reads
        );
        assert_eq!(
            (ticks(&[shown]), ticks(&first.frames), ticks(&next.frames)),
            (vec![500], vec![500], vec![501, 502])
        );
        assert_eq!(c.index().stats().chunk_reads - before.chunk_reads, 1, "seek then play reads the chunk once");
        // Between two frames: the one before is shown, the one after comes next.
        c.seek(2.5025).unwrap();
        assert_eq!(ticks(&[c.current_frame().unwrap().unwrap()]), vec![500]);
        assert_eq!(ticks(&c.advance(0.0025, 100).unwrap().frames), vec![501]);
        // Outside the range: clamped.
        c.seek(-5.0).unwrap();
        assert_eq!((c.position_s(), ticks(&[c.current_frame().unwrap().unwrap()])), (0.0, vec![0]));
        c.seek(1e9).unwrap();
        assert_eq!((c.position_s(), ticks(&[c.current_frame().unwrap().unwrap()])), (4.995, vec![999]));
        // Playing at the end: the last frame, then paused.
        let last = c.advance(0.5, 100).unwrap();
        assert_eq!((ticks(&last.frames), last.ended, c.is_playing()), (vec![999], true, false));
        // Backwards works too.
        c.seek(1.0).unwrap();
        c.play();
        assert_eq!(ticks(&c.advance(0.0, 100).unwrap().frames), vec![200]);
        let e = c.seek(f64::NAN).unwrap_err().to_string();
        println!("{e}");
        assert!(e.contains("finite") && c.position_s() == 1.0);
        assert!(c.seek(f64::INFINITY).is_err());
    }

    #[test]
    fn bad_speed_and_steps_are_refused() {
        let dir = TempDir::new("replay-errors");
        let mut c = cursor_on(&dir, 100);
        for bad in [0.05, 0.0, -1.0, 100.5, f64::NAN, f64::INFINITY] {
            let e = c.set_speed(bad).unwrap_err().to_string();
            println!("speed {bad}: {e}");
            assert!(e.contains("within 0.1–100") && e.contains(&format!("got {bad}")));
        }
        assert_eq!(c.speed(), 1.0);
        c.set_speed(0.1).unwrap();
        c.set_speed(100.0).unwrap();
        c.play();
        for bad in [-0.1, f64::NAN, f64::INFINITY] {
            let e = c.advance(bad, 10).unwrap_err().to_string();
            println!("step {bad}: {e}");
            assert!(e.contains("wall-clock step"));
        }
        assert!(matches!(c.advance(0.1, 0), Err(ReplayError::MaxFrames)));
        assert_eq!(c.position_s(), 0.0, "a refused step changes nothing");
        let e = ReplayCursor::new(c.index().clone(), "/nope").unwrap_err().to_string();
        println!("{e}");
        assert!(e.contains("no topic `/nope`"));
    }

    /// Run with `cargo test --release -p platform --lib session::replay -- --ignored --nocapture`.
    #[test]
    #[ignore = "benchmark: writes about 1 GB"]
    fn bench_replay_one_hour() {
        let dir = TempDir::new("bench-replay");
        let report = bench_replay(dir.path()).unwrap();
        assert!(report.contains("range query"));
    }
}
