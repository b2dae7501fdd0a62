//! The ground station app: what a person sees and does.
//!
//! Layout (dense, one screen): a top bar with the link, role, authority, mode and interlocks
//! (always visible); the command panels on the left; the events and command history at the
//! bottom; the plots on the right; the 3-D view in the middle. The views show
//! [`Store::shown`]: live telemetry, or the replayed session while one plays.
//!
//! Talking to the platform (link, store, handshake, heartbeat, authority, command ids, the log
//! of what was sent) is the [`Session`]'s; the app keeps the forms and panels and calls into it.
//! Every message goes out through [`Session::send`], which also records it ([`GroundApp::sent`])
//! so tests can see what a click did. Hazardous commands (thrusters, overriding an interlock, a thruster pulse) go
//! through a confirmation dialog that alone sets `confirm: true`.

mod bottom;
pub mod checks;
mod commands;
mod diagnose;
pub mod liveness;
mod model_view;
mod plot_lines;
mod plots;
mod replay;
mod reports;
mod status;
mod style;

use crate::link::Incoming;
use crate::session::Session;
use crate::store::Store;
use crate::view3d;
use shared::mode::Command;
use shared::protocol::{ClientMessage, Role, ServerMessage};
use std::time::Duration;

/// The app repaints at least this often, so telemetry (20 Hz by default) shows without input.
const REPAINT_PERIOD: Duration = Duration::from_millis(50);
/// Telemetry rate asked for on every new connection [Hz] (the platform's default, 20 Hz).
const DEFAULT_RATE_HZ: f64 = 20.0;
/// Most wheel-angle step integrated between two frames [s]: a longer gap (pause, reconnect,
/// seek) would spin the drawn wheels by an arbitrary angle.
const MAX_WHEEL_STEP_S: f64 = 0.5;

/// A hazardous command waiting for the operator's confirmation.
#[derive(Debug, Clone, PartialEq)]
pub struct PendingConfirm {
    /// The command as it will go out (with `confirm: true` already set).
    pub command: Command,
    /// What it does, in words, for the dialog.
    pub what: String,
    /// Why it asks: a hazardous command, or a display behind the rig.
    pub why: ConfirmWhy,
}

/// Why a command waits for the operator's confirmation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConfirmWhy {
    /// Thrusters, an interlock override, a pulse: the platform asks for `confirm: true`.
    Hazardous,
    /// The screen shows the rig as it was seconds ago ([`liveness`]).
    DisplayBehind,
}

/// The text fields of the command panels (kept as typed, parsed when sent).
#[derive(Debug, Clone)]
struct Forms {
    token: String,
    url: String,
    rate_hz: f64,
    gp: [String; 3],
    gr: [String; 3],
    gamma: String,
    /// Why the last gain set was refused (shown in place of sending).
    gains_refusal: Option<String>,
    target_deg: [String; 3],
    target_refusal: Option<String>,
    amplitude_n_m: [String; 3],
    frequency_hz: String,
    duration_s: String,
    excitation_refusal: Option<String>,
    wheel_bias_rpm: String,
    bias_refusal: Option<String>,
    pulse_valve: usize,
    pulse_duration_s: String,
    pulse_refusal: Option<String>,
    /// Diagnose: the live rig's last this many seconds.
    diagnose_last_s: f64,
    diagnose_split: shared::protocol::Split,
}

