//! Batch runs: an experiment played closed loop on the simulated rig as fast as the machine
//! allows, recorded as one session file. `platform run --experiment FILE.toml`.

use crate::executive::experiment::Experiment;
use crate::executive::{Executive, SessionSink};
use crate::fsw::commands::Incoming;
use crate::fsw::config::FlightConfig;
use crate::fsw::flight_software::FlightSoftware;
use crate::hardware::Hardware;
use crate::hardware::simulated::SimulatedRig;
use crate::session::schema::Channels;
use crate::session::{Recorder, RecorderConfig, RecorderThread, SessionInfo};
use anyhow::{Context, Result, anyhow};
use shared::mode::Event;
use shared::telemetry::{LoopTiming, Telemetry};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What a batch run reports.
#[derive(Debug, Clone)]
pub struct RunSummary {
    pub session: Option<PathBuf>,
    pub ticks: u64,
    pub sim_s: f64,
    pub wall_s: f64,
    pub last: Option<Telemetry>,
    pub events: Vec<Event>,
}

impl RunSummary {
    pub fn realtime_factor(&self) -> f64 {
        self.sim_s / self.wall_s.max(1e-9)
    }
}

/// Options of a batch run.
pub struct BatchOptions<'a> {
    /// Folder for the session file; `None` records nothing (benchmarks, some tests).
    pub out_dir: Option<&'a Path>,
    pub progress: bool,
    /// Called with every telemetry frame (tests use it to watch the run).
    pub observer: Option<&'a mut dyn FnMut(&Telemetry)>,
}

/// What a session's metadata says of its flight configuration (`config.flight`): the file it was
/// loaded from, or `default` for the shipped one. The diagnosis re-runs the flight software with
/// it to recompute the derived frames a session records only every few ticks.
pub fn flight_source(path: Option<&Path>) -> String {
    // Absolute, so that it still resolves from wherever the session is diagnosed.
    path.map_or_else(
        || FLIGHT_DEFAULT.to_string(),
        |p| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf()).display().to_string(),
    )
}

/// `config.flight` of a session flown with the shipped flight configuration.
pub const FLIGHT_DEFAULT: &str = "default";

/// Plays `exp` with the flight configuration `flight`, recording (if at all) with the default
/// recorder configuration.
pub fn run(exp: &Experiment, flight: &FlightConfig, opts: BatchOptions) -> Result<RunSummary> {
    let rc = RecorderConfig::from_toml(RecorderConfig::DEFAULT_TOML).map_err(|e| anyhow!("recorder config: {e}"))?;
    run_recording_with(exp, flight, opts, &rc)
}

/// [`run`] with the recorder configured by `rc` (the session benchmark compares compressions).
pub fn run_recording_with(
    exp: &Experiment,
    flight: &FlightConfig,
    opts: BatchOptions,
    rc: &RecorderConfig,
) -> Result<RunSummary> {
    run_inner(exp, flight, opts, rc, None)
}

/// Plays `exp` on `rig` instead of the experiment's simulated rig (`platform run --rig-connect`:
/// a rig in another process in lockstep, as fast as both sides go). The experiment's `rig`,
/// `cm_offset_m` and `[initial]` are the simulated rig's and do not apply; its steps do.
pub fn run_on(
    exp: &Experiment,
    flight: &FlightConfig,
    opts: BatchOptions,
    rig: Box<dyn Hardware + Send>,
) -> Result<RunSummary> {
    let rc = RecorderConfig::from_toml(RecorderConfig::DEFAULT_TOML).map_err(|e| anyhow!("recorder config: {e}"))?;
    run_inner(exp, flight, opts, &rc, Some(rig))
}

fn run_inner(
    exp: &Experiment,
    flight: &FlightConfig,
    opts: BatchOptions,
    rc: &RecorderConfig,
    rig: Option<Box<dyn Hardware + Send>>,
) -> Result<RunSummary> {
    let remote = rig.is_some();
    let rig: Box<dyn Hardware + Send> = match rig {
        Some(r) => r,
        None => Box::new(
            SimulatedRig::new(&exp.rig, &exp.initial, exp.seed)
                .map_err(|e| anyhow!("rig: {e}"))?
                .named(format!("the simulated rig of experiment {}", exp.name)),
        ),
    };
    let described = rig.describe();
    let fsw = FlightSoftware::new(flight).map_err(|e| anyhow!("flight software: {e}"))?;
    let (thread, sink) = match opts.out_dir {
        Some(dir) => {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("{}: cannot create the sessions folder", dir.display()))?;
            let id = SessionInfo::unique_id(&exp.name);
            let path = dir.join(format!("{id}.mcap"));
            let info = SessionInfo::new(id)
                .with_config("experiment", &serde_json::json!({ "name": exp.name, "description": exp.description, "duration_s": exp.duration_s, "seed": exp.seed, "steps": exp.steps }))?
                .with_config("rig", &(!remote).then_some(&exp.rig))?
                .with_config("rig_connected", &described)?
                .with_config("flight", &flight_source(exp.flight.as_deref()))?
                .with_config("kind", &"batch")?;
            let mut rec = Recorder::create_with(&path, info, rc)?;
            let channels = Channels::add(&mut rec)?;
            let thread = RecorderThread::spawn(rec, rc.queue_capacity_records)?;
            let sender = thread.sender().ok_or_else(|| anyhow!("recorder thread has no sender"))?;
            let sink = SessionSink { sender, channels, blocking: true, derived_every: rc.derived_every_ticks };
            (Some((thread, path)), Some(sink))
        }
        None => (None, None),
    };
    let mut ex = Executive::new(rig, fsw, sink);
    // Opened (a remote rig: connected, its hello checked) and activated, outputs safe first.
    ex.start().map_err(|e| anyhow!("{e}"))?;
    let dt = flight.executive.period_s;
    let n = (exp.duration_s / dt).round() as u64;
    let bar = if opts.progress {
        let b = indicatif::ProgressBar::new(n);
        b.set_style(
            indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} ticks, {elapsed} elapsed, eta {eta}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b.set_message(exp.name.clone());
        Some(b)
    } else {
        None
    };
    let mut observer = opts.observer;
    let mut next_step = 0;
    let mut events = Vec::new();
    let mut last = None;
    let start = Instant::now();
    let mut timing = LoopTiming::default();
    for k in 0..n {
        let t = k as f64 * dt;
        let mut cmds = Vec::new();
        while next_step < exp.steps.len() && exp.steps[next_step].t_s <= t + 0.5 * dt {
            let command = exp.steps[next_step].command.clone();
            cmds.push(Incoming { seq: next_step as u64, source: "experiment".to_string(), command });
            next_step += 1;
        }
        let t0 = Instant::now();
        let r = ex.tick(cmds, timing)?;
        timing.tick_s = t0.elapsed().as_secs_f64();
        events.extend(ex.last_report().events.iter().cloned());
        if let Some(o) = observer.as_mut() {
            o(&r.telemetry);
        }
        last = Some(r.telemetry);
        if let Some(b) = &bar
            && k % 200 == 0
        {
            b.set_position(k);
        }
    }
    let wall_s = start.elapsed().as_secs_f64();
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    ex.stop();
    drop(ex);
    let session = match thread {
        Some((t, path)) => {
            t.close()?;
            Some(path)
        }
        None => None,
    };
    Ok(RunSummary { session, ticks: n, sim_s: n as f64 * dt, wall_s, last, events })
}
