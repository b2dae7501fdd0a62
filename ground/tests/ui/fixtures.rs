//! What the UI tests share: the made-up platform and telemetry, the harness, snapshot helpers.

pub use egui_kittest::kittest::{NodeT, Queryable};
pub use egui_kittest::{Harness, SnapshotOptions};
pub use ground::app::GroundApp;
pub use ground::link::Incoming;
pub use shared::attitude::{Euler321, quat_from_euler};
pub use shared::mode::{Command, Event, EventKind, Mode};
pub use shared::protocol::{
    AckStatus, Bucket, ClientMessage, PlatformSummary, ReplayAction, Role, ServerMessage, SessionEntry,
};
pub use shared::rig::{GainSet, Interlock};
pub use shared::telemetry::{
    ActuatorCommands, AttitudeEstimate, Health, LoopTiming, MoiEstimate, MomentumStatus, Sequence, SequencePhase,
    Telemetry,
};

/// Window size [points] (the native window's default).
pub const SIZE: [f32; 2] = [1400.0, 900.0];
/// Per-pixel threshold (kittest's default: weighted squared YIQ distance) and most pixels
/// allowed over it. Zero: on this machine's lavapipe (llvmpipe, Mesa, Vulkan) the renders are
/// identical from run to run, and changing one letter of a button label ("Send gains" →
/// "Send gainz") changes 18 pixels, so any allowance near that would let such a change through.
/// Another Mesa version may anti-alias text differently: regenerate the snapshots there.
pub const THRESHOLD: f32 = 0.6;
pub const MAX_FAILED_PIXELS: usize = 0;
pub const ME: &str = "client-1@127.0.0.1:50000";

pub fn platform() -> PlatformSummary {
    PlatformSummary {
        period_s: 0.005,
        hardware: "simulated".into(),
        modes: Mode::ALL.to_vec(),
        tilt_limit_deg: 25.0,
        tilt_trip_deg: 25.0,
        recover_rearm_deg: 20.0,
        gimbal_lock_angle_deg: 90.0,
        lamp_direction_inertial: [0.984807753012208, 0.0, -0.17364817766693033],
    }
}

pub fn hello(role: Role, authority: Option<&str>) -> ServerMessage {
    ServerMessage::Hello {
        protocol_version: shared::protocol::PROTOCOL_VERSION,
        session_id: "serve-1740830400000-4242".into(),
        role,
        client: ME.into(),
        platform: platform(),
        authority: authority.map(str::to_string),
        latest: None,
    }
}

/// Frame `i` of a made-up RW-mode run at 20 Hz: a slow attitude oscillation, wheels near
/// 1500 rpm, gimbals locked at 90°, MOI estimates converging.
pub fn frame(i: u64) -> Telemetry {
    let t = i as f64 * 0.05;
    let e = Euler321 { phi: 0.04 * (0.5 * t).sin(), theta: -0.03 * (0.3 * t).cos(), psi: 0.2 + 0.01 * t };
    let q = quat_from_euler(&e);
    let att = AttitudeEstimate {
        q: [q.w, q.i, q.j, q.k],
        euler_rad: [e.phi, e.theta, e.psi],
        omega_rad_s: [0.02 * (0.5 * t).cos(), 0.009 * (0.3 * t).sin(), 0.01],
    };
    let w = 157.0 + (t * 0.2).sin();
    Telemetry {
        seq: i * 10,
        t_s: t,
        mode: Mode::Rw,
        attitude: att,
        attitude_dmu: att,
        attitude_mekf: att,
        target_q: [1.0, 0.0, 0.0, 0.0],
        wheel_speed_rad_s: [w, w - 0.5, w + 0.3, w - 0.1],
        gamma_rad: [std::f64::consts::FRAC_PI_2; 4],
        gamma_dot_rad_s: [0.0; 4],
        commands: ActuatorCommands {
            wheel_torque_n_m: [0.002 * (t).sin(), -0.001, 0.0005 * (t).cos(), 0.0],
            wheel_accel_rad_s2: [0.4 * (t).sin(), -0.2, 0.1 * (t).cos(), 0.0],
            gimbal_rate_rad_s: [0.0; 4],
            gimbal_lock: [true; 4],
            valves: [false; 8],
            torque_demand_n_m: [0.001, -0.0004, 0.002],
        },
        supply_pressure_pa: 2.0e7,
        regulated_pressure_pa: 6.9e5,
        moi: MoiEstimate {
            running: true,
            x: [1.2 + 0.1 / (1.0 + t), 0.01, -0.02, 1.3, 0.0, 2.1 - 0.1 / (1.0 + t), 0.001, -0.002, 0.05],
            sigma: Some([0.01; 9]),
            condition_number: Some(40.0 + 100.0 / (1.0 + t)),
            samples: i,
        },
        health: Health { tilt_rad: (e.phi.cos() * e.theta.cos()).acos(), sun_present: true, ..Default::default() },
        timing: LoopTiming { tick_s: 3e-6, jitter_s: 1e-4, overruns: 0, wall_unix_ns: 0 },
        truth: None,
        ..Default::default()
    }
}

