use super::*;

fn telemetry() -> Telemetry {
    serde_json::from_value(serde_json::json!({
        "seq": 1, "t_s": 0.0, "mode": "idle",
        "attitude": {"q": [1.0, 0.0, 0.0, 0.0], "euler_rad": [0.0, 0.0, 0.0], "omega_rad_s": [0.0, 0.0, 0.0]},
        "attitude_dmu": {"q": [1.0, 0.0, 0.0, 0.0], "euler_rad": [0.0, 0.0, 0.0], "omega_rad_s": [0.0, 0.0, 0.0]},
        "attitude_mekf": {"q": [1.0, 0.0, 0.0, 0.0], "euler_rad": [0.0, 0.0, 0.0], "omega_rad_s": [0.0, 0.0, 0.0]},
        "target_q": [1.0, 0.0, 0.0, 0.0],
        "wheel_speed_rad_s": [0.0, 0.0, 0.0, 0.0],
        "gamma_rad": [0.0, 0.0, 0.0, 0.0],
        "gamma_dot_rad_s": [0.0, 0.0, 0.0, 0.0],
        "commands": {"wheel_torque_n_m": [0.0, 0.0, 0.0, 0.0], "wheel_accel_rad_s2": [0.0, 0.0, 0.0, 0.0],
            "gimbal_rate_rad_s": [0.0, 0.0, 0.0, 0.0], "gimbal_lock": [false, false, false, false],
            "valves": [false, false, false, false, false, false, false, false],
            "torque_demand_n_m": [0.0, 0.0, 0.0]},
        "supply_pressure_pa": 0.0, "regulated_pressure_pa": 0.0,
        "moi": {"running": false, "x": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], "sigma": null,
            "condition_number": null, "samples": 0},
        "health": {"tilt_rad": 0.0, "tilt_interlock": false, "wheel_overspeed": false, "gimbal_travel": false,
            "low_supply_pressure": false, "overridden": [false, false, false, false], "sun_present": false,
            "dmu_bad_frames": 0, "singularity_measure": 0.0},
        "timing": {"tick_s": 0.0, "jitter_s": 0.0, "overruns": 0},
        "truth": null
    }))
    .expect("the test's own telemetry literal parses")
}

#[test]
fn from_telemetry_takes_attitude_gimbals_valves_and_summary() {
    let mut t = telemetry();
    t.attitude.q = [2.0, 0.0, 0.0, 0.0];
    t.gamma_rad = [0.1, -0.2, 0.3, f64::NAN];
    t.commands.valves[4] = true;
    let p = PlatformSummary {
        period_s: 0.005,
        hardware: "simulated".into(),
        modes: vec![],
        tilt_limit_deg: 25.0,
        tilt_trip_deg: 25.0,
        recover_rearm_deg: 20.0,
        gimbal_lock_angle_deg: 90.0,
        lamp_direction_inertial: [0.0, 2.0, 0.0],
    };
    let s = Scene::from_telemetry(&t, Some(&p), [1.0, 2.0, f64::INFINITY, 4.0]);
    println!("scene from telemetry: {s:?}");
    assert_eq!(s.q, [1.0, 0.0, 0.0, 0.0]);
    assert_eq!(s.gamma_rad, [0.1, -0.2, 0.3, DEFAULT_GAMMA_RAD]);
    assert_eq!(s.wheel_angle_rad, [1.0, 2.0, 0.0, 4.0]);
    assert!(s.valves[4] && !s.valves[3]);
    assert_eq!(s.tilt_limit_deg, 25.0);
    assert_eq!(s.lamp_direction_inertial, [0.0, 1.0, 0.0]);
}

#[test]
fn bad_attitude_and_summary_fall_back_to_defaults() {
    let mut t = telemetry();
    t.attitude.q = [f64::NAN, 0.0, 0.0, 0.0];
    let p = PlatformSummary {
        period_s: 0.005,
        hardware: "simulated".into(),
        modes: vec![],
        tilt_limit_deg: f64::NAN,
        tilt_trip_deg: 0.0,
        recover_rearm_deg: 0.0,
        gimbal_lock_angle_deg: 90.0,
        lamp_direction_inertial: [0.0, 0.0, 0.0],
    };
    let s = Scene::from_telemetry(&t, Some(&p), [0.0; 4]);
    let d = Scene::default();
    assert_eq!(s.q, d.q);
    assert_eq!(s.tilt_limit_deg, d.tilt_limit_deg);
    assert_eq!(s.lamp_direction_inertial, d.lamp_direction_inertial);
    let s = Scene::from_telemetry(&t, None, [0.0; 4]);
    assert_eq!(s.tilt_limit_deg, 30.0);
}

#[test]
fn wheel_angles_advance_and_wrap() {
    let mut a = [0.0, 6.0, 1.0, 2.0];
    advance_wheel_angles(&mut a, &[100.0, 10.0, f64::NAN, -3.0], 0.05);
    println!("wheel angles after 50 ms: {a:?}");
    assert!((a[0] - 5.0).abs() < 1e-12);
    assert!((a[1] - (6.5 - std::f64::consts::TAU)).abs() < 1e-12);
    assert_eq!(a[2], 1.0);
    assert!((a[3] - 1.85).abs() < 1e-12);
}
