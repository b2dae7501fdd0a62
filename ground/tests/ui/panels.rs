//! The live readouts, the gains in force, and the plots' layout and history refresh.

use super::fixtures::*;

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
    h.get_by_label("trip in 412 s: an automatic dump comes first");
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

#[test]
fn a_lost_rig_is_shown_as_lost_not_live_and_the_rig_is_named() {
    let mut app = fed_app(100);
    let mut f = frame(100);
    f.mode = Mode::Safe;
    f.rig.state = shared::telemetry::RigState::Lost;
    f.rig.times_lost = 1;
    app.apply(ServerMessage::Telemetry { replay: false, frame: Box::new(f) });
    let mut h = harness(app);
    h.run();
    let lost = h.query_all_by_label_contains("RIG LOST").count();
    let live = h.query_all_by_label("LIVE").count();
    let named = h.query_all_by_label_contains("rig simulated").count();
    println!("RIG LOST shown {lost}× (the top bar and the plots' header), LIVE {live}×, the rig named {named}×");
    assert_eq!(lost, 2);
    assert_eq!(live, 0);
    assert_eq!(named, 1);
    // The frame after it from a rig that answers again: LIVE once more.
    let mut app = fed_app(100);
    app.apply(ServerMessage::Telemetry { replay: false, frame: Box::new(frame(101)) });
    let mut h = harness(app);
    h.run();
    assert_eq!(h.query_all_by_label_contains("RIG LOST").count(), 0);
    let live_connected = h.query_all_by_label("LIVE").count();
    println!("LIVE with the rig answering: {live_connected}×");
    assert_eq!(live_connected, 2, "the top bar and the plots say LIVE only while the rig answers");
}
