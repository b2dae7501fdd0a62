//! The 200 Hz control loop of `platform serve`, on its own thread against the wall clock. It
//! takes commands from a bounded queue without waiting, publishes every telemetry frame to a
//! broadcast channel (slow readers lag, the loop never waits), and hands command outcomes and
//! events to the link. Overruns and jitter go into the next frame's `timing`; each frame's
//! `timing.wall_unix_ns` is the wall clock at the start of its own tick.

use crate::executive::Executive;
use crate::fsw::commands::Incoming;
use crate::hardware::Hardware;
use shared::mode::{CommandOutcome, Event};
use shared::telemetry::{LoopTiming, Telemetry};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TryRecvError};
use std::time::{Duration, Instant};

/// How the control loop's thread is scheduled (`platform serve --rt-priority N --pin-cpu K`).
/// By default the loop asks for SCHED_FIFO at [`DEFAULT_RT_PRIORITY`] and, where the system
/// refuses it (no root, no CAP_SYS_NICE, no rtprio limit), runs as an ordinary thread and says
/// what it would need; the platform's own background work runs below it either way
/// ([`crate::priority`]). `--rt-priority 0` asks for an ordinary thread.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Realtime {
    /// SCHED_FIFO priority, 1–99, or 0 for an ordinary thread; `None`: the default.
    pub priority: Option<i32>,
    /// The one CPU the loop runs on.
    pub cpu: Option<usize>,
}

/// The loop's SCHED_FIFO priority when none is asked for: 50, the level of the kernel's
/// threaded interrupt handlers, so the loop cannot starve the interrupts it depends on.
pub const DEFAULT_RT_PRIORITY: i32 = 50;

impl Realtime {
    /// Applies the settings to the calling thread and says what it got; an explicit request
    /// that cannot be met is an error that says which and why.
    pub fn apply(&self) -> Result<String, String> {
        #[cfg(target_os = "linux")]
        {
            let mut said = vec![];
            if let Some(cpu) = self.cpu {
                let n = std::thread::available_parallelism().map_or(1, |n| n.get());
                if cpu >= n {
                    return Err(format!("--pin-cpu {cpu}: this machine has CPUs 0..{}", n - 1));
                }
                // SAFETY: a zeroed cpu_set_t is the empty set; CPU_SET writes inside it, and
                // sched_setaffinity(0, ..) changes only the calling thread.
                let r = unsafe {
                    let mut set: libc::cpu_set_t = std::mem::zeroed();
                    libc::CPU_SET(cpu, &mut set);
                    libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
                };
                if r != 0 {
                    return Err(format!("--pin-cpu {cpu}: {}", std::io::Error::last_os_error()));
                }
                said.push(format!("pinned to CPU {cpu}"));
            }
            let (p, asked) = match self.priority {
                Some(0) => {
                    said.push("an ordinary thread (--rt-priority 0)".into());
                    return Ok(said.join(", "));
                }
                Some(p) => (p, true),
                None => (DEFAULT_RT_PRIORITY, false),
            };
            if !(1..=99).contains(&p) {
                return Err(format!("--rt-priority {p}: SCHED_FIFO priorities are 1–99 (0: an ordinary thread)"));
            }
            let param = libc::sched_param { sched_priority: p };
            // SAFETY: pthread_self is this thread; param lives across the call.
            let r = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
            if r == 0 {
                crate::priority::set_loop_realtime(true);
                said.push(format!("SCHED_FIFO priority {p}"));
            } else {
                let why = std::io::Error::from_raw_os_error(r);
                let need = "run as root, or give the binary CAP_SYS_NICE (setcap cap_sys_nice+ep PLATFORM) or the user an rtprio limit";
                if asked {
                    return Err(format!("--rt-priority {p}: SCHED_FIFO refused ({why}); {need}"));
                }
                said.push(format!(
                    "an ordinary thread: SCHED_FIFO {p} refused ({why}); {need} for real-time priority; \
                     the platform's background work runs below the loop (nice 5-19) either way"
                ));
            }
            Ok(said.join(", "))
        }
        #[cfg(not(target_os = "linux"))]
        {
            match (self.priority, self.cpu) {
                (None | Some(0), None) => Ok("an ordinary thread".into()),
                _ => Err("--rt-priority and --pin-cpu are implemented on Linux only".into()),
            }
        }
    }
}

