//! The link's shared state: command authority, the command history and each command's ack
//! lifecycle (received → accepted/rejected → completed/failed), the latest telemetry for hellos,
//! and the link-loss watchdog.

use super::LinkConfig;
use super::control_loop::LoopReport;
use crate::fsw::commands::Incoming;
use shared::mode::{Command, CommandOutcome, Event, EventKind, Mode};
use shared::protocol::{AckStatus, HistoryEntry, PlatformSummary, ServerMessage};
use shared::telemetry::{SequencePhase, Telemetry};
use std::collections::{HashMap, VecDeque};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Instant, SystemTime, UNIX_EPOCH};
use tokio::sync::{broadcast, mpsc};

/// When an accepted command counts as done.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Completion {
    Now,
    /// The mode is reached (RW and MOI identification: with the gimbals locked).
    Mode {
        mode: Mode,
        locked: bool,
    },
    /// At rig time `t_s`, if the mode is still active.
    At {
        t_s: f64,
    },
}

#[derive(Debug, Clone)]
struct Pending {
    client: u64,
    id: u64,
    rule: Completion,
    deadline_t_s: f64,
    /// Rig time of the tick that accepted it: frames older than that say nothing about it.
    accepted_t_s: f64,
}

struct State {
    latest: Option<Arc<Telemetry>>,
    authority: Option<(u64, String)>,
    /// The last `max_history_entries` commands, oldest first; their numbers (`seq`) run on by
    /// one, so a command's entry is found by its distance from the first (the whole record is
    /// the session's `/commands`).
    history: VecDeque<HistoryEntry>,
    next_seq: u64,
    pending: HashMap<u64, Pending>,
    clients: HashMap<u64, mpsc::Sender<ServerMessage>>,
    last_operator_contact: Instant,
    watchdog_fired: bool,
    /// Why the rig is not flying, while it is not (from the loop's rig events).
    rig_note: Option<String>,
}

impl State {
    /// The history entry of command `seq`, if it is still kept.
    fn entry_mut(&mut self, seq: u64) -> Option<&mut HistoryEntry> {
        let first = self.history.front()?.seq;
        let i = usize::try_from(seq.checked_sub(first)?).ok()?;
        self.history.get_mut(i)
    }
}

pub struct Hub {
    pub cfg: LinkConfig,
    pub token: String,
    pub session_id: String,
    pub summary: PlatformSummary,
    pub sessions_dir: PathBuf,
    /// Diagnosis reports (default: `reports` inside the sessions folder).
    pub reports_dir: PathBuf,
    /// File name of the session being recorded now.
    pub live_session: String,
    pub telemetry: broadcast::Sender<Arc<Telemetry>>,
    /// Session indexes shared by replays and range queries.
    pub indexes: super::replay::IndexCache,
    /// Events and authority changes, to every client.
    pub broadcast: broadcast::Sender<ServerMessage>,
    /// Diagnose and Apply over the link, and the shadow's model.
    pub diagnoses: Arc<super::diagnose::Diagnoses>,
    /// The shadow's settings, when this platform runs one: a replayed session recorded without a
    /// shadow gets one recomputed with the shadow's model now.
    pub shadow_config: Option<crate::shadow::ShadowConfig>,
    /// Turns true when the platform stops: each connection sends a Close (1001, going away)
    /// saying why, instead of the socket being reset under the ground station.
    pub stopping: tokio::sync::watch::Sender<Option<String>>,
    commands: std::sync::mpsc::SyncSender<Incoming>,
    next_client: AtomicU64,
    state: Mutex<State>,
}

impl Hub {
    /// What a replay needs to recompute a shadow: the shadow's model now and its settings.
    pub fn recompute_setup(&self) -> Option<crate::shadow::recompute::RecomputeSetup> {
        let config = self.shadow_config.clone()?;
        let m = self.diagnoses.model_file()?;
        Some(crate::shadow::recompute::RecomputeSetup {
            model: crate::diagnosis::library::ModelSpec::from_rig(m.rig),
            name: m.name,
            config,
            period_s: self.summary.period_s,
        })
    }
}

fn unix_ms() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_millis() as u64).unwrap_or(0)
}

