//! `platform bench --link --viewers N --rate HZ --seconds S`: a real `platform serve` and N
//! viewers over real sockets, each subscribed at HZ. Prints the loop→client latency of every
//! frame received (receive wall clock less the frame's `timing.wall_unix_ns`, the start of its
//! tick: so it includes the tick itself, the hub, the per-client queue, JSON and the socket),
//! the loop's period jitter and overruns from the recorded session (every tick, not only the
//! frames sent), frames dropped for slow viewers, and the CPU of the server and of the clients.
//! Printed, not asserted: timing.

use super::served::{Client, Served, cpu_s_of, mcaps, quantile, unix_ns};
use crate::session::Session;
use crate::session::schema::topics;
use anyhow::{Context, Result, bail};
use shared::protocol::{ClientMessage, ServerMessage};
use shared::telemetry::Telemetry;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// What the benchmark runs.
#[derive(Debug, Clone)]
pub struct LinkBench {
    pub config: PathBuf,
    pub viewers: usize,
    pub rate_hz: f64,
    pub seconds: f64,
    /// Passed to `platform serve` (`--rt-priority`, `--pin-cpu`).
    pub serve_args: Vec<String>,
    /// Run diagnoses one after another beside the loop all through the measurement, as an
    /// operator pressing Diagnose does (the live rig's last 50 s each).
    pub diagnose: bool,
}

/// Settling time before measuring [s]: connections made, subscriptions in force.
const SETTLE_S: f64 = 2.0;

/// One viewer's tally.
#[derive(Default)]
struct Tally {
    latencies_us: Vec<f64>,
    frames: u64,
    /// Frames missing from the `seq` sequence beyond the subscribed decimation.
    seq_gaps: u64,
    /// Frames the platform said it dropped for this client.
    dropped: u64,
}

