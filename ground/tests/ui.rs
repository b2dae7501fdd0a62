//! The ground station's screen, driven like a person would (egui_kittest: clicks and text
//! through AccessKit), rendered with kittest's wgpu renderer (lavapipe here). The app is
//! offline: server messages are fed with `GroundApp::apply`, and `GroundApp::sent` shows what
//! each click sent.
//!
//! Snapshots are `tests/snapshots/ui_*.png`; `UPDATE_SNAPSHOTS=1 cargo test -p ground --test ui`
//! rewrites them. They are compared at kittest's per-pixel threshold 0.6 (weighted squared YIQ
//! distance) with at most `MAX_FAILED_PIXELS` differing pixels, and they mask the 3-D view (a
//! magenta rectangle): it is drawn by `view3d` and checked by its own tests, so these snapshots
//! stay those of the panels around it.

use egui_kittest::kittest::{NodeT, Queryable};
use egui_kittest::{Harness, SnapshotOptions};
use ground::app::GroundApp;
use ground::link::Incoming;
use shared::attitude::{Euler321, quat_from_euler};
use shared::mode::{Command, Event, EventKind, GainSet, Interlock, Mode};
use shared::protocol::{
    AckStatus, Bucket, ClientMessage, PlatformSummary, ReplayAction, Role, ServerMessage, SessionEntry,
};
use shared::telemetry::{
    ActuatorCommands, AttitudeEstimate, Health, LoopTiming, MoiEstimate, MomentumStatus, Sequence, SequencePhase,
    Telemetry,
};

/// Window size [points] (the native window's default).
const SIZE: [f32; 2] = [1400.0, 900.0];
/// Per-pixel threshold (kittest's default: weighted squared YIQ distance) and most pixels
/// allowed over it. Zero: on this machine's lavapipe (llvmpipe, Mesa, Vulkan) the renders are
/// identical from run to run, and changing one letter of a button label ("Send gains" →
/// "Send gainz") changes 18 pixels, so any allowance near that would let such a change through.
/// Another Mesa version may anti-alias text differently: regenerate the snapshots there.
const THRESHOLD: f32 = 0.6;
const MAX_FAILED_PIXELS: usize = 0;
const ME: &str = "client-1@127.0.0.1:50000";

fn platform() -> PlatformSummary {
    PlatformSummary {
        period_s: 0.005,
        hardware: "simulated".into(),
        modes: Mode::ALL.to_vec(),
        tilt_limit_deg: 25.0,
        gimbal_lock_angle_deg: 90.0,
        lamp_direction_inertial: [0.984807753012208, 0.0, -0.17364817766693033],
    }
}

fn hello(role: Role, authority: Option<&str>) -> ServerMessage {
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
fn frame(i: u64) -> Telemetry {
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
        timing: LoopTiming { tick_s: 3e-6, jitter_s: 1e-4, overruns: 0 },
        truth: None,
        ..Default::default()
    }
}

/// An app that has heard the platform's hello (as the operator holding authority) and `n`
/// telemetry frames.
fn fed_app(n: u64) -> GroundApp {
    let mut app = GroundApp::offline();
    app.apply(hello(Role::Operator, Some(ME)));
    for i in 0..n {
        app.apply(ServerMessage::Telemetry { replay: false, frame: Box::new(frame(i)) });
    }
    app
}

fn harness(app: GroundApp) -> Harness<'static, GroundApp> {
    Harness::builder().with_size(SIZE).wgpu().build_eframe(move |_cc| app)
}

/// The commands sent, in order.
fn commands(app: &GroundApp) -> Vec<(u64, Command)> {
    app.sent()
        .iter()
        .filter_map(|m| match m {
            ClientMessage::Command { id, command } => Some((*id, command.clone())),
            _ => None,
        })
        .collect()
}

/// The last message sent that is not a heartbeat.
fn last_sent(app: &GroundApp) -> Option<&ClientMessage> {
    app.sent().iter().rev().find(|m| !matches!(m, ClientMessage::Heartbeat))
}

fn snapshot_options() -> SnapshotOptions {
    SnapshotOptions::new().threshold(THRESHOLD).max_failed_pixels(MAX_FAILED_PIXELS)
}

/// Masks the 3-D view and compares the frame with snapshot `name`, saying what it shows.
fn snapshot(h: &mut Harness<'static, GroundApp>, name: &str, what: &str) {
    mask_view3d(h);
    println!("snapshot {name}: {what}; threshold {THRESHOLD}, ≤ {MAX_FAILED_PIXELS} pixels");
    h.snapshot_options(name, &snapshot_options());
}

