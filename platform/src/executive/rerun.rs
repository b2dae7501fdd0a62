//! Re-running flight software on a recorded session: the replay driver feeds the recorded raw
//! inputs and the recorded commands back, tick by tick, and the outputs are compared with the
//! recorded ones. Same flight software, same inputs: the outputs must agree bit for bit.
//!
//! A session records the derived frames (`/telemetry`) only every few ticks
//! (`recorder.derived_every_ticks`); the same re-run gives back the frame of every tick
//! ([`for_each_tick`]), which the diagnosis and a replay's recomputed shadow read.

use crate::executive::Executive;
use crate::executive::batch::FLIGHT_DEFAULT;
use crate::fsw::commands::Incoming;
use crate::fsw::config::FlightConfig;
use crate::fsw::flight_software::FlightSoftware;
use crate::hardware::replay::ReplayRig;
use crate::hardware::{RawInputs, RawOutputs};
use crate::session::Session;
use crate::session::digits::{self, SignificantDigits};
use crate::session::schema::{CommandRecord, topics};
use anyhow::{Context, Result, anyhow};
use shared::telemetry::Telemetry;
use std::collections::HashMap;
use std::path::Path;

#[derive(Debug, Clone, Default)]
pub struct ReplayReport {
    pub ticks: u64,
    pub output_mismatches: u64,
    /// Recorded telemetry frames compared (one every `derived_every_ticks`).
    pub telemetry_compared: u64,
    pub telemetry_mismatches: u64,
    pub first_mismatch: Option<u64>,
}

/// Re-runs `flight` on `path`'s raw inputs and commands and compares every tick's outputs and
/// every recorded telemetry frame.
pub fn replay_session(path: &Path, flight: &FlightConfig) -> Result<ReplayReport> {
    let s = Session::open(path)?;
    let outputs: Vec<RawOutputs> =
        s.messages_as::<RawOutputs>(topics::RAW_OUTPUTS)?.map(|r| r.map(|(_, m)| m)).collect::<Result<_, _>>()?;
    let recorded = recorded_telemetry(&s)?;
    let mut same = SameFrame::of(&s);
    let mut rep = ReplayReport::default();
    rerun(&s, flight, &recorded, |k, out, tel| {
        let mut differs = false;
        if outputs.get(k) != Some(out) {
            rep.output_mismatches += 1;
            differs = true;
        }
        if let Some(t) = recorded.get(&tick_key(tel.t_s)) {
            rep.telemetry_compared += 1;
            if !same.check(t, tel) {
                rep.telemetry_mismatches += 1;
                differs = true;
            }
        }
        if differs && rep.first_mismatch.is_none() {
            rep.first_mismatch = Some(k as u64);
        }
        rep.ticks += 1;
    })?;
    Ok(rep)
}

/// The telemetry frame of every tick of a session, in order, handed to `f` one at a time (an
/// hour's frames are not held at once). A session that records the derived frames only every
/// few ticks has the flight software re-run on its raw inputs and commands with the flight
/// configuration its metadata names (`config.flight`), each frame's `timing` taken from the
/// recorded frame of that tick where there is one; one that records every tick is read as it
/// is. An error if a recorded frame differs from the re-run's (the flight software or its
/// configuration is not the one flown): `f` has then seen the frames before it.
pub fn for_each_tick(s: &Session, mut f: impl FnMut(&Telemetry)) -> Result<()> {
    let recorded_frames = s.message_count(topics::TELEMETRY).unwrap_or(0);
    let ticks = s.message_count(topics::RAW_INPUTS).unwrap_or(0);
    if recorded_frames >= ticks {
        for m in s.messages_as::<Telemetry>(topics::TELEMETRY)? {
            f(&m?.1);
        }
        return Ok(());
    }
    let flight = flight_of(s)?;
    let recorded = recorded_telemetry(s)?;
    let mut same = SameFrame::of(s);
    let mut first_mismatch = None;
    rerun(s, &flight, &recorded, |k, _, tel| {
        if first_mismatch.is_some() {
            return;
        }
        match recorded.get(&tick_key(tel.t_s)) {
            Some(t) if !same.check(t, tel) => first_mismatch = Some((k, tel.t_s)),
            _ => f(tel),
        }
    })?;
    if let Some((k, t)) = first_mismatch {
        return Err(anyhow!(
            "{}: re-running the flight software does not give the recorded telemetry (first at tick {k}, t = {t:.3} s): it was flown with another flight software or configuration",
            s.path().display()
        ));
    }
    Ok(())
}

