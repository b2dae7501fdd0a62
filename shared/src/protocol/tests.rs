//! Tests of the link protocol (`protocol/`): every message through JSON and back, every kind
//! of bad frame refused with a reason that names the problem, `decode_client` never panicking on
//! random or mutated frames, and the JSON Schemas in `docs/schemas/` current.
//!
//! Over 600 lines on purpose: one sample of every message and command at the top, which every
//! property below runs over; split into files, each would need them.

use crate::mode::{Command, Event, EventKind, Mode};
use crate::protocol::*;
use crate::rig::{AttitudeSource, GainSet, Interlock, N_THRUSTERS};
use crate::telemetry::{
    ActuatorCommands, AttitudeEstimate, Health, LoopTiming, MoiEstimate, MomentumStatus, Sequence, SequencePhase,
    Telemetry, TruthFrame,
};
use proptest::prelude::*;
use serde_json::Value;
use std::collections::BTreeSet;
use std::f64::consts::FRAC_PI_4;

/// One command of every kind, with the numbers an operator would send.
fn commands() -> Vec<Command> {
    vec![
        Command::SetMode { mode: Mode::Thrusters, confirm: true },
        Command::SetGains { gains: GainSet { gp: [0.8, 0.8, 1.2], gr: [2.5, 2.5, 3.0], gamma: 0.35 } },
        Command::SetAttitudeTarget { euler_deg: [5.0, -3.5, 90.0] },
        Command::SetWheelBias { rpm: 1500.0 },
        Command::StartMoi,
        Command::StopMoi,
        Command::Excitation { amplitude_n_m: [0.05, 0.05, 0.02], frequency_hz: 0.2, duration_s: 60.0 },
        Command::ThrusterPulse { valve: 7, duration_s: 0.02, confirm: true },
        Command::OverrideInterlock { interlock: Interlock::Tilt, overridden: true, confirm: true },
        Command::SetAttitudeSource { source: AttitudeSource::Dmu },
        Command::Safe,
        Command::Abort,
        Command::CancelSequence,
        Command::MomentumDump { confirm: true },
        Command::SetAutoDump { enabled: false },
        Command::Recover,
    ]
}

/// One client message of every type (every command, every replay action).
fn client_samples() -> Vec<ClientMessage> {
    let mut v = vec![
        ClientMessage::Authenticate { token: "s3cret-operator-token".into() },
        ClientMessage::Subscribe { rate_hz: 50.0 },
        ClientMessage::RequestAuthority { take_over: true },
        ClientMessage::ReleaseAuthority,
        ClientMessage::Heartbeat,
        ClientMessage::History,
        ClientMessage::ListSessions,
        ClientMessage::ListReports,
        ClientMessage::ReplayOpen { session: "2025-03-01T12-00-00.mcap".into() },
        ClientMessage::ReplayControl { control: ReplayAction::Play },
        ClientMessage::ReplayControl { control: ReplayAction::Pause },
        ClientMessage::ReplayControl { control: ReplayAction::Speed { factor: 4.0 } },
        ClientMessage::ReplayControl { control: ReplayAction::Seek { t_s: 12.5, window_s: 30.0 } },
        ClientMessage::ReplayClose,
        ClientMessage::Diagnose { span: DiagnoseSpan::Live { last_s: 600.0 }, split: Split::Interleaved },
        ClientMessage::Diagnose {
            span: DiagnoseSpan::Session { session: "a.mcap".into(), t0_s: 0.0, t1_s: 300.0 },
            split: Split::Time,
        },
        ClientMessage::DiagnoseCancel,
        ClientMessage::ApplyModel,
        ClientMessage::RangeQuery {
            session: "2025-03-01T12-00-00.mcap".into(),
            field: "attitude.euler_rad.0".into(),
            t0_s: 0.0,
            t1_s: 60.0,
            buckets: 600,
            fields: vec!["wheel_speed_rad_s.0".into(), "health.tilt_rad".into()],
        },
    ];
    v.extend(
        commands().into_iter().enumerate().map(|(i, command)| ClientMessage::Command { id: 100 + i as u64, command }),
    );
    v
}

fn attitude(k: f64) -> AttitudeEstimate {
    let half = 0.5 * k;
    AttitudeEstimate {
        q: [half.cos(), 0.0, 0.0, half.sin()],
        euler_rad: [0.0, 0.0, k],
        omega_rad_s: [0.001, -0.002, 0.01],
    }
}

