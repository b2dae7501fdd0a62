//! The 200 Hz executive: one tick = read → flight software → write → telemetry frame → recorder.
//! It runs the tick as fast as possible (batch runs, tests) or against the wall clock (served
//! runs), counting overruns and period jitter. Recording goes through the session recorder's
//! queue; in real time the loop never waits on it (a full queue drops and counts), in batch it
//! waits, so a batch session is always complete.

pub mod batch;
pub mod experiment;
pub mod rerun;

use crate::fsw::commands::Incoming;
use crate::fsw::flight_software::{FlightSoftware, TickReport};
use crate::hardware::{Hardware, HardwareError, RawInputs, RawOutputs};
use crate::session::schema::{Channels, CommandRecord, SessionMessage};
use crate::session::{ChannelId, Payload, Record, RecordSender};
use shared::mode::{Event, Mode};
use shared::telemetry::{LoopTiming, RigState, Telemetry, TruthFrame};

/// Where a tick's records go.
pub struct SessionSink {
    pub sender: RecordSender<SessionMessage>,
    pub channels: Channels,
    /// Batch: wait for room in the queue (complete sessions); real time: never wait.
    pub blocking: bool,
    /// `/telemetry` and `/truth` every this many ticks (`recorder.derived_every_ticks`).
    pub derived_every: u64,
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

/// The rig link as the executive sees it (serve): up, or down with the reason and the tick of
/// the next attempt to reopen it.
#[derive(Debug, Clone, PartialEq)]
enum Link {
    Up,
    /// `reopen`: the rig is lost and must be opened again; else only the tick failed.
    Down {
        why: String,
        retry_at_tick: u64,
        reopen: bool,
    },
}

/// The executive: the flight software, its hardware, and the session sink.
pub struct Executive<H: Hardware> {
    pub hw: H,
    pub fsw: FlightSoftware,
    pub sink: Option<SessionSink>,
    report: TickReport,
    ticks: u64,
    link: Link,
    times_lost: u64,
    /// Rig time of the last sample [s] (a tick without the rig carries on from it).
    t_s: f64,
    /// Ticks between attempts to reopen a lost rig.
    reopen_every: u64,
    /// Events of the link (lost, back) for the next tick's report.
    pending_events: Vec<Event>,
    /// Added to the rig's sample times so the platform's clock runs on monotonic across a rig
    /// that restarted with its own clock at 0 [s].
    t_offset_s: f64,
    /// The next sample after a reconnection sets `t_offset_s`.
    rebase: bool,
}

/// What one tick returns to its caller.
pub struct TickResult {
    pub telemetry: Telemetry,
    pub outputs: RawOutputs,
}

impl<H: Hardware> Executive<H> {
    pub fn new(hw: H, fsw: FlightSoftware, sink: Option<SessionSink>) -> Executive<H> {
        Executive {
            hw,
            fsw,
            sink,
            report: TickReport::default(),
            ticks: 0,
            link: Link::Up,
            times_lost: 0,
            t_s: 0.0,
            reopen_every: 200,
            pending_events: Vec::new(),
            t_offset_s: 0.0,
            rebase: false,
        }
    }

    /// Reopens a lost rig every `every_s` of ticks (serve).
    pub fn with_reopen_interval(mut self, every_s: f64) -> Executive<H> {
        self.reopen_every = ((every_s / self.hw.period_s()).round() as u64).max(1);
        self
    }

    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// Whether the rig answers now, and if not why.
    pub fn rig_lost(&self) -> Option<&str> {
        match &self.link {
            Link::Up => None,
            Link::Down { why, .. } => Some(why),
        }
    }

    /// Opens and activates the rig (its outputs safe before the first write). A rig that is
    /// not there does not stop a served platform: it starts lost and is tried again.
    pub fn start(&mut self) -> Result<(), HardwareError> {
        let r = self.hw.open().and_then(|()| self.hw.activate());
        match &r {
            Ok(()) => self.pending_events.push(Event {
                t_s: 0.0,
                kind: shared::mode::EventKind::Info,
                message: format!("rig connected: {}", self.hw.describe()),
            }),
            Err(e) => {
                let why = e.to_string();
                let ev = self.fsw.rig_lost(0.0, &why);
                self.pending_events.push(ev);
                self.link = Link::Down { why, retry_at_tick: self.reopen_every, reopen: true };
            }
        }
        r
    }

    /// Outputs safe and the rig let go (exit, SIGTERM, the end of a run).
    pub fn stop(&mut self) {
        self.hw.close();
    }

    /// One tick with the operators' `commands` (each numbered, with who sent it), `timing` of
    /// the previous tick. Their answers, in their order, are in [`Self::last_report`]. A driver
    /// error ends the tick (batch runs and replays stop on it; `serve` uses
    /// [`Self::tick_supervised`]).
    pub fn tick(
        &mut self,
        commands: impl IntoIterator<Item = Incoming>,
        timing: LoopTiming,
    ) -> Result<TickResult, HardwareError> {
        let raw = self.hw.read()?;
        let truth = self.hw.truth();
        self.report.events.clear();
        self.report.outcomes.clear();
        let (out, tel) = self.fsw.tick(&raw, commands, timing, &mut self.report);
        // Safe is safe outputs, whatever a law left in the commands.
        let out = if self.fsw.mode() == Mode::Safe { RawOutputs::safe() } else { out };
        self.hw.write(&out)?;
        let tel = self.finish(Some((&raw, &out)), tel, truth);
        Ok(TickResult { telemetry: tel, outputs: out })
    }

