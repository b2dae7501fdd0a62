//! The flight software closed loop on the simulated rig (every effect and sensor on): the
//! paper's Figs 18–21 levelling, attitude hold in every actuator mode, interlocks, refused
//! transitions, and bit-exact replay of a recorded session.

use platform::executive::batch::{BatchOptions, RunSummary, run};
use platform::executive::experiment::Experiment;
use platform::fsw::config::FlightConfig;
use shared::attitude::tilt;
use shared::mode::{EventKind, Mode};
use shared::telemetry::Telemetry;
use std::path::Path;

fn experiment(text: &str) -> Experiment {
    Experiment::parse(text, Path::new(".")).unwrap_or_else(|e| panic!("experiment: {e:#}"))
}

fn run_observed(exp: &Experiment, mut f: impl FnMut(&Telemetry)) -> RunSummary {
    let flight = FlightConfig::default_flight();
    let mut obs = |t: &Telemetry| f(t);
    run(exp, &flight, BatchOptions { out_dir: None, progress: false, observer: Some(&mut obs) }).expect("run")
}

fn true_tilt_deg(t: &Telemetry) -> f64 {
    let q = t.truth.expect("simulated rig has truth").attitude.q;
    tilt(&nalgebra::Quaternion::new(q[0], q[1], q[2], q[3])).to_degrees()
}

fn print_events(s: &RunSummary) {
    for e in &s.events {
        println!("  {:8.3} s {:?}: {}", e.t_s, e.kind, e.message);
    }
}

/// Figs 18–21: RW-mode levelling from a 10° and a 20° tilt, every effect on, without touching the
/// ±30° stops. Settling: the true tilt stays below 1° from then on (the CM offset of the shipped
/// rig leaves a steady tilt of about 0.5° that Eq. 11, having no integral action, does not remove).
#[test]
fn stabilizer_levels_from_10_and_20_degrees() {
    for tilt0 in [10.0, 20.0] {
        let exp = experiment(&format!(
            r#"name = "level"
               duration_s = 60.0
               [initial]
               euler_deg = [{tilt0}, 0.0, 0.0]
               gimbal_deg = [90.0, 90.0, 90.0, 90.0]
               [[at]]
               t_s = 0.0
               do = {{ command = "set_mode", mode = "rw" }}"#
        ));
        let (mut max_tilt, mut stop, mut settled_at, mut last_tilt) = (0.0f64, false, None, 0.0);
        let s = run_observed(&exp, |t| {
            let a = true_tilt_deg(t);
            max_tilt = max_tilt.max(a);
            stop |= t.truth.is_some_and(|x| x.bearing_stop);
            if a < 1.0 {
                settled_at.get_or_insert(t.t_s);
            } else {
                settled_at = None;
            }
            last_tilt = a;
        });
        print_events(&s);
        println!(
            "from {tilt0}°: settling time (tilt < 1°) {:?} s, max tilt {max_tilt:.2}°, final tilt {last_tilt:.3}°, stop contact {stop}",
            settled_at
        );
        assert!(!stop, "touched the stops");
        assert!(settled_at.is_some_and(|t| t < 40.0), "did not settle");
        assert_eq!(s.last.map(|t| t.mode), Some(Mode::Rw));
    }
}

/// Each mode holds a level attitude: RMS of the true attitude error over the last 10 s of 30 s.
#[test]
fn every_mode_holds_attitude() {
    let cases = [
        ("rw", "gimbal_deg = [90.0, 90.0, 90.0, 90.0]\nwheel_rpm = [0.0, 0.0, 0.0, 0.0]", 1.0),
        ("cmg", "gimbal_deg = [0.0, 0.0, 0.0, 0.0]\nwheel_rpm = [2000.0, 2000.0, 2000.0, 2000.0]", 1.0),
        ("vscmg", "gimbal_deg = [0.0, 0.0, 0.0, 0.0]\nwheel_rpm = [2000.0, 2000.0, 2000.0, 2000.0]", 1.0),
        ("thrusters", "gimbal_deg = [90.0, 90.0, 90.0, 90.0]", 1.5),
    ];
    for (mode, init, limit_deg) in cases {
        let exp = experiment(&format!(
            r#"name = "hold"
               duration_s = 30.0
               [initial]
               euler_deg = [3.0, -2.0, 5.0]
               {init}
               [[at]]
               t_s = 0.0
               do = {{ command = "set_mode", mode = "{mode}", confirm = true }}"#
        ));
        let (mut sum, mut n, mut worst) = (0.0, 0, 0.0f64);
        let s = run_observed(&exp, |t| {
            if t.t_s >= 20.0 {
                let q = t.truth.expect("truth").attitude.q;
                let e = shared::attitude::attitude_error(
                    &nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]),
                    &nalgebra::Quaternion::identity(),
                )
                .to_degrees();
                sum += e * e;
                n += 1;
                worst = worst.max(e);
            }
        });
        print_events(&s);
        let rms = (sum / n as f64).sqrt();
        println!("{mode}: attitude error over 20–30 s: RMS {rms:.3}°, max {worst:.3}° (limit {limit_deg}°)");
        assert_eq!(s.last.map(|t| t.mode.name()), Some(mode), "{mode} left its mode");
        assert!(rms <= limit_deg, "{mode} RMS {rms}");
    }
}