fn telemetry() -> Telemetry {
    Telemetry {
        seq: 4711,
        t_s: 23.555,
        mode: Mode::Rw,
        attitude: attitude(0.1),
        attitude_dmu: attitude(0.11),
        attitude_mekf: attitude(0.1),
        target_q: [1.0, 0.0, 0.0, 0.0],
        wheel_speed_rad_s: [157.08, 157.1, 156.9, 157.0],
        gamma_rad: [FRAC_PI_4, -FRAC_PI_4, FRAC_PI_4, -FRAC_PI_4],
        gamma_dot_rad_s: [0.0; 4],
        commands: ActuatorCommands {
            wheel_torque_n_m: [0.01, -0.02, 0.0, 0.005],
            wheel_accel_rad_s2: [1.5, -3.0, 0.0, 0.75],
            gimbal_rate_rad_s: [0.0; 4],
            gimbal_lock: [true; 4],
            valves: [false, true, false, false, false, false, false, true],
            torque_demand_n_m: [0.003, -0.001, 0.02],
        },
        supply_pressure_pa: 2.0e7,
        regulated_pressure_pa: 6.9e5,
        moi: MoiEstimate {
            running: true,
            x: [1.2, 0.01, -0.02, 1.3, 0.005, 2.1, 0.001, -0.002, 0.0005],
            sigma: Some([0.01; 9]),
            condition_number: Some(42.0),
            samples: 1200,
        },
        health: Health {
            tilt_rad: 0.02,
            tilt_interlock: false,
            wheel_overspeed: false,
            gimbal_travel: false,
            low_supply_pressure: false,
            overridden: [false, true, false, false],
            sun_present: true,
            dmu_bad_frames: 3,
            dmu_stale_frames: 2,
            dmu_lost_frames: 1,
            singularity_measure: 0.87,
            recovering: false,
        },
        timing: LoopTiming { tick_s: 2.9e-6, jitter_s: 1.0e-4, overruns: 0, wall_unix_ns: 0 },
        truth: Some(TruthFrame {
            attitude: attitude(0.1001),
            gamma_rad: [FRAC_PI_4, -FRAC_PI_4, FRAC_PI_4, -FRAC_PI_4],
            gamma_dot_rad_s: [0.0; 4],
            wheel_speed_rad_s: [157.0; 4],
            supply_pressure_pa: 2.0e7,
            regulated_pressure_pa: 6.9e5,
            bearing_stop: false,
        }),
        sequence: shared_sequence(),
        momentum: MomentumStatus {
            wheel_margin_rad_s: [250.0, 240.0, 230.0, 220.0],
            gimbal_margin_rad: [1.2, 1.1, 1.0, 0.9],
            time_to_trip_s: Some(120.0),
            dumps: 2,
            auto_dump: true,
        },
        gains: GainSet { gp: [6.3, 6.3, 7.2], gr: [5.0, 5.0, 8.0], gamma: 5.0 },
        gains_fixed: false,
        rig: shared_rig(),
    }
}

fn shared_sequence() -> Sequence {
    Sequence {
        phase: SequencePhase::SpinUp,
        target: Some(Mode::Cmg),
        wheel_target_rad_s: [314.0, -314.0, 314.0, -314.0],
        gimbal_target_rad: [FRAC_PI_4; 4],
        progress: 0.4,
        time_left_s: 12.5,
    }
}

/// One server message of every type (every ack status).
fn server_samples() -> Vec<ServerMessage> {
    let platform = PlatformSummary {
        period_s: 0.005,
        hardware: "simulated".into(),
        modes: Mode::ALL.to_vec(),
        tilt_limit_deg: 25.0,
        tilt_trip_deg: 25.0,
        recover_rearm_deg: 20.0,
        gimbal_lock_angle_deg: 45.0,
        lamp_direction_inertial: [0.6, 0.0, -0.8],
    };
    let mut v = vec![
        ServerMessage::Hello {
            protocol_version: PROTOCOL_VERSION,
            session_id: "2025-03-01T12-00-00".into(),
            role: Role::Viewer,
            client: "client-3".into(),
            platform: platform.clone(),
            authority: None,
            latest: None,
        },
        ServerMessage::Hello {
            protocol_version: PROTOCOL_VERSION,
            session_id: "2025-03-01T12-00-00".into(),
            role: Role::Operator,
            client: "client-3".into(),
            platform,
            authority: Some("client-3".into()),
            latest: Some(Box::new(telemetry())),
        },
        ServerMessage::Telemetry { replay: false, frame: Box::new(telemetry()) },
        ServerMessage::Telemetry { replay: true, frame: Box::new(Telemetry { truth: None, ..telemetry() }) },
        ServerMessage::Error { reason: "invalid message: field `rate_hz`: invalid type".into() },
        ServerMessage::Event { event: Event { t_s: 12.0, kind: EventKind::ModeChange, message: "idle -> rw".into() } },
        ServerMessage::Dropped { frames: 12 },
        ServerMessage::Authority { holder: Some("client-3".into()) },
        ServerMessage::Authority { holder: None },
        ServerMessage::History {
            entries: vec![HistoryEntry {
                seq: 1,
                id: 100,
                who: "client-3".into(),
                received_unix_ms: 1_740_830_400_000,
                t_s: 12.0,
                command: Command::SetMode { mode: Mode::Rw, confirm: false },
                status: AckStatus::Completed,
                reason: None,
            }],
        },
        ServerMessage::Sessions {
            sessions: vec![
                SessionEntry { name: "a.mcap".into(), bytes: 1_048_576, duration_s: Some(600.0), live: false },
                SessionEntry { name: "b.mcap".into(), bytes: 4096, duration_s: None, live: true },
            ],
        },
        ServerMessage::Reports {
            reports: vec![ReportEntry {
                name: "rig-2026-12-13".into(),
                url: "/reports/rig-2026-12-13/index.html".into(),
                accepted: vec!["coulomb_friction".into(), "gimbal_lag".into()],
            }],
        },
        ServerMessage::Replay { session: "a.mcap".into(), playing: true, speed: 4.0, t_s: 12.5, duration_s: 600.0 },
        ServerMessage::Range {
            session: "a.mcap".into(),
            field: "attitude.euler_rad.0".into(),
            buckets: vec![
                Bucket { t0_s: 0.0, t1_s: 0.1, min: -0.01, max: 0.02, count: 20 },
                Bucket { t0_s: 0.1, t1_s: 0.2, min: 0.0, max: 0.03, count: 20 },
            ],
        },
        ServerMessage::Shadow { replay: false, frame: Box::new(shadow_sample()) },
        ServerMessage::Diagnosis {
            status: DiagnosisStatus {
                id: 2,
                state: DiagnosisState::Done,
                stage: "done".into(),
                started_by: "client-1@127.0.0.1:50000".into(),
                span: DiagnoseSpan::Live { last_s: 600.0 },
                split: Split::Interleaved,
                elapsed_s: 5.2,
                result: Some(DiagnosisResult {
                    accepted: vec![AcceptedChange {
                        label: "cm_offset:mis_set".into(),
                        advice: "set platform.cm_offset_m to [3.0e-5, -3.0e-5, 1.0e-4]".into(),
                        parameters: vec![FittedParameter {
                            name: "offset_m[0]".into(),
                            value: 3.0e-5,
                            low: 2.9e-5,
                            high: 3.1e-5,
                        }],
                        holdout_gap_closed: Some(0.97),
                    }],
                    holdout_cost: vec![9.1, 1.02],
                    how_far: "97 % of the gap above the achievable floor closed".into(),
                    warnings: vec![],
                    report_url: "/reports/serve-1-diagnosis-2/index.html".into(),
                    training_s: 300.0,
                    holdout_s: 300.0,
                    friction_curves: vec![FrictionCurveView {
                        model: "reference".into(),
                        wheel: 1,
                        bins: vec![FrictionPoint {
                            speed_rpm: -250.0,
                            torque_nm: 1.2e-3,
                            low_nm: 0.9e-3,
                            high_nm: 1.5e-3,
                        }],
                    }],
                }),
            },
        },
        ServerMessage::Diagnosis {
            status: DiagnosisStatus {
                id: 3,
                state: DiagnosisState::Running,
                stage: "round 1: screening coulomb_friction (1/15)".into(),
                started_by: "client-1@127.0.0.1:50000".into(),
                span: DiagnoseSpan::Session { session: "a.mcap".into(), t0_s: 10.0, t1_s: 130.0 },
                split: Split::Time,
                elapsed_s: 0.4,
                result: None,
            },
        },
    ];
    for status in
        [AckStatus::Received, AckStatus::Accepted, AckStatus::Rejected, AckStatus::Completed, AckStatus::Failed]
    {
        let reason = matches!(status, AckStatus::Rejected | AckStatus::Failed).then(|| "tilt 31° beyond 30°".into());
        v.push(ServerMessage::Ack { id: 100, status, reason });
    }
    v
}

