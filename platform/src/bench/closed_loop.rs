//! `platform bench --closed-loop`: the closed loop (the simulated rig with every effect and
//! sensor, and the flight software with both attitude estimators, the MOI estimator and the
//! controllers) per mode, in µs per 200 Hz tick and multiples of real time against the 5000×
//! target on one core; then where a tick's time goes, by stage.

use crate::executive::batch::{BatchOptions, run};
use crate::executive::experiment::Experiment;
use crate::fsw::commands::Incoming;
use crate::fsw::config::FlightConfig;
use crate::fsw::flight_software::{FlightSoftware, TickReport};
use crate::hardware::Hardware;
use crate::hardware::simulated::SimulatedRig;
use crate::sim::config::RigConfig;
use anyhow::{Result, anyhow};
use shared::telemetry::LoopTiming;
use std::path::Path;
use std::time::Instant;

/// The 5000× target of issue 13.
const TARGET_X: f64 = 5000.0;

/// The three benchmarked modes: name, initial state, and the experiment's commands.
fn cases() -> [(&'static str, &'static str, String); 3] {
    let set_mode = |m: &str| format!("[[at]]\nt_s = 0.0\ndo = {{ command = \"set_mode\", mode = \"{m}\" }}\n");
    [
        ("rw", "gimbal_deg = [90.0, 90.0, 90.0, 90.0]", set_mode("rw")),
        ("cmg", "wheel_rpm = [2000.0, 2000.0, 2000.0, 2000.0]", set_mode("cmg")),
        (
            "moi_id",
            "gimbal_deg = [90.0, 90.0, 90.0, 90.0]",
            format!(
                "{}[[at]]\nt_s = 0.5\ndo = {{ command = \"set_mode\", mode = \"moi_id\" }}\n[[at]]\nt_s = 0.5\ndo = {{ command = \"start_moi\" }}\n",
                set_mode("rw")
            ),
        ),
    ]
}

fn experiment(cfg: &RigConfig, seconds: f64, init: &str, steps: &str) -> Result<Experiment> {
    let text =
        format!("name = \"bench\"\nduration_s = {seconds}\n[initial]\neuler_deg = [3.0, -2.0, 1.0]\n{init}\n{steps}");
    let mut exp = Experiment::parse(&text, Path::new("."))?;
    exp.rig = cfg.clone();
    Ok(exp)
}

/// Per mode: the batch run's µs per tick and real-time factor, and (with `recording`) the same
/// run recording a session.
pub fn run_modes(cfg: &RigConfig, seconds: f64, recording: bool) -> Result<()> {
    let flight = FlightConfig::default_flight();
    println!("closed loop, rig + flight software, {seconds} s of rig time per case, one core:");
    for (name, init, steps) in cases() {
        let exp = experiment(cfg, seconds, init, &steps)?;
        let bare = run(&exp, &flight, BatchOptions { out_dir: None, progress: false, observer: None })?;
        let mut line = format!(
            "  {name:7} {:.2} us/tick: {:.0}x real time ({:.2}x of the {TARGET_X:.0}x target)",
            bare.wall_s * 1e6 / bare.ticks as f64,
            bare.realtime_factor(),
            bare.realtime_factor() / TARGET_X,
        );
        if recording {
            let dir = std::env::temp_dir().join(format!("iacs-bench-{}", std::process::id()));
            let rec = run(&exp, &flight, BatchOptions { out_dir: Some(&dir), progress: false, observer: None })?;
            let bytes = rec.session.as_ref().and_then(|p| std::fs::metadata(p).ok()).map_or(0, |m| m.len());
            line += &format!(
                "; recording a session: {:.0}x ({:.1} MB/min of rig time)",
                rec.realtime_factor(),
                bytes as f64 / 1e6 / (seconds / 60.0)
            );
            let _ = std::fs::remove_dir_all(&dir);
        }
        println!("{line}");
    }
    Ok(())
}

/// Where a closed-loop tick's time goes: the executive's tick taken apart (sensors and DAQ read,
/// the true state, the flight software, the DAC and the plant's step), each stage timed.
fn stages(cfg: &RigConfig, seconds: f64) -> Result<()> {
    let flight = FlightConfig::default_flight();
    // The clock itself, to say how much of each stage is the timer.
    let n = 100_000;
    let t0 = Instant::now();
    for _ in 0..n {
        std::hint::black_box(Instant::now());
    }
    let clock_us = t0.elapsed().as_secs_f64() * 1e6 / n as f64;
    println!("where a tick goes (the same loop, each stage timed; the clock costs {:.3} us a reading):", clock_us);
    println!("  {:7} {:>9} {:>9} {:>9} {:>9} {:>9}", "mode", "sensors", "truth", "fsw", "plant", "total");
    let mut worst_fsw = 0.0f64;
    for (name, init, steps) in cases() {
        let exp = experiment(cfg, seconds, init, &steps)?;
        let mut rig = SimulatedRig::new(&exp.rig, &exp.initial, exp.seed).map_err(|e| anyhow!("rig: {e}"))?;
        let mut fsw = FlightSoftware::new(&flight).map_err(|e| anyhow!("flight software: {e}"))?;
        let mut report = TickReport::default();
        let dt = flight.executive.period_s;
        let ticks = (exp.duration_s / dt).round() as u64;
        let mut next = 0;
        let mut spent = [0.0f64; 4];
        for k in 0..ticks {
            let t = k as f64 * dt;
            let mut cmds = Vec::new();
            while next < exp.steps.len() && exp.steps[next].t_s <= t + 0.5 * dt {
                cmds.push(Incoming {
                    seq: next as u64,
                    source: "bench".into(),
                    command: exp.steps[next].command.clone(),
                });
                next += 1;
            }
            let a = Instant::now();
            let raw = rig.read()?;
            let b = Instant::now();
            std::hint::black_box(rig.truth());
            let c = Instant::now();
            report.events.clear();
            report.outcomes.clear();
            let (out, tel) = fsw.tick(&raw, cmds, LoopTiming::default(), &mut report);
            std::hint::black_box(&tel);
            let d = Instant::now();
            rig.write(&out)?;
            let e = Instant::now();
            for (s, (x, y)) in spent.iter_mut().zip([(a, b), (b, c), (c, d), (d, e)]) {
                *s += (y - x).as_secs_f64();
            }
        }
        let us = spent.map(|s| s * 1e6 / ticks as f64);
        let total: f64 = us.iter().sum();
        let pct = |x: f64| format!("{:.2} {:>2.0}%", x, 100.0 * x / total);
        println!(
            "  {name:7} {:>9} {:>9} {:>9} {:>9} {:>6.2} us",
            pct(us[0]),
            pct(us[1]),
            pct(us[2]),
            pct(us[3]),
            total
        );
        worst_fsw = worst_fsw.max(us[2]);
    }
    // The budget argument in one line: a tick at the target has `period / target` of wall time.
    let budget_us = flight.executive.period_s / TARGET_X * 1e6;
    println!(
        "a tick at {TARGET_X:.0}x has {budget_us:.2} us; the flight software alone takes up to {worst_fsw:.2} us ({:.1}x the budget)",
        worst_fsw / budget_us
    );
    Ok(())
}

/// `platform bench --closed-loop`.
pub fn run_only(config: &Path, seconds: f64) -> Result<()> {
    if !(seconds.is_finite() && seconds > 0.0) {
        anyhow::bail!("--seconds must be positive, got {seconds}");
    }
    let cfg = RigConfig::load(config)?;
    run_modes(&cfg, seconds, false)?;
    stages(&cfg, seconds)
}
