//! "Model vs rig": the shadow model's frames beside the live telemetry, as the platform sends
//! them (docs/shadow.md): the summary naming the channel and regime that carry the gap, the
//! residual strips, the model's predictions dashed over the measured traces, the toggle.

use super::fixtures::*;
use shared::channels::{GROUPS, N_CH, WHEEL};
use shared::shadow::{RegimeShare, ShadowFrame, ShadowSample};

/// A shadow frame at rig time `t` whose model predicts each wheel 30 rpm (3.1 rad/s) slower than `frame`
/// measures, the gap on wheel speed 2.
fn shadow(t: f64) -> ShadowFrame {
    let f = frame((t / 0.05).round() as u64);
    let mut measured = [0.0; N_CH];
    measured[..3].copy_from_slice(&f.attitude_dmu.omega_rad_s);
    measured[3..6].copy_from_slice(&f.attitude_dmu.euler_rad);
    measured[6..10].copy_from_slice(&f.wheel_speed_rad_s);
    measured[10..14].copy_from_slice(&f.gamma_rad);
    let mut predicted = measured;
    for p in &mut predicted[WHEEL..WHEEL + 4] {
        *p -= 30.0 * shared::units::RPM_TO_RAD_S;
    }
    let mut mean_r2 = [1.0; N_CH];
    mean_r2[WHEEL + 1] = 7.7;
    let mut share = [0.0; N_CH];
    share[WHEEL + 1] = 0.62;
    share[WHEEL] = 0.2;
    let series = (0..3)
        .map(|k| ShadowSample {
            t_s: t - 0.2 + 0.1 * k as f64,
            predicted,
            group_rms: std::array::from_fn(|g| if GROUPS[g].0 == "wheel speed" { 2.6 } else { 1.0 }),
        })
        .collect();
    ShadowFrame {
        t_s: t,
        model: "nominal (assets/iacs.toml)".into(),
        revision: 0,
        window_t0_s: t - 1.0,
        measured,
        predicted,
        predicted_q: f.attitude.q,
        sigma: [1e-3; N_CH],
        mean_r2,
        share,
        regimes: vec![RegimeShare {
            regime: "command_opposes_speed".into(),
            channel: "wheel_speed_2".into(),
            share: 0.41,
            mean_r2: 9.3,
        }],
        noise_band_mean_r2: 1.5,
        horizon_s: 20.0,
        series,
        dropped_frames: 0,
        cpu_fraction: 0.004,
        recomputed: false,
    }
}

#[test]
fn model_vs_rig_names_the_gap_and_draws_the_model_over_the_rig() {
    let mut app = fed_app(400);
    for k in 1..=80 {
        app.apply(ServerMessage::Shadow { replay: false, frame: Box::new(shadow(k as f64 * 0.25)) });
    }
    let mut h = harness(app);
    h.run();
    let summary = h.get_by_label_contains("gap in wheel_speed_2");
    let text = text_of(&summary);
    println!("summary: {text}");
    assert!(text.contains("62 %") && text.contains("command_opposes_speed / wheel_speed_2"));
    let stats = h.state().plot_stats().to_vec();
    let stat = |slug: &str| stats.iter().find(|s| s.slug == slug).cloned().expect(slug);
    let residual = stat("model_residual");
    let wheels = stat("wheel_speed");
    println!(
        "residual strips: {} points over {:?}..{:?}; wheel speed: {} measured, {} model points",
        residual.points, residual.t_min, residual.t_max, wheels.points, wheels.model_points
    );
    assert!(residual.points >= 5 * 200, "five strips of 240 samples each");
    assert!(wheels.model_points >= 4 * 200, "four dashed wheel lines");
    assert_eq!(stat("tilt").model_points, 0, "the shadow does not model the tilt plot");
    snapshot(&mut h, "ui_model", "Model vs rig: gap on wheel speed 2, dashed model lines, residual strips");
    // The toggle takes it all away.
    h.get_by_label("Model vs rig").click();
    h.run();
    assert!(h.query_by_label_contains("gap in wheel_speed_2").is_none());
    let stats = h.state().plot_stats().to_vec();
    assert!(stats.iter().all(|s| s.slug != "model_residual" && s.model_points == 0));
}

/// A model within the noise band says so; replay frames of the shadow do not show live.
#[test]
fn a_model_inside_the_noise_band_says_so_and_replayed_frames_stay_out_of_live() {
    let mut app = fed_app(100);
    let mut f = shadow(5.0);
    f.mean_r2 = [1.1; N_CH];
    app.apply(ServerMessage::Shadow { replay: true, frame: Box::new(shadow(4.0)) });
    let mut h = harness(app);
    h.run();
    assert!(h.query_by_label_contains("gap in").is_none(), "a replayed frame is not the live shadow");
    h.state_mut().apply(ServerMessage::Shadow { replay: false, frame: Box::new(f) });
    h.run();
    let t = text_of(&h.get_by_label_contains("every channel within the noise band"));
    println!("{t}");
    assert!(t.contains("1.10"));
}

/// Opens "Diagnose and apply", folding the sections above it first so the panel is on screen (a
/// click lands only on what is shown).
fn open_diagnose_panel(h: &mut egui_kittest::Harness<'static, ground::app::GroundApp>) {
    h.run();
    for s in ["Live rig", "Connection and role", "Gains (Eq. 11)", "Attitude set-point"] {
        h.get_by_label(s).click();
        h.run();
    }
    h.get_by_label("Diagnose and apply").click();
    h.run();
}

