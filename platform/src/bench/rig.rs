//! `platform bench --rig`: the rig protocol (docs/rig-protocol.md) over a real socket to a real
//! `platform rig` process on this machine. Lockstep: the round trip of one tick (outputs k sent
//! → sample k+1 taken, which includes the rig's plant step) and lockstep ticks per second,
//! against the same plant and flight software in this process. Real time: the platform's 200 Hz
//! clock against the rig's own, late and repeated samples, the loop's period jitter.

use super::served::quantile;
use crate::executive::Executive;
use crate::fsw::config::FlightConfig;
use crate::fsw::flight_software::FlightSoftware;
use crate::hardware::remote::protocol::Timing;
use crate::hardware::remote::{HardwareFile, RemoteRig};
use crate::hardware::simulated::{InitialState, SimulatedRig};
use crate::hardware::{Hardware, RawOutputs};
use crate::sim::config::RigConfig;
use anyhow::{Context, Result, anyhow, bail};
use shared::telemetry::LoopTiming;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

struct RigProcess(Child);

impl Drop for RigProcess {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// `platform rig --listen 127.0.0.1:0` (this binary), and its port.
fn start_rig(config: &Path) -> Result<(RigProcess, u16)> {
    let exe = std::env::current_exe().context("this binary's path")?;
    let mut child = Command::new(exe)
        .args(["rig", "--listen", "127.0.0.1:0", "--rig"])
        .arg(config)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .context("cannot start `platform rig`")?;
    let out = child.stdout.take().context("rig stdout")?;
    let mut lines = BufReader::new(out).lines();
    let mut port = None;
    for line in lines.by_ref() {
        let line = line?;
        if let Some(rest) = line.strip_prefix("rig: listening on 127.0.0.1:") {
            port = rest.split(' ').next().and_then(|p| p.parse().ok());
            break;
        }
    }
    std::thread::spawn(move || for _ in lines {});
    let port = port.ok_or_else(|| anyhow!("`platform rig` printed no port"))?;
    Ok((RigProcess(child), port))
}

fn remote(port: u16, timing: Timing, period_s: f64) -> RemoteRig {
    let mut cfg = HardwareFile::default_file().remote_rig;
    cfg.connect = format!("127.0.0.1:{port}");
    cfg.timing = timing;
    RemoteRig::new(cfg, period_s)
}

pub fn run(config: &Path, seconds: f64) -> Result<()> {
    if !(seconds.is_finite() && seconds > 0.0) {
        bail!("--seconds must be positive");
    }
    let rig_cfg = RigConfig::load(config)?;
    let flight = FlightConfig::default_flight();
    let period = flight.executive.period_s;
    let ticks = (seconds / period).round() as u64;

    // Lockstep: round trips at the rig's pace, with the flight software in the loop.
    let (_rig, port) = start_rig(config)?;
    let mut ex = Executive::new(remote(port, Timing::Lockstep, period), FlightSoftware::new(&flight)?, None);
    ex.start().map_err(|e| anyhow!("{e}"))?;
    let mut rtt_us = Vec::with_capacity(ticks as usize);
    let t0 = Instant::now();
    let mut cmds = vec![];
    for _ in 0..ticks {
        let s = Instant::now();
        let r = ex.tick_supervised(&mut cmds, LoopTiming::default());
        rtt_us.push(s.elapsed().as_secs_f64() * 1e6);
        if let Some(why) = ex.rig_lost() {
            bail!("the rig was lost: {why}");
        }
        let _ = r;
    }
    let wall = t0.elapsed().as_secs_f64();
    ex.stop();
    let lockstep_rate = ticks as f64 / wall;

    // The same plant and flight software in this process, for the ratio.
    let sim = SimulatedRig::new(&rig_cfg, &InitialState { gimbal_deg: [90.0; 4], ..Default::default() }, 1)?;
    let mut local = Executive::new(sim, FlightSoftware::new(&flight)?, None);
    let t0 = Instant::now();
    for _ in 0..ticks {
        local.tick(Vec::new(), LoopTiming::default()).map_err(|e| anyhow!("{e}"))?;
    }
    let local_rate = ticks as f64 / t0.elapsed().as_secs_f64();

    println!("rig protocol over 127.0.0.1 to a `platform rig` process, {ticks} ticks each:");
    println!(
        "  lockstep: {lockstep_rate:.0} ticks/s ({:.1}x real time; in this process {local_rate:.0} ticks/s, {:.1}x the socket's)",
        lockstep_rate * period,
        local_rate / lockstep_rate
    );
    println!(
        "  lockstep tick with its round trip (read sample k, flight software, send outputs k; the rig steps): p50 {:.0} us, p99 {:.0} us, max {:.0} us",
        quantile(&mut rtt_us, 0.5),
        quantile(&mut rtt_us, 0.99),
        quantile(&mut rtt_us, 1.0)
    );

    // Real time: both clocks at 200 Hz; the platform's ticks paced as the served loop paces them.
    let (_rig, port) = start_rig(config)?;
    let mut ex = Executive::new(remote(port, Timing::RealTime, period), FlightSoftware::new(&flight)?, None);
    ex.start().map_err(|e| anyhow!("{e}"))?;
    let p = Duration::from_secs_f64(period);
    let mut next = Instant::now();
    let mut jitter_us = Vec::with_capacity(ticks as usize);
    let mut last = None;
    for _ in 0..ticks {
        let now = Instant::now();
        if now + Duration::from_micros(150) < next {
            std::thread::sleep(next - now - Duration::from_micros(150));
        }
        while Instant::now() < next {
            std::hint::spin_loop();
        }
        jitter_us.push(Instant::now().saturating_duration_since(next).as_secs_f64() * 1e6);
        last = Some(ex.tick_supervised(&mut cmds, LoopTiming::default()).telemetry);
        next += p;
        if Instant::now() > next {
            next = Instant::now();
        }
    }
    let _ = ex.hw.write(&RawOutputs::safe());
    ex.stop();
    let t = last.context("no tick")?;
    println!(
        "  real time at 200 Hz: {} ticks, repeated samples {} ({:.2} %), late {}, times lost {}; platform period jitter p50 {:.0} us, p99 {:.0} us, max {:.0} us",
        ticks,
        t.rig.repeated_samples,
        100.0 * t.rig.repeated_samples as f64 / ticks as f64,
        t.rig.late_samples,
        t.rig.times_lost,
        quantile(&mut jitter_us, 0.5),
        quantile(&mut jitter_us, 0.99),
        quantile(&mut jitter_us, 1.0)
    );
    Ok(())
}
