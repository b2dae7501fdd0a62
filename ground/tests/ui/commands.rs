//! Command panels, the confirmation dialog, connection and authority, reports, and the main
//! screen's snapshots.

use super::fixtures::*;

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

/// The clock of the stale-display test [Unix s]: 12.3 s after the frames' wall time.
fn twelve_seconds_later() -> f64 {
    STAMP_S + 12.3
}
const STAMP_S: f64 = 1.8e9;

#[test]
fn a_display_behind_the_rig_says_so_and_commands_ask_first() {
    let mut app = fed_app(40).with_clock(twelve_seconds_later);
    let mut f = frame(40);
    f.timing.wall_unix_ns = (STAMP_S * 1e9) as u64;
    app.apply(ServerMessage::Telemetry { replay: false, frame: Box::new(f) });
    let mut h = harness(app);
    h.run();
    let age = h.state().live_age();
    println!("display age: {age:?}");
    assert!(age.stale && (age.lag_s.unwrap_or(0.0) - 12.3).abs() < 1e-3);
    let behind = h.query_all_by_label_contains("BEHIND").count();
    println!("\"BEHIND\" shown {behind}× (the top bar and the plots' header)");
    assert_eq!(behind, 2);
    let live = h.query_all_by_label("LIVE").count();
    println!("LIVE shown {live}× while 12 s behind");
    assert_eq!(live, 0, "neither the top bar nor the plots say LIVE");
    snapshot(&mut h, "ui_display_behind", "the display 12 s behind the rig");
    h.get_by_label("RW").click();
    h.run();
    let pending = h.state().pending_confirmation().cloned();
    println!("RW while behind: sent {:?}, pending {pending:?}", commands(h.state()));
    assert!(commands(h.state()).is_empty(), "nothing sent before the operator confirms");
    assert_eq!(pending.as_ref().map(|p| p.why), Some(ground::app::ConfirmWhy::DisplayBehind));
    h.get_by_label_contains("The display is behind the rig");
    h.get_by_label("Confirm").click();
    h.run();
    assert_eq!(commands(h.state()), vec![(1, Command::SetMode { mode: Mode::Rw, confirm: false })]);
    // Safe, SAFE NOW and ABORT never wait.
    h.get_by_label("Safe").click();
    h.run();
    h.get_by_label("SAFE NOW").click();
    h.run();
    h.get_by_label("ABORT").click();
    h.run();
    let sent: Vec<Command> = commands(h.state()).into_iter().skip(1).map(|(_, c)| c).collect();
    println!("Safe, SAFE NOW, ABORT while behind: {sent:?}");
    assert_eq!(sent, vec![Command::SetMode { mode: Mode::Safe, confirm: false }, Command::Safe, Command::Abort]);
    assert!(h.state().pending_confirmation().is_none());
}

#[test]
fn after_a_tilt_trip_the_mode_panel_says_why_and_offers_recover() {
    let mut app = fed_app(40);
    let mut f = frame(40);
    f.mode = Mode::Safe;
    f.health.tilt_rad = 27.9f64.to_radians();
    f.health.tilt_interlock = true;
    app.apply(ServerMessage::Telemetry { replay: false, frame: Box::new(f) });
    let mut h = harness(app);
    h.run();
    let why = text_of(&h.get_by_label_contains("beyond the 25° tilt interlock"));
    println!("shown: {why}");
    let tilt_limits: Vec<String> = h.query_all_by_label_contains("30°").map(|n| text_of(&n)).collect();
    println!("labels naming the 30° stops: {tilt_limits:?}");
    assert!(tilt_limits.is_empty(), "one tilt limit on screen: the trip level");
    h.get_by_label("Recover").click();
    h.run();
    println!("sent: {:?}", commands(h.state()));
    assert_eq!(commands(h.state()), vec![(1, Command::Recover)]);
    // While it recovers the panel says so, and offers nothing more.
    let mut app = fed_app(40);
    let mut f = frame(41);
    f.health.tilt_rad = 22.0f64.to_radians();
    f.health.recovering = true;
    app.apply(ServerMessage::Telemetry { replay: false, frame: Box::new(f) });
    let mut h = harness(app);
    h.run();
    let shown = text_of(&h.get_by_label_contains("Recovering"));
    println!("recovering: {shown}");
    assert_eq!(h.query_all_by_label("Recover").count(), 0);
}

#[test]
fn connect_while_holding_authority_asks_first() {
    let mut h = harness(fed_app(40));
    h.run();
    assert!(h.state().session().holds_authority());
    let url = h.query_all_by_label("URL").find(|n| n.accesskit_node().role() == egui::accesskit::Role::TextInput);
    let url = url.expect("the URL field");
    url.focus();
    url.type_text("ws://127.0.0.1:9/ws");
    h.run();
    h.get_by_label("Connect").click();
    h.run();
    let asked = text_of(&h.get_by_label_contains("Connecting to ws://127.0.0.1:9/ws drops it"));
    println!("asked: {asked}");
    assert!(h.state().session().holds_authority(), "nothing changed before the answer");
    h.get_by_label("Stay connected").click();
    h.run();
    assert_eq!(h.query_all_by_label_contains("Connecting to").count(), 0);
    assert!(h.state().session().holds_authority(), "still connected, still holding authority");
}
