//! The client session without a link: messages are fed with `Session::apply` and
//! `Session::incoming`, the clock with `Session::poll`, and `Session::sent` shows what went out.

use super::*;
use shared::mode::Mode;
use shared::protocol::{AckStatus, PlatformSummary};

const ME: &str = "client-1@127.0.0.1:50000";

fn hello(role: Role, authority: Option<&str>) -> ServerMessage {
    ServerMessage::Hello {
        protocol_version: PROTOCOL_VERSION,
        session_id: "serve-1740830400000-4242".into(),
        role,
        client: ME.into(),
        platform: PlatformSummary {
            period_s: 0.005,
            hardware: "simulated".into(),
            modes: Mode::ALL.to_vec(),
            tilt_limit_deg: 25.0,
            tilt_trip_deg: 25.0,
            recover_rearm_deg: 20.0,
            gimbal_lock_angle_deg: 90.0,
            lamp_direction_inertial: [1.0, 0.0, 0.0],
        },
        authority: authority.map(str::to_string),
        latest: None,
    }
}

/// Runs the session's clock from `t0_s` to `t1_s` in steps of `dt_s`, as the app does each frame.
fn run_clock(s: &mut Session, t0_s: f64, t1_s: f64, dt_s: f64) {
    let steps = ((t1_s - t0_s) / dt_s).round() as usize;
    for k in 0..=steps {
        let incoming = s.poll(t0_s + k as f64 * dt_s);
        assert!(incoming.is_empty(), "no link, nothing delivered");
        s.timers();
    }
}

fn count(s: &Session, m: &ClientMessage) -> usize {
    s.sent().iter().filter(|x| *x == m).count()
}

#[test]
fn a_new_connection_gets_the_handshake() {
    let mut s = Session::offline();
    s.incoming(Incoming::Opened, 20.0);
    assert_eq!(
        s.sent(),
        &[ClientMessage::Subscribe { rate_hz: 20.0 }, ClientMessage::History, ClientMessage::ListSessions]
    );
    // With a token: re-authenticates on every new connection, at the rate asked for then.
    let mut s = Session::offline().with_operator_token("secret".into());
    s.incoming(Incoming::Opened, 5.0);
    assert_eq!(
        s.sent(),
        &[
            ClientMessage::Subscribe { rate_hz: 5.0 },
            ClientMessage::Authenticate { token: "secret".into() },
            ClientMessage::History,
            ClientMessage::ListSessions
        ]
    );
}

#[test]
fn an_operator_token_asks_for_authority_once_operator() {
    let mut s = Session::offline().with_operator_token("secret".into());
    s.apply(hello(Role::Viewer, None));
    assert_eq!(count(&s, &ClientMessage::RequestAuthority { take_over: false }), 0, "viewers do not ask");
    s.apply(hello(Role::Operator, None));
    s.apply(hello(Role::Operator, None));
    assert_eq!(count(&s, &ClientMessage::RequestAuthority { take_over: false }), 1, "asked once, never taken over");
}

#[test]
fn authority_is_tracked_and_asked_for_again_after_a_reconnect() {
    let mut s = Session::offline();
    s.apply(hello(Role::Operator, None));
    assert!(!s.holds_authority());
    s.apply(ServerMessage::Authority { holder: Some(ME.into()) });
    assert!(s.holds_authority());
    s.apply(ServerMessage::Authority { holder: Some("client-2@127.0.0.1:50001".into()) });
    assert!(!s.holds_authority(), "someone else took over");
    s.apply(ServerMessage::Authority { holder: Some(ME.into()) });
    // The link drops and reopens: the old connection's role and authority are forgotten ...
    s.incoming(Incoming::Opened, 20.0);
    assert_eq!(s.store().role, None);
    assert!(!s.holds_authority());
    // ... and authority is asked for again once operator on the new one.
    s.apply(hello(Role::Operator, None));
    assert_eq!(s.sent().last(), Some(&ClientMessage::RequestAuthority { take_over: false }));
}