/// A shadow frame with every field set (docs/shadow.md).
fn shadow_sample() -> crate::shadow::ShadowFrame {
    use crate::channels::N_CH;
    use crate::shadow::{RegimeShare, ShadowFrame, ShadowSample};
    let ramp = |k: f64| std::array::from_fn::<f64, N_CH, _>(|c| k * (c as f64 + 1.0) / 7.0);
    ShadowFrame {
        t_s: 42.25,
        model: "nominal (assets/iacs.toml)".into(),
        revision: 1,
        window_t0_s: 41.0,
        measured: ramp(0.01),
        predicted: ramp(0.011),
        predicted_q: [0.999, 0.01, -0.02, 0.03],
        sigma: ramp(1e-4),
        mean_r2: ramp(1.3),
        share: ramp(0.02),
        regimes: vec![RegimeShare {
            regime: "command_opposes_speed".into(),
            channel: "wheel_speed_2".into(),
            share: 0.41,
            mean_r2: 7.7,
        }],
        noise_band_mean_r2: 1.5,
        horizon_s: 60.0,
        series: vec![ShadowSample { t_s: 42.2, predicted: ramp(0.012), group_rms: [1.0, 1.1, 2.7, 0.9, 1.2] }],
        dropped_frames: 3,
        cpu_fraction: 0.012,
        recomputed: false,
    }
}

/// The `const` tags of a tagged enum's schema (`oneOf[*].properties.<tag>.const`).
fn schema_tags(schema: &Value, tag: &str) -> BTreeSet<String> {
    schema["oneOf"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|v| v["properties"][tag]["const"].as_str().map(str::to_owned))
        .collect()
}

fn type_of(v: &impl serde::Serialize, tag: &str) -> String {
    serde_json::to_value(v).ok().and_then(|j| j[tag].as_str().map(str::to_owned)).unwrap_or_default()
}

#[test]
fn every_client_message_round_trips_through_json() {
    let samples = client_samples();
    for m in &samples {
        let text = serde_json::to_string(m).expect("serialises");
        println!("{text}");
        assert_eq!(decode_client(&text).as_ref(), Ok(m), "{text}");
        assert_eq!(type_of(m, "type"), m.type_name(), "type_name agrees with the serde tag");
    }
    // Every `type` and every `command` the schema knows is among the samples.
    let schema = serde_json::to_value(schemars::schema_for!(ClientMessage)).expect("schema");
    let types: BTreeSet<String> = samples.iter().map(|m| m.type_name().to_owned()).collect();
    assert_eq!(types, schema_tags(&schema, "type"));
    let cmd_schema = serde_json::to_value(schemars::schema_for!(Command)).expect("schema");
    let names: BTreeSet<String> = commands().iter().map(|c| c.name().to_owned()).collect();
    assert_eq!(names, schema_tags(&cmd_schema, "command"));
    println!("{} client messages, {} client types, {} commands", samples.len(), types.len(), names.len());
}