/// Lets the calling thread's sleeps end at their deadline: Linux wakes an ordinary thread up to
/// its timer slack (50 µs by default) late so that wake-ups can be merged, and each of those
/// microseconds is jitter of the tick. A SCHED_FIFO thread has no slack; this gives an ordinary
/// one the same 1 ns (no privilege needed). Nothing to do elsewhere.
fn precise_sleep() {
    #[cfg(target_os = "linux")]
    // SAFETY: PR_SET_TIMERSLACK takes the slack in ns and changes only the calling thread.
    unsafe {
        libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0);
    }
}

/// What a tick reports back to the link besides telemetry.
#[derive(Debug, Clone)]
pub struct LoopReport {
    pub t_s: f64,
    pub outcomes: Vec<(u64, CommandOutcome)>,
    pub events: Vec<Event>,
}

/// At most this many commands go into one tick (a burst waits for the next tick).
const MAX_COMMANDS_PER_TICK: usize = 16;

/// Runs `ex` at its hardware's period until `stop` is set; every frame also goes to the shadow
/// model's queue, if there is one, without waiting. Each tick's start is waited for by sleeping
/// until `spin` before it and spinning the rest (`link.loop_spin_us`). The rig is opened first
/// (a rig that is not there yet is tried again: the loop goes on without it, in Safe), and its
/// outputs are made safe and the rig let go when the loop ends, also when it panics.
pub fn run<H: Hardware>(
    mut ex: Executive<H>,
    commands: Receiver<Incoming>,
    telemetry: tokio::sync::broadcast::Sender<Arc<Telemetry>>,
    reports: tokio::sync::mpsc::UnboundedSender<LoopReport>,
    shadow: Option<SyncSender<Arc<Telemetry>>>,
    stop: Arc<AtomicBool>,
    spin: Duration,
) -> Result<u64, String> {
    if let Err(e) = ex.start() {
        println!("rig: {e}; the platform starts in Safe and tries again");
    }
    let ran = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        ticks(&mut ex, &commands, &telemetry, &reports, shadow.as_ref(), &stop, spin)
    }));
    // Whatever ended the loop, the rig is left with safe outputs.
    let _ = ex.hw.safe();
    ex.stop();
    match ran {
        Ok(()) => Ok(ex.ticks()),
        Err(p) => {
            let what = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic".into());
            Err(format!("the control loop panicked ({what}); the rig's outputs were made safe"))
        }
    }
}

fn ticks<H: Hardware>(
    ex: &mut Executive<H>,
    commands: &Receiver<Incoming>,
    telemetry: &tokio::sync::broadcast::Sender<Arc<Telemetry>>,
    reports: &tokio::sync::mpsc::UnboundedSender<LoopReport>,
    shadow: Option<&SyncSender<Arc<Telemetry>>>,
    stop: &AtomicBool,
    spin: Duration,
) {
    let period = Duration::from_secs_f64(ex.hw.period_s());
    precise_sleep();
    let mut next = Instant::now();
    let mut timing = LoopTiming::default();
    let mut overruns = 0;
    let mut batch: Vec<Incoming> = Vec::with_capacity(MAX_COMMANDS_PER_TICK);
    while !stop.load(Ordering::Relaxed) {
        // A sleep ends late by the kernel's wake-up latency (~70 µs on this machine, more under
        // load): sleep to just short of the start, then spin to it.
        let now = Instant::now();
        if now + spin < next {
            std::thread::sleep(next - now - spin);
        }
        while Instant::now() < next {
            std::hint::spin_loop();
        }
        let start = Instant::now();
        timing.wall_unix_ns = unix_ns();
        let jitter = start.saturating_duration_since(next).as_secs_f64();
        batch.clear();
        while batch.len() < MAX_COMMANDS_PER_TICK {
            match commands.try_recv() {
                Ok(c) => batch.push(c),
                Err(TryRecvError::Empty | TryRecvError::Disconnected) => break,
            }
        }
        let r = ex.tick_supervised(&mut batch, timing);
        let rep = ex.last_report();
        if !rep.outcomes.is_empty() || !rep.events.is_empty() {
            let outcomes = rep.outcomes.iter().map(|a| (a.seq, a.outcome.clone())).collect();
            let _ = reports.send(LoopReport { t_s: r.telemetry.t_s, outcomes, events: rep.events.clone() });
        }
        let frame = Arc::new(r.telemetry);
        // Frames made without the rig hold no new measurement: the shadow does not see them.
        if let Some(s) = shadow.filter(|_| frame.rig.state == shared::telemetry::RigState::Connected) {
            // A full queue drops the frame: the shadow sees the gap and starts afresh.
            let _ = s.try_send(frame.clone());
        }
        let _ = telemetry.send(frame);
        let took = start.elapsed();
        next += period;
        if Instant::now() > next {
            overruns += 1;
            // Skip ahead rather than burst to catch up: the rig's time stays one period a tick.
            next = Instant::now();
        }
        timing = LoopTiming { tick_s: took.as_secs_f64(), jitter_s: jitter, overruns, wall_unix_ns: 0 };
    }
}

