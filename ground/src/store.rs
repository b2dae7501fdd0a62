//! What the ground station knows: the platform's hello, the latest telemetry, bounded plot
//! series, events, the command history and acks, sessions and the replay state. Updated from
//! server messages only; memory stays bounded in long sessions.

use shared::mode::Event;
use shared::protocol::{
    AckStatus, Bucket, HistoryEntry, PlatformSummary, ReportEntry, Role, ServerMessage, SessionEntry,
};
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
    pub replay: Option<(String, bool, f64, f64, f64)>,
    pub latest_replay: Option<Telemetry>,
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

impl Store {
    /// The frame the views show: the replay's while replaying, else the live one.
    pub fn shown(&self) -> Option<&Telemetry> {
        if self.replaying { self.latest_replay.as_ref().or(self.latest.as_ref()) } else { self.latest.as_ref() }
    }

    pub fn shown_series(&self) -> &BTreeMap<Channel, VecDeque<[f64; 2]>> {
        if self.replaying { &self.replay_series } else { &self.series }
    }

    /// Points held in all series (the memory bound).
    pub fn points(&self) -> usize {
        self.series.values().chain(self.replay_series.values()).map(|s| s.len()).sum()
    }

    /// A new connection: nothing of the old one may be shown as current.
    pub fn reset_link(&mut self) {
        self.role = None;
        self.authority = None;
        self.replaying = false;
        self.replay = None;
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
                self.replay_series.clear();
                if let Some(t) = latest {
                    self.latest = Some(*t);
                }
            }
            ServerMessage::Telemetry { replay, frame } => {
                self.frames += 1;
                if replay {
                    self.replaying = true;
                    push(&mut self.replay_series, &frame);
                    self.latest_replay = Some(*frame);
                } else {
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
            ServerMessage::Error { reason } => self.last_error = Some(reason),
            ServerMessage::Event { event } => {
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
                self.replaying = true;
                self.replay = Some((session, playing, speed, t_s, duration_s));
            }
            ServerMessage::Range { field, buckets, .. } => {
                self.ranges.insert(field, buckets);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::mode::Mode;
    use shared::telemetry::*;

    fn frame(seq: u64, t_s: f64) -> Telemetry {
        Telemetry {
            seq,
            t_s,
            mode: Mode::Rw,
            attitude: AttitudeEstimate {
                q: [1.0, 0.0, 0.0, 0.0],
                euler_rad: [0.01 * t_s.sin(), 0.0, 0.0],
                omega_rad_s: [0.0; 3],
            },
            attitude_dmu: AttitudeEstimate::default(),
            attitude_mekf: AttitudeEstimate::default(),
            target_q: [1.0, 0.0, 0.0, 0.0],
            wheel_speed_rad_s: [100.0; 4],
            gamma_rad: [1.57; 4],
            gamma_dot_rad_s: [0.0; 4],
            commands: ActuatorCommands::default(),
            supply_pressure_pa: 1e7,
            regulated_pressure_pa: 7e5,
            moi: MoiEstimate::default(),
            health: Health::default(),
            timing: LoopTiming::default(),
            truth: None,
            ..Default::default()
        }
    }

    /// An hour of live telemetry at 20 Hz (72 000 frames) keeps every series at MAX_POINTS.
    #[test]
    fn memory_stays_bounded_over_an_hour_of_telemetry() {
        let mut s = Store::default();
        for k in 0..72_000u64 {
            s.apply(ServerMessage::Telemetry { replay: false, frame: Box::new(frame(k, k as f64 * 0.05)) });
        }
        let series = s.series.len();
        let bytes = s.points() * std::mem::size_of::<[f64; 2]>();
        println!(
            "after 1 h at 20 Hz: {series} series, {} points, {:.1} MB of plot data",
            s.points(),
            bytes as f64 / 1e6
        );
        assert!(s.series.values().all(|v| v.len() <= MAX_POINTS));
        assert!(s.points() <= series * MAX_POINTS);
        assert_eq!(s.frames, 72_000);
    }
}