impl Default for Forms {
    fn default() -> Self {
        // The paper's stabilising-controller gains (section "Stabilizing controller", after
        // Eq. 14: G_p = diag(6.3, 6.3, 7.2), G_r = diag(5, 5, 8), γ = 5) as the starting text.
        let s = |v: f64| format!("{v}");
        Forms {
            token: String::new(),
            url: String::new(),
            rate_hz: DEFAULT_RATE_HZ,
            gp: [s(6.3), s(6.3), s(7.2)],
            gr: [s(5.0), s(5.0), s(8.0)],
            gamma: s(5.0),
            gains_refusal: None,
            target_deg: [s(0.0), s(0.0), s(0.0)],
            target_refusal: None,
            // Excitation defaults: the example of docs/protocol.md (0.05, 0.05, 0.02 N m at 0.2 Hz
            // for 60 s), well inside the flight software's ±0.3 N m, (0, 5] Hz, (0, 600] s.
            amplitude_n_m: [s(0.05), s(0.05), s(0.02)],
            frequency_hz: s(0.2),
            duration_s: s(60.0),
            excitation_refusal: None,
            wheel_bias_rpm: s(0.0),
            bias_refusal: None,
            pulse_valve: 0,
            // Thruster pulse default: 50 ms, the example of docs/protocol.md.
            pulse_duration_s: s(0.05),
            pulse_refusal: None,
            // Two minutes: four blocks of each part in the interleaved split.
            diagnose_last_s: 120.0,
            diagnose_split: shared::protocol::Split::Interleaved,
        }
    }
}

/// Plot controls.
#[derive(Debug, Clone)]
struct PlotControls {
    /// Time window shown [s].
    window_s: f64,
    /// Frozen at this rig time [s] while paused.
    paused_at_s: Option<f64>,
    /// Which of the plots are shown.
    shown: [bool; plots::N_GROUPS],
    /// Fewer, larger plots: only the essentials (attitude, wheel speeds, gimbal angles, tilt),
    /// each taller.
    large: bool,
    /// "Model vs rig": the shadow model's summary, residual strips and dashed predictions.
    model: bool,
    /// How many times the 3-D ghost magnifies the model's attitude error.
    ghost_gain: f64,
}

/// What one plot drew in the last frame, for tests (kittest and the browser): whether it was
/// blank, and the largest time step a drawn line took (a line bridging a seek would show here).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PlotStat {
    pub slug: String,
    /// Points drawn, all lines.
    pub points: usize,
    /// Span of the drawn points [s], if any.
    pub t_min: Option<f64>,
    pub t_max: Option<f64>,
    /// The window shown [s].
    pub window: [f64; 2],
    /// Largest time step within one drawn line segment [s].
    pub max_step_s: f64,
    /// Line segments drawn (gaps break a line into segments).
    pub segments: usize,
    /// Points of the model's (dashed) lines drawn.
    pub model_points: usize,
    /// The earliest of them [s] (after a seek in a replay: how far back the model lines reach).
    pub model_t_min: Option<f64>,
}

impl PlotStat {
    fn empty(slug: &str, window: [f64; 2]) -> PlotStat {
        PlotStat {
            slug: slug.to_string(),
            points: 0,
            t_min: None,
            t_max: None,
            window,
            max_step_s: 0.0,
            segments: 0,
            model_points: 0,
            model_t_min: None,
        }
    }

    /// Counts one drawn line segment.
    fn add_segment(&mut self, seg: &[[f64; 2]]) {
        self.points += seg.len();
        self.segments += 1;
        for w in seg.windows(2) {
            self.max_step_s = self.max_step_s.max(w[1][0] - w[0][0]);
        }
        if let (Some(a), Some(b)) = (seg.first(), seg.last()) {
            self.t_min = Some(self.t_min.map_or(a[0], |m: f64| m.min(a[0])));
            self.t_max = Some(self.t_max.map_or(b[0], |m: f64| m.max(b[0])));
        }
    }
}

/// Replay controls being dragged (sent when let go, so a drag is one message).
#[derive(Debug, Clone, Default)]
struct ReplayControls {
    speed: Option<f64>,
    seek_s: Option<f64>,
}

