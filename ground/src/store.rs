//! What the ground station knows: the platform's hello, the latest telemetry, bounded plot
//! series, events, the command history and acks, sessions and the replay state. Updated from
//! server messages only; memory stays bounded in long sessions.
//!
//! Live and replay are kept apart: `latest` and `series` are always the live rig's (the platform
//! keeps sending live telemetry while this client replays), `latest_replay` and `replay_series`
//! the recording's. A live mode change or interlock trip while replaying raises an [`Alert`].
//! After a seek, the replay series are refilled around the new position from `range` replies
//! (see [`Store::begin_seek`]), never joined across the jump.

use shared::mode::{Event, EventKind, Mode};
use shared::protocol::{
    AckStatus, Bucket, HistoryEntry, PlatformSummary, ReportEntry, Role, ServerMessage, SessionEntry,
};
use shared::shadow::{N_GROUPS, ShadowFrame};
use shared::telemetry::Telemetry;
use std::collections::{BTreeMap, VecDeque};

/// Most points kept per plot series; older ones are dropped (at 20 Hz: 10 minutes).
pub const MAX_POINTS: usize = 12_000;
/// Most events kept.
pub const MAX_EVENTS: usize = 500;

/// The plotted channels (the paper's Figs 18–21 and more).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Channel {
    /// φ, θ, ψ [deg].
    Euler(usize),
    /// p, q, r [deg/s].
    Rate(usize),
    /// Ω1–4 [rpm].
    WheelSpeed(usize),
    /// γ1–4 [deg].
    Gimbal(usize),
    /// Wheel torque commands [mN m].
    WheelTorque(usize),
    /// Gimbal rate commands [deg/s].
    GimbalRateCmd(usize),
    /// Ω̇_c [rad/s²] (Fig. 21).
    WheelAccelCmd(usize),
    /// MOI estimate X[i].
    Moi(usize),
    /// Regressor condition number (Fig. 17).
    Condition,
    /// Tilt [deg].
    Tilt,
}

impl Channel {
    /// The plot legend's name. Only characters egui's default fonts have (no combining dot
    /// above for the time derivatives: it would draw as a missing glyph).
    pub fn label(&self) -> String {
        match self {
            Channel::Euler(i) => ["φ [deg]", "θ [deg]", "ψ [deg]"][*i].to_string(),
            Channel::Rate(i) => ["p [deg/s]", "q [deg/s]", "r [deg/s]"][*i].to_string(),
            Channel::WheelSpeed(i) => format!("Ω{} [rpm]", i + 1),
            Channel::Gimbal(i) => format!("γ{} [deg]", i + 1),
            Channel::WheelTorque(i) => format!("u{} [mN m]", i + 1),
            Channel::GimbalRateCmd(i) => format!("dγc{}/dt [deg/s]", i + 1),
            Channel::WheelAccelCmd(i) => format!("dΩc{}/dt [rad/s²]", i + 1),
            Channel::Moi(i) => ["Ix", "Ixy", "Ixz", "Iy", "Iyz", "Iz", "mg rx", "mg ry", "mg rz"][*i].to_string(),
            Channel::Condition => "condition number".to_string(),
            Channel::Tilt => "tilt [deg]".to_string(),
        }
    }

    fn value(&self, t: &Telemetry) -> Option<f64> {
        let d = 180.0 / std::f64::consts::PI;
        Some(match self {
            Channel::Euler(i) => t.attitude.euler_rad[*i] * d,
            Channel::Rate(i) => t.attitude.omega_rad_s[*i] * d,
            Channel::WheelSpeed(i) => t.wheel_speed_rad_s[*i] * 30.0 / std::f64::consts::PI,
            Channel::Gimbal(i) => t.gamma_rad[*i] * d,
            Channel::WheelTorque(i) => t.commands.wheel_torque_n_m[*i] * 1e3,
            Channel::GimbalRateCmd(i) => t.commands.gimbal_rate_rad_s[*i] * d,
            Channel::WheelAccelCmd(i) => t.commands.wheel_accel_rad_s2[*i],
            Channel::Moi(i) => {
                if !t.moi.running && t.moi.samples == 0 {
                    return None;
                }
                t.moi.x[*i]
            }
            Channel::Condition => t.moi.condition_number?,
            Channel::Tilt => t.health.tilt_rad * d,
        })
    }

