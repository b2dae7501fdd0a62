//! The 200 Hz executive: one tick = read → flight software → write → telemetry frame → recorder.
//! It runs the tick as fast as possible (batch runs, tests) or against the wall clock (served
//! runs), counting overruns and period jitter. Recording goes through the session recorder's
//! queue; in real time the loop never waits on it (a full queue drops and counts), in batch it
//! waits, so a batch session is always complete.

use crate::fsw::flight_software::{FlightSoftware, TickReport};
use crate::hardware::{Hardware, HardwareError, RawInputs, RawOutputs};
use crate::session::{ChannelId, Payload, Record, RecordSender, Recorder, SessionError};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use shared::mode::{Command, CommandOutcome, Event};
use shared::telemetry::{LoopTiming, Telemetry, TruthFrame};

/// A command with its outcome, as recorded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CommandRecord {
    pub t_s: f64,
    /// Who sent it (`experiment`, an operator's name, …).
    pub source: String,
    pub command: Command,
    pub outcome: CommandOutcome,
}

/// Everything a session records, one variant per channel; serialised as its inner value.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum SessionMessage {
    RawInputs(RawInputs),
    RawOutputs(RawOutputs),
    Telemetry(Box<Telemetry>),
    Truth(TruthFrame),
    Command(Box<CommandRecord>),
    Event(Event),
}

/// The session's channels (topics in the MCAP file).
#[derive(Debug, Clone, Copy)]
pub struct Channels {
    pub raw_inputs: ChannelId,
    pub raw_outputs: ChannelId,
    pub telemetry: ChannelId,
    pub truth: ChannelId,
    pub commands: ChannelId,
    pub events: ChannelId,
}

pub mod topics {
    pub const RAW_INPUTS: &str = "/raw/inputs";
    pub const RAW_OUTPUTS: &str = "/raw/outputs";
    pub const TELEMETRY: &str = "/telemetry";
    pub const TRUTH: &str = "/truth";
    pub const COMMANDS: &str = "/commands";
    pub const EVENTS: &str = "/events";
}

impl Channels {
    pub fn add(rec: &mut Recorder) -> Result<Channels, SessionError> {
        Ok(Channels {
            raw_inputs: rec.add_channel_for::<RawInputs>(topics::RAW_INPUTS)?,
            raw_outputs: rec.add_channel_for::<RawOutputs>(topics::RAW_OUTPUTS)?,
            telemetry: rec.add_channel_for::<Telemetry>(topics::TELEMETRY)?,
            truth: rec.add_channel_for::<TruthFrame>(topics::TRUTH)?,
            commands: rec.add_channel_for::<CommandRecord>(topics::COMMANDS)?,
            events: rec.add_channel_for::<Event>(topics::EVENTS)?,
        })
    }
}

/// Where a tick's records go.
pub struct SessionSink {
    pub sender: RecordSender<SessionMessage>,
    pub channels: Channels,
    /// Batch: wait for room in the queue (complete sessions); real time: never wait.
    pub blocking: bool,
}

impl SessionSink {
    fn send(&self, channel: ChannelId, t_s: f64, msg: SessionMessage) {
        let rec = Record { channel, log_time_ns: (t_s.max(0.0) * 1e9).round() as u64, payload: Payload::Message(msg) };
        if self.blocking {
            self.sender.record_blocking(rec);
        } else {
            self.sender.record(rec);
        }
    }
}

/// The executive: the flight software, its hardware, and the session sink.
pub struct Executive<H: Hardware> {
    pub hw: H,
    pub fsw: FlightSoftware,
    pub sink: Option<SessionSink>,
    report: TickReport,
    ticks: u64,
}

/// What one tick returns to its caller.
pub struct TickResult {
    pub telemetry: Telemetry,
    pub outputs: RawOutputs,
}

impl<H: Hardware> Executive<H> {
    pub fn new(hw: H, fsw: FlightSoftware, sink: Option<SessionSink>) -> Executive<H> {
        Executive { hw, fsw, sink, report: TickReport::default(), ticks: 0 }
    }

    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// One tick with the operators' `commands` (each with who sent it), `timing` of the previous
    /// tick. The outcomes in [`Self::last_report`] are in the order of `commands`.
    pub fn tick(&mut self, commands: &[(String, Command)], timing: LoopTiming) -> Result<TickResult, HardwareError> {
        let raw = self.hw.read()?;
        let truth = self.hw.truth();
        self.report.events.clear();
        self.report.outcomes.clear();
        let list: Vec<Command> = commands.iter().map(|(_, c)| c.clone()).collect();
        let (out, mut tel) = self.fsw.tick(&raw, &list, timing, &mut self.report);
        self.hw.write(&out)?;
        tel.truth = truth;
        self.ticks += 1;
        if let Some(s) = &self.sink {
            let t = raw.t_s;
            s.send(s.channels.raw_inputs, t, SessionMessage::RawInputs(raw));
            s.send(s.channels.raw_outputs, t, SessionMessage::RawOutputs(out));
            s.send(s.channels.telemetry, t, SessionMessage::Telemetry(Box::new(tel)));
            if let Some(tr) = truth {
                s.send(s.channels.truth, t, SessionMessage::Truth(tr));
            }
            for ((command, outcome), (source, _)) in self.report.outcomes.iter().zip(commands) {
                let r = CommandRecord {
                    t_s: t,
                    source: source.to_string(),
                    command: command.clone(),
                    outcome: outcome.clone(),
                };
                s.send(s.channels.commands, t, SessionMessage::Command(Box::new(r)));
            }
            for e in &self.report.events {
                s.send(s.channels.events, t, SessionMessage::Event(e.clone()));
            }
        }
        Ok(TickResult { telemetry: tel, outputs: out })
    }

    /// Events and outcomes of the last tick.
    pub fn last_report(&self) -> &TickReport {
        &self.report
    }
}
