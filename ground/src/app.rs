//! The ground station app: what a person sees and does.
//!
//! Layout (dense, one screen): a top bar with the link, role, authority, mode and interlocks
//! (always visible); the command panels on the left; the events and command history at the
//! bottom; the plots on the right; the 3-D view in the middle. The views show
//! [`Store::shown`]: live telemetry, or the replayed session while one plays.
//!
//! Every message goes out through [`GroundApp::send`], which also records it ([`GroundApp::sent`])
//! so tests can see what a click did. Commands carry increasing ids, noted in the store for the
//! ack lifecycle. Hazardous commands (thrusters, overriding an interlock, a thruster pulse) go
//! through a confirmation dialog that alone sets `confirm: true`.

mod bottom;
pub mod checks;
mod commands;
mod plots;
mod replay;
mod reports;
mod status;
mod style;

use crate::link::{Incoming, Link};
use crate::store::Store;
use crate::view3d;
use shared::mode::Command;
use shared::protocol::{ClientMessage, PROTOCOL_VERSION, Role, ServerMessage};
use std::time::Duration;

/// The app repaints at least this often, so telemetry (20 Hz by default) shows without input.
const REPAINT_PERIOD: Duration = Duration::from_millis(50);
/// Heartbeat period while operator [s]: the platform's link watchdog trips after 5 s of silence
/// (docs/protocol.md, "The watchdog"); 2 Hz leaves ten chances.
const HEARTBEAT_PERIOD_S: f64 = 0.5;
/// Telemetry rate asked for on every new connection [Hz] (the platform's default, 20 Hz).
const DEFAULT_RATE_HZ: f64 = 20.0;
/// Most client messages kept for [`GroundApp::sent`] (memory stays bounded in long sessions:
/// heartbeats alone are 7200 an hour).
const MAX_SENT_LOG: usize = 4096;
/// Most wheel-angle step integrated between two frames [s]: a longer gap (pause, reconnect,
/// seek) would spin the drawn wheels by an arbitrary angle.
const MAX_WHEEL_STEP_S: f64 = 0.5;
/// The platform history is asked for this long after an ack [s] (acks of one command come in a
/// burst: one request covers them) ...
const HISTORY_AFTER_ACK_S: f64 = 0.3;
/// ... and at least this often [s] (other operators' commands).
const HISTORY_PERIOD_S: f64 = 5.0;

/// A hazardous command waiting for the operator's confirmation.
#[derive(Debug, Clone, PartialEq)]
pub struct PendingConfirm {
    /// The command as it will go out (with `confirm: true` already set).
    pub command: Command,
    /// What it does, in words, for the dialog.
    pub what: String,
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
}

/// Replay controls being dragged (sent when let go, so a drag is one message).
#[derive(Debug, Clone, Default)]
struct ReplayControls {
    speed: Option<f64>,
    seek_s: Option<f64>,
}