impl Hub {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        cfg: LinkConfig,
        token: String,
        session_id: String,
        summary: PlatformSummary,
        sessions_dir: PathBuf,
        live_session: String,
        telemetry: broadcast::Sender<Arc<Telemetry>>,
        commands: std::sync::mpsc::SyncSender<Incoming>,
    ) -> Hub {
        let (broadcast, _) = broadcast::channel(1024);
        Hub {
            cfg,
            token,
            session_id,
            summary,
            reports_dir: sessions_dir.join("reports"),
            sessions_dir,
            live_session,
            telemetry,
            indexes: super::replay::IndexCache::default(),
            broadcast,
            diagnoses: Arc::new(super::diagnose::Diagnoses::default()),
            shadow_config: None,
            stopping: tokio::sync::watch::Sender::new(None),
            commands,
            next_client: AtomicU64::new(1),
            state: Mutex::new(State {
                latest: None,
                authority: None,
                history: VecDeque::new(),
                next_seq: 1,
                pending: HashMap::new(),
                clients: HashMap::new(),
                last_operator_contact: Instant::now(),
                watchdog_fired: false,
                rig_note: None,
            }),
        }
    }

    /// The platform's summary for a hello now: the rig's description, and why it is not
    /// flying while it is not (so a ground station that connects later is told too).
    pub fn summary_now(&self) -> PlatformSummary {
        let mut s = self.summary.clone();
        if let Some(note) = &self.state().rig_note {
            s.hardware = format!("{} ({note})", s.hardware);
        }
        s
    }

    fn state(&self) -> MutexGuard<'_, State> {
        // A panic while holding the lock must not take the link down with it.
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Connections open now.
    pub fn client_count(&self) -> usize {
        self.state().clients.len()
    }

    pub fn register(&self, tx: mpsc::Sender<ServerMessage>) -> u64 {
        let id = self.next_client.fetch_add(1, Ordering::Relaxed);
        self.state().clients.insert(id, tx);
        id
    }

    /// A client left: it no longer holds authority (the watchdog keeps counting from its last
    /// message).
    pub fn unregister(&self, client: u64) {
        let released = {
            let mut s = self.state();
            s.clients.remove(&client);
            if s.authority.as_ref().is_some_and(|(c, _)| *c == client) {
                s.authority = None;
                true
            } else {
                false
            }
        };
        if released {
            let _ = self.broadcast.send(ServerMessage::Authority { holder: None });
        }
    }

    pub fn latest(&self) -> Option<Arc<Telemetry>> {
        self.state().latest.clone()
    }

    pub fn authority(&self) -> Option<String> {
        self.state().authority.as_ref().map(|(_, n)| n.clone())
    }

    pub fn holds_authority(&self, client: u64) -> bool {
        self.state().authority.as_ref().is_some_and(|(c, _)| *c == client)
    }

    /// A message from `client`: if it holds authority, the watchdog restarts.
    pub fn contact(&self, client: u64) {
        let mut s = self.state();
        if s.authority.as_ref().is_some_and(|(c, _)| *c == client) {
            s.last_operator_contact = Instant::now();
            s.watchdog_fired = false;
        }
    }

    /// Gives authority to `client` if free (or `take_over`); returns the new holder or why not.
    pub fn request_authority(&self, client: u64, name: &str, take_over: bool) -> Result<(), String> {
        let previous = {
            let mut s = self.state();
            match &s.authority {
                Some((c, _)) if *c == client => return Ok(()),
                Some((_, holder)) if !take_over => {
                    return Err(format!(
                        "command authority is held by {holder}; send request_authority with take_over: true to take it"
                    ));
                }
                _ => {}
            }
            let previous = s.authority.replace((client, name.to_string()));
            s.last_operator_contact = Instant::now();
            s.watchdog_fired = false;
            previous
        };
        let msg = match previous {
            Some((_, p)) => format!("{name} took command authority from {p}"),
            None => format!("{name} holds command authority"),
        };
        self.event(EventKind::Info, msg);
        let _ = self.broadcast.send(ServerMessage::Authority { holder: Some(name.to_string()) });
        Ok(())
    }

    pub fn release_authority(&self, client: u64) -> Result<(), String> {
        {
            let mut s = self.state();
            if s.authority.as_ref().is_none_or(|(c, _)| *c != client) {
                return Err("you do not hold command authority".into());
            }
            s.authority = None;
        }
        let _ = self.broadcast.send(ServerMessage::Authority { holder: None });
        Ok(())
    }

    /// Tells every client of a link event (not recorded: the session has the loop's own).
    pub fn event(&self, kind: EventKind, message: String) {
        let t_s = self.latest().map_or(0.0, |t| t.t_s);
        let _ = self.broadcast.send(ServerMessage::Event { event: Event { t_s, kind, message } });
    }

    pub fn history(&self) -> Vec<HistoryEntry> {
        self.state().history.iter().cloned().collect()
    }

    /// Hands a command to the flight software: history entry, `received` ack. `Err` (nothing
    /// queued) if the loop's queue is full.
    pub fn submit(&self, client: u64, who: &str, id: u64, command: Command) -> Result<(), String> {
        let mut s = self.state();
        let seq = s.next_seq;
        let t_s = s.latest.as_ref().map_or(0.0, |t| t.t_s);
        let lc = Incoming { seq, source: who.to_string(), command: command.clone() };
        self.commands.try_send(lc).map_err(|_| "the flight software's command queue is full; try again".to_string())?;
        s.next_seq += 1;
        let entry = HistoryEntry {
            seq,
            id,
            who: who.to_string(),
            received_unix_ms: unix_ms(),
            t_s,
            command: command.clone(),
            status: AckStatus::Received,
            reason: None,
        };
        s.history.push_back(entry);
        while s.history.len() > self.cfg.max_history_entries {
            s.history.pop_front();
        }
        let rule = match command {
            Command::SetMode { mode, .. } => Completion::Mode { mode, locked: matches!(mode, Mode::Rw | Mode::MoiId) },
            Command::ThrusterPulse { duration_s, .. } => Completion::At { t_s: t_s + duration_s },
            Command::Excitation { duration_s, .. } => Completion::At { t_s: t_s + duration_s },
            _ => Completion::Now,
        };
        s.pending.insert(
            seq,
            Pending {
                client,
                id,
                rule,
                deadline_t_s: t_s + self.cfg.completion_timeout_s,
                accepted_t_s: f64::INFINITY,
            },
        );
        if let Some(tx) = s.clients.get(&client) {
            let _ = tx.try_send(ServerMessage::Ack { id, status: AckStatus::Received, reason: None });
        }
        Ok(())
    }

    fn ack(s: &mut State, seq: u64, status: AckStatus, reason: Option<String>) {
        let Some(p) = s.pending.get(&seq).cloned() else { return };
        if let Some(e) = s.entry_mut(seq) {
            e.status = status;
            e.reason = reason.clone();
        }
        if let Some(tx) = s.clients.get(&p.client) {
            let _ = tx.try_send(ServerMessage::Ack { id: p.id, status, reason });
        }
        if matches!(status, AckStatus::Rejected | AckStatus::Completed | AckStatus::Failed) {
            s.pending.remove(&seq);
        }
    }

    /// Outcomes and events of one tick.
    pub fn on_report(&self, r: LoopReport) {
        {
            let mut s = self.state();
            for (seq, outcome) in r.outcomes {
                match outcome {
                    CommandOutcome::Accepted => {
                        if let Some(p) = s.pending.get_mut(&seq) {
                            p.accepted_t_s = r.t_s;
                        }
                        Self::ack(&mut s, seq, AckStatus::Accepted, None);
                        if s.pending.get(&seq).is_some_and(|p| p.rule == Completion::Now) {
                            Self::ack(&mut s, seq, AckStatus::Completed, None);
                        }
                    }
                    CommandOutcome::Rejected { reason } => Self::ack(&mut s, seq, AckStatus::Rejected, Some(reason)),
                }
            }
        }
        for e in r.events {
            if let Some(i) = e.message.find("rig lost: ") {
                self.state().rig_note = Some(e.message[i..].to_string());
            } else if let Some(why) = e.message.strip_prefix("rig still lost: ") {
                self.state().rig_note = Some(format!("rig lost: {why}"));
            } else if e.message.starts_with("rig back") || e.message.starts_with("rig connected") {
                self.state().rig_note = None;
            }
            let _ = self.broadcast.send(ServerMessage::Event { event: e });
        }
    }

    /// Every telemetry frame: latest, completions, watchdog. Returns a watchdog command to send.
    pub fn on_telemetry(&self, t: Arc<Telemetry>) {
        let mut s = self.state();
        s.latest = Some(t.clone());
        let accepted: Vec<u64> = s
            .pending
            .iter()
            // Accepted by the flight software, not yet completed or failed.
            .filter(|(_, p)| p.accepted_t_s.is_finite())
            .map(|(seq, _)| *seq)
            .collect();
        for seq in accepted {
            let Some(p) = s.pending.get(&seq).cloned() else { continue };
            // The report and the telemetry of one tick travel separately: a frame from before
            // the command took effect must not fail it ("mode left") on its way.
            if t.t_s + 1e-9 < p.accepted_t_s {
                continue;
            }
            let done = match p.rule {
                Completion::Now => Some(Ok(())),
                Completion::Mode { mode, locked } => {
                    // A sequence towards the mode (spin-up, gimbal slew, spin-down) is the
                    // mode coming about: it flies another mode meanwhile (RW while the wheels
                    // spin up for CMG) and may take longer than the completion timeout.
                    // A momentum dump inside the sequence (the trim after a spin-up) reports the
                    // mode it flies as its target, not the sequence's: it counts as on the way.
                    let sequencing = match t.sequence.phase {
                        SequencePhase::None => false,
                        SequencePhase::MomentumDump => true,
                        _ => t.sequence.target == Some(mode),
                    };
                    if sequencing {
                        let left = t.sequence.time_left_s.max(0.0);
                        let until = t.t_s + left + self.cfg.completion_timeout_s;
                        if let Some(p) = s.pending.get_mut(&seq) {
                            p.deadline_t_s = p.deadline_t_s.max(until);
                        }
                        None
                    } else if t.mode == mode && (!locked || t.commands.gimbal_lock.iter().all(|l| *l)) {
                        Some(Ok(()))
                    } else if t.mode != mode {
                        Some(Err(format!("mode left for {} before completion", t.mode.name())))
                    } else {
                        None
                    }
                }
                Completion::At { t_s } => {
                    if !t.mode.is_active() {
                        Some(Err(format!("mode went to {} before the end", t.mode.name())))
                    } else if t.t_s >= t_s {
                        Some(Ok(()))
                    } else {
                        None
                    }
                }
            };
            let deadline = s.pending.get(&seq).map_or(p.deadline_t_s, |p| p.deadline_t_s);
            let done = match done {
                None if t.t_s > deadline => {
                    Some(Err(format!("not completed within {} s", self.cfg.completion_timeout_s)))
                }
                d => d,
            };
            match done {
                Some(Ok(())) => Self::ack(&mut s, seq, AckStatus::Completed, None),
                Some(Err(why)) => Self::ack(&mut s, seq, AckStatus::Failed, Some(why)),
                None => {}
            }
        }
        let lost = s.last_operator_contact.elapsed().as_secs_f64();
        if t.mode.is_active() && !s.watchdog_fired && lost > self.cfg.watchdog_s {
            s.watchdog_fired = true;
            let holder = s.authority.as_ref().map(|(_, n)| n.clone());
            drop(s);
            let why = match holder {
                Some(h) => format!(
                    "link-loss watchdog: no message from the operator {h} for {lost:.1} s in {} mode; going safe",
                    t.mode.name()
                ),
                None => format!(
                    "link-loss watchdog: no operator holds command authority for {lost:.1} s in {} mode; going safe",
                    t.mode.name()
                ),
            };
            let _ = self.commands.try_send(Incoming { seq: 0, source: "watchdog".into(), command: Command::Safe });
            self.event(EventKind::InterlockTrip, why);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The link keeps the newest `max_history_entries` commands, and an ack still reaches the
    /// entry of a kept one (found by its number).
    #[test]
    fn the_history_keeps_the_newest_commands_and_acks_them() {
        let mut cfg = LinkConfig::parse(LinkConfig::DEFAULT_TOML).expect("link.toml");
        cfg.max_history_entries = 10;
        let (tel, _) = broadcast::channel(4);
        let (tx, rx) = std::sync::mpsc::sync_channel(1000);
        let summary = PlatformSummary {
            period_s: 0.005,
            hardware: "test".into(),
            modes: Mode::ALL.to_vec(),
            tilt_limit_deg: 25.0,
            tilt_trip_deg: 25.0,
            recover_rearm_deg: 20.0,
            gimbal_lock_angle_deg: 90.0,
            lamp_direction_inertial: [1.0, 0.0, 0.0],
        };
        let hub = Hub::new(cfg, "t".repeat(16), "s".into(), summary, std::env::temp_dir(), "live.mcap".into(), tel, tx);
        for id in 0..25 {
            hub.submit(1, "tester", id, Command::Safe).expect("queued");
        }
        let last = rx.try_iter().last().expect("commands reached the loop").seq;
        hub.on_report(LoopReport { t_s: 0.1, outcomes: vec![(last, CommandOutcome::Accepted)], events: vec![] });
        let h = hub.history();
        println!("kept {} of 25: ids {:?}", h.len(), h.iter().map(|e| e.id).collect::<Vec<_>>());
        assert_eq!(h.len(), 10);
        assert_eq!((h[0].id, h[9].id), (15, 24));
        assert_eq!(h[9].status, AckStatus::Completed);
    }
}