#[test]
fn every_server_message_round_trips_through_json() {
    let samples = server_samples();
    for m in &samples {
        let text = serde_json::to_string(m).expect("serialises");
        println!(
            "{}",
            if text.len() > 300 { format!("{}… ({} bytes)", &text[..300], text.len()) } else { text.clone() }
        );
        let back: ServerMessage = serde_json::from_str(&text).expect("decodes");
        assert_eq!(&back, m);
    }
    let schema = serde_json::to_value(schemars::schema_for!(ServerMessage)).expect("schema");
    let types: BTreeSet<String> = samples.iter().map(|m| type_of(m, "type")).collect();
    assert_eq!(types, schema_tags(&schema, "type"));
    println!("{} server messages, {} server types", samples.len(), types.len());
}

/// Decodes `text`, expects a refusal containing every one of `needles`, prints it.
fn refused(text: &str, needles: &[&str]) -> String {
    let shown = match text.char_indices().nth(120) {
        Some((i, _)) => format!("{}… ({} bytes)", &text[..i], text.len()),
        None => text.into(),
    };
    let reason = match decode_client(text) {
        Ok(m) => panic!("accepted {shown} as {m:?}"),
        Err(r) => r,
    };
    println!("{shown}\n    -> {reason}");
    assert!(reason.starts_with("invalid "), "reason says it is refused: {reason}");
    for n in needles {
        assert!(reason.contains(n), "reason for {shown} should contain {n:?}: {reason}");
    }
    reason
}

