//! `platform bench`: speed of the plant, in µs per step and multiples of real time.

use crate::config::RigConfig;
use crate::model::eom::Drive;
use crate::scenario::{InputTable, Scenario, simulate};
use anyhow::{Result, bail};
use std::path::Path;
use std::time::Instant;

/// The torque-free reference scenario, compiled in so the benchmark runs from any folder.
const TORQUE_FREE: &str = include_str!("../../assets/reference/torque_free.json");

pub fn run(config: &Path, seconds: f64) -> Result<()> {
    if !(seconds.is_finite() && seconds > 0.0) {
        bail!("--seconds must be positive, got {seconds}");
    }
    let _cfg = RigConfig::load(config)?;
    let sc = Scenario::parse(TORQUE_FREE)?;
    let inputs = InputTable::default();
    let steps = (seconds / sc.dt_s).round() as usize;
    // Warm up, then time the bare Eq. 1-2 dynamics (one RK4 step = 4 evaluations).
    simulate(&sc, &inputs, 1.0, |_, _, _| {});
    let start = Instant::now();
    let end = simulate(&sc, &inputs, seconds, |_, _, _| {});
    let el = start.elapsed().as_secs_f64();
    std::hint::black_box(end);
    let us_step = el * 1e6 / steps as f64;
    println!("dynamics (torque_free scenario, 4 VSCMGs, RK4): {us_step:.3} us/step over {steps} steps");
    println!("  target <= 0.7 us/step: {:.2}x of target", us_step / 0.7);
    println!("  Basilisk (C++ core) ~22 us/step on this kind of machine: {:.1}x faster", 22.0 / us_step);
    println!("  real-time factor at 5 ms steps: {:.0}x", sc.dt_s * 1e6 / us_step);
    let _ = Drive::default();
    Ok(())
}