/// The flight configuration a session names in its metadata (`default`, absent: the shipped one).
pub fn flight_of(s: &Session) -> Result<FlightConfig> {
    let info = s.info()?;
    match info.config.get("flight").and_then(|v| v.as_str()) {
        None | Some(FLIGHT_DEFAULT) => Ok(FlightConfig::default_flight()),
        Some(p) => FlightConfig::load(Path::new(p))
            .with_context(|| format!("{}: the flight configuration it was flown with", s.path().display())),
    }
}

/// Compares a recorded telemetry frame with the re-run's frame of its tick, as the recorder
/// wrote it: the values themselves where the channel holds them in full, the text where it
/// holds them to fewer digits (`recorder.derived_float_digits`; rounding a recorded frame again
/// gives its text back, so equal text is equal frames to those digits).
struct SameFrame {
    digits: Option<SignificantDigits>,
    recorded: Vec<u8>,
    rerun: Vec<u8>,
}

impl SameFrame {
    fn of(s: &Session) -> SameFrame {
        let digits = s.channel(topics::TELEMETRY).and_then(|c| c.float_digits());
        SameFrame { digits, recorded: Vec::with_capacity(4096), rerun: Vec::with_capacity(4096) }
    }

    fn check(&mut self, recorded: &Telemetry, rerun: &Telemetry) -> bool {
        // The recorded frame carries no truth (it has its own channel).
        let rerun = Telemetry { truth: recorded.truth, ..*rerun };
        let Some(d) = self.digits else { return *recorded == rerun };
        self.recorded.clear();
        self.rerun.clear();
        // Serialising a telemetry frame into memory cannot fail (no maps with non-string keys).
        let written =
            digits::to_writer(&mut self.recorded, recorded, d).and(digits::to_writer(&mut self.rerun, &rerun, d));
        written.is_ok() && self.recorded == self.rerun
    }
}

/// A frame's tick as a key: its time in µs (ticks are 5 ms apart).
fn tick_key(t_s: f64) -> i64 {
    (t_s * 1e6).round() as i64
}

fn recorded_telemetry(s: &Session) -> Result<HashMap<i64, Telemetry>> {
    let mut by_tick = HashMap::new();
    for m in s.messages_as::<Telemetry>(topics::TELEMETRY)? {
        let (_, t) = m?;
        by_tick.insert(tick_key(t.t_s), t);
    }
    Ok(by_tick)
}

/// The re-run: `f(tick index, outputs, telemetry)` for every recorded raw input.
fn rerun(
    s: &Session,
    flight: &FlightConfig,
    recorded: &HashMap<i64, Telemetry>,
    mut f: impl FnMut(usize, &RawOutputs, &Telemetry),
) -> Result<()> {
    let inputs: Vec<RawInputs> =
        s.messages_as::<RawInputs>(topics::RAW_INPUTS)?.map(|r| r.map(|(_, m)| m)).collect::<Result<_, _>>()?;
    let commands: Vec<CommandRecord> =
        s.messages_as::<CommandRecord>(topics::COMMANDS)?.map(|r| r.map(|(_, m)| m)).collect::<Result<_, _>>()?;
    if inputs.is_empty() {
        return Err(anyhow!("{}: no {} messages to replay", s.path().display(), topics::RAW_INPUTS));
    }
    let period = flight.executive.period_s;
    let fsw = FlightSoftware::new(flight).map_err(|e| anyhow!("flight software: {e}"))?;
    // The rig takes the inputs themselves (an hour's are ~0.2 GB): only their times stay here.
    let times: Vec<f64> = inputs.iter().map(|r| r.t_s).collect();
    let mut ex = Executive::new(ReplayRig::new(inputs, period), fsw, None);
    let mut c = 0;
    for (k, &t_s) in times.iter().enumerate() {
        let mut cmds = Vec::new();
        while c < commands.len() && commands[c].t_s == t_s {
            let (source, command) = (commands[c].source.clone(), commands[c].command.clone());
            cmds.push(Incoming { seq: c as u64, source, command });
            c += 1;
        }
        // The timing a frame carries is the loop's, not the flight software's (it only copies
        // it into the frame): the recorded frame's of this tick, where there is one.
        let timing = recorded.get(&tick_key(t_s)).map(|t| t.timing).unwrap_or_default();
        let r = ex.tick(cmds, timing)?;
        f(k, &r.outputs, &r.telemetry);
    }
    Ok(())
}