pub struct GroundApp {
    /// The link to the platform and what it said.
    session: Session,
    pending: Option<PendingConfirm>,
    forms: Forms,
    plot: PlotControls,
    replay: ReplayControls,
    /// Accumulated wheel spin angle for the 3-D view [rad], from the shown frames' speeds.
    wheel_angle_rad: [f64; 4],
    last_wheel_t_s: Option<f64>,
    view3d: Option<view3d::View3d>,
    /// Whether the 3-D panel had a wgpu render state last frame.
    view3d_rendered: bool,
    /// The main buttons' rectangles this frame (name → rect in points), for browser tests.
    rects: Vec<(String, egui::Rect)>,
    styled: bool,
    /// The plots as drawn in the last frame.
    plot_stats: Vec<PlotStat>,
    /// How old the live frame on screen is ([`liveness`]).
    liveness: liveness::Liveness,
    /// The wall clock [Unix s] (tests set their own).
    clock: fn() -> f64,
    /// Fewer frames while the display cannot keep up.
    rate: liveness::RateGovernor,
    /// A Connect asked while this client holds authority, waiting for the operator's yes.
    pending_reconnect: Option<String>,
}

impl GroundApp {
    /// The app for eframe. Connects to `url` (`ws://HOST:PORT/ws`) when given; the 3-D view
    /// uses the creation context's wgpu render state when there is one.
    pub fn new(cc: &eframe::CreationContext, url: Option<String>) -> GroundApp {
        let mut app = GroundApp::offline();
        if let Some(rs) = cc.wgpu_render_state.as_ref() {
            app.view3d = Some(view3d::View3d::new(rs));
        }
        style::apply(&cc.egui_ctx);
        app.styled = true;
        if let Some(u) = url {
            app.connect(&u);
        }
        app
    }

    /// An app with no link (tests feed it with [`GroundApp::apply`]); everything it tries to
    /// send is recorded in [`GroundApp::sent`].
    /// Authenticates with `token` on every connection and asks for command authority (the web
    /// build takes it from `?token=`; the browser test uses it).
    pub fn with_operator_token(mut self, token: String) -> GroundApp {
        self.session = self.session.with_operator_token(token);
        self
    }

    pub fn offline() -> GroundApp {
        GroundApp {
            session: Session::offline(),
            pending: None,
            forms: Forms::default(),
            // 60 s: the span of the paper's Figs 18-21.
            plot: PlotControls {
                window_s: 60.0,
                paused_at_s: None,
                shown: plots::default_shown(),
                large: false,
                model: true,
                ghost_gain: 10.0,
            },
            replay: ReplayControls::default(),
            wheel_angle_rad: [0.0; 4],
            last_wheel_t_s: None,
            view3d: None,
            view3d_rendered: false,
            rects: Vec::new(),
            styled: false,
            plot_stats: Vec::new(),
            liveness: liveness::Liveness::default(),
            clock: liveness::wall_now_unix_s,
            rate: liveness::RateGovernor::default(),
            pending_reconnect: None,
        }
    }

    /// The app with `clock` [Unix s] for its wall clock (tests of the display's age).
    pub fn with_clock(mut self, clock: fn() -> f64) -> GroundApp {
        self.clock = clock;
        self
    }

    /// How old the live frame on screen was at the last draw.
    pub fn live_age(&self) -> liveness::LiveAge {
        self.liveness.age()
    }

    /// Starts (or restarts) the link to `url`.
    pub fn connect(&mut self, url: &str) {
        self.forms.url = url.to_string();
        self.session.connect(url);
    }

    pub fn store(&self) -> &Store {
        self.session.store()
    }

    /// The client session (link, handshake, authority, what was sent).
    pub fn session(&self) -> &Session {
        &self.session
    }

    /// Every message the app sent or tried to send (the most recent
    /// [`crate::session::MAX_SENT_LOG`]).
    pub fn sent(&self) -> &[ClientMessage] {
        self.session.sent()
    }

    /// The hazardous command waiting for confirmation, if any.
    pub fn pending_confirmation(&self) -> Option<&PendingConfirm> {
        self.pending.as_ref()
    }

    /// The main buttons' rectangles in points, recorded in the last frame (mode buttons as
    /// `mode_<name>` with the protocol's mode names, e.g. `mode_rw`), for browser tests.
    pub fn widget_rects(&self) -> Vec<(String, egui::Rect)> {
        self.rects.clone()
    }

    /// The plots as drawn in the last frame.
    pub fn plot_stats(&self) -> &[PlotStat] {
        &self.plot_stats
    }