/// Diagnose and apply: the operator's click sends `diagnose` for the live rig's last 120 s
/// (interleaved, the recommended split); the result shows the change with its parameters, and
/// "Apply to the shadow" sends `apply_model`. A viewer's panel is greyed out.
#[test]
fn diagnose_sends_the_span_and_apply_sends_apply_model() {
    use shared::protocol::{
        AcceptedChange, DiagnoseSpan, DiagnosisResult, DiagnosisState, DiagnosisStatus, FittedParameter,
        FrictionCurveView, FrictionPoint, Split,
    };
    let mut h = harness(fed_app(100));
    open_diagnose_panel(&mut h);
    h.get_by_label("Diagnose").click();
    h.run();
    println!("sent: {:?}", last_sent(h.state()));
    assert_eq!(
        last_sent(h.state()),
        Some(&ClientMessage::Diagnose { span: DiagnoseSpan::Live { last_s: 120.0 }, split: Split::Interleaved })
    );
    let status = |state, result| DiagnosisStatus {
        id: 1,
        state,
        stage: if state == DiagnosisState::Done { "done".into() } else { "round 1: fitting cm_offset:mis_set".into() },
        started_by: ME.into(),
        span: DiagnoseSpan::Live { last_s: 120.0 },
        split: Split::Interleaved,
        elapsed_s: 3.4,
        result,
    };
    h.state_mut().apply(ServerMessage::Diagnosis { status: status(DiagnosisState::Running, None) });
    h.run();
    h.get_by_label_contains("diagnosis 1: running after 3.4 s — round 1: fitting cm_offset:mis_set");
    let result = DiagnosisResult {
        accepted: vec![AcceptedChange {
            label: "cm_offset:mis_set".into(),
            advice: "set platform.cm_offset_m to [2.95e-5, -2.90e-5, 9.7e-5]".into(),
            parameters: vec![FittedParameter {
                name: "offset_m_x".into(),
                value: 2.95e-5,
                low: 2.73e-5,
                high: 3.17e-5,
            }],
            holdout_gap_closed: Some(1.0),
        }],
        holdout_cost: vec![2.66, 0.97],
        how_far: "100 % of the gap above the achievable floor closed".into(),
        warnings: vec!["too little training data".into()],
        report_url: "/reports/serve-1-diagnosis-1/index.html".into(),
        training_s: 60.0,
        holdout_s: 60.0,
        friction_curves: ["reference", "corrected"]
            .iter()
            .map(|m| FrictionCurveView {
                model: m.to_string(),
                wheel: 0,
                bins: (0..5)
                    .map(|k| {
                        let v = if *m == "reference" { -1.0e-3 } else { 0.0 };
                        FrictionPoint {
                            speed_rpm: -500.0 + 250.0 * k as f64,
                            torque_nm: v,
                            low_nm: v - 2e-4,
                            high_nm: v + 2e-4,
                        }
                    })
                    .collect(),
            })
            .collect(),
    };
    h.state_mut().apply(ServerMessage::Diagnosis { status: status(DiagnosisState::Done, Some(result)) });
    h.run();
    h.get_by_label_contains("cm_offset:mis_set, 100 % of the gap closed");
    h.get_by_label_contains("offset_m_x = 2.950e-5 [2.730e-5, 3.170e-5]");
    h.get_by_label_contains("held-out mean r² 2.66 -> 0.97");
    h.get_by_label("friction as a curve").click();
    h.run();
    h.get_by_label("Apply to the shadow").click();
    h.run();
    assert_eq!(last_sent(h.state()), Some(&ClientMessage::ApplyModel));
    snapshot(&mut h, "ui_diagnose", "a finished diagnosis with Apply");
}

/// A replayed session recorded without a shadow: the platform recomputes one, and the summary
/// says so instead of giving a revision.
#[test]
fn a_recomputed_shadow_is_named_as_such_in_replay() {
    let mut app = fed_app(100);
    app.apply(replay_state(5.0, true));
    let mut f = shadow(5.0);
    f.recomputed = true;
    app.apply(ServerMessage::Shadow { replay: true, frame: Box::new(f) });
    let mut h = harness(app);
    h.run();
    let t = text_of(&h.get_by_label_contains("recomputed for this replay"));
    println!("{t}");
    assert!(t.contains("gap in wheel_speed_2") && !t.contains("revision"));
}

/// While replaying, Diagnose asks for the span the plots show of the replayed session: the
/// window before the replay position.
#[test]
fn diagnose_while_replaying_sends_the_plotted_span_of_the_session() {
    use shared::protocol::{DiagnoseSpan, Split};
    let mut app = fed_app(100);
    app.apply(replay_state(95.0, false));
    let mut h = harness(app);
    open_diagnose_panel(&mut h);
    h.get_by_label_contains("span: what the plots show of the replayed session");
    h.get_by_label("Diagnose").click();
    h.run();
    let sent = last_sent(h.state()).cloned();
    println!("sent: {sent:?}");
    match sent {
        Some(ClientMessage::Diagnose { span: DiagnoseSpan::Session { session, t0_s, t1_s }, split }) => {
            assert_eq!(session, SESSION);
            assert_eq!(split, Split::Interleaved);
            assert!((t1_s - 95.0).abs() < 1e-9 && t0_s < t1_s && t0_s >= 0.0, "{t0_s}..{t1_s}");
        }
        other => panic!("expected a session span, sent {other:?}"),
    }
}