fn trip_of(s: &RunSummary, name: &str) -> Option<f64> {
    s.events.iter().find(|e| e.kind == EventKind::InterlockTrip && e.message.contains(name)).map(|e| e.t_s)
}

/// Each interlock trips to Safe, logged, on a rig driven into it.
#[test]
fn each_interlock_trips_to_safe() {
    // Tilt: weak (valid) gains cannot stop a 4 °/s roll before 25°.
    let tilt = experiment(
        r#"name = "tilt"
           duration_s = 20.0
           [initial]
           omega_deg_s = [4.0, 0.0, 0.0]
           gimbal_deg = [90.0, 90.0, 90.0, 90.0]
           [[at]]
           t_s = 0.0
           do = { command = "set_mode", mode = "rw" }
           [[at]]
           t_s = 0.0
           do = { command = "set_gains", gains = { gp = [0.01, 0.01, 0.01], gr = [0.01, 0.01, 0.01], gamma = 1.0 } }"#,
    );
    // Wheel overspeed: a 0.2 mm horizontal CM offset is a 0.26 N m gravity torque the wheels
    // absorb until they run out of speed.
    let overspeed = experiment(
        r#"name = "overspeed"
           duration_s = 60.0
           cm_offset_m = [2.0e-4, 0.0, 1.0e-4]
           [initial]
           gimbal_deg = [90.0, 90.0, 90.0, 90.0]
           [[at]]
           t_s = 0.0
           do = { command = "set_auto_dump", enabled = false }
           [[at]]
           t_s = 0.0
           do = { command = "set_mode", mode = "rw" }"#,
    );
    // Gimbal travel: the CMG / VSCMG steering's soft limit (92°) keeps the gimbals inside the 95°
    // trip in closed loop (tests/operations.rs), so the interlock is checked on the sensor path:
    // gimbals held at 93° in thruster mode, where the potentiometer's 0.6° noise (Table 1)
    // reads past 95° (3.3 sigma) within about a second.
    let travel = experiment(
        r#"name = "travel"
           duration_s = 60.0
           cm_offset_m = [2.0e-4, 0.0, 1.0e-4]
           [initial]
           gimbal_deg = [93.0, 93.0, 93.0, 93.0]
           [[at]]
           t_s = 0.0
           do = { command = "set_mode", mode = "thrusters", confirm = true }"#,
    );
    // Low supply: tanks charged to 320 psi; holding a yaw offset against the CM offset empties them.
    let text = include_str!("../../assets/iacs.toml")
        .replace("tank_initial_pressure_psi = 2000.0", "tank_initial_pressure_psi = 320.0");
    let dir = std::env::temp_dir().join(format!("iacs-lowsupply-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    std::fs::write(dir.join("rig.toml"), text).expect("write rig");
    let low = Experiment::parse(
        r#"name = "low_supply"
           duration_s = 120.0
           rig = "rig.toml"
           cm_offset_m = [1.0e-4, 1.0e-4, 1.0e-4]
           [initial]
           gimbal_deg = [90.0, 90.0, 90.0, 90.0]
           [[at]]
           t_s = 0.0
           do = { command = "set_mode", mode = "thrusters", confirm = true }"#,
        &dir,
    )
    .expect("low supply experiment");
    for (exp, name) in
        [(tilt, "Tilt"), (overspeed, "WheelOverspeed"), (travel, "GimbalTravel"), (low, "LowSupplyPressure")]
    {
        let s = run_observed(&exp, |_| {});
        print_events(&s);
        let t = trip_of(&s, name);
        println!("{}: {name} tripped at {t:?} s, final mode {:?}", exp.name, s.last.map(|t| t.mode));
        assert!(t.is_some(), "{name} did not trip");
        assert_eq!(s.last.map(|t| t.mode), Some(Mode::Safe));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Refused transitions and commands change nothing: the run with them is bit-identical to the
/// run without them, and each refusal says why.
#[test]
fn refused_transitions_leave_the_state_unchanged() {
    let base = r#"name = "refuse"
        duration_s = 10.0
        [initial]
        euler_deg = [5.0, 0.0, 0.0]
        gimbal_deg = [90.0, 90.0, 90.0, 90.0]
        [[at]]
        t_s = 0.0
        do = { command = "set_mode", mode = "rw" }
        "#;
    let refused = [
        r#"do = { command = "momentum_dump" }"#,
        r#"do = { command = "cancel_sequence" }"#,
        r#"do = { command = "set_mode", mode = "thrusters" }"#,
        r#"do = { command = "set_mode", mode = "rw" }"#,
        r#"do = { command = "set_gains", gains = { gp = [6.3, 6.3, 11.0], gr = [5.0, 5.0, 8.0], gamma = 5.0 } }"#,
        r#"do = { command = "set_gains", gains = { gp = [6.3, -1.0, 7.2], gr = [5.0, 5.0, 8.0], gamma = 5.0 } }"#,
        r#"do = { command = "set_attitude_target", euler_deg = [28.0, 0.0, 0.0] }"#,
        r#"do = { command = "start_moi" }"#,
        r#"do = { command = "thruster_pulse", valve = 2, duration_s = 0.05, confirm = true }"#,
        r#"do = { command = "override_interlock", interlock = "tilt", overridden = true }"#,
        r#"do = { command = "set_wheel_bias", rpm = 5000.0 }"#,
        r#"do = { command = "excitation", amplitude_n_m = [1.0, 0.0, 0.0], frequency_hz = 0.2, duration_s = 5.0 }"#,
    ];
    let mut with = base.to_string();
    for r in refused {
        with.push_str(&format!("[[at]]\nt_s = 3.0\n{r}\n"));
    }
    let mut a = Vec::new();
    let mut b = Vec::new();
    let sa = run_observed(&experiment(base), |t| a.push(*t));
    let sb = run_observed(&experiment(&with), |t| b.push(*t));
    let rejections: Vec<_> = sb
        .events
        .iter()
        .filter(|e| matches!(e.kind, EventKind::TransitionRefused | EventKind::CommandRejected))
        .collect();
    for e in &rejections {
        println!("  {:.3} s {:?}: {}", e.t_s, e.kind, e.message);
    }
    assert_eq!(rejections.len(), refused.len(), "every command refused with a reason");
    assert_eq!(sa.events.len() + refused.len(), sb.events.len());
    // Loop timing is wall-clock time: the only field that may differ between two runs.
    let strip = |t: &Telemetry| Telemetry { timing: Default::default(), ..*t };
    let differing = a.iter().zip(&b).filter(|(x, y)| strip(x) != strip(y)).count();
    println!("{} ticks compared, {differing} differ", a.len());
    assert_eq!(a.len(), b.len());
    assert_eq!(differing, 0);
}

/// A recorded session replayed through the replay driver reproduces the flight software's
/// outputs and telemetry bit for bit.
#[test]
fn replay_reproduces_the_recorded_session_bit_for_bit() {
    let exp = experiment(
        r#"name = "replay"
           duration_s = 8.0
           [initial]
           euler_deg = [6.0, -3.0, 10.0]
           gimbal_deg = [80.0, 85.0, 90.0, 95.0]
           [[at]]
           t_s = 0.0
           do = { command = "set_mode", mode = "rw" }
           [[at]]
           t_s = 1.0
           do = { command = "set_attitude_target", euler_deg = [1.0, 1.0, 5.0] }
           [[at]]
           t_s = 2.0
           do = { command = "set_mode", mode = "cmg" }"#,
    );
    let dir = std::env::temp_dir().join(format!("iacs-replay-{}", std::process::id()));
    let flight = FlightConfig::default_flight();
    let s = run(&exp, &flight, BatchOptions { out_dir: Some(&dir), progress: false, observer: None }).expect("run");
    let path = s.session.expect("recorded");
    let r = platform::executive::rerun::replay_session(&path, &flight).expect("replay");
    println!(
        "replayed {} ticks: {} output and {} telemetry mismatches",
        r.ticks, r.output_mismatches, r.telemetry_mismatches
    );
    assert_eq!(r.ticks, s.ticks);
    assert_eq!((r.output_mismatches, r.telemetry_mismatches), (0, 0));
    // The derived frames are recorded to 9 digits (recorder.derived_float_digits), every 4th
    // tick, and each was compared as the recorder writes it.
    let session = platform::session::Session::open(&path).expect("open");
    let digits = session.channel("/telemetry").and_then(|c| c.float_digits()).map(|d| d.digits());
    println!("{} frames compared, /telemetry written to {digits:?} digits", r.telemetry_compared);
    assert_eq!(digits, Some(9));
    assert_eq!(r.telemetry_compared, s.ticks.div_ceil(4));
    // Other gains: the same comparison sees the frames differ.
    let mut other = flight.clone();
    other.control.stabilizer.gp[0] *= 1.5;
    let r = platform::executive::rerun::replay_session(&path, &other).expect("replay");
    println!("with other gains: {} of {} frames differ", r.telemetry_mismatches, r.telemetry_compared);
    assert!(r.telemetry_mismatches > r.telemetry_compared / 2);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A platform at its stop after a tilt trip (the centre of mass 3× further off sideways than the
/// nominal rig's: its Idle equilibrium is 23°, so it swings between the trip level and the 30°
/// stop): every mode is refused while the tilt interlock holds; one `recover` rights it in RW
/// with the interlock relaxed, re-arms the interlock below `recover_rearm_deg`, and leaves it
/// level in RW.
#[test]
fn recover_rights_a_platform_resting_on_its_stop() {
    let exp = experiment(
        r#"name = "recover"
           duration_s = 60.0
           cm_offset_m = [0.00003, -0.00003, 0.0001]
           [initial]
           euler_deg = [28.5, -9.0, 30.0]
           gimbal_deg = [90.0, 90.0, 90.0, 90.0]
           [[at]]
           t_s = 2.0
           do = { command = "set_mode", mode = "rw" }
           [[at]]
           t_s = 3.0
           do = { command = "recover" }
           [[at]]
           t_s = 3.5
           do = { command = "recover" }
           [[at]]
           t_s = 30.0
           do = { command = "recover" }"#,
    );
    let flight = FlightConfig::default_flight();
    let (mut stop_before, mut min_before, mut max_after, mut yaw_at_recover, mut last) =
        (false, f64::INFINITY, 0.0f64, None, None);
    let s = run_observed(&exp, |t| {
        if t.t_s < 3.0 {
            stop_before |= t.truth.is_some_and(|x| x.bearing_stop);
            min_before = min_before.min(true_tilt_deg(t));
        }
        if t.t_s >= 3.0 && yaw_at_recover.is_none() {
            yaw_at_recover = Some(t.attitude.euler_rad[2].to_degrees());
        }
        if t.t_s > 40.0 {
            max_after = max_after.max(true_tilt_deg(t));
        }
        last = Some(*t);
    });
    print_events(&s);
    let refused = s.events.iter().find(|e| e.kind == EventKind::TransitionRefused).map(|e| e.message.clone());
    assert!(refused.as_deref().is_some_and(|m| m.contains("Tilt")), "rw refused on the stop: {refused:?}");
    let done = s.events.iter().find(|e| e.message.starts_with("recover done")).map(|e| e.t_s);
    let last = last.expect("frames");
    let yaw = last.attitude.euler_rad[2].to_degrees();
    println!(
        "before recover: tilt at least {min_before:.1}°, touching the stop {stop_before}; recover done at {done:?} s (re-arm below {}°); tilt 40-60 s at most {max_after:.2}°; \
         final mode {}, recovering {}, yaw {yaw:.1}° (at recover {:.1}°)",
        flight.interlocks.recover_rearm_deg,
        last.mode.name(),
        last.health.recovering,
        yaw_at_recover.unwrap_or(f64::NAN)
    );
    assert!(min_before > flight.interlocks.tilt_trip_deg, "beyond the trip level until recover");
    assert!(done.is_some_and(|t| t - 3.0 < flight.interlocks.recover_timeout_s), "recover done in time");
    assert_eq!(last.mode, Mode::Rw);
    assert!(!last.health.recovering, "the interlock is armed again");
    assert!(max_after < 3.0, "level in RW");
    assert!((yaw - yaw_at_recover.unwrap_or(f64::NAN)).abs() < 5.0, "at the yaw it had");
    assert!(!s.events.iter().any(|e| e.kind == EventKind::InterlockTrip && e.t_s > 3.0), "no trip after recover");
    // One recover at a time (a second would restart its clock), and none on a level platform.
    let rejected: Vec<&str> =
        s.events.iter().filter(|e| e.kind == EventKind::CommandRejected).map(|e| e.message.as_str()).collect();
    println!("rejected: {rejected:?}");
    assert!(rejected.iter().any(|m| m.contains("already under way")));
    assert!(rejected.iter().any(|m| m.contains("nothing to recover")));
}