    /// The telemetry field this channel plots, as a `range_query` path, and the factor from the
    /// field's unit to the plotted one.
    pub fn field(&self) -> (String, f64) {
        let d = 180.0 / std::f64::consts::PI;
        match self {
            Channel::Euler(i) => (format!("attitude.euler_rad.{i}"), d),
            Channel::Rate(i) => (format!("attitude.omega_rad_s.{i}"), d),
            Channel::WheelSpeed(i) => (format!("wheel_speed_rad_s.{i}"), 30.0 / std::f64::consts::PI),
            Channel::Gimbal(i) => (format!("gamma_rad.{i}"), d),
            Channel::WheelTorque(i) => (format!("commands.wheel_torque_n_m.{i}"), 1e3),
            Channel::GimbalRateCmd(i) => (format!("commands.gimbal_rate_rad_s.{i}"), d),
            Channel::WheelAccelCmd(i) => (format!("commands.wheel_accel_rad_s2.{i}"), 1.0),
            Channel::Moi(i) => (format!("moi.x.{i}"), 1.0),
            Channel::Condition => ("moi.condition_number".to_string(), 1.0),
            Channel::Tilt => ("health.tilt_rad".to_string(), d),
        }
    }

    /// The plotted channel showing shadow channel `c` ([`shared::channels::CHANNELS`]), if one
    /// does: the model's gyro over the rates, its DMU angles over the attitude.
    pub fn of_shadow(c: usize) -> Option<Channel> {
        use shared::channels::{ATT, GAMMA, GAMMA_DOT, GYRO, WHEEL};
        match c {
            _ if c < ATT => Some(Channel::Rate(c - GYRO)),
            _ if c < WHEEL => Some(Channel::Euler(c - ATT)),
            _ if c < GAMMA => Some(Channel::WheelSpeed(c - WHEEL)),
            _ if c < GAMMA_DOT => Some(Channel::Gimbal(c - GAMMA)),
            _ => None,
        }
    }

    /// The channel plotting `field` (a `range` reply's), if any.
    pub fn from_field(field: &str) -> Option<Channel> {
        Channel::all().into_iter().find(|c| c.field().0 == field)
    }

    pub fn all() -> Vec<Channel> {
        let mut v = Vec::new();
        for i in 0..3 {
            v.push(Channel::Euler(i));
        }
        for i in 0..3 {
            v.push(Channel::Rate(i));
        }
        for i in 0..4 {
            v.extend([
                Channel::WheelSpeed(i),
                Channel::Gimbal(i),
                Channel::WheelTorque(i),
                Channel::GimbalRateCmd(i),
                Channel::WheelAccelCmd(i),
            ]);
        }
        for i in 0..9 {
            v.push(Channel::Moi(i));
        }
        v.extend([Channel::Condition, Channel::Tilt]);
        v
    }
}

/// The status of one command this client sent.
#[derive(Debug, Clone, PartialEq)]
pub struct SentCommand {
    pub id: u64,
    pub what: String,
    pub status: AckStatus,
    pub reason: Option<String>,
}

/// The replay this client has open, as the platform last said.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayInfo {
    pub session: String,
    pub playing: bool,
    pub speed: f64,
    /// Position [s from the session's start]: that of the last frame sent while playing.
    pub t_s: f64,
    pub duration_s: f64,
}

/// Something on the live rig the operator must see while looking at a replay.
#[derive(Debug, Clone, PartialEq)]
pub struct Alert {
    /// Live rig time [s].
    pub t_s: f64,
    pub text: String,
}

/// A range query sent after a seek: its answers refill the replay series over `t0_s..t1_s`.
#[derive(Debug, Clone, PartialEq)]
pub struct RangeRequest {
    pub session: String,
    pub t0_s: f64,
    pub t1_s: f64,
    pub buckets: u32,
    pub channels: Vec<Channel>,
}

/// Most alerts kept.
pub const MAX_ALERTS: usize = 50;

