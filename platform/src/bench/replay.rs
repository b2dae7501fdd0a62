//! `platform bench --replay-dir DIR`: writing, opening, seeking and range queries on a synthetic
//! session of 200 Hz telemetry (one hour, or ten minutes where the disk is short).
//!
//! [`synthetic_telemetry`] is also the frame the session index's tests plot.

use crate::session::index::FieldPath;
use crate::session::{Frame, Recorder, ReplayCursor, SessionError, SessionIndex, SessionInfo};
use shared::mode::Mode;
use shared::telemetry::{ActuatorCommands, AttitudeEstimate, Health, LoopTiming, MoiEstimate, Telemetry, TruthFrame};
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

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
            dmu_stale_frames: tick / 20_000,
            dmu_lost_frames: tick / 30_000,
            singularity_measure: 0.5 + 0.4 * n(160),
            recovering: false,
        },
        timing: LoopTiming {
            tick_s: 1e-4 * (1.0 + n(170)),
            jitter_s: 1e-5 * n(171),
            overruns: tick / 100_000,
            wall_unix_ns: 0,
        },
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
pub fn run(dir: &Path) -> Result<String, SessionError> {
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
        let fp = FieldPath::parse(field).map_err(|e| bench_error(path, e))?;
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