    /// One tick that never fails: a lost rig (or one that fails a tick) sends the flight
    /// software to Safe with an alert, the outputs safe; ticks go on without it (telemetry marked
    /// lost, commands refused) and the rig is reopened every `reopen_interval`; when it answers,
    /// the platform flies it in Safe until the operator commands a mode.
    pub fn tick_supervised(&mut self, commands: &mut Vec<Incoming>, timing: LoopTiming) -> TickResult {
        if let Link::Down { retry_at_tick, reopen, why } = &self.link
            && self.ticks >= *retry_at_tick
        {
            if !reopen {
                // Only a tick failed: read again (the mode stays Safe).
                self.link = Link::Up;
            } else {
                let before = why.clone();
                match self.hw.open().and_then(|()| self.hw.activate()) {
                    Ok(()) => {
                        self.link = Link::Up;
                        self.rebase = true;
                        let e = self.fsw.rig_back(self.t_s, &self.hw.describe().to_string());
                        self.pending_events.push(e);
                    }
                    Err(e) => {
                        let why = e.to_string();
                        if why != before {
                            self.pending_events.push(Event {
                                t_s: self.t_s,
                                kind: shared::mode::EventKind::Info,
                                message: format!("rig still lost: {why}"),
                            });
                        }
                        self.link = Link::Down { why, retry_at_tick: self.ticks + self.reopen_every, reopen: true };
                    }
                }
            }
        }
        if self.link == Link::Up {
            match self.hw.read() {
                Ok(mut raw) => {
                    if self.rebase {
                        // A rig that comes back may have restarted its clock: the session's
                        // time axis and the flight software's clock carry on from the last tick.
                        self.t_offset_s = self.t_s + self.hw.period_s() - raw.t_s;
                        self.rebase = false;
                    }
                    raw.t_s += self.t_offset_s;
                    let truth = self.hw.truth();
                    self.report.events.clear();
                    self.report.outcomes.clear();
                    self.report.events.append(&mut self.pending_events);
                    let (out, tel) = self.fsw.tick(&raw, commands.drain(..), timing, &mut self.report);
                    let out = if self.fsw.mode() == Mode::Safe { RawOutputs::safe() } else { out };
                    let written = self.hw.write(&out);
                    let tel = self.finish(Some((&raw, &out)), tel, truth);
                    if let Err(e) = written {
                        self.lose(e);
                    }
                    return TickResult { telemetry: tel, outputs: out };
                }
                Err(e) => self.lose(e),
            }
        }
        let why = self.rig_lost().unwrap_or("the rig failed").to_string();
        self.report.events.clear();
        self.report.outcomes.clear();
        self.report.events.append(&mut self.pending_events);
        self.t_s += self.hw.period_s();
        let tel = self.fsw.tick_without_rig(self.t_s, &why, commands.drain(..), timing, &mut self.report);
        let tel = self.finish(None, tel, None);
        TickResult { telemetry: tel, outputs: RawOutputs::safe() }
    }

    /// The rig failed: outputs safe (best effort), the flight software to Safe with the reason.
    fn lose(&mut self, e: HardwareError) {
        let _ = self.hw.safe();
        let why = e.to_string();
        let retry_at_tick = if e.is_retryable() { self.ticks + 1 } else { self.ticks + self.reopen_every };
        if !e.is_retryable() {
            self.hw.close();
        }
        if self.link == Link::Up {
            self.times_lost += 1;
            let ev = self.fsw.rig_lost(self.t_s, &why);
            self.pending_events.push(ev);
        }
        self.link = Link::Down { why, retry_at_tick, reopen: !e.is_retryable() };
    }

    /// The frame's rig health, the tick counted, the records sent.
    fn finish(
        &mut self,
        io: Option<(&RawInputs, &RawOutputs)>,
        mut tel: Telemetry,
        truth: Option<TruthFrame>,
    ) -> Telemetry {
        tel.truth = truth;
        tel.rig = self.hw.health();
        tel.rig.state = if self.link == Link::Up { RigState::Connected } else { RigState::Lost };
        tel.rig.times_lost = self.times_lost;
        if let Some((raw, _)) = io {
            self.t_s = raw.t_s;
        }
        let tick = self.ticks;
        self.ticks += 1;
        if let Some(s) = &self.sink {
            let t = tel.t_s;
            if let Some((raw, out)) = io {
                s.send(s.channels.raw_inputs, t, SessionMessage::RawInputs(*raw));
                s.send(s.channels.raw_outputs, t, SessionMessage::RawOutputs(*out));
            }
            if tick.is_multiple_of(s.derived_every.max(1)) {
                // The truth has its own channel: not twice in the file.
                s.send(s.channels.telemetry, t, SessionMessage::Telemetry(Box::new(Telemetry { truth: None, ..tel })));
                if let Some(tr) = truth {
                    s.send(s.channels.truth, t, SessionMessage::Truth(tr));
                }
            }
            for a in &self.report.outcomes {
                let r = CommandRecord {
                    t_s: t,
                    source: a.source.clone(),
                    command: a.command.clone(),
                    outcome: a.outcome.clone(),
                };
                s.send(s.channels.commands, t, SessionMessage::Command(Box::new(r)));
            }
            for e in &self.report.events {
                s.send(s.channels.events, t, SessionMessage::Event(e.clone()));
            }
        }
        tel
    }

    /// Events and outcomes of the last tick.
    pub fn last_report(&self) -> &TickReport {
        &self.report
    }
}