#[derive(Debug, Default)]
pub struct Store {
    pub platform: Option<PlatformSummary>,
    pub session_id: Option<String>,
    pub client: Option<String>,
    pub role: Option<Role>,
    pub authority: Option<String>,
    pub latest: Option<Telemetry>,
    /// Live series, (t [s], value), bounded by [`MAX_POINTS`].
    pub series: BTreeMap<Channel, VecDeque<[f64; 2]>>,
    /// Replay series (filled while a replay plays), bounded the same way.
    pub replay_series: BTreeMap<Channel, VecDeque<[f64; 2]>>,
    pub replaying: bool,
    pub replay: Option<ReplayInfo>,
    /// The recorded frame the replay views show (`None` until the first one arrives: the views
    /// then say so, and never show a live frame instead).
    pub latest_replay: Option<Telemetry>,
    /// The range query answering the last seek, while its replies are awaited.
    pub range_request: Option<RangeRequest>,
    /// Live events the operator has not acknowledged yet (raised while replaying).
    pub alerts: Vec<Alert>,
    /// The live mode and interlock flags when last looked at, to notice changes.
    live_mode_seen: Option<Mode>,
    pub events: VecDeque<Event>,
    pub history: Vec<HistoryEntry>,
    pub sent: Vec<SentCommand>,
    pub sessions: Vec<SessionEntry>,
    /// Diagnosis reports the platform serves.
    pub reports: Vec<ReportEntry>,
    pub ranges: BTreeMap<String, Vec<Bucket>>,
    /// The last error the platform answered.
    pub last_error: Option<String>,
    /// Frames the platform said this client missed.
    pub dropped_frames: u64,
    pub frames: u64,
    /// The last diagnosis the platform ran or runs (`diagnose` over the link).
    pub diagnosis: Option<shared::protocol::DiagnosisStatus>,
    /// The shadow model beside the live rig, and the replay's recorded one.
    pub shadow: ShadowView,
    pub replay_shadow: ShadowView,
}

/// What the ground station keeps of the shadow model (docs/shadow.md).
#[derive(Debug, Default)]
pub struct ShadowView {
    pub latest: Option<ShadowFrame>,
    /// The model's predictions in plotted units, per plotted channel, bounded by [`MAX_POINTS`].
    pub predicted: BTreeMap<Channel, VecDeque<[f64; 2]>>,
    /// RMS normalised residual of each channel group of [`shared::channels::GROUPS`] (1 = noise).
    pub residual: [VecDeque<[f64; 2]>; N_GROUPS],
}

impl ShadowView {
    fn push(&mut self, f: ShadowFrame) {
        for s in &f.series {
            // A seek backwards in a replay, or a restarted platform, restarts the series.
            if self.residual[0].back().is_some_and(|p| p[0] > s.t_s) {
                self.clear();
            }
            for (c, v) in s.predicted.iter().enumerate() {
                if let Some(ch) = Channel::of_shadow(c)
                    && v.is_finite()
                {
                    bounded_push(self.predicted.entry(ch).or_default(), [s.t_s, v * ch.field().1]);
                }
            }
            for (g, v) in s.group_rms.iter().enumerate() {
                if v.is_finite() {
                    bounded_push(&mut self.residual[g], [s.t_s, *v]);
                }
            }
        }
        self.latest = Some(f);
    }

    fn clear(&mut self) {
        self.latest = None;
        self.predicted.clear();
        for r in &mut self.residual {
            r.clear();
        }
    }

    /// Points held (the memory bound).
    fn points(&self) -> usize {
        self.predicted.values().map(VecDeque::len).sum::<usize>()
            + self.residual.iter().map(VecDeque::len).sum::<usize>()
    }
}

fn bounded_push(s: &mut VecDeque<[f64; 2]>, p: [f64; 2]) {
    s.push_back(p);
    while s.len() > MAX_POINTS {
        s.pop_front();
    }
}

fn push(series: &mut BTreeMap<Channel, VecDeque<[f64; 2]>>, t: &Telemetry) {
    for ch in Channel::all() {
        if let Some(v) = ch.value(t)
            && v.is_finite()
        {
            let s = series.entry(ch).or_default();
            // A seek backwards in a replay restarts the series.
            if s.back().is_some_and(|p| p[0] > t.t_s) {
                s.clear();
            }
            s.push_back([t.t_s, v]);
            while s.len() > MAX_POINTS {
                s.pop_front();
            }
        }
    }
}

/// Points of a `range` reply in plotted units: each bucket's min and max, at a quarter and three
/// quarters of its span (so a spike in any bucket stays visible).
pub fn range_points(buckets: &[Bucket], scale: f64) -> Vec<[f64; 2]> {
    let mut out = Vec::with_capacity(buckets.len() * 2);
    for b in buckets.iter().filter(|b| b.count > 0 && b.min.is_finite() && b.max.is_finite()) {
        let w = b.t1_s - b.t0_s;
        if b.min == b.max {
            out.push([b.t0_s + 0.5 * w, b.min * scale]);
        } else {
            out.push([b.t0_s + 0.25 * w, b.min * scale]);
            out.push([b.t0_s + 0.75 * w, b.max * scale]);
        }
    }
    out
}

