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
            plot: PlotControls { window_s: 60.0, paused_at_s: None, shown: plots::default_shown() },
            replay: ReplayControls::default(),
            wheel_angle_rad: [0.0; 4],
            last_wheel_t_s: None,
            view3d: None,
            view3d_rendered: false,
            rects: Vec::new(),
            notice: None,
            styled: false,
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

    /// Whether the last frame drew the 3-D view with wgpu (false: the panel showed why not).
    pub fn view3d_rendered(&self) -> bool {
        self.view3d_rendered
    }

    /// Feeds one server message, as if the link had delivered it.
    pub fn apply(&mut self, m: ServerMessage) {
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
        if !ok && !matches!(m, ClientMessage::Heartbeat) {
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

    /// One frame's work without drawing: the link, heartbeats, the repaint timer.
    pub fn tick(&mut self, ctx: &egui::Context) {
        self.now_s = ctx.input(|i| i.time);
        self.poll_link();
        self.heartbeat();
        ctx.request_repaint_after(REPAINT_PERIOD);
    }

    /// Draws the whole screen into `ui`. `render_state` is eframe's wgpu state for the 3-D view.
    pub fn show(&mut self, ui: &mut egui::Ui, render_state: Option<&egui_wgpu::RenderState>) {
        if !self.styled {
            style::apply(ui.ctx());
            self.styled = true;
        }
        self.rects.clear();
        egui::Panel::top("status").show(ui, |ui| self.status_bar(ui));
        egui::Panel::left("commands").resizable(true).default_size(300.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| self.command_panels(ui));
        });
        egui::Panel::bottom("events").resizable(true).default_size(190.0).show(ui, |ui| self.bottom_panel(ui));
        egui::Panel::right("plots").resizable(true).default_size(460.0).show(ui, |ui| self.plots_panel(ui));
        egui::CentralPanel::default().show(ui, |ui| self.view3d_panel(ui, render_state));
        self.confirm_dialog(ui);
    }

    /// The 3-D view of the shown frame (live or replay), drawn by [`view3d`] with wgpu.
    fn view3d_panel(&mut self, ui: &mut egui::Ui, render_state: Option<&egui_wgpu::RenderState>) {
        self.view3d_rendered = false;
        let Some(rs) = render_state else {
            style::placeholder(ui, "3-D view: no wgpu render state (this renderer has none)");
            return;
        };
        let Some(frame) = self.store.shown() else {
            style::placeholder(ui, "3-D view: waiting for the first telemetry frame");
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
        }
    }
}