/// An app that has heard the platform's hello (as the operator holding authority) and `n`
/// telemetry frames.
pub fn fed_app(n: u64) -> GroundApp {
    let mut app = GroundApp::offline();
    app.apply(hello(Role::Operator, Some(ME)));
    for i in 0..n {
        app.apply(ServerMessage::Telemetry { replay: false, frame: Box::new(frame(i)) });
    }
    app
}

pub fn harness(app: GroundApp) -> Harness<'static, GroundApp> {
    Harness::builder().with_size(SIZE).wgpu().build_eframe(move |_cc| app)
}

/// The commands sent, in order.
pub fn commands(app: &GroundApp) -> Vec<(u64, Command)> {
    app.sent()
        .iter()
        .filter_map(|m| match m {
            ClientMessage::Command { id, command } => Some((*id, command.clone())),
            _ => None,
        })
        .collect()
}

/// The last message sent that is not a heartbeat.
pub fn last_sent(app: &GroundApp) -> Option<&ClientMessage> {
    app.sent().iter().rev().find(|m| !matches!(m, ClientMessage::Heartbeat))
}

pub fn snapshot_options() -> SnapshotOptions {
    SnapshotOptions::new().threshold(THRESHOLD).max_failed_pixels(MAX_FAILED_PIXELS)
}

/// Masks the 3-D view and compares the frame with snapshot `name`, saying what it shows.
pub fn snapshot(h: &mut Harness<'static, GroundApp>, name: &str, what: &str) {
    mask_view3d(h);
    println!("snapshot {name}: {what}; threshold {THRESHOLD}, ≤ {MAX_FAILED_PIXELS} pixels");
    h.snapshot_options(name, &snapshot_options());
}

/// Masks the 3-D view's rectangle (see the module comment), less the confirmation dialog where
/// one lies over it.
pub fn mask_view3d(h: &mut Harness<'static, GroundApp>) {
    let rects = h.state().widget_rects();
    let find = |name: &str| rects.iter().find(|(n, _)| n == name).map(|(_, r)| *r);
    let Some(v) = find("view3d") else { return };
    // The hole is the dialog less its rounded corners, where the 3-D view shows through.
    match find("confirm_dialog").map(|d| d.shrink(8.0).intersect(v)).filter(|d| d.is_positive()) {
        None => h.mask(v),
        Some(d) => {
            // Four strips around the dialog.
            for r in [
                egui::Rect::from_min_max(v.min, egui::pos2(v.max.x, d.min.y)),
                egui::Rect::from_min_max(egui::pos2(v.min.x, d.max.y), v.max),
                egui::Rect::from_min_max(egui::pos2(v.min.x, d.min.y), egui::pos2(d.min.x, d.max.y)),
                egui::Rect::from_min_max(egui::pos2(d.max.x, d.min.y), egui::pos2(v.max.x, d.max.y)),
            ] {
                if r.is_positive() {
                    h.mask(r);
                }
            }
        }
    }
}

pub const SESSION: &str = "stabilize-1740830000000-4100.mcap";

pub fn sessions() -> ServerMessage {
    ServerMessage::Sessions {
        sessions: vec![SessionEntry { name: SESSION.into(), bytes: 1 << 20, duration_s: Some(120.0), live: false }],
    }
}

pub fn replay_state(t_s: f64, playing: bool) -> ServerMessage {
    ServerMessage::Replay { session: SESSION.into(), playing, speed: 1.0, t_s, duration_s: 120.0 }
}

/// A replayed frame at `t_s`: mode CMG, so it cannot be mistaken for the live (RW) one.
pub fn replayed(t_s: f64) -> ServerMessage {
    let mut f = frame((t_s / 0.05).round() as u64);
    f.t_s = t_s;
    f.mode = Mode::Cmg;
    ServerMessage::Telemetry { replay: true, frame: Box::new(f) }
}

pub fn seeks(app: &GroundApp) -> Vec<f64> {
    app.sent()
        .iter()
        .filter_map(|m| match m {
            ClientMessage::ReplayControl { control: ReplayAction::Seek { t_s, .. } } => Some(*t_s),
            _ => None,
        })
        .collect()
}

/// A node's text (egui puts a label's text in the AccessKit label or value).
pub fn text_of(n: &egui_kittest::Node<'_>) -> String {
    n.accesskit_node().label().or_else(|| n.value()).unwrap_or_default()
}

/// Clicks the widget labelled `label` after scrolling it into view (the left panel scrolls).
pub fn click_in_view(h: &mut Harness<'static, GroundApp>, label: &str) {
    h.get_by_label(label).scroll_to_me();
    h.run();
    h.get_by_label(label).click();
    h.run();
}

pub fn rect_of(h: &Harness<'static, GroundApp>, name: &str) -> egui::Rect {
    h.state().widget_rects().into_iter().find(|(n, _)| n == name).map(|(_, r)| r).unwrap_or_else(|| panic!("no {name}"))
}

/// An app replaying SESSION (opened by a click), paused at 0 with the frame at the start.
pub fn replaying_harness() -> Harness<'static, GroundApp> {
    let mut app = fed_app(200);
    app.apply(sessions());
    let mut h = harness(app);
    h.run();
    click_in_view(&mut h, "Open");
    h.state_mut().apply(replay_state(0.0, false));
    h.state_mut().apply(replayed(0.0));
    h.run();
    h
}
