//! `platform bench --soak SECONDS`: a real `platform serve` with the simulated rig under a
//! churning load for SECONDS, its resident memory sampled every few seconds. The load, each on
//! its own thread over a real socket:
//! - operators that connect, authenticate, take authority, send a command, wait for its final
//!   ack, release and disconnect, every 2 s;
//! - viewers that connect, take 1 s of telemetry at 50 Hz and leave, every 3 s;
//! - four viewers that stay at 20 Hz throughout;
//! - a slow client subscribed at 200 Hz that reads one message a second (the link drops frames
//!   for it, and must not hold them);
//! - a replaying client on a session recorded before the soak (the all-modes tour): 10x speed,
//!   a seek every 5 s, closed and reopened every 30 s;
//! - range queries on that session, one a second.
//!
//! At the end the server is stopped (SIGTERM) and its session opened. It fails (exit status 2)
//! if a command went unanswered, a client saw an error, or the session is not readable; the
//! memory and overrun figures are printed, with a last `SOAK key=value` line for scripts.

use super::served::{Client, Served, mcaps};
use crate::executive::batch::{BatchOptions, run as run_batch};
use crate::executive::experiment::Experiment;
use crate::fsw::config::FlightConfig;
use crate::session::Session;
use crate::session::schema::topics;
use anyhow::{Context, Result, anyhow, bail};
use shared::mode::{Command, Mode};
use shared::protocol::{AckStatus, ClientMessage, ReplayAction, ServerMessage};
use shared::telemetry::Telemetry;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// The tour recorded for the replaying client, compiled in.
const TOUR: &str = include_str!("../../../assets/experiments/all_modes.toml");
/// Memory is sampled this often [s].
const SAMPLE_S: f64 = 5.0;
/// The target: resident memory at the end within this much of its value after the first
/// minute (issue 13) [%].
const RSS_GROWTH_TARGET_PCT: f64 = 10.0;

#[derive(Debug, Clone)]
pub struct SoakBench {
    pub config: PathBuf,
    pub seconds: f64,
    pub serve_args: Vec<String>,
}

/// Counters the load threads share.
#[derive(Default)]
struct Counters {
    commands: AtomicU64,
    acked: AtomicU64,
    connections: AtomicU64,
    frames: AtomicU64,
    replay_frames: AtomicU64,
    seeks: AtomicU64,
    ranges: AtomicU64,
    slow_read: AtomicU64,
    slow_dropped: AtomicU64,
}