/// Masks the 3-D view's rectangle (see the module comment), less the confirmation dialog where
/// one lies over it.
fn mask_view3d(h: &mut Harness<'static, GroundApp>) {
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

#[test]
fn mode_buttons_send_set_mode_and_thrusters_wait_for_confirmation() {
    let mut h = harness(fed_app(40));
    h.run();
    h.get_by_label("RW").click();
    h.run();
    let c = commands(h.state());
    println!("after clicking RW: {c:?}");
    assert_eq!(c, vec![(1, Command::SetMode { mode: Mode::Rw, confirm: false })]);

    h.get_by_label("Thrusters").click();
    h.run();
    let pending = h.state().pending_confirmation().cloned();
    println!("after clicking Thrusters: {} commands, pending {pending:?}", commands(h.state()).len());
    assert_eq!(commands(h.state()).len(), 1, "nothing sent before confirmation");
    assert_eq!(pending.map(|p| p.command), Some(Command::SetMode { mode: Mode::Thrusters, confirm: true }));
    h.get_by_label_contains("Switch to THRUSTERS mode");

    h.get_by_label("Cancel").click();
    h.run();
    println!("after Cancel: {} commands, pending {:?}", commands(h.state()).len(), h.state().pending_confirmation());
    assert_eq!(commands(h.state()).len(), 1, "cancel sends nothing");
    assert!(h.state().pending_confirmation().is_none());

    h.get_by_label("Thrusters").click();
    h.run();
    h.get_by_label("Confirm").click();
    h.run();
    let c = commands(h.state());
    println!("after Thrusters + Confirm: {c:?}");
    assert_eq!(c.len(), 2);
    assert_eq!(c[1], (2, Command::SetMode { mode: Mode::Thrusters, confirm: true }));
    assert!(h.state().pending_confirmation().is_none());
    // Each command is noted for its acks.
    let noted: Vec<u64> = h.state().store().sent.iter().map(|s| s.id).collect();
    assert_eq!(noted, vec![1, 2]);
}

#[test]
fn overriding_an_interlock_needs_confirmation() {
    let mut h = harness(fed_app(10));
    h.run();
    h.get_by_label("Interlocks").click();
    h.run();
    h.get_by_label("Override tilt").click();
    h.run();
    assert!(commands(h.state()).is_empty(), "nothing sent before confirmation");
    h.get_by_label("Confirm").click();
    h.run();
    let c = commands(h.state());
    println!("after Override tilt + Confirm: {c:?}");
    assert_eq!(
        c,
        vec![(1, Command::OverrideInterlock { interlock: Interlock::Tilt, overridden: true, confirm: true })]
    );
}

#[test]
fn gains_outside_eq11_are_refused_in_the_ui_with_the_reason() {
    let mut h = harness(fed_app(10));
    h.run();
    h.get_by_label("Gp x").set_text_value_accesskit("12");
    h.run();
    h.get_by_label("Send gains").click();
    h.run();
    let reason = h.get_by_label_contains("not sent:").value().unwrap_or_default();
    println!("Gp x 12, γ 5 → shown: {reason:?}; commands sent: {}", commands(h.state()).len());
    assert!(commands(h.state()).is_empty(), "an invalid gain set is not sent");
    assert!(reason.contains("λmax(G_p) = 12 exceeds 2γ = 10"), "{reason}");

    h.get_by_label("Gp x").set_text_value_accesskit("6.3");
    h.run();
    h.get_by_label("Send gains").click();
    h.run();
    let c = commands(h.state());
    println!("Gp x 6.3 → sent {c:?}");
    assert_eq!(
        c,
        vec![(1, Command::SetGains { gains: GainSet { gp: [6.3, 6.3, 7.2], gr: [5.0, 5.0, 8.0], gamma: 5.0 } })]
    );
    assert!(h.query_by_label_contains("not sent:").is_none(), "the refusal is cleared");

    // A non-positive rate gain: not positive definite.
    h.get_by_label("Gr z").set_text_value_accesskit("0");
    h.run();
    h.get_by_label("Send gains").click();
    h.run();
    let reason = h.get_by_label_contains("not sent:").value().unwrap_or_default();
    println!("Gr z 0 → shown: {reason:?}");
    assert!(reason.contains("G_r z = 0"));
    assert_eq!(commands(h.state()).len(), 1);
}

#[test]
fn set_point_beyond_tilt_limit_less_margin_is_refused() {
    let mut h = harness(fed_app(10));
    h.run();
    h.get_by_label("θ target [deg]").set_text_value_accesskit("21");
    h.run();
    h.get_by_label("Send set-point").click();
    h.run();
    let reason = h.get_by_label_contains("not sent:").value().unwrap_or_default();
    println!("θ 21° with a 25° interlock → shown: {reason:?}");
    assert!(commands(h.state()).is_empty());
    assert!(reason.contains("21.0°") && reason.contains("20.0°"), "{reason}");
    h.get_by_label("θ target [deg]").set_text_value_accesskit("12");
    h.get_by_label("ψ target [deg]").set_text_value_accesskit("90");
    h.run();
    h.get_by_label("Send set-point").click();
    h.run();
    let c = commands(h.state());
    println!("θ 12°, ψ 90° → sent {c:?}");
    assert_eq!(c, vec![(1, Command::SetAttitudeTarget { euler_deg: [0.0, 12.0, 90.0] })]);
}

#[test]
fn widget_rects_name_the_main_buttons_where_they_are() {
    let mut h = harness(fed_app(10));
    h.run();
    let rects = h.state().widget_rects();
    let names: Vec<&str> = rects.iter().map(|(n, _)| n.as_str()).collect();
    println!("{} rects: {names:?}", rects.len());
    for m in Mode::ALL {
        let name = format!("mode_{}", m.name());
        let r = rects.iter().find(|(n, _)| *n == name).map(|(_, r)| *r);
        let r = r.unwrap_or_else(|| panic!("{name} missing"));
        assert!(r.width() > 10.0 && r.height() > 10.0, "{name}: {r:?}");
    }
    let rw = rects.iter().find(|(n, _)| n == "mode_rw").map(|(_, r)| *r).unwrap_or(egui::Rect::NOTHING);
    let node = h.get_by_label("RW").rect();
    println!("mode_rw {rw:?}, AccessKit node {node:?}");
    assert!((rw.center() - node.center()).length() < 1.0, "the exported rect is the button's");
    assert!(names.contains(&"view3d") && names.contains(&"gains_send"));
}

#[test]
fn the_3d_panel_draws_with_the_wgpu_render_state() {
    // No telemetry yet: the panel says so. `GroundApp::new` takes the creation context's render
    // state, as eframe gives it.
    let mut h = Harness::builder().with_size(SIZE).wgpu().build_eframe(|cc| {
        let info = cc.wgpu_render_state.as_ref().map(|rs| rs.adapter.get_info());
        println!("wgpu adapter: {:?}", info.map(|i| (i.name, i.backend, i.device_type)));
        GroundApp::new(cc, None)
    });
    h.run();
    h.get_by_label_contains("waiting for the first telemetry frame");
    assert!(!h.state().view3d_rendered());
    // With telemetry and kittest's wgpu render state, the 3-D view draws.
    h.state_mut().apply(ServerMessage::Telemetry { replay: false, frame: Box::new(frame(0)) });
    h.run();
    let r = h.state().widget_rects().into_iter().find(|(n, _)| n == "view3d").map(|(_, r)| r);
    println!("3-D view drawn: {}, rect {r:?}", h.state().view3d_rendered());
    assert!(h.state().view3d_rendered());
    let r = r.unwrap_or(egui::Rect::NOTHING);
    assert!(r.width() > 300.0 && r.height() > 300.0);
}

#[test]
fn snapshot_main_screen() {
    let mut app = fed_app(400);
    app.apply(ServerMessage::Event {
        event: Event { t_s: 0.5, kind: EventKind::ModeChange, message: "idle -> rw".into() },
    });
    app.apply(ServerMessage::Event {
        event: Event {
            t_s: 3.0,
            kind: EventKind::CommandRejected,
            message: "thruster mode is hazardous: send it again with confirm: true".into(),
        },
    });
    app.apply(ServerMessage::Event {
        event: Event {
            t_s: 9.0,
            kind: EventKind::InterlockTrip,
            message: "tilt 25.3° at or beyond the 25.0° trip level".into(),
        },
    });
    let mut h = harness(app);
    h.run();
    h.get_by_label("RW").click();
    h.run();
    h.state_mut().apply(ServerMessage::Ack { id: 1, status: AckStatus::Completed, reason: None });
    h.run();
    // Hover the rates plot at t ≈ 12 s: the linked cursor marks the same t on every plot.
    let rates = h.state().widget_rects().into_iter().find(|(n, _)| n == "plot_rates").map(|(_, r)| r);
    let rates = rates.unwrap_or_else(|| panic!("no rates plot"));
    h.hover_at(egui::pos2(rates.left() + 0.6 * rates.width(), rates.center().y));
    h.run();
    snapshot(&mut h, "ui_main", "400 frames (20 s), 3 events, 1 command completed, cursor on the rates plot");
}

#[test]
fn snapshot_confirmation_dialog() {
    let mut h = harness(fed_app(100));
    h.run();
    h.get_by_label("Thrusters").click();
    h.run();
    snapshot(&mut h, "ui_confirm", "the thrusters confirmation");
}

#[test]
fn replay_panel_lists_opens_plays_and_goes_back_to_live() {
    let mut app = fed_app(100);
    app.apply(ServerMessage::Sessions {
        sessions: vec![
            SessionEntry {
                name: "stabilize-1740830000000-4100.mcap".into(),
                bytes: 1 << 20,
                duration_s: Some(600.0),
                live: false,
            },
            SessionEntry { name: "serve-1740830400000-4242.mcap".into(), bytes: 4096, duration_s: None, live: true },
        ],
    });
    let mut h = harness(app);
    h.run();
    if let Some(first) = h.get_all_by_label("Open").next() {
        first.click();
    }
    h.run();
    println!("after Open: last sent {:?}", last_sent(h.state()));
    assert_eq!(
        last_sent(h.state()),
        Some(&ClientMessage::ReplayOpen { session: "stabilize-1740830000000-4100.mcap".into() })
    );
    h.state_mut().apply(ServerMessage::Replay {
        session: "stabilize-1740830000000-4100.mcap".into(),
        playing: false,
        speed: 1.0,
        t_s: 0.0,
        duration_s: 600.0,
    });
    for i in 0..60 {
        let mut f = frame(i);
        f.mode = Mode::Cmg;
        h.state_mut().apply(ServerMessage::Telemetry { replay: true, frame: Box::new(f) });
    }
    h.run();
    // The views follow the replay: the shown frame is the replay's.
    assert_eq!(h.state().store().shown().map(|t| t.mode), Some(Mode::Cmg));
    assert!(h.query_all_by_label_contains("REPLAY").count() >= 2, "the badge and the replay header");
    click_in_view(&mut h, "Play replay");
    assert_eq!(last_sent(h.state()), Some(&ClientMessage::ReplayControl { control: ReplayAction::Play }));
    snapshot(&mut h, "ui_replay", "a replay opened, 60 replayed frames");
    h.get_by_label("Back to live").click();
    h.run();
    println!("after Back to live: last sent {:?}", last_sent(h.state()));
    assert_eq!(last_sent(h.state()), Some(&ClientMessage::ReplayClose));
}

#[test]
fn a_new_connection_resubscribes_reauthenticates_and_asks_for_authority_again() {
    let mut h = harness(GroundApp::offline());
    h.run();
    h.get_by_label("Operator token").set_text_value_accesskit("8c1f0e9a4b7d2c6e5f3a1b0c9d8e7f6a");
    h.run();
    h.get_by_label("Authenticate").click();
    h.run();
    let token = "8c1f0e9a4b7d2c6e5f3a1b0c9d8e7f6a".to_string();
    assert_eq!(last_sent(h.state()), Some(&ClientMessage::Authenticate { token: token.clone() }));
    // The platform makes us operator; we hold authority; then the link drops and reopens.
    h.state_mut().apply(hello(Role::Operator, Some(ME)));
    let before = h.state().sent().len();
    h.state_mut().incoming(Incoming::Opened);
    let after: Vec<ClientMessage> =
        h.state().sent()[before..].iter().filter(|m| !matches!(m, ClientMessage::Heartbeat)).cloned().collect();
    println!("on the new connection: {after:?}; role {:?}", h.state().store().role);
    assert_eq!(
        after,
        vec![
            ClientMessage::Subscribe { rate_hz: 20.0 },
            ClientMessage::Authenticate { token },
            ClientMessage::History,
            ClientMessage::ListSessions
        ]
    );
    assert_eq!(h.state().store().role, None, "the old connection's role is forgotten");
    assert_eq!(h.state().store().authority, None);
    // Operator again on the new connection: authority is asked for, never taken over.
    h.state_mut().apply(hello(Role::Operator, None));
    println!("after the new hello: {:?}", last_sent(h.state()));
    assert_eq!(last_sent(h.state()), Some(&ClientMessage::RequestAuthority { take_over: false }));
}

#[test]
fn operators_send_a_heartbeat_every_half_second() {
    let mut viewer = GroundApp::offline();
    viewer.apply(hello(Role::Viewer, None));
    // The app's clock is egui's, which advances by the step time: 1/60 s, so 600 steps are 10 s.
    let mut h = Harness::builder().with_size(SIZE).with_step_dt(1.0 / 60.0).wgpu().build_eframe(move |_cc| viewer);
    h.run_steps(600);
    let beats =
        |h: &Harness<'static, GroundApp>| h.state().sent().iter().filter(|m| **m == ClientMessage::Heartbeat).count();
    println!("viewer, 10 s: {} heartbeats", beats(&h));
    assert_eq!(beats(&h), 0);
    h.state_mut().apply(hello(Role::Operator, None));
    h.run_steps(600);
    let n = beats(&h);
    println!("operator, 10 s at 60 steps/s: {n} heartbeats (0.5 s period: 20, ±1 for the step grid)");
    assert!((19..=21).contains(&n), "{n}");
}

#[test]
fn reports_panel_lists_diagnosis_reports_with_links() {
    let mut app = fed_app(10);
    app.apply(ServerMessage::Reports {
        reports: vec![shared::protocol::ReportEntry {
            name: "rig-a".into(),
            url: "/reports/rig-a/index.html".into(),
            accepted: vec!["coulomb_friction".into(), "gimbal_lag".into()],
        }],
    });
    let mut h = harness(app);
    h.run();
    h.get_by_label("Diagnosis reports").click();
    h.run();
    h.get_by_label("List reports").click();
    h.run();
    println!("after List reports: last sent {:?}", last_sent(h.state()));
    assert_eq!(last_sent(h.state()), Some(&ClientMessage::ListReports));
    assert!(h.query_by_label("rig-a: coulomb_friction, gimbal_lag").is_some(), "the report's row");
    let links = h.get_all_by_label("Open").count();
    println!("report row shown with {links} Open link(s)");
    assert_eq!(links, 1, "one Open link, for the report (no sessions listed)");
}

const SESSION: &str = "stabilize-1740830000000-4100.mcap";

fn sessions() -> ServerMessage {
    ServerMessage::Sessions {
        sessions: vec![SessionEntry { name: SESSION.into(), bytes: 1 << 20, duration_s: Some(120.0), live: false }],
    }
}

fn replay_state(t_s: f64, playing: bool) -> ServerMessage {
    ServerMessage::Replay { session: SESSION.into(), playing, speed: 1.0, t_s, duration_s: 120.0 }
}

/// A replayed frame at `t_s`: mode CMG, so it cannot be mistaken for the live (RW) one.
fn replayed(t_s: f64) -> ServerMessage {
    let mut f = frame((t_s / 0.05).round() as u64);
    f.t_s = t_s;
    f.mode = Mode::Cmg;
    ServerMessage::Telemetry { replay: true, frame: Box::new(f) }
}

fn seeks(app: &GroundApp) -> Vec<f64> {
    app.sent()
        .iter()
        .filter_map(|m| match m {
            ClientMessage::ReplayControl { control: ReplayAction::Seek { t_s } } => Some(*t_s),
            _ => None,
        })
        .collect()
}

/// A node's text (egui puts a label's text in the AccessKit label or value).
fn text_of(n: &egui_kittest::Node<'_>) -> String {
    n.accesskit_node().label().or_else(|| n.value()).unwrap_or_default()
}

/// Clicks the widget labelled `label` after scrolling it into view (the left panel scrolls).
fn click_in_view(h: &mut Harness<'static, GroundApp>, label: &str) {
    h.get_by_label(label).scroll_to_me();
    h.run();
    h.get_by_label(label).click();
    h.run();
}

fn rect_of(h: &Harness<'static, GroundApp>, name: &str) -> egui::Rect {
    h.state().widget_rects().into_iter().find(|(n, _)| n == name).map(|(_, r)| r).unwrap_or_else(|| panic!("no {name}"))
}

/// An app replaying SESSION (opened by a click), paused at 0 with the frame at the start.
fn replaying_harness() -> Harness<'static, GroundApp> {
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

/// Between Open and the replay's first frame the views show no frame (never the live one under
/// the REPLAY badge); then the recording's. The top bar stays the live rig's throughout.
#[test]
fn open_shows_the_recording_never_the_live_frame() {
    let mut app = fed_app(200);
    app.apply(sessions());
    let mut h = harness(app);
    h.run();
    h.get_by_label("Open").click();
    h.run();
    let shown = h.state().store().shown().map(|t| t.t_s);
    println!("after Open, before any replay message: shown frame {shown:?}");
    assert_eq!(last_sent(h.state()), Some(&ClientMessage::ReplayOpen { session: SESSION.into() }));
    assert!(shown.is_none(), "no live frame under the REPLAY badge");
    assert!(
        h.query_all_by_label_contains("waiting for the replay's first frame").count() >= 2,
        "3-D view and plots wait"
    );
    h.state_mut().apply(replay_state(0.0, false));
    h.state_mut().apply(replayed(0.0));
    h.state_mut().apply(ServerMessage::Telemetry { replay: false, frame: Box::new(frame(201)) });
    h.run();
    let p = h.state().probe();
    println!("then: replay frame t {}, live mode {}", p["replay_frame_t_s"], p["live"]["mode"]);
    assert_eq!(h.state().store().shown().map(|t| t.mode), Some(Mode::Cmg));
    assert_eq!(p["live"]["mode"], "rw", "the top bar keeps the live mode");
    h.get_by_label("mode RW");
    h.get_by_label_contains("recorded t 0.00 s");
}

/// While playing, the timeline shows the platform's position (which follows the frames, within
/// 0.1 s); playing and pausing send no seek; one drag of the timeline sends exactly one seek, to
/// where it was let go, followed by one range query for the plots.
#[test]
fn the_timeline_follows_playback_and_a_drag_is_one_seek() {
    let mut h = replaying_harness();
    click_in_view(&mut h, "Play replay");
    let mut worst: f64 = 0.0;
    for k in 1..=40 {
        let t = k as f64 * 0.05;
        h.state_mut().apply(replayed(t));
        h.state_mut().apply(replay_state(t, true));
        h.run();
        let p = h.state().probe();
        let (pos, shown) = (p["replay"]["t_s"].as_f64().unwrap_or(-1.0), p["replay_frame_t_s"].as_f64().unwrap_or(9.0));
        worst = worst.max((pos - shown).abs());
    }
    let label = text_of(&h.get_by_label_contains("/ 120.00 s"));
    println!(
        "after 2 s of play: timeline label {label:?}; worst |position − frame shown| {worst:.3} s; seeks sent {:?}",
        seeks(h.state())
    );
    assert!(label.starts_with("2.00 /"), "{label}");
    assert!(worst <= 0.1);
    assert!(seeks(h.state()).is_empty(), "playing sends no seek");
    click_in_view(&mut h, "Pause replay");
    h.state_mut().apply(replay_state(2.0, false));
    h.run_steps(5);
    println!("after Pause: seeks sent {:?}", seeks(h.state()));
    assert!(seeks(h.state()).is_empty(), "pausing sends no seek (no rounding seek)");
    // Drag the timeline from 2 s to three quarters of its width and let go.
    let r = rect_of(&h, "replay_timeline");
    let y = r.center().y;
    h.hover_at(egui::pos2(r.left() + 6.0, y));
    h.run();
    h.drag_at(egui::pos2(r.left() + 6.0, y));
    h.run();
    for k in 1..=10 {
        h.hover_at(egui::pos2(r.left() + 6.0 + (0.75 * r.width() - 6.0) * k as f32 / 10.0, y));
        h.run();
    }
    let during = seeks(h.state()).len();
    h.drop_at(egui::pos2(r.left() + 0.75 * r.width(), y));
    h.run();
    h.run();
    let s = seeks(h.state());
    let range = h.state().sent().iter().rev().find_map(|m| match m {
        ClientMessage::RangeQuery { field, fields, t0_s, t1_s, .. } => {
            Some((field.clone(), fields.len(), *t0_s, *t1_s))
        }
        _ => None,
    });
    println!("drag to 3/4: {during} seeks while dragging, then {s:?}; range query {range:?}");
    assert_eq!(during, 0, "nothing sent while dragging");
    assert_eq!(s.len(), 1, "exactly one seek");
    assert!((s[0] - 90.0).abs() < 4.0, "near 3/4 of 120 s: {}", s[0]);
    let (field, more, t0, t1) = range.unwrap_or_default();
    assert_eq!(field, "attitude.euler_rad.0");
    assert!(more >= 10 && (t1 - s[0]).abs() < 1e-9 && (t0 - (s[0] - 60.0)).abs() < 1e-9);
    h.run_steps(5);
    assert_eq!(seeks(h.state()).len(), 1, "no seek after the gesture");
}

/// After a seek the plots show the recorded data of the window before the new position (from
/// the range replies): no plot blank, none with a line across the jump.
#[test]
fn plots_after_a_seek_show_recorded_data_not_a_bridge() {
    let mut h = replaying_harness();
    for k in 1..=100 {
        h.state_mut().apply(replayed(k as f64 * 0.05));
    }
    h.state_mut().apply(replay_state(5.0, false));
    h.run();
    click_in_view(&mut h, "+10 s");
    let s = seeks(h.state());
    let (fields, t0, t1, buckets) = h
        .state()
        .sent()
        .iter()
        .rev()
        .find_map(|m| match m {
            ClientMessage::RangeQuery { field, fields, t0_s, t1_s, buckets, .. } => {
                Some((std::iter::once(field.clone()).chain(fields.clone()).collect::<Vec<_>>(), *t0_s, *t1_s, *buckets))
            }
            _ => None,
        })
        .unwrap_or_default();
    println!("+10 s from 5 s: seeks {s:?}, range {t0}..{t1} s in {buckets} buckets for {} fields", fields.len());
    assert_eq!(s, vec![15.0]);
    h.state_mut().apply(replay_state(15.0, false));
    h.state_mut().apply(replayed(15.0));
    h.run();
    let blank: Vec<String> = h.state().plot_stats().iter().filter(|p| p.points > 2).map(|p| p.slug.clone()).collect();
    println!("before the range replies, plots with more than the seek's frame: {blank:?}");
    let w = (t1 - t0) / buckets as f64;
    for f in &fields {
        let buckets: Vec<Bucket> = (0..buckets)
            .map(|k| {
                let a = t0 + k as f64 * w;
                Bucket { t0_s: a, t1_s: a + w, min: 0.01 * (a).sin(), max: 0.01 * (a).sin() + 0.001, count: 40 }
            })
            .collect();
        h.state_mut().apply(ServerMessage::Range { session: SESSION.into(), field: f.clone(), buckets });
    }
    h.run();
    for p in h.state().plot_stats() {
        println!(
            "  {}: {} points, {:?}..{:?} s in window {:?}, largest step {:.3} s, {} segments",
            p.slug, p.points, p.t_min, p.t_max, p.window, p.max_step_s, p.segments
        );
        assert!(p.points > 50, "{} is blank", p.slug);
        assert!(p.t_min.is_some_and(|t| t < 1.0) && p.t_max.is_some_and(|t| t >= 14.9), "{} shows 0..15 s", p.slug);
        assert!(p.max_step_s < 1.0, "{}: a line across a gap", p.slug);
    }
    snapshot(&mut h, "ui_replay_seek", "paused at 15 s after a +10 s seek, plots refilled");
}

/// A live mode change and a live interlock trip while replaying raise the red banner over
/// everything, until acknowledged; SAFE NOW stays live (it goes out while replaying).
#[test]
fn a_live_trip_during_replay_is_an_alert_and_safe_now_still_acts() {
    let mut h = replaying_harness();
    assert!(h.query_by_label_contains("LIVE RIG").is_none());
    let mut f = frame(201);
    f.mode = Mode::Safe;
    h.state_mut().apply(ServerMessage::Telemetry { replay: false, frame: Box::new(f) });
    h.state_mut().apply(ServerMessage::Event {
        event: Event {
            t_s: 10.05,
            kind: EventKind::InterlockTrip,
            message: "tilt 25.3° at or beyond the 25.0° trip level".into(),
        },
    });
    h.run();
    let banner = text_of(&h.get_by_label_contains("LIVE RIG"));
    println!("banner: {banner:?}; alerts {:?}", h.state().probe()["alerts"]);
    assert!(banner.contains("live interlock trip: tilt 25.3°"));
    assert!(h.query_by_label_contains("(+1 more)").is_some(), "the mode change too");
    h.get_by_label("mode SAFE");
    snapshot(&mut h, "ui_replay_alert", "a live trip during a replay");
    h.get_by_label("SAFE NOW").click();
    h.run();
    println!("SAFE NOW while replaying: {:?}", commands(h.state()));
    assert_eq!(commands(h.state()), vec![(1, Command::Safe)]);
    assert!(h.get_by_label("RW").accesskit_node().is_disabled(), "other commands are greyed out while replaying");
    h.get_by_label("Acknowledge").click();
    h.run();
    assert!(h.query_by_label_contains("LIVE RIG").is_none(), "acknowledged");
}

/// The live panel: wheel speeds in rpm with the sequence's targets and their margins, gimbal
/// angles, tilt, the sequence's progress and time left, momentum; the buttons send their
/// commands (the dump through the confirmation); the gains in force are read back, and in
/// thrusters mode shown as fixed with the reason.
#[test]
fn live_readouts_sequence_momentum_and_gains_in_force() {
    let mut app = fed_app(100);
    let mut f = frame(100);
    f.mode = Mode::Rw;
    f.wheel_speed_rad_s = [150.0, -150.0, 150.0, -150.0];
    f.sequence = Sequence {
        phase: SequencePhase::SpinUp,
        target: Some(Mode::Cmg),
        wheel_target_rad_s: [314.16, -314.16, 314.16, -314.16],
        gimbal_target_rad: [0.0; 4],
        progress: 0.48,
        time_left_s: 21.4,
    };
    f.momentum = MomentumStatus {
        wheel_margin_rad_s: [370.0, 370.0, 370.0, 370.0],
        gimbal_margin_rad: [0.1; 4],
        time_to_trip_s: Some(412.0),
        dumps: 2,
        auto_dump: true,
    };
    f.gains = GainSet { gp: [6.3, 6.3, 7.2], gr: [5.0, 5.0, 8.0], gamma: 5.0 };
    app.apply(ServerMessage::Telemetry { replay: false, frame: Box::new(f) });
    let mut h = harness(app);
    h.run();
    let seq = h.get_all_by_label_contains("wheel spin-up -> CMG 48 %, 21 s left").count();
    println!("sequence shown {seq} times (top bar and live panel)");
    assert_eq!(seq, 2);
    let count = |h: &Harness<'static, GroundApp>, l: &str| h.query_all_by_label(l).count();
    println!(
        "wheel speeds +1432 rpm ×{}, −1432 ×{}, targets +3000 ×{}, margins 3533 rpm ×{}",
        count(&h, "+1432"),
        count(&h, "-1432"),
        count(&h, "+3000"),
        count(&h, "3533")
    );
    assert_eq!((count(&h, "+1432"), count(&h, "-1432"), count(&h, "+3000"), count(&h, "3533")), (2, 2, 2, 4));
    h.get_by_label("trip in 412 s");
    h.get_by_label("2 dumps");
    h.get_by_label_contains("in force: Gp [6.3, 6.3, 7.2]");
    snapshot(&mut h, "ui_sequence", "spin-up to CMG at 48 %");
    h.get_by_label("Cancel sequence").click();
    h.run();
    h.get_by_label("Auto dump: on").click();
    h.run();
    h.get_by_label("Momentum dump…").click();
    h.run();
    assert_eq!(commands(h.state()).len(), 2, "the dump waits for confirmation");
    h.get_by_label("Confirm").click();
    h.run();
    let c: Vec<Command> = commands(h.state()).into_iter().map(|(_, c)| c).collect();
    println!("sent: {c:?}");
    assert_eq!(
        c,
        vec![Command::CancelSequence, Command::SetAutoDump { enabled: false }, Command::MomentumDump { confirm: true }]
    );
    let mut f = frame(101);
    f.mode = Mode::Thrusters;
    f.gains = GainSet { gp: [2.0, 2.0, 2.0], gr: [3.0, 3.0, 3.0], gamma: 1.5 };
    f.gains_fixed = true;
    h.state_mut().apply(ServerMessage::Telemetry { replay: false, frame: Box::new(f) });
    h.run();
    let why = text_of(&h.get_by_label_contains("flies the fixed [thruster_gains]"));
    println!("thrusters mode: {why}");
    h.get_by_label_contains("in force: Gp [2.0, 2.0, 2.0]");
}

/// Each plot's name and height.
fn plot_heights(h: &Harness<'static, GroundApp>) -> Vec<(String, f32)> {
    h.state().widget_rects().into_iter().filter(|(n, _)| n.starts_with("plot_")).map(|(n, r)| (n, r.height())).collect()
}

/// "Fewer, larger": only the essential plots, each taller, with its unit on the y axis.
#[test]
fn fewer_larger_plots() {
    let mut h = harness(fed_app(400));
    h.run();
    let before = plot_heights(&h);
    h.get_by_label("Fewer, larger").click();
    h.run();
    let after = plot_heights(&h);
    println!("plots before: {before:?}\nafter Fewer, larger: {after:?}");
    assert!(before.iter().all(|(_, h)| *h >= 90.0), "every plot area tall enough for five y ticks");
    assert_eq!(after.len(), 4);
    assert!(after.iter().all(|(_, h)| *h >= 190.0));
    snapshot(&mut h, "ui_large_plots", "fewer, larger plots");
}

/// The platform history is asked for again after acks and every few seconds, without a click.
#[test]
fn history_is_kept_current_without_a_click() {
    let mut h = Harness::builder().with_size(SIZE).with_step_dt(1.0 / 60.0).wgpu().build_eframe(|_cc| fed_app(10));
    h.run_steps(10);
    let asks =
        |h: &Harness<'static, GroundApp>| h.state().sent().iter().filter(|m| **m == ClientMessage::History).count();
    let before = asks(&h);
    h.state_mut().apply(ServerMessage::Ack { id: 1, status: AckStatus::Received, reason: None });
    h.state_mut().apply(ServerMessage::Ack { id: 1, status: AckStatus::Accepted, reason: None });
    h.run_steps(30);
    println!("history requests: {before} before, {} half a second after two acks", asks(&h));
    assert_eq!(asks(&h), before + 1, "one request for the burst of acks");
}