/// The wall clock now [Unix ns] (0 if the clock reads before 1970).
pub fn unix_ns() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fsw::config::FlightConfig;
    use crate::fsw::flight_software::FlightSoftware;
    use crate::hardware::simulated::{InitialState, SimulatedRig};
    use crate::hardware::{HardwareError, RawInputs, RawOutputs, RigDescription};
    use crate::sim::config::RigConfig;
    use std::sync::Mutex;

    /// The simulated rig, with a bug in its driver that panics on read `panic_at`, and a log of
    /// what the loop did to it.
    struct Faulty {
        rig: SimulatedRig,
        reads: u32,
        panic_at: u32,
        log: Arc<Mutex<Vec<String>>>,
    }

    impl Hardware for Faulty {
        fn read(&mut self) -> Result<RawInputs, HardwareError> {
            self.reads += 1;
            if self.reads == self.panic_at {
                panic!("a driver bug on read {}", self.reads);
            }
            self.rig.read()
        }
        fn write(&mut self, out: &RawOutputs) -> Result<(), HardwareError> {
            self.log
                .lock()
                .map_err(|e| HardwareError::Lost(e.to_string()))?
                .push(format!("write safe={}", *out == RawOutputs::safe()));
            self.rig.write(out)
        }
        fn safe(&mut self) -> Result<(), HardwareError> {
            self.log.lock().map_err(|e| HardwareError::Lost(e.to_string()))?.push("safe".into());
            Ok(())
        }
        fn close(&mut self) {
            if let Ok(mut l) = self.log.lock() {
                l.push("close".into());
            }
        }
        fn period_s(&self) -> f64 {
            self.rig.period_s()
        }
        fn describe(&self) -> RigDescription {
            self.rig.describe()
        }
    }

    #[test]
    fn a_panic_in_the_loop_leaves_the_rig_safe_and_says_so() {
        let log = Arc::new(Mutex::new(vec![]));
        let rig = SimulatedRig::new(&RigConfig::default_rig(), &InitialState::default(), 1).expect("rig");
        let hw = Faulty { rig, reads: 0, panic_at: 20, log: log.clone() };
        let ex = Executive::new(hw, FlightSoftware::new(&FlightConfig::default_flight()).expect("fsw"), None);
        let (_cmd_tx, cmd_rx) = std::sync::mpsc::sync_channel(4);
        let (tel_tx, _tel_rx) = tokio::sync::broadcast::channel(4);
        let (rep_tx, _rep_rx) = tokio::sync::mpsc::unbounded_channel();
        let stop = Arc::new(AtomicBool::new(false));
        let r = run(ex, cmd_rx, tel_tx, rep_tx, None, stop, Duration::ZERO);
        let log = log.lock().expect("log").clone();
        println!("loop ended: {r:?}; the rig saw: first {:?} ... last {:?}", &log[..2], &log[log.len() - 3..]);
        let e = r.expect_err("a panic is an error");
        assert!(e.contains("panicked") && e.contains("a driver bug") && e.contains("safe"), "{e}");
        assert_eq!(log.first().map(String::as_str), Some("safe"), "safe before the first write (activate)");
        assert_eq!(&log[log.len() - 2..], ["safe", "close"], "safe, then let go, after the panic");
    }
}