    /// A summary of what the screen shows, as JSON, for tests (the web build publishes it as
    /// `window.iacsState`): the live rig, the replay, the alerts, the plots, the last commands.
    pub fn probe(&self) -> serde_json::Value {
        let store = self.session.store();
        let live = store.latest.as_ref().map(|t| {
            serde_json::json!({
                "t_s": t.t_s,
                "mode": t.mode.name(),
                "sequence": {
                    "phase": serde_json::to_value(t.sequence.phase).unwrap_or_default(),
                    "target": t.sequence.target.map(|m| m.name()),
                    "progress": t.sequence.progress,
                },
                "gains": serde_json::to_value(t.gains).unwrap_or_default(),
                "gains_fixed": t.gains_fixed,
            })
        });
        let replay = store.replay.as_ref().map(|r| {
            serde_json::json!({"session": r.session, "playing": r.playing, "t_s": r.t_s, "duration_s": r.duration_s})
        });
        let sent: Vec<serde_json::Value> = store
            .sent
            .iter()
            .rev()
            .take(20)
            .map(|c| serde_json::json!({"id": c.id, "what": c.what, "status": style::ack_word(c.status), "reason": c.reason}))
            .collect();
        let seeks: Vec<f64> = self
            .sent()
            .iter()
            .filter_map(|m| match m {
                ClientMessage::ReplayControl { control: shared::protocol::ReplayAction::Seek { t_s, .. } } => {
                    Some(*t_s)
                }
                _ => None,
            })
            .collect();
        let age = self.liveness.age();
        serde_json::json!({
            "rig_t_s": age.rig_t_s,
            "lag_s": age.lag_s,
            "behind_s": age.behind_s,
            "stale": age.stale,
            "connected": self.session.is_connected(),
            "seeks": seeks,
            "holds_authority": self.session.holds_authority(),
            "role": match store.role { Some(Role::Operator) => "operator", Some(Role::Viewer) => "viewer", None => "none" },
            "live": live,
            "replaying": store.replaying,
            "replay": replay,
            "replay_frame_t_s": store.latest_replay.as_ref().map(|t| t.t_s),
            "alerts": store.alerts.iter().map(|a| a.text.clone()).collect::<Vec<_>>(),
            "plots": self.plot_stats,
            "gains_refusal": self.forms.gains_refusal,
            "sent": sent,
            "history": store.history.len(),
            "dropped": store.dropped_frames,
            "undecodable": self.session.undecodable(),
            "pending_confirmation": self.pending.as_ref().map(|p| p.what.clone()),
            "diagnosis": store.diagnosis.as_ref().map(|d| serde_json::json!({
                "id": d.id,
                "state": serde_json::to_value(d.state).unwrap_or_default(),
                "stage": d.stage,
                "accepted": d.result.as_ref().map(|r| r.accepted.iter().map(|a| a.label.clone()).collect::<Vec<_>>()),
                "report_url": d.result.as_ref().map(|r| r.report_url.clone()),
            })),
            "model": self.plot.model.then(|| {
                let v = store.shown_shadow();
                model_view::gap_now(v).map(|(summary, gap)| {
                    serde_json::json!({
                        "summary": summary,
                        "gap": gap,
                        "t_s": v.latest.as_ref().map(|f| f.t_s),
                        "revision": v.latest.as_ref().map(|f| f.revision),
                        "name": v.latest.as_ref().map(|f| f.model.clone()),
                        "mean_r2": v.latest.as_ref().map(|f| f.mean_r2.to_vec()),
                        "horizon_s": v.latest.as_ref().map(|f| f.horizon_s),
                        "ghost_gain": self.plot.ghost_gain,
                    })
                })
            }).flatten(),
        })
    }

    /// Whether the last frame drew the 3-D view with wgpu (false: the panel showed why not).
    pub fn view3d_rendered(&self) -> bool {
        self.view3d_rendered
    }