pub fn run(b: &LinkBench) -> Result<()> {
    if b.viewers == 0 || !(1.0..=200.0).contains(&b.rate_hz) || b.seconds.is_nan() || b.seconds <= 0.0 {
        bail!("--viewers must be at least 1, --rate within 1–200 Hz and --seconds positive");
    }
    let dir = std::env::temp_dir().join(format!("iacs-bench-link-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let result = measure(b, &dir);
    let _ = std::fs::remove_dir_all(&dir);
    result
}

fn measure(b: &LinkBench, dir: &std::path::Path) -> Result<()> {
    // A live diagnosis needs the shortest span recorded first.
    let settle = if b.diagnose { shared::protocol::MIN_DIAGNOSE_S + 5.0 } else { SETTLE_S };
    let served = Served::start(dir, &b.config, b.seconds + settle + 30.0, &b.serve_args)?;
    let step = (200.0 / b.rate_hz).round() as u64;
    let measuring = Arc::new(AtomicBool::new(false));
    let done = Arc::new(AtomicBool::new(false));
    let mut threads = Vec::new();
    for _ in 0..b.viewers {
        let (measuring, done, port) = (measuring.clone(), done.clone(), served.port);
        let rate_hz = b.rate_hz;
        threads.push(std::thread::spawn(move || -> Result<Tally> {
            let mut c = Client::connect(port, Duration::from_millis(100))?;
            c.send(&ClientMessage::Subscribe { rate_hz })?;
            let mut t = Tally::default();
            let mut last_seq: Option<u64> = None;
            while !done.load(Ordering::Relaxed) {
                let Some(m) = c.recv()? else { continue };
                let now = unix_ns();
                if !measuring.load(Ordering::Relaxed) {
                    continue;
                }
                match m {
                    ServerMessage::Telemetry { replay: false, frame } => {
                        t.frames += 1;
                        if frame.timing.wall_unix_ns > 0 {
                            t.latencies_us.push(now.saturating_sub(frame.timing.wall_unix_ns) as f64 * 1e-3);
                        }
                        if let Some(prev) = last_seq {
                            t.seq_gaps += (frame.seq.saturating_sub(prev) / step).saturating_sub(1);
                        }
                        last_seq = Some(frame.seq);
                    }
                    ServerMessage::Dropped { frames } => t.dropped += frames,
                    _ => {}
                }
            }
            c.close();
            Ok(t)
        }));
    }
    let diagnoses = b.diagnose.then(|| {
        let (done, port, token) = (done.clone(), served.port, served.token.clone());
        std::thread::spawn(move || diagnose_all_along(port, &token, &done).context("the diagnosing operator"))
    });
    std::thread::sleep(Duration::from_secs_f64(settle));
    let (cpu0, self0, t0) = (served.cpu_s(), cpu_s_of("/proc/self/stat"), Instant::now());
    let wall0 = unix_ns();
    measuring.store(true, Ordering::Relaxed);
    std::thread::sleep(Duration::from_secs_f64(b.seconds));
    measuring.store(false, Ordering::Relaxed);
    let wall1 = unix_ns();
    let elapsed = t0.elapsed().as_secs_f64();
    let (cpu1, self1) = (served.cpu_s(), cpu_s_of("/proc/self/stat"));
    let rss = served.rss_bytes();
    done.store(true, Ordering::Relaxed);
    let mut tallies = Vec::new();
    for t in threads {
        tallies.push(t.join().map_err(|_| anyhow::anyhow!("a viewer thread panicked"))?.context("a viewer")?);
    }
    let diagnosed = match diagnoses {
        Some(h) => Some(h.join().map_err(|_| anyhow::anyhow!("the diagnosing client panicked"))??),
        None => None,
    };
    let sessions = served.sessions.clone();
    served.stop(Duration::from_secs(20))?;
    let session = mcaps(&sessions).into_iter().next().context("`platform serve` recorded no session")?;
    let loop_stats = loop_figures(&session, wall0, wall1)?;

    let mut lat: Vec<f64> = tallies.iter().flat_map(|t| t.latencies_us.iter().copied()).collect();
    let frames: u64 = tallies.iter().map(|t| t.frames).sum();
    let gaps: u64 = tallies.iter().map(|t| t.seq_gaps).sum();
    let dropped: u64 = tallies.iter().map(|t| t.dropped).sum();
    let expected = (b.viewers as f64 * b.rate_hz * b.seconds).round();
    let cpu = |a: Option<f64>, b: Option<f64>| match (a, b) {
        (Some(a), Some(b)) => format!("{:.1} %", 100.0 * (b - a) / elapsed),
        _ => "?".into(),
    };
    println!(
        "link: {} viewers at {} Hz for {:.0} s, a real `platform serve` on 127.0.0.1:",
        b.viewers, b.rate_hz, b.seconds
    );
    println!("  frames received {frames} of ~{expected:.0} expected; seq gaps {gaps}, reported dropped {dropped}");
    if let Some((started, finished)) = diagnosed {
        println!("  beside the loop: {started} diagnoses started, {finished} finished (the live rig's last 50 s each)");
    }
    let (p50, p99, max) = (quantile(&mut lat, 0.5), quantile(&mut lat, 0.99), quantile(&mut lat, 1.0));
    println!(
        "  latency loop->client: p50 {:.0} us, p99 {:.0} us, max {:.0} us (target p99 <= 2000 us: {})",
        p50,
        p99,
        max,
        if p99 <= 2000.0 { "met" } else { "missed" }
    );
    let (mut jit, mut tick) = (loop_stats.jitter_us, loop_stats.tick_us);
    println!(
        "  loop ({} recorded frames, every 4th tick): period jitter p50 {:.0} us, p99 {:.0} us, max {:.0} us (target p99 <= 200 us: {}); tick p99 {:.0} us; overruns {}",
        jit.len(),
        quantile(&mut jit, 0.5),
        quantile(&mut jit, 0.99),
        quantile(&mut jit, 1.0),
        if quantile(&mut jit, 0.99) <= 200.0 { "met" } else { "missed" },
        quantile(&mut tick, 0.99),
        loop_stats.overruns
    );
    println!(
        "  CPU: server {} of one core (resident {:.0} MB), these {} clients {}",
        cpu(cpu0, cpu1),
        rss.map_or(f64::NAN, |r| r as f64 / 1e6),
        b.viewers,
        cpu(self0, self1)
    );
    Ok(())
}

/// The loop's own figures over the measured window, from every tick in the session.
/// Starts a diagnosis, waits for its end, starts the next, until `done`; (started, finished).
fn diagnose_all_along(port: u16, token: &str, done: &AtomicBool) -> Result<(u64, u64)> {
    use shared::protocol::{DiagnoseSpan, DiagnosisState};
    let mut c = Client::connect(port, Duration::from_millis(100))?;
    c.send(&ClientMessage::Authenticate { token: token.to_string() })?;
    c.until(Duration::from_secs(10), |m| {
        matches!(m, ServerMessage::Hello { role: shared::protocol::Role::Operator, .. }).then_some(())
    })
    .context("operator hello")?;
    let (mut started, mut finished) = (0, 0);
    // Wait until the session holds the shortest span.
    let ready = Instant::now() + Duration::from_secs_f64(shared::protocol::MIN_DIAGNOSE_S + 2.0);
    while Instant::now() < ready && !done.load(Ordering::Relaxed) {
        let _ = c.recv()?;
    }
    while !done.load(Ordering::Relaxed) {
        let span = DiagnoseSpan::Live { last_s: shared::protocol::MIN_DIAGNOSE_S };
        c.send(&ClientMessage::Diagnose { span, split: Default::default() })?;
        started += 1;
        while !done.load(Ordering::Relaxed) {
            match c.recv()? {
                Some(ServerMessage::Diagnosis { status }) if status.state != DiagnosisState::Running => {
                    finished += 1;
                    break;
                }
                Some(ServerMessage::Error { .. }) => {
                    // Refused (one at a time): try again shortly.
                    std::thread::sleep(Duration::from_millis(200));
                    break;
                }
                _ => {}
            }
        }
    }
    c.close();
    Ok((started, finished))
}

struct LoopStats {
    jitter_us: Vec<f64>,
    tick_us: Vec<f64>,
    overruns: u64,
}

fn loop_figures(path: &std::path::Path, wall0: u64, wall1: u64) -> Result<LoopStats> {
    let s = Session::open(path)?;
    let mut st = LoopStats { jitter_us: Vec::new(), tick_us: Vec::new(), overruns: 0 };
    let mut first_overruns = None;
    for m in s.messages_as::<Telemetry>(topics::TELEMETRY)? {
        let (_, t) = m?;
        let w = t.timing.wall_unix_ns;
        if w < wall0 || w > wall1 {
            continue;
        }
        st.jitter_us.push(t.timing.jitter_s * 1e6);
        st.tick_us.push(t.timing.tick_s * 1e6);
        let o = *first_overruns.get_or_insert(t.timing.overruns);
        st.overruns = t.timing.overruns - o;
    }
    if st.jitter_us.is_empty() {
        bail!("{}: no telemetry in the measured window", path.display());
    }
    Ok(st)
}