pub fn run(b: &SoakBench) -> Result<()> {
    if b.seconds.is_nan() || b.seconds < 10.0 {
        bail!("--soak takes at least 10 s, got {}", b.seconds);
    }
    let dir = std::env::temp_dir().join(format!("iacs-bench-soak-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let result = soak(b, &dir);
    let _ = std::fs::remove_dir_all(&dir);
    result
}

fn soak(b: &SoakBench, dir: &Path) -> Result<()> {
    let sessions = dir.join("sessions");
    let exp = Experiment::parse(TOUR, Path::new("assets/experiments"))?;
    let recorded = run_batch(
        &exp,
        &FlightConfig::default_flight(),
        BatchOptions { out_dir: Some(&sessions), progress: false, observer: None },
    )?
    .session
    .context("the tour recorded no session")?;
    let replay_name = file_name(&recorded)?;
    let served = Served::start(dir, &b.config, b.seconds + 60.0, &b.serve_args)?;
    let port = served.port;
    println!("soak: {:.0} s against `platform serve` (pid {}) on port {port}", b.seconds, served.pid());
    let n = Arc::new(Counters::default());
    let stop = Arc::new(AtomicBool::new(false));
    let mut load: Vec<(&str, std::thread::JoinHandle<Result<()>>)> = Vec::new();
    let spawn = |name: &'static str, f: Box<dyn FnOnce() -> Result<()> + Send>| (name, std::thread::spawn(f));
    for k in 0..2u64 {
        let (n, stop, token) = (n.clone(), stop.clone(), served.token.clone());
        load.push(spawn("operator", Box::new(move || operators(port, &token, k, &n, &stop))));
    }
    {
        let (n, stop) = (n.clone(), stop.clone());
        load.push(spawn("churning viewer", Box::new(move || churning_viewers(port, &n, &stop))));
    }
    for _ in 0..4 {
        let (n, stop) = (n.clone(), stop.clone());
        load.push(spawn("steady viewer", Box::new(move || steady_viewer(port, &n, &stop))));
    }
    {
        let (n, stop) = (n.clone(), stop.clone());
        load.push(spawn("slow client", Box::new(move || slow_client(port, &n, &stop))));
    }
    {
        let (n, stop, name) = (n.clone(), stop.clone(), replay_name.clone());
        load.push(spawn("replaying client", Box::new(move || replaying(port, &name, &n, &stop))));
    }
    {
        let (n, stop, name) = (n.clone(), stop.clone(), replay_name.clone());
        load.push(spawn("range queries", Box::new(move || range_queries(port, &name, &n, &stop))));
    }

    let t0 = Instant::now();
    let mut rss: Vec<(f64, u64)> = Vec::new();
    let cpu0 = served.cpu_s();
    while t0.elapsed().as_secs_f64() < b.seconds {
        std::thread::sleep(Duration::from_secs_f64(SAMPLE_S.min(b.seconds - t0.elapsed().as_secs_f64()).max(0.0)));
        let t = t0.elapsed().as_secs_f64();
        if let Some(r) = served.rss_bytes() {
            rss.push((t, r));
            if ((t / SAMPLE_S).round() as u64).is_multiple_of(12) {
                println!("  t = {t:>6.0} s: resident {:.1} MB", r as f64 / 1e6);
            }
        }
        if load.iter().any(|(_, h)| h.is_finished()) {
            break;
        }
    }
    let elapsed = t0.elapsed().as_secs_f64();
    let cpu = served.cpu_s().zip(cpu0).map(|(b, a)| 100.0 * (b - a) / elapsed);
    stop.store(true, Ordering::Relaxed);
    let mut failures = Vec::new();
    for (name, h) in load {
        match h.join() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => failures.push(format!("{name}: {e:#}")),
            Err(_) => failures.push(format!("{name}: panicked")),
        }
    }
    let live: Vec<PathBuf> = mcaps(&sessions).into_iter().filter(|p| p != &recorded).collect();
    let status = served.stop(Duration::from_secs(30))?;
    if !status.success() {
        failures.push(format!("`platform serve` ended with {status}"));
    }
    let session = live.first().context("`platform serve` recorded no session")?;
    let (frames, overruns, complete) = read_back(session)?;
    if !complete {
        failures.push(format!("{}: not complete after a clean stop", session.display()));
    }

    // Memory: the first minute is start-up (caches, buffers); compare the end with it.
    let base_t = 60.0f64.min(elapsed / 2.0);
    let base = rss.iter().find(|(t, _)| *t >= base_t).map(|s| s.1);
    let end = rss.last().map(|s| s.1);
    let peak = rss.iter().map(|s| s.1).max();
    let growth = base.zip(end).map(|(a, b)| 100.0 * (b as f64 - a as f64) / a as f64);
    let mb = |b: Option<u64>| b.map_or(f64::NAN, |b| b as f64 / 1e6);
    let (commands, acked) = (n.commands.load(Ordering::Relaxed), n.acked.load(Ordering::Relaxed));
    if acked < commands {
        failures.push(format!("{} of {commands} commands got no final ack", commands - acked));
    }
    println!(
        "  resident memory: {:.1} MB at {base_t:.0} s, {:.1} MB at the end ({:+.1} %, target within +{RSS_GROWTH_TARGET_PCT} %: {}), peak {:.1} MB",
        mb(base),
        mb(end),
        growth.unwrap_or(f64::NAN),
        if growth.is_some_and(|g| g <= RSS_GROWTH_TARGET_PCT) { "met" } else { "missed" },
        mb(peak)
    );
    println!(
        "  server CPU {} of one core; loop overruns {overruns}; session {} telemetry frames (every 4th tick), complete: {complete}",
        cpu.map_or("?".into(), |c| format!("{c:.0} %")),
        frames
    );
    println!(
        "  load: {} connections, {commands} commands ({acked} acked), {} live frames, {} replay frames, {} seeks, {} range replies; the slow client read {} messages (its socket full: the link drops frames for it rather than hold them; {} drops reported in what it read)",
        n.connections.load(Ordering::Relaxed),
        n.frames.load(Ordering::Relaxed),
        n.replay_frames.load(Ordering::Relaxed),
        n.seeks.load(Ordering::Relaxed),
        n.ranges.load(Ordering::Relaxed),
        n.slow_read.load(Ordering::Relaxed),
        n.slow_dropped.load(Ordering::Relaxed),
    );
    println!(
        "SOAK seconds={elapsed:.0} rss_base_mb={:.1} rss_end_mb={:.1} rss_growth_pct={:.2} overruns={overruns} commands={commands} acked={acked} failures={}",
        mb(base),
        mb(end),
        growth.unwrap_or(f64::NAN),
        failures.len()
    );
    if !failures.is_empty() {
        bail!("soak failed:\n  {}", failures.join("\n  "));
    }
    Ok(())
}

fn file_name(p: &Path) -> Result<String> {
    p.file_name().and_then(|n| n.to_str()).map(str::to_string).ok_or_else(|| anyhow!("{}: no file name", p.display()))
}

/// Telemetry frames, overruns (last frame's count) and whether the file is complete.
fn read_back(path: &Path) -> Result<(u64, u64, bool)> {
    let s = Session::open(path)?;
    let mut frames = 0;
    let mut overruns = 0;
    for m in s.messages_as::<Telemetry>(topics::TELEMETRY)? {
        let (_, t) = m?;
        frames += 1;
        overruns = t.timing.overruns;
    }
    Ok((frames, overruns, s.is_complete()))
}

const LONG: Duration = Duration::from_secs(10);

/// Sleeps `d` unless `stop` is set first; false if stopped.
fn pause(d: Duration, stop: &AtomicBool) -> bool {
    let end = Instant::now() + d;
    while Instant::now() < end {
        if stop.load(Ordering::Relaxed) {
            return false;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    !stop.load(Ordering::Relaxed)
}

fn connect(port: u16, n: &Counters) -> Result<Client> {
    n.connections.fetch_add(1, Ordering::Relaxed);
    Client::connect(port, Duration::from_millis(100))
}

/// The operator's command cycle: RW, then yaw targets within ±20°, the attitude source.
fn command(k: u64) -> Command {
    match k % 4 {
        0 => Command::SetMode { mode: Mode::Rw, confirm: false },
        1 => Command::SetAttitudeTarget { euler_deg: [0.0, 0.0, (k % 9) as f64 * 5.0 - 20.0] },
        2 => Command::SetAttitudeSource { source: shared::rig::AttitudeSource::Mekf },
        _ => Command::SetAttitudeTarget { euler_deg: [2.0, -2.0, 0.0] },
    }
}

fn operators(port: u16, token: &str, who: u64, n: &Counters, stop: &AtomicBool) -> Result<()> {
    let mut k = who;
    while pause(Duration::from_secs(2), stop) {
        let mut c = connect(port, n)?;
        let me = c.until(LONG, |m| match m {
            ServerMessage::Hello { client, .. } => Some(client.clone()),
            _ => None,
        })?;
        c.send(&ClientMessage::Authenticate { token: token.into() })?;
        c.until(LONG, |m| {
            matches!(m, ServerMessage::Hello { role: shared::protocol::Role::Operator, .. }).then_some(())
        })?;
        // Authority may be held by the other operator for a moment: ask until it is ours.
        let got = (0..20).any(|_| {
            c.send(&ClientMessage::RequestAuthority { take_over: false }).is_ok()
                && c.until(Duration::from_millis(500), |m| match m {
                    ServerMessage::Authority { holder } if holder.as_deref() == Some(me.as_str()) => Some(()),
                    _ => None,
                })
                .is_ok()
        });
        if !got {
            c.close();
            continue;
        }
        let id = 1000 * who + k;
        c.send(&ClientMessage::Command { id, command: command(k) })?;
        n.commands.fetch_add(1, Ordering::Relaxed);
        let status = c.until(LONG, |m| match m {
            ServerMessage::Ack { id: i, status, .. } if *i == id && *status != AckStatus::Received => Some(*status),
            _ => None,
        });
        if status.is_ok() {
            n.acked.fetch_add(1, Ordering::Relaxed);
        }
        c.send(&ClientMessage::ReleaseAuthority)?;
        c.close();
        k += 2;
    }
    Ok(())
}

fn churning_viewers(port: u16, n: &Counters, stop: &AtomicBool) -> Result<()> {
    while pause(Duration::from_secs(3), stop) {
        let mut c = connect(port, n)?;
        c.send(&ClientMessage::Subscribe { rate_hz: 50.0 })?;
        let end = Instant::now() + Duration::from_secs(1);
        while Instant::now() < end {
            if let Some(ServerMessage::Telemetry { .. }) = c.recv()? {
                n.frames.fetch_add(1, Ordering::Relaxed);
            }
        }
        c.close();
    }
    Ok(())
}

fn steady_viewer(port: u16, n: &Counters, stop: &AtomicBool) -> Result<()> {
    let mut c = connect(port, n)?;
    c.send(&ClientMessage::Subscribe { rate_hz: 20.0 })?;
    while !stop.load(Ordering::Relaxed) {
        if let Some(ServerMessage::Telemetry { .. }) = c.recv()? {
            n.frames.fetch_add(1, Ordering::Relaxed);
        }
    }
    c.close();
    Ok(())
}

fn slow_client(port: u16, n: &Counters, stop: &AtomicBool) -> Result<()> {
    let mut c = connect(port, n)?;
    c.send(&ClientMessage::Subscribe { rate_hz: 200.0 })?;
    while pause(Duration::from_secs(1), stop) {
        match c.recv()? {
            Some(ServerMessage::Dropped { frames }) => {
                n.slow_dropped.fetch_add(frames, Ordering::Relaxed);
            }
            Some(_) => {}
            None => continue,
        }
        n.slow_read.fetch_add(1, Ordering::Relaxed);
    }
    c.close();
    Ok(())
}

fn replaying(port: u16, session: &str, n: &Counters, stop: &AtomicBool) -> Result<()> {
    let mut k = 0u64;
    while !stop.load(Ordering::Relaxed) {
        let mut c = connect(port, n)?;
        c.send(&ClientMessage::ReplayOpen { session: session.into() })?;
        c.until(LONG, |m| matches!(m, ServerMessage::Replay { .. }).then_some(()))?;
        c.send(&ClientMessage::ReplayControl { control: ReplayAction::Speed { factor: 10.0 } })?;
        c.send(&ClientMessage::ReplayControl { control: ReplayAction::Play })?;
        let reopen = Instant::now() + Duration::from_secs(30);
        let mut next_seek = Instant::now() + Duration::from_secs(5);
        while Instant::now() < reopen && !stop.load(Ordering::Relaxed) {
            match c.recv()? {
                Some(ServerMessage::Telemetry { replay: true, .. }) => {
                    n.replay_frames.fetch_add(1, Ordering::Relaxed);
                }
                Some(ServerMessage::Error { reason }) => bail!("replay: {reason}"),
                _ => {}
            }
            if Instant::now() >= next_seek {
                k += 1;
                let t_s = (k * 37 % 190) as f64;
                c.send(&ClientMessage::ReplayControl { control: ReplayAction::Seek { t_s, window_s: 30.0 } })?;
                c.send(&ClientMessage::ReplayControl { control: ReplayAction::Play })?;
                n.seeks.fetch_add(1, Ordering::Relaxed);
                next_seek += Duration::from_secs(5);
            }
        }
        c.send(&ClientMessage::ReplayClose)?;
        c.close();
    }
    Ok(())
}

fn range_queries(port: u16, session: &str, n: &Counters, stop: &AtomicBool) -> Result<()> {
    let mut c = connect(port, n)?;
    let fields = ["attitude.euler_rad.2", "wheel_speed_rad_s.0", "health.tilt_rad", "gamma_rad.1"];
    let mut k = 0usize;
    while pause(Duration::from_secs(1), stop) {
        k += 1;
        let t0_s = (k * 13 % 150) as f64;
        c.send(&ClientMessage::RangeQuery {
            session: session.into(),
            field: fields[k % fields.len()].into(),
            t0_s,
            t1_s: t0_s + 40.0,
            buckets: 500,
            fields: Vec::new(),
        })?;
        match c.until(LONG, |m| match m {
            ServerMessage::Range { .. } => Some(Ok(())),
            ServerMessage::Error { reason } => Some(Err(reason.clone())),
            _ => None,
        })? {
            Ok(()) => n.ranges.fetch_add(1, Ordering::Relaxed),
            Err(reason) => bail!("range query: {reason}"),
        };
    }
    c.close();
    Ok(())
}