pub struct GroundApp {
    store: Store,
    link: Option<Link>,
    sent: Vec<ClientMessage>,
    next_id: u64,
    /// Ids of commands that could not go out (no connection), for the history.
    unsent: std::collections::BTreeSet<u64>,
    /// The app's clock [s] (egui's input time).
    now_s: f64,
    last_heartbeat_s: f64,
    /// The token last sent, re-sent on every new connection (re-authentication).
    token: Option<String>,
    /// Whether this client held authority when its link dropped: asked for again (never taken
    /// over) once it is an operator on the new connection.
    want_authority: bool,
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
    /// A notice from the app itself (not the platform), e.g. "not connected".
    notice: Option<String>,
    styled: bool,
    /// When the platform history is to be asked for again [s of the app's clock]: soon after
    /// every ack, and every [`HISTORY_PERIOD_S`] anyway, so it is current without a click.
    history_due_s: Option<f64>,
    last_history_s: f64,
    /// The plots as drawn in the last frame.
    plot_stats: Vec<PlotStat>,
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
        self.token = Some(token);
        self.want_authority = true;
        self
    }

    pub fn offline() -> GroundApp {
        GroundApp {
            store: Store::default(),
            link: None,
            sent: Vec::new(),
            next_id: 1,
            unsent: Default::default(),
            now_s: 0.0,
            last_heartbeat_s: f64::NEG_INFINITY,
            token: None,
            want_authority: false,
            pending: None,
            forms: Forms::default(),
            // 60 s: the span of the paper's Figs 18-21.
            plot: PlotControls { window_s: 60.0, paused_at_s: None, shown: plots::default_shown(), large: false },
            replay: ReplayControls::default(),
            wheel_angle_rad: [0.0; 4],
            last_wheel_t_s: None,
            view3d: None,
            view3d_rendered: false,
            rects: Vec::new(),
            notice: None,
            styled: false,
            history_due_s: None,
            last_history_s: f64::NEG_INFINITY,
            plot_stats: Vec::new(),
        }
    }

    /// Starts (or restarts) the link to `url`.
    pub fn connect(&mut self, url: &str) {
        self.forms.url = url.to_string();
        self.link = Some(Link::new(url));
        self.store.reset_link();
    }

    pub fn store(&self) -> &Store {
        &self.store
    }

    /// Every message the app sent or tried to send (the most recent [`MAX_SENT_LOG`]).
    pub fn sent(&self) -> &[ClientMessage] {
        &self.sent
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
        let live = self.store.latest.as_ref().map(|t| {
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
        let replay = self.store.replay.as_ref().map(|r| {
            serde_json::json!({"session": r.session, "playing": r.playing, "t_s": r.t_s, "duration_s": r.duration_s})
        });
        let sent: Vec<serde_json::Value> = self
            .store
            .sent
            .iter()
            .rev()
            .take(20)
            .map(|c| serde_json::json!({"id": c.id, "what": c.what, "status": style::ack_word(c.status), "reason": c.reason}))
            .collect();
        let seeks: Vec<f64> = self
            .sent
            .iter()
            .filter_map(|m| match m {
                ClientMessage::ReplayControl { control: shared::protocol::ReplayAction::Seek { t_s } } => Some(*t_s),
                _ => None,
            })
            .collect();
        serde_json::json!({
            "connected": self.link.as_ref().is_some_and(|l| l.is_connected()),
            "seeks": seeks,
            "holds_authority": self.holds_authority(),
            "role": match self.store.role { Some(Role::Operator) => "operator", Some(Role::Viewer) => "viewer", None => "none" },
            "live": live,
            "replaying": self.store.replaying,
            "replay": replay,
            "replay_frame_t_s": self.store.latest_replay.as_ref().map(|t| t.t_s),
            "alerts": self.store.alerts.iter().map(|a| a.text.clone()).collect::<Vec<_>>(),
            "plots": self.plot_stats,
            "gains_refusal": self.forms.gains_refusal,
            "sent": sent,
            "history": self.store.history.len(),
            "dropped": self.store.dropped_frames,
            "pending_confirmation": self.pending.as_ref().map(|p| p.what.clone()),
        })
    }

    /// Whether the last frame drew the 3-D view with wgpu (false: the panel showed why not).
    pub fn view3d_rendered(&self) -> bool {
        self.view3d_rendered
    }

    /// Feeds one server message, as if the link had delivered it.
    pub fn apply(&mut self, m: ServerMessage) {
        if matches!(m, ServerMessage::Ack { .. }) {
            // The history shows every command's latest status: ask again once this burst of
            // acks is over.
            self.history_due_s.get_or_insert(self.now_s + HISTORY_AFTER_ACK_S);
        }
        let hello_operator = matches!(&m, ServerMessage::Hello { role: Role::Operator, .. });
        if let ServerMessage::Hello { protocol_version, .. } = &m
            && *protocol_version != PROTOCOL_VERSION
        {
            // docs/protocol.md: a client should refuse a version it does not know; this one
            // goes on (to show what it can) and says so.
            self.notice = Some(format!(
                "the platform speaks protocol version {protocol_version}, this ground station {PROTOCOL_VERSION}: expect refusals"
            ));
        }
        let frame_info = match &m {
            ServerMessage::Telemetry { replay, frame } => Some((*replay, frame.t_s, frame.wheel_speed_rad_s)),
            _ => None,
        };
        self.store.apply(m);
        if let Some((replay, t, speeds)) = frame_info {
            // The drawn wheels follow the frames the views show.
            if replay == self.store.replaying {
                self.spin_wheels(t, speeds);
            }
        }
        if hello_operator && self.want_authority {
            self.want_authority = false;
            self.send(ClientMessage::RequestAuthority { take_over: false });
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

    /// Sends `m` (recorded in [`GroundApp::sent`] whether or not it went out); false when not
    /// connected, which the top bar shows.
    pub fn send(&mut self, m: ClientMessage) -> bool {
        let ok = self.link.as_mut().is_some_and(|l| l.send(&m));
        // Background requests (heartbeats, history refreshes) do not nag when offline.
        if !ok && !matches!(m, ClientMessage::Heartbeat | ClientMessage::History) {
            self.notice = Some(format!("not sent ({}): not connected", m.type_name()));
        }
        self.sent.push(m);
        if self.sent.len() > MAX_SENT_LOG {
            // Drop the oldest half at once: amortised O(1) per message.
            self.sent.drain(..MAX_SENT_LOG / 2);
        }
        ok
    }

    /// Sends a command with the next id and notes it for the ack lifecycle.
    fn command(&mut self, command: Command) {
        let id = self.next_id;
        self.next_id += 1;
        self.store.note_sent(id, describe(&command));
        if !self.send(ClientMessage::Command { id, command }) {
            self.unsent.insert(id);
            while self.unsent.len() > crate::store::MAX_EVENTS {
                self.unsent.pop_first();
            }
        }
    }

    /// Opens a recorded session for replay. The replay views wait for its first frame (the
    /// platform sends the one at the start with the state).
    fn open_replay(&mut self, session: String) {
        self.replay = Default::default();
        self.store.begin_open();
        self.send(ClientMessage::ReplayOpen { session });
    }

    /// Back to live.
    fn close_replay(&mut self) {
        self.replay = Default::default();
        self.store.end_replay();
        self.send(ClientMessage::ReplayClose);
    }

    /// One seek to `t_s` (exactly where asked), then one range query that refills the shown
    /// plots over the window before it.
    fn seek(&mut self, t_s: f64) {
        self.send(ClientMessage::ReplayControl { control: shared::protocol::ReplayAction::Seek { t_s } });
        let channels = self.plotted_channels();
        if let Some(req) = self.store.begin_seek(t_s, self.plot.window_s, &channels) {
            let fields: Vec<String> = req.channels.iter().map(|c| c.field().0).collect();
            let (first, rest) = fields.split_first().map(|(f, r)| (f.clone(), r.to_vec())).unwrap_or_default();
            self.send(ClientMessage::RangeQuery {
                session: req.session,
                field: first,
                t0_s: req.t0_s,
                t1_s: req.t1_s,
                buckets: req.buckets,
                fields: rest,
            });
        }
    }

    /// A hazardous command: asks first; the dialog's "Confirm" sends it.
    fn ask_confirm(&mut self, command: Command, what: String) {
        self.pending = Some(PendingConfirm { command, what });
    }

    fn poll_link(&mut self) {
        let Some(link) = self.link.as_mut() else { return };
        let incoming = link.poll(self.now_s);
        for inc in incoming {
            self.incoming(inc);
        }
    }

    /// Handles what the link delivered (tests feed it the same way).
    pub fn incoming(&mut self, inc: Incoming) {
        match inc {
            Incoming::Opened => self.on_opened(),
            Incoming::Message(m) => self.apply(*m),
            Incoming::Undecodable(e) => {
                self.notice = Some(format!("a platform message this build cannot decode: {e}"));
            }
        }
    }

    /// A new connection: forget what belonged to the old one, then subscribe, re-authenticate
    /// and ask for what the panels show.
    fn on_opened(&mut self) {
        let held = matches!((&self.store.authority, &self.store.client), (Some(a), Some(c)) if a == c);
        self.want_authority |= held;
        self.store.reset_link();
        self.replay = ReplayControls::default();
        self.notice = None;
        self.send(ClientMessage::Subscribe { rate_hz: self.forms.rate_hz });
        if let Some(t) = self.token.clone() {
            self.send(ClientMessage::Authenticate { token: t });
        }
        self.send(ClientMessage::History);
        self.send(ClientMessage::ListSessions);
    }

    /// A heartbeat every [`HEARTBEAT_PERIOD_S`] while this client is an operator (tried while
    /// the link is down too: it costs nothing, and the role is only forgotten on a new one).
    fn heartbeat(&mut self) {
        if self.store.role == Some(Role::Operator) && self.now_s - self.last_heartbeat_s >= HEARTBEAT_PERIOD_S {
            self.last_heartbeat_s = self.now_s;
            self.send(ClientMessage::Heartbeat);
        }
    }

    /// Records a main button's rectangle (for [`GroundApp::widget_rects`]) and passes it on.
    /// The WebSocket address of the link, if there is one.
    fn link_url(&self) -> Option<String> {
        self.link.as_ref().map(|l| l.url().to_string())
    }

    fn track(&mut self, name: &str, r: egui::Response) -> egui::Response {
        self.rects.push((name.to_string(), r.rect));
        r
    }

    /// One frame's work without drawing: the link, heartbeats, history, the repaint timer.
    pub fn tick(&mut self, ctx: &egui::Context) {
        self.now_s = ctx.input(|i| i.time);
        self.poll_link();
        self.heartbeat();
        self.refresh_history();
        ctx.request_repaint_after(REPAINT_PERIOD);
    }

    /// Asks for the platform history when due (after acks, and periodically while connected).
    fn refresh_history(&mut self) {
        let connected = self.link.as_ref().is_some_and(|l| l.is_connected());
        let after_ack = self.history_due_s.is_some_and(|t| self.now_s >= t);
        let periodic = connected && self.now_s - self.last_history_s >= HISTORY_PERIOD_S;
        if after_ack || periodic {
            self.history_due_s = None;
            self.last_history_s = self.now_s;
            self.send(ClientMessage::History);
        }
    }

    /// Draws the whole screen into `ui`. `render_state` is eframe's wgpu state for the 3-D view.
    pub fn show(&mut self, ui: &mut egui::Ui, render_state: Option<&egui_wgpu::RenderState>) {
        if !self.styled {
            style::apply(ui.ctx());
            self.styled = true;
        }
        self.rects.clear();
        egui::Panel::top("status").show(ui, |ui| self.status_bar(ui));
        if !self.store.alerts.is_empty() {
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
    }

    /// The live alerts raised during a replay: red, above everything, until acknowledged.
    fn alert_banner(&mut self, ui: &mut egui::Ui) {
        let n = self.store.alerts.len();
        let Some(last) = self.store.alerts.last().cloned() else { return };
        ui.horizontal_wrapped(|ui| {
            let text = format!("LIVE RIG at t {:.1} s: {}", last.t_s, last.text);
            let r = ui.label(egui::RichText::new(text).color(egui::Color32::WHITE).strong().size(16.0));
            self.rects.push(("alert_banner".to_string(), r.rect));
            if n > 1 {
                ui.label(egui::RichText::new(format!("(+{} more)", n - 1)).color(egui::Color32::WHITE));
            }
            let b = ui.button(egui::RichText::new("Acknowledge").strong());
            if self.track("alert_ack", b).clicked() {
                self.store.acknowledge_alerts();
            }
        });
        if n > 1 {
            for a in self.store.alerts.iter().rev().skip(1).take(3) {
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
        if self.store.replaying {
            self.replay_header(ui);
        }
        let Some(rs) = render_state else {
            style::placeholder(ui, "3-D view: no wgpu render state (this renderer has none)");
            return;
        };
        let Some(frame) = self.store.shown() else {
            let why = if self.store.replaying {
                "3-D view: waiting for the replay's first frame"
            } else {
                "3-D view: waiting for the first telemetry frame"
            };
            style::placeholder(ui, why);
            return;
        };
        let scene = view3d::Scene::from_telemetry(frame, self.store.platform.as_ref(), self.wheel_angle_rad);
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
            ui.heading(egui::RichText::new("Hazardous command").color(style::DANGER));
            ui.label(&p.what);
            ui.label("It goes out with confirm: true.");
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
                self.command(p.command);
            }
            Some(false) => self.pending = None,
            None => {}
        }
    }
}

/// A command in a few words, for the history.
fn describe(c: &Command) -> String {
    match c {
        Command::SetMode { mode, confirm } => {
            format!("mode {}{}", mode.name(), if *confirm { " (confirmed)" } else { "" })
        }
        Command::SetGains { gains } => format!("gains Gp {:?} Gr {:?} γ {}", gains.gp, gains.gr, gains.gamma),
        Command::SetAttitudeTarget { euler_deg } => {
            format!("target φ {:.1}° θ {:.1}° ψ {:.1}°", euler_deg[0], euler_deg[1], euler_deg[2])
        }
        Command::SetWheelBias { rpm } => format!("wheel bias {rpm} rpm"),
        Command::Excitation { amplitude_n_m, frequency_hz, duration_s } => {
            format!("excitation {amplitude_n_m:?} N m, {frequency_hz} Hz, {duration_s} s")
        }
        Command::ThrusterPulse { valve, duration_s, .. } => format!("pulse valve {valve}, {duration_s} s"),
        Command::OverrideInterlock { interlock, overridden, .. } => {
            format!("{} {interlock:?}", if *overridden { "override" } else { "restore" })
        }
        Command::SetAttitudeSource { source } => format!("attitude source {source:?}"),
        Command::MomentumDump { confirm } => format!("momentum dump{}", if *confirm { " (confirmed)" } else { "" }),
        Command::SetAutoDump { enabled } => format!("auto dump {}", if *enabled { "on" } else { "off" }),
        other => other.name().replace('_', " "),
    }
}

impl eframe::App for GroundApp {
    fn logic(&mut self, ctx: &egui::Context, _frame: &mut eframe::Frame) {
        self.tick(ctx);
    }

    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let rs = frame.wgpu_render_state().cloned();
        self.show(ui, rs.as_ref());
        // The web build publishes the main buttons' rectangles for browser tests.
        #[cfg(target_arch = "wasm32")]
        {
            let held = matches!((&self.store.authority, &self.store.client), (Some(a), Some(c)) if a == c);
            crate::web::export_widget_rects(&self.rects, held);
            crate::web::export_state(&self.probe());
        }
    }
}