    /// Feeds one server message, as if the link had delivered it.
    pub fn apply(&mut self, m: ServerMessage) {
        let frame_info = match &m {
            ServerMessage::Telemetry { replay, frame } => Some((*replay, frame.t_s, frame.wheel_speed_rad_s)),
            _ => None,
        };
        self.session.apply(m);
        if let Some((replay, t, speeds)) = frame_info {
            // The drawn wheels follow the frames the views show.
            if replay == self.session.store().replaying {
                self.spin_wheels(t, speeds);
            }
        }
    }

    /// Integrates the drawn wheels' angle; the angle is only for the picture.
    fn spin_wheels(&mut self, t_s: f64, speed_rad_s: [f64; 4]) {
        if let Some(t0) = self.last_wheel_t_s {
            let dt = t_s - t0;
            if dt > 0.0 && dt <= MAX_WHEEL_STEP_S {
                view3d::advance_wheel_angles(&mut self.wheel_angle_rad, &speed_rad_s, dt);
            }
        }
        self.last_wheel_t_s = Some(t_s);
    }

    /// Sends `m` through the session (recorded in [`GroundApp::sent`] whether or not it went
    /// out); false when not connected, which the top bar shows.
    pub fn send(&mut self, m: ClientMessage) -> bool {
        self.session.send(m)
    }

    /// Sends a command with the next id (the session notes it for the ack lifecycle). While the
    /// display is behind the rig, a command chosen by what the screen shows asks first; SAFE NOW,
    /// ABORT and the others of [`never_waits`] never do.
    fn command(&mut self, command: Command) {
        let age = self.liveness.age();
        if age.stale && !self.store().replaying && !never_waits(&command) {
            let what = format!(
                "The screen shows the rig as it was {} ago: what you see is not the rig now. Send \"{}\" anyway?",
                liveness::lag_words(age.behind_s.unwrap_or(0.0)),
                crate::session::describe(&command)
            );
            self.pending = Some(PendingConfirm { command, what, why: ConfirmWhy::DisplayBehind });
            return;
        }
        self.session.command(command);
    }

    /// Opens a recorded session for replay (the replay controls start afresh).
    fn open_replay(&mut self, session: String) {
        self.replay = Default::default();
        self.session.open_replay(session);
    }

    /// Back to live.
    fn close_replay(&mut self) {
        self.replay = Default::default();
        self.session.close_replay();
    }

    /// One seek to `t_s`, then one range query that refills the shown plots over the window
    /// before it.
    fn seek(&mut self, t_s: f64) {
        let channels = self.plotted_channels();
        self.session.seek(t_s, self.plot.window_s, &channels);
    }

    /// A hazardous command: asks first; the dialog's "Confirm" sends it.
    fn ask_confirm(&mut self, command: Command, what: String) {
        self.pending = Some(PendingConfirm { command, what, why: ConfirmWhy::Hazardous });
    }

    /// Handles what the link delivered (tests feed it the same way).
    pub fn incoming(&mut self, inc: Incoming) {
        match inc {
            Incoming::Opened => {
                // A new connection: the old one's replay gesture is void, and it starts at the
                // operator's rate.
                self.replay = ReplayControls::default();
                self.rate.reset();
                self.session.incoming(Incoming::Opened, self.forms.rate_hz);
            }
            Incoming::Message(m) => self.apply(*m),
            other => self.session.incoming(other, self.forms.rate_hz),
        }
    }

    /// The WebSocket address of the link, if there is one.
    fn link_url(&self) -> Option<String> {
        self.session.link_url()
    }

    /// Records a main button's rectangle (for [`GroundApp::widget_rects`]) and passes it on.
    fn track(&mut self, name: &str, r: egui::Response) -> egui::Response {
        self.rects.push((name.to_string(), r.rect));
        r
    }

    /// One frame's work without drawing: the link, heartbeats, history, the repaint timer.
    pub fn tick(&mut self, ctx: &egui::Context) {
        for inc in self.session.poll(ctx.input(|i| i.time)) {
            self.incoming(inc);
        }
        self.session.timers();
        ctx.request_repaint_after(REPAINT_PERIOD);
    }