/// Replaces the points of `s` within `t0..=t1` by `points` (in time order), keeping the rest.
fn merge_span(s: &mut VecDeque<[f64; 2]>, t0: f64, t1: f64, points: &[[f64; 2]]) {
    let before: Vec<[f64; 2]> = s.iter().copied().filter(|p| p[0] < t0).collect();
    let after: Vec<[f64; 2]> = s.iter().copied().filter(|p| p[0] > t1).collect();
    s.clear();
    s.extend(before);
    s.extend(points.iter().copied().filter(|p| p[0] >= t0 && p[0] <= t1));
    s.extend(after);
    while s.len() > MAX_POINTS {
        s.pop_front();
    }
}

impl Store {
    /// The frame the views show: the replay's while replaying (`None` until it has come), else
    /// the live one.
    pub fn shown(&self) -> Option<&Telemetry> {
        if self.replaying { self.latest_replay.as_ref() } else { self.latest.as_ref() }
    }

    /// The replay position to show [s from the session's start]: the platform's, which follows
    /// the frames it sends.
    pub fn replay_position(&self) -> Option<f64> {
        self.replay.as_ref().map(|r| r.t_s)
    }

    /// A seek to `t_s` was sent: the replay series are emptied (never a line across the jump)
    /// and the range query that refills them over the window before `t_s` is returned for the
    /// caller to send (`None` without an open replay or channels).
    pub fn begin_seek(&mut self, t_s: f64, window_s: f64, channels: &[Channel]) -> Option<RangeRequest> {
        let r = self.replay.as_mut()?;
        r.t_s = t_s;
        let session = r.session.clone();
        self.replay_series.clear();
        self.replay_shadow.clear();
        if channels.is_empty() {
            self.range_request = None;
            return None;
        }
        // Five buckets a second, a min and a max each: finer than a plot's pixels at 60 s.
        let t0 = (t_s - window_s).max(0.0);
        let t1 = t_s.max(t0 + 0.01);
        let buckets = ((t1 - t0) * 5.0).ceil().clamp(10.0, 2000.0) as u32;
        let req = RangeRequest { session, t0_s: t0, t1_s: t1, buckets, channels: channels.to_vec() };
        self.range_request = Some(req.clone());
        Some(req)
    }

    /// `replay_open` was sent: from now on the replay views show the recording or say they
    /// wait for it, never the live frame.
    pub fn begin_open(&mut self) {
        self.reset_replay(true);
    }

    /// `replay_close` was sent: back to the live views at once (the platform's hello follows).
    pub fn end_replay(&mut self) {
        self.reset_replay(false);
    }

    /// Forgets the replay's state and data; `replaying` says whether the views now wait for one.
    fn reset_replay(&mut self, replaying: bool) {
        self.replaying = replaying;
        self.replay = None;
        self.latest_replay = None;
        self.range_request = None;
        self.replay_series.clear();
        self.replay_shadow.clear();
    }

    /// Acknowledges (clears) the live alerts.
    pub fn acknowledge_alerts(&mut self) {
        self.alerts.clear();
    }

    fn alert(&mut self, t_s: f64, text: String) {
        self.alerts.push(Alert { t_s, text });
        if self.alerts.len() > MAX_ALERTS {
            self.alerts.remove(0);
        }
    }

    pub fn shown_series(&self) -> &BTreeMap<Channel, VecDeque<[f64; 2]>> {
        if self.replaying { &self.replay_series } else { &self.series }
    }

    /// The shadow model of what the views show: the replay's recorded one while replaying.
    pub fn shown_shadow(&self) -> &ShadowView {
        if self.replaying { &self.replay_shadow } else { &self.shadow }
    }

    /// Points held in all series (the memory bound).
    pub fn points(&self) -> usize {
        self.series.values().chain(self.replay_series.values()).map(|s| s.len()).sum::<usize>()
            + self.shadow.points()
            + self.replay_shadow.points()
    }

    /// A new connection: nothing of the old one may be shown as current.
    pub fn reset_link(&mut self) {
        self.role = None;
        self.authority = None;
        self.replaying = false;
        self.replay = None;
        self.latest_replay = None;
        self.range_request = None;
    }

    pub fn note_sent(&mut self, id: u64, what: String) {
        self.sent.push(SentCommand { id, what, status: AckStatus::Received, reason: None });
        if self.sent.len() > MAX_EVENTS {
            self.sent.remove(0);
        }
    }