#[test]
fn operators_heartbeat_every_half_second_viewers_never() {
    let mut s = Session::offline();
    s.apply(hello(Role::Viewer, None));
    run_clock(&mut s, 0.0, 10.0, 1.0 / 60.0);
    assert_eq!(count(&s, &ClientMessage::Heartbeat), 0);
    s.apply(hello(Role::Operator, None));
    run_clock(&mut s, 10.0, 20.0, 0.01);
    let n = count(&s, &ClientMessage::Heartbeat);
    println!("operator, 10 s at 100 steps/s: {n} heartbeats");
    assert!((20..=21).contains(&n), "{n} (period {HEARTBEAT_PERIOD_S} s)");
}

#[test]
fn command_ids_increase_and_unsent_ones_are_noted() {
    let mut s = Session::offline();
    let ids: Vec<u64> = [Command::Safe, Command::StartMoi, Command::SetMode { mode: Mode::Rw, confirm: false }]
        .into_iter()
        .map(|c| s.command(c))
        .collect();
    assert_eq!(ids, vec![1, 2, 3]);
    let sent: Vec<u64> = s
        .sent()
        .iter()
        .filter_map(|m| match m {
            ClientMessage::Command { id, .. } => Some(*id),
            _ => None,
        })
        .collect();
    assert_eq!(sent, ids, "every command is in the log, in order");
    assert!(ids.iter().all(|id| s.is_unsent(*id)), "offline: none went out");
    assert_eq!(s.store().sent.len(), 3, "noted for the ack lifecycle");
    assert_eq!(s.notice(), Some("not sent (command): not connected"));
}

#[test]
fn the_history_is_asked_for_soon_after_acks() {
    let mut s = Session::offline();
    let id = s.command(Command::Safe);
    run_clock(&mut s, 1.0, 1.0, 1.0);
    let before = count(&s, &ClientMessage::History);
    s.apply(ServerMessage::Ack { id, status: AckStatus::Accepted, reason: None });
    s.apply(ServerMessage::Ack { id, status: AckStatus::Completed, reason: None });
    run_clock(&mut s, 1.0, 1.2, 0.1);
    assert_eq!(count(&s, &ClientMessage::History), before, "not before {HISTORY_AFTER_ACK_S} s");
    run_clock(&mut s, 1.3, 2.0, 0.1);
    assert_eq!(count(&s, &ClientMessage::History), before + 1, "one request for the burst");
}

#[test]
fn the_sent_log_stays_bounded() {
    let mut s = Session::offline();
    for _ in 0..3 * MAX_SENT_LOG {
        s.send(ClientMessage::Heartbeat);
    }
    assert!(s.sent().len() <= MAX_SENT_LOG);
    assert!(s.sent().len() >= MAX_SENT_LOG / 2);
    assert_eq!(s.notice(), None, "heartbeats do not nag when offline");
}

#[test]
fn a_foreign_protocol_version_is_noted() {
    let mut s = Session::offline();
    let mut h = hello(Role::Viewer, None);
    if let ServerMessage::Hello { protocol_version, .. } = &mut h {
        *protocol_version = PROTOCOL_VERSION + 1;
    }
    s.apply(h);
    assert!(s.notice().is_some_and(|n| n.contains("expect refusals")), "{:?}", s.notice());
    s.incoming(Incoming::Opened, 20.0);
    // (Offline, the handshake itself notes that it was not sent.)
    assert!(!s.notice().is_some_and(|n| n.contains("expect refusals")), "a new connection clears it");
}

#[test]
fn a_message_this_build_cannot_decode_is_named_by_its_type() {
    // A newer platform's `diagnosis` message with a field this build does not know (what a stale
    // page met when `friction_curves` was added): the notice names it and says to reload.
    let text = r#"{"type":"diagnosis","status":{"id":1,"state":"done","stage":"","field_of_the_future":1}}"#;
    let e = match serde_json::from_str::<ServerMessage>(text) {
        Err(e) => e,
        Ok(m) => panic!("decoded {m:?}"),
    };
    let mut s = Session::offline();
    s.incoming(crate::link::undecodable(text, e), 20.0);
    let n = s.notice().unwrap_or_default().to_string();
    println!("notice: {n}");
    assert!(n.contains("a `diagnosis` message") && n.contains("reload the page"), "{n}");
    assert_eq!(s.undecodable(), 1);
    s.incoming(crate::link::undecodable("not json", serde_json::from_str::<ServerMessage>("x").unwrap_err()), 20.0);
    assert!(s.notice().is_some_and(|n| n.starts_with("a message from")), "{:?}", s.notice());
    assert_eq!(s.undecodable(), 2);
}