    /// Draws the whole screen into `ui`. `render_state` is eframe's wgpu state for the 3-D view.
    pub fn show(&mut self, ui: &mut egui::Ui, render_state: Option<&egui_wgpu::RenderState>) {
        if !self.styled {
            style::apply(ui.ctx());
            self.styled = true;
        }
        self.rects.clear();
        let live = self.session.store().latest.as_ref().map(|t| (t.t_s, t.timing.wall_unix_ns));
        let now = (self.clock)();
        let age = self.liveness.on_draw(now, live, self.rate.lowered_hz.unwrap_or(self.forms.rate_hz));
        if self.session.is_connected()
            && !self.session.store().replaying
            && let Some(rate_hz) = self.rate.update(now, age.stale, self.forms.rate_hz)
        {
            self.send(ClientMessage::Subscribe { rate_hz });
        }
        egui::Panel::top("status").show(ui, |ui| self.status_bar(ui));
        if !self.session.store().alerts.is_empty() {
            egui::Panel::top("alerts")
                .frame(egui::Frame::new().fill(style::DANGER_FILL).inner_margin(6.0))
                .show(ui, |ui| self.alert_banner(ui));
        }
        egui::Panel::left("commands").resizable(true).default_size(300.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| self.command_panels(ui));
        });
        egui::Panel::bottom("events").resizable(true).default_size(190.0).show(ui, |ui| self.bottom_panel(ui));
        egui::Panel::right("plots").resizable(true).default_size(460.0).show(ui, |ui| self.plots_panel(ui));
        egui::CentralPanel::default().show(ui, |ui| self.view3d_panel(ui, render_state));
        self.confirm_dialog(ui);
        self.reconnect_dialog(ui);
    }

    /// Connect while holding command authority: the new connection starts without it, and a
    /// rig in thrusters mode goes to Safe when the link watchdog misses its operator. Ask first.
    fn reconnect_dialog(&mut self, ui: &mut egui::Ui) {
        let Some(url) = self.pending_reconnect.clone() else { return };
        let mut decision = None;
        let modal = egui::Modal::new(egui::Id::unique("confirm_reconnect")).show(ui.ctx(), |ui| {
            ui.set_max_width(360.0);
            ui.heading(egui::RichText::new("You hold command authority").color(style::WARN));
            ui.label(format!(
                "Connecting to {url} drops it: the new connection starts as a viewer, and the platform's link \
                 watchdog sends a rig in thrusters mode to Safe when its operator goes quiet. Connect anyway?"
            ));
            ui.horizontal(|ui| {
                let c = ui.button(egui::RichText::new("Connect anyway").strong());
                if self.track("reconnect_confirm", c).clicked() {
                    decision = Some(true);
                }
                if ui.button("Stay connected").clicked() {
                    decision = Some(false);
                }
            });
        });
        if modal.should_close() && decision.is_none() {
            decision = Some(false);
        }
        match decision {
            Some(true) => {
                self.pending_reconnect = None;
                self.connect(&url);
            }
            Some(false) => self.pending_reconnect = None,
            None => {}
        }
    }

    /// The live alerts raised during a replay: red, above everything, until acknowledged.
    fn alert_banner(&mut self, ui: &mut egui::Ui) {
        let n = self.session.store().alerts.len();
        let Some(last) = self.session.store().alerts.last().cloned() else { return };
        ui.horizontal_wrapped(|ui| {
            let text = format!("LIVE RIG at t {:.1} s: {}", last.t_s, last.text);
            let r = ui.label(egui::RichText::new(text).color(egui::Color32::WHITE).strong().size(16.0));
            self.rects.push(("alert_banner".to_string(), r.rect));
            if n > 1 {
                ui.label(egui::RichText::new(format!("(+{} more)", n - 1)).color(egui::Color32::WHITE));
            }
            let b = ui.button(egui::RichText::new("Acknowledge").strong());
            if self.track("alert_ack", b).clicked() {
                self.session.store_mut().acknowledge_alerts();
            }
        });
        if n > 1 {
            for a in self.session.store().alerts.iter().rev().skip(1).take(3) {
                ui.label(
                    egui::RichText::new(format!("t {:.1} s: {}", a.t_s, a.text)).color(egui::Color32::WHITE).small(),
                );
            }
        }
    }

    /// The 3-D view of the shown frame (live or replay), drawn by [`view3d`] with wgpu; while
    /// replaying, under a header saying so.
    fn view3d_panel(&mut self, ui: &mut egui::Ui, render_state: Option<&egui_wgpu::RenderState>) {
        self.view3d_rendered = false;
        if self.session.store().replaying {
            self.replay_header(ui);
        }
        let Some(rs) = render_state else {
            style::placeholder(ui, "3-D view: no wgpu render state (this renderer has none)");
            return;
        };
        let Some(frame) = self.session.store().shown() else {
            let why = if self.session.store().replaying {
                "3-D view: waiting for the replay's first frame"
            } else {
                "3-D view: waiting for the first telemetry frame"
            };
            style::placeholder(ui, why);
            return;
        };
        let ghost = if self.plot.model {
            self.session.store().shown_shadow().latest.as_ref().and_then(|f| {
                let m = &f.measured[shared::channels::ATT..shared::channels::ATT + 3];
                model_view::ghost_attitude(frame.attitude.q, [m[0], m[1], m[2]], f.predicted_q, self.plot.ghost_gain)
            })
        } else {
            None
        };
        let scene = view3d::Scene::from_telemetry(frame, self.session.store().platform.as_ref(), self.wheel_angle_rad)
            .with_ghost(ghost);
        let v = self.view3d.get_or_insert_with(|| view3d::View3d::new(rs));
        let r = v.show(ui, rs, &scene);
        self.rects.push(("view3d".to_string(), r.rect));
        self.view3d_rendered = true;
    }

    fn confirm_dialog(&mut self, ui: &mut egui::Ui) {
        let Some(p) = self.pending.clone() else { return };
        let mut decision = None;
        let modal = egui::Modal::new(egui::Id::unique("confirm_hazard")).show(ui.ctx(), |ui| {
            ui.set_max_width(360.0);
            let heading = match p.why {
                ConfirmWhy::Hazardous => "Hazardous command",
                ConfirmWhy::DisplayBehind => "The display is behind the rig",
            };
            ui.heading(egui::RichText::new(heading).color(style::DANGER));
            ui.label(&p.what);
            ui.label("Confirm sends it; Cancel leaves the rig as it is.");
            ui.horizontal(|ui| {
                let c = ui.add(egui::Button::new(egui::RichText::new("Confirm").strong()).fill(style::DANGER_FILL));
                if self.track("confirm", c).clicked() {
                    decision = Some(true);
                }
                let x = ui.button("Cancel");
                if self.track("cancel", x).clicked() {
                    decision = Some(false);
                }
            });
        });
        self.rects.push(("confirm_dialog".to_string(), modal.response.rect));
        if modal.should_close() && decision.is_none() {
            decision = Some(false);
        }
        match decision {
            Some(true) => {
                self.pending = None;
                // Confirmed: it goes out as it is (no second question).
                self.session.command(p.command);
            }
            Some(false) => self.pending = None,
            None => {}
        }
    }
}

/// Commands that must never wait for a question: they make the rig safer whatever it does now
/// (SAFE NOW, ABORT, the Safe mode button, stopping an identification, restoring an interlock).
fn never_waits(c: &Command) -> bool {
    use shared::mode::Mode;
    matches!(
        c,
        Command::Safe
            | Command::Abort
            | Command::SetMode { mode: Mode::Safe, .. }
            | Command::StopMoi
            | Command::OverrideInterlock { overridden: false, .. }
    )
}

impl eframe::App for GroundApp {
    fn logic(&mut self, ctx: &egui::Context, _frame: &mut eframe::Frame) {
        self.tick(ctx);
    }

    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let rs = frame.wgpu_render_state().cloned();
        self.show(ui, rs.as_ref());
    }
}