    pub fn apply(&mut self, m: ServerMessage) {
        match m {
            ServerMessage::Hello { session_id, role, client, platform, authority, latest, .. } => {
                self.session_id = Some(session_id);
                self.role = Some(role);
                self.client = Some(client);
                self.platform = Some(platform);
                self.authority = authority;
                // A hello also ends a replay (after `replay_close`): its state and frames go.
                self.replaying = false;
                self.replay = None;
                self.latest_replay = None;
                self.range_request = None;
                self.replay_series.clear();
                self.replay_shadow.clear();
                if let Some(t) = latest {
                    self.live_mode_seen = Some(t.mode);
                    self.latest = Some(*t);
                }
            }
            ServerMessage::Telemetry { replay, frame } => {
                self.frames += 1;
                if replay {
                    // Frames of a replay this client has closed (still in flight) are not shown.
                    if self.replaying {
                        push(&mut self.replay_series, &frame);
                        self.latest_replay = Some(*frame);
                    }
                } else {
                    if let Some(before) = self.live_mode_seen
                        && before != frame.mode
                        && self.replaying
                    {
                        self.alert(
                            frame.t_s,
                            format!(
                                "live mode changed: {} -> {}",
                                before.name().to_uppercase(),
                                frame.mode.name().to_uppercase()
                            ),
                        );
                    }
                    self.live_mode_seen = Some(frame.mode);
                    push(&mut self.series, &frame);
                    self.latest = Some(*frame);
                }
            }
            ServerMessage::Ack { id, status, reason } => {
                if let Some(s) = self.sent.iter_mut().rev().find(|s| s.id == id) {
                    s.status = status;
                    s.reason = reason;
                }
            }
            ServerMessage::Error { reason } => {
                // An open that failed leaves no replay to wait for.
                if reason.starts_with("replay_open:") && self.replay.is_none() {
                    self.replaying = false;
                }
                self.last_error = Some(reason);
            }
            ServerMessage::Event { event } => {
                if self.replaying && event.kind == EventKind::InterlockTrip {
                    self.alert(event.t_s, format!("live interlock trip: {}", event.message));
                }
                self.events.push_back(event);
                while self.events.len() > MAX_EVENTS {
                    self.events.pop_front();
                }
            }
            ServerMessage::Dropped { frames } => self.dropped_frames += frames,
            ServerMessage::Authority { holder } => self.authority = holder,
            ServerMessage::History { entries } => self.history = entries,
            ServerMessage::Sessions { sessions } => self.sessions = sessions,
            ServerMessage::Reports { reports } => self.reports = reports,
            ServerMessage::Replay { session, playing, speed, t_s, duration_s } => {
                if self.replay.as_ref().is_none_or(|r| r.session != session) {
                    // Another session (or the first): nothing of the last one may show.
                    self.replay_series.clear();
                    self.replay_shadow.clear();
                    self.latest_replay = None;
                    self.range_request = None;
                }
                self.replaying = true;
                self.replay = Some(ReplayInfo { session, playing, speed, t_s, duration_s });
            }
            ServerMessage::Range { session, field, buckets } => {
                self.apply_range(&session, &field, &buckets);
                self.ranges.insert(field, buckets);
            }
            ServerMessage::Diagnosis { status } => self.diagnosis = Some(status),
            ServerMessage::Shadow { replay, frame } => {
                if !replay {
                    self.shadow.push(*frame);
                } else if self.replaying {
                    self.replay_shadow.push(*frame);
                }
            }
        }
    }
}

impl Store {
    /// A `range` reply: if it answers the last seek's query, it refills that channel's replay
    /// series over the query's span (replies to an older seek are left out).
    fn apply_range(&mut self, session: &str, field: &str, buckets: &[Bucket]) {
        let Some(req) = &self.range_request else { return };
        let Some(ch) = Channel::from_field(field) else { return };
        let answers = req.session == session
            && req.channels.contains(&ch)
            && buckets.first().is_none_or(|b| (b.t0_s - req.t0_s).abs() < 1e-6);
        if !answers || !self.replaying {
            return;
        }
        let (t0, t1) = (req.t0_s, req.t1_s);
        let pts = range_points(buckets, ch.field().1);
        merge_span(self.replay_series.entry(ch).or_default(), t0, t1, &pts);
    }
}

#[cfg(test)]
mod tests;