#[test]
fn invalid_json_is_refused_with_its_position() {
    refused("", &["empty"]);
    refused("   \n", &["empty"]);
    refused(r#"{"type":"heartbeat""#, &["line 1 column 19", "EOF"]);
    refused(r#"{"type":heartbeat}"#, &["line 1 column 9", "expected value"]);
    refused("{'type':'heartbeat'}", &["line 1 column 2", "key must be a string"]);
    refused(r#"{"type":"heartbeat"} {"type":"heartbeat"}"#, &["line 1 column 22", "trailing", "one JSON object"]);
    refused("{\"type\":\n\"subscribe\",\n\"rate_hz\": 2O}", &["line 3 column 13"]);
    refused("{\"type\":\"authenticate\",\"token\":\"a\u{1}b\"}", &["control character"]);
    let deep = format!(r#"{{"type":"heartbeat","x":{}{}}}"#, "[".repeat(200), "]".repeat(200));
    refused(&deep, &["recursion limit"]);
}

#[test]
fn numbers_json_cannot_carry_are_refused_plainly() {
    refused(r#"{"type":"subscribe","rate_hz":NaN}"#, &["line 1 column 31", "NaN and Infinity are not JSON"]);
    refused(r#"{"type":"subscribe","rate_hz":Infinity}"#, &["NaN and Infinity are not JSON"]);
    refused(r#"{"type":"subscribe","rate_hz":-Infinity}"#, &["NaN and Infinity are not JSON"]);
    refused(r#"{"type":"subscribe","rate_hz":1e999}"#, &["line 1 column 35", "number out of range", "finite"]);
    refused(r#"{"type":"subscribe","rate_hz":-1e400}"#, &["number out of range"]);
    refused(
        r#"{"type":"command","id":1,"command":{"command":"set_attitude_target","euler_deg":[0,1e309,0]}}"#,
        &["number out of range"],
    );
    refused(r#"{"type":"command","id":18446744073709551616,"command":{"command":"safe"}}"#, &["field `id`"]);
    refused(r#"{"type":"command","id":-1,"command":{"command":"safe"}}"#, &["field `id`", "integer `-1`"]);
    refused(r#"{"type":"command","id":1.5,"command":{"command":"safe"}}"#, &["field `id`", "`1.5`"]);
    refused(
        r#"{"type":"range_query","session":"a.mcap","field":"t_s","t0_s":0,"t1_s":1,"buckets":4294967296}"#,
        &["field `buckets`"],
    );
}

#[test]
fn unknown_types_and_missing_tags_are_refused() {
    refused(r#"{"type":"warp"}"#, &["field `type`", "unknown variant `warp`", "`heartbeat`"]);
    refused(r#"{"type":5}"#, &["field `type`", "integer `5`"]);
    refused(r#"{"typo":"heartbeat"}"#, &["missing field `type`"]);
    refused(r#"{}"#, &["missing field `type`"]);
    refused(
        r#"{"type":"command","id":1,"command":{"command":"warp"}}"#,
        &["field `command.command`", "unknown variant `warp`", "`set_mode`"],
    );
    refused(r#"{"type":"command","id":1,"command":{"mode":"rw"}}"#, &["missing field `command`"]);
    refused(
        r#"{"type":"command","id":1,"command":{"command":"set_mode","mode":"warp"}}"#,
        &["field `command.mode`", "unknown variant `warp`", "`thrusters`"],
    );
    refused(r#"{"type":"replay_control","control":{"action":"rewind"}}"#, &["field `control.action`", "`rewind`"]);
}

#[test]
fn non_objects_and_array_forms_are_refused() {
    // serde's derive would take these (fields in order): the protocol does not.
    refused(r#"["heartbeat"]"#, &["must be a JSON object", "got an array"]);
    refused(r#"["subscribe", 20]"#, &["must be a JSON object"]);
    refused("5", &["must be a JSON object", "got a number"]);
    refused("null", &["must be a JSON object", "got null"]);
    refused(r#""heartbeat""#, &["must be a JSON object", "got a string"]);
    refused(r#"{"type":"command","id":1,"command":["safe"]}"#, &["field `command`", "expected a JSON object"]);
    refused(r#"{"type":"command","id":1,"command":"safe"}"#, &["field `command`", "a command object"]);
    refused(
        r#"{"type":"command","id":1,"command":{"command":"set_gains","gains":[[1,1,1],[2,2,2],0.5]}}"#,
        &["field `command.gains`", "expected a JSON object, got an array"],
    );
}

#[test]
fn duplicate_keys_are_refused() {
    refused(r#"{"type":"heartbeat","type":"heartbeat"}"#, &["duplicate field `type`"]);
    refused(r#"{"type":"subscribe","rate_hz":1,"rate_hz":200}"#, &["duplicate field `rate_hz`"]);
    refused(
        r#"{"type":"command","id":1,"command":{"command":"set_wheel_bias","rpm":1,"rpm":2}}"#,
        &["duplicate field `rpm`"],
    );
}

/// Every object of `v` by path, and every number leaf by path (for both: JSON paths as
/// `decode_client` writes them, arrays by their field).
fn walk(v: &Value, path: &mut Vec<String>, objects: &mut Vec<Vec<String>>, numbers: &mut Vec<Vec<String>>) {
    match v {
        Value::Object(o) => {
            objects.push(path.clone());
            for (k, x) in o {
                path.push(k.clone());
                walk(x, path, objects, numbers);
                path.pop();
            }
        }
        Value::Array(a) => {
            for x in a {
                walk(x, path, objects, numbers);
            }
        }
        Value::Number(_) => numbers.push(path.clone()),
        _ => {}
    }
}

fn at_mut<'a>(v: &'a mut Value, path: &[String]) -> &'a mut Value {
    path.iter().fold(v, |v, k| &mut v[k.as_str()])
}

#[test]
fn unknown_fields_are_refused_in_every_object_of_every_message() {
    // Including commands, replay actions and unit variants, where serde's deny_unknown_fields
    // does not reach (e.g. {"type":"heartbeat","x":1}, {"command":"safe","x":1}).
    let mut checked = 0;
    for m in client_samples() {
        let v = serde_json::to_value(&m).expect("value");
        let (mut objects, mut numbers) = (Vec::new(), Vec::new());
        walk(&v, &mut Vec::new(), &mut objects, &mut numbers);
        for p in objects {
            let mut bad = v.clone();
            if let Value::Object(o) = at_mut(&mut bad, &p) {
                o.insert("zz_extra".into(), Value::from(1));
            }
            let field = p.iter().chain(["zz_extra".to_string()].iter()).cloned().collect::<Vec<_>>().join(".");
            refused(&bad.to_string(), &["unknown field `zz_extra`", &format!("field `{field}`")]);
            checked += 1;
        }
    }
    println!("unknown field refused in {checked} objects");
    assert!(checked >= 30, "{checked}");
}

#[test]
fn wrong_types_are_refused_naming_the_field() {
    let mut checked = 0;
    for m in client_samples() {
        let v = serde_json::to_value(&m).expect("value");
        let (mut objects, mut numbers) = (Vec::new(), Vec::new());
        walk(&v, &mut Vec::new(), &mut objects, &mut numbers);
        // A number given as a string: the reason names the field (the array for an element).
        for p in numbers.iter().collect::<BTreeSet<_>>() {
            let mut bad = v.clone();
            let slot = at_mut(&mut bad, p);
            match slot {
                Value::Array(a) => a[0] = Value::from("1"),
                x => *x = Value::from("1"),
            }
            refused(&bad.to_string(), &["invalid type: string \"1\"", &format!("field `{}`", p.join("."))]);
            checked += 1;
        }
        // An object given as an array of its values (serde's derive takes it; the protocol not).
        for p in objects.iter().filter(|p| !p.is_empty()) {
            let mut bad = v.clone();
            let slot = at_mut(&mut bad, p);
            let values: Vec<Value> = slot.as_object().map(|o| o.values().cloned().collect()).unwrap_or_default();
            *slot = Value::Array(values);
            refused(&bad.to_string(), &[&format!("field `{}`", p.join("."))]);
            checked += 1;
        }
    }
    refused(r#"{"type":"request_authority","take_over":"yes"}"#, &["field `take_over`", "expected a boolean"]);
    refused(r#"{"type":"authenticate","token":42}"#, &["field `token`", "expected a string"]);
    refused(
        r#"{"type":"command","id":1,"command":{"command":"set_attitude_target","euler_deg":[1,2]}}"#,
        &["field `command.euler_deg`", "invalid length 2"],
    );
    refused(
        r#"{"type":"command","id":1,"command":{"command":"thruster_pulse","valve":-1,"duration_s":0.02}}"#,
        &["field `command.valve`", "integer `-1`"],
    );
    println!("wrong type refused at {checked} places");
    assert!(checked >= 40, "{checked}");
}

#[test]
fn missing_fields_are_refused_naming_the_object() {
    refused(r#"{"type":"subscribe"}"#, &["missing field `rate_hz`"]);
    refused(r#"{"type":"command","command":{"command":"safe"}}"#, &["missing field `id`"]);
    refused(r#"{"type":"command","id":1}"#, &["missing field `command`"]);
    refused(
        r#"{"type":"command","id":1,"command":{"command":"excitation","amplitude_n_m":[0,0,0],"frequency_hz":1}}"#,
        &["field `command`", "missing field `duration_s`"],
    );
    refused(
        r#"{"type":"command","id":1,"command":{"command":"set_gains","gains":{"gp":[1,1,1],"gr":[1,1,1]}}}"#,
        &["field `command.gains`", "missing field `gamma`"],
    );
    refused(
        r#"{"type":"replay_control","control":{"action":"speed"}}"#,
        &["field `control`", "missing field `factor`"],
    );
    // Defaults: `confirm` and `take_over` may be left out.
    assert_eq!(
        decode_client(r#"{"type":"command","id":3,"command":{"command":"set_mode","mode":"rw"}}"#),
        Ok(ClientMessage::Command { id: 3, command: Command::SetMode { mode: Mode::Rw, confirm: false } })
    );
    assert_eq!(
        decode_client(r#"{"type":"request_authority"}"#),
        Ok(ClientMessage::RequestAuthority { take_over: false })
    );
}

#[test]
fn out_of_range_values_are_refused() {
    let cmd = |c: &str| format!(r#"{{"type":"command","id":7,"command":{c}}}"#);
    refused(r#"{"type":"subscribe","rate_hz":0.5}"#, &["invalid `subscribe` message", "rate_hz", "1–200 Hz", "0.5"]);
    refused(r#"{"type":"subscribe","rate_hz":500}"#, &["rate_hz", "500"]);
    refused(
        &cmd(r#"{"command":"thruster_pulse","valve":8,"duration_s":0.02,"confirm":true}"#),
        &["invalid `command` message", "command.valve must be 0..=7", "got 8"],
    );
    refused(
        &cmd(r#"{"command":"thruster_pulse","valve":2,"duration_s":0,"confirm":true}"#),
        &["command.duration_s must be > 0 s"],
    );
    refused(
        &cmd(r#"{"command":"excitation","amplitude_n_m":[0.1,0,0],"frequency_hz":-1,"duration_s":10}"#),
        &["command.frequency_hz must be > 0 Hz", "-1"],
    );
    refused(
        &cmd(r#"{"command":"excitation","amplitude_n_m":[0.1,0,0],"frequency_hz":1,"duration_s":-10}"#),
        &["command.duration_s must be > 0 s"],
    );
    refused(
        r#"{"type":"replay_control","control":{"action":"speed","factor":1000}}"#,
        &["control.factor", "0.1–100", "1000"],
    );
    refused(r#"{"type":"replay_control","control":{"action":"seek","t_s":-1}}"#, &["control.t_s", ">= 0 s"]);
    let rq = |t0: f64, t1: f64, b: u32| {
        format!(
            r#"{{"type":"range_query","session":"a.mcap","field":"attitude.euler_rad.0","t0_s":{t0},"t1_s":{t1},"buckets":{b}}}"#
        )
    };
    refused(&rq(10.0, 5.0, 10), &["t1_s (5 s) must be after t0_s (10 s)"]);
    refused(&rq(0.0, 5.0, 0), &["buckets must be within 1–10000, got 0"]);
    refused(&rq(0.0, 5.0, 10_001), &["got 10001"]);
    // Physics is the flight software's: an Eq. 11 gain set that violates its condition, or a
    // target beyond the tilt interlock, decodes (and is rejected in an ack).
    assert!(
        decode_client(&cmd(r#"{"command":"set_gains","gains":{"gp":[-1,-1,-1],"gr":[0,0,0],"gamma":-5}}"#)).is_ok()
    );
    assert!(decode_client(&cmd(r#"{"command":"set_attitude_target","euler_deg":[80,0,0]}"#)).is_ok());
}

#[test]
fn non_finite_command_numbers_are_refused_by_validation() {
    // JSON cannot carry them, but a command built in code (an experiment script) can.
    let cases = [
        (Command::SetAttitudeTarget { euler_deg: [0.0, f64::NAN, 0.0] }, "euler_deg[1] must be a finite number"),
        (
            Command::SetGains { gains: GainSet { gp: [1.0, 1.0, f64::INFINITY], gr: [1.0; 3], gamma: 1.0 } },
            "gains.gp[2] must be a finite number, got inf",
        ),
        (
            Command::SetGains { gains: GainSet { gp: [1.0; 3], gr: [1.0; 3], gamma: f64::NAN } },
            "gains.gamma must be a finite number, got NaN",
        ),
        (Command::SetWheelBias { rpm: f64::NEG_INFINITY }, "rpm must be a finite number, got -inf"),
        (
            Command::Excitation { amplitude_n_m: [f64::NAN, 0.0, 0.0], frequency_hz: 1.0, duration_s: 1.0 },
            "amplitude_n_m[0] must be a finite number",
        ),
        (
            Command::Excitation { amplitude_n_m: [0.0; 3], frequency_hz: f64::INFINITY, duration_s: 1.0 },
            "frequency_hz must be a finite number",
        ),
        (Command::ThrusterPulse { valve: 1, duration_s: f64::NAN, confirm: true }, "duration_s must be a finite"),
    ];
    for (c, want) in cases {
        let r = validate_command(&c).expect_err("refused");
        println!("{c:?}\n    -> {r}");
        assert!(r.contains(want), "{r}");
        let m = ClientMessage::Command { id: 1, command: c };
        assert!(validate_client(&m).expect_err("refused").starts_with("command."));
    }
    let r = validate_client(&ClientMessage::Subscribe { rate_hz: f64::NAN }).expect_err("refused");
    println!("rate_hz NaN -> {r}");
    assert!(r.contains("rate_hz must be a finite number"));
    for c in commands() {
        assert_eq!(validate_command(&c), Ok(()), "{c:?}");
    }
}

#[test]
fn long_strings_and_large_frames_are_refused_with_short_reasons() {
    refused(
        &format!(r#"{{"type":"authenticate","token":"{}"}}"#, "k".repeat(257)),
        &["token is 257 bytes long, at most 256"],
    );
    refused(r#"{"type":"authenticate","token":""}"#, &["token must not be empty"]);
    let long = format!("{}.mcap", "s".repeat(300));
    let r = refused(&format!(r#"{{"type":"replay_open","session":"{long}"}}"#), &["session must be a file name"]);
    assert!(r.len() < 200, "the name is quoted short: {} bytes", r.len());
    for bad in ["../etc/passwd", "/etc/passwd", ".hidden", "a\\\\b.mcap", "a\\u0000b.mcap", ""] {
        refused(&format!(r#"{{"type":"replay_open","session":"{bad}"}}"#), &["session must be a file name"]);
    }
    refused(
        &format!(
            r#"{{"type":"range_query","session":"a.mcap","field":"{}","t0_s":0,"t1_s":1,"buckets":1}}"#,
            "f".repeat(201)
        ),
        &["field must name a telemetry field"],
    );
    // A 60 KiB unknown type: serde quotes it; the reason is cut.
    let r = refused(&format!(r#"{{"type":"{}"}}"#, "x".repeat(60_000)), &["unknown variant"]);
    assert!(r.len() <= 512, "{} bytes", r.len());
    let r = refused(&format!(r#"{{"type":"heartbeat","{}":1}}"#, "é".repeat(30_000)), &["unknown field"]);
    assert!(r.len() <= 512, "{} bytes", r.len());
    let big = format!(r#"{{"type":"authenticate","token":"{}"}}"#, "k".repeat(MAX_FRAME_BYTES));
    refused(&big, &[&format!("{} bytes, at most 65536", big.len())]);
    // The largest frame that is taken: 64 KiB exactly, padded with whitespace.
    let pad = r#"{"type":"heartbeat"}"#;
    let exact = format!("{pad}{}", " ".repeat(MAX_FRAME_BYTES - pad.len()));
    assert_eq!(decode_client(&exact), Ok(ClientMessage::Heartbeat));
    println!("a {}-byte frame decodes", exact.len());
}

/// After a successful decode, the message re-serialises and decodes to itself.
fn round_trips(m: &ClientMessage) -> Result<(), String> {
    let text = serde_json::to_string(m).map_err(|e| e.to_string())?;
    match decode_client(&text) {
        Ok(back) if &back == m => Ok(()),
        other => Err(format!("{m:?} -> {text} -> {other:?}")),
    }
}

/// A byte-level edit of a frame.
#[derive(Debug, Clone)]
enum Edit {
    Delete(usize, usize),
    Insert(usize, Vec<u8>),
    Replace(usize, u8),
    Duplicate(usize, usize),
}

fn apply(mut b: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    for e in edits {
        let n = b.len().max(1);
        match e {
            Edit::Delete(at, len) => {
                let at = at % n;
                let end = (at + len).min(b.len());
                if at < end {
                    b.drain(at..end);
                }
            }
            Edit::Insert(at, bytes) => {
                let at = at % (b.len() + 1);
                b.splice(at..at, bytes.iter().copied());
            }
            Edit::Replace(at, byte) => {
                if !b.is_empty() {
                    let at = at % b.len();
                    b[at] = *byte;
                }
            }
            Edit::Duplicate(at, len) => {
                let at = at % n;
                let end = (at + len).min(b.len());
                let chunk = b.get(at..end).map(<[u8]>::to_vec).unwrap_or_default();
                b.splice(at..at, chunk);
            }
        }
    }
    b
}

/// JSON-ish bytes: what a mutation is likely to need to reach deeper into the decoder.
fn token() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        prop::sample::select(vec![
            "{",
            "}",
            "[",
            "]",
            ":",
            ",",
            "\"",
            "\\",
            "null",
            "true",
            "-",
            "0",
            "1e999",
            "NaN",
            "-0",
            "\"type\"",
            "\"command\"",
            "\"confirm\"",
            "\"x\":1",
            "\\u0000",
            "\u{e9}",
            "18446744073709551616",
        ])
        .prop_map(|s| s.as_bytes().to_vec()),
        prop::collection::vec(any::<u8>(), 1..4),
    ]
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), 1..8usize).prop_map(|(a, l)| Edit::Delete(a, l)),
        (any::<usize>(), token()).prop_map(|(a, t)| Edit::Insert(a, t)),
        (any::<usize>(), any::<u8>()).prop_map(|(a, b)| Edit::Replace(a, b)),
        (any::<usize>(), 1..16usize).prop_map(|(a, l)| Edit::Duplicate(a, l)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4000, ..ProptestConfig::default() })]

    #[test]
    fn decode_never_panics_on_random_bytes(bytes in prop::collection::vec(any::<u8>(), 0..600)) {
        prop_assert_eq!(check_decode_property(&frame_text(&bytes)), Ok(()));
    }

    #[test]
    fn decode_never_panics_on_mutated_messages(
        which in any::<prop::sample::Index>(),
        edits in prop::collection::vec(edit(), 1..6),
    ) {
        let samples = client_samples();
        let m = which.get(&samples);
        let bytes = apply(serde_json::to_vec(m).expect("serialises"), &edits);
        prop_assert_eq!(check_decode_property(&frame_text(&bytes)), Ok(()));
    }

    #[test]
    fn any_finite_numbers_round_trip_exactly(
        e in prop::array::uniform3(any::<f64>().prop_filter("finite", |x| x.is_finite())),
        id in any::<u64>(),
        valve in 0..N_THRUSTERS,
        d in 1e-300f64..1e300,
    ) {
        for command in [
            Command::SetAttitudeTarget { euler_deg: e },
            Command::SetGains { gains: GainSet { gp: e, gr: [e[2], e[0], e[1]], gamma: e[1] } },
            Command::ThrusterPulse { valve, duration_s: d, confirm: false },
        ] {
            prop_assert_eq!(round_trips(&ClientMessage::Command { id, command }), Ok(()));
        }
    }
}

/// The fuzz corpus (`fuzz/corpus/decode_client/`, minimised with `cargo fuzz cmin`) and the seeds
/// (`fuzz/seeds/decode_client/`) replayed through the fuzz target's property on stable: what the
/// fuzzer once reached stays checked in every `cargo test`.
#[test]
fn the_fuzz_corpus_replays_clean() {
    let fuzz = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz");
    let mut checked = 0;
    for dir in ["corpus/decode_client", "seeds/decode_client"] {
        let entries = std::fs::read_dir(fuzz.join(dir)).unwrap_or_else(|e| panic!("fuzz/{dir}: {e}"));
        for entry in entries {
            let path = entry.expect("a directory entry").path();
            let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            if let Err(why) = check_decode_property(&frame_text(&bytes)) {
                panic!("{}: {why}", path.display());
            }
            checked += 1;
        }
    }
    println!("fuzz corpus and seeds: {checked} inputs, every one refused with a reason or round-tripped");
    assert!(checked > 26, "the corpus is in the repository (fuzz/corpus/decode_client), not only the seeds");
}

fn shared_rig() -> crate::telemetry::RigHealth {
    crate::telemetry::RigHealth {
        state: crate::telemetry::RigState::Lost,
        times_lost: 1,
        late_samples: 4,
        repeated_samples: 5,
        dmu_resyncs: 6,
        dmu_bad_checksums: 7,
        dmu_reopens: 1,
    }
}

/// The schemas documented for client authors, by file name in `docs/schemas/`.
fn schemas() -> Vec<(&'static str, schemars::Schema)> {
    vec![
        ("ClientMessage", schemars::schema_for!(ClientMessage)),
        ("ServerMessage", schemars::schema_for!(ServerMessage)),
        ("Telemetry", schemars::schema_for!(Telemetry)),
        ("Command", schemars::schema_for!(Command)),
    ]
}

#[test]
fn schemas_in_docs_are_current() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/schemas");
    let write = std::env::var("IACS_WRITE_SCHEMAS").is_ok_and(|v| v == "1");
    let mut stale = Vec::new();
    for (name, schema) in schemas() {
        let text = serde_json::to_string_pretty(&schema).expect("schema serialises") + "\n";
        let path = dir.join(format!("{name}.json"));
        if write {
            std::fs::create_dir_all(&dir).expect("docs/schemas");
            std::fs::write(&path, &text).expect("write schema");
            println!("wrote {} ({} bytes)", path.display(), text.len());
        } else {
            let on_disk = std::fs::read_to_string(&path).unwrap_or_default();
            println!("{name}.json: {} bytes generated, {} on disk", text.len(), on_disk.len());
            if on_disk != text {
                stale.push(format!("docs/schemas/{name}.json"));
            }
        }
    }
    assert!(
        stale.is_empty(),
        "{} differ from the Rust types; regenerate with\n    IACS_WRITE_SCHEMAS=1 cargo test -p shared --lib schemas_in_docs_are_current\nand commit them",
        stale.join(", ")
    );
}

#[test]
fn examples_in_docs_decode() {
    // Every ```json block in docs/protocol.md is a message a client sends (it passes
    // `decode_client`) or one the platform sends (it decodes as a ServerMessage). The two sets
    // of `type`s only share `history`, which as a reply has `entries`.
    let doc = include_str!("../../../docs/protocol.md");
    let (mut client, mut server) = (0, 0);
    for block in doc.split("```json\n").skip(1) {
        let json = block.split_once("```").map_or(block, |(j, _)| j);
        match (decode_client(json), serde_json::from_str::<ServerMessage>(json)) {
            (Ok(_), _) => client += 1,
            (_, Ok(_)) => server += 1,
            (Err(c), Err(s)) => {
                panic!("docs/protocol.md example decodes neither way:\n{json}\nclient: {c}\nserver: {s}")
            }
        }
    }
    println!("docs/protocol.md: {client} client and {server} server examples decode");
    assert!(client >= 20 && server >= 12, "{client} client, {server} server examples");
}
