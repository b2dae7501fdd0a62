use super::*;
use crate::fsw::estimation::config::EstimationConfig;
use shared::attitude::attitude_error;
use shared::rig::N_UNITS;

/// A measurement with only the fields the attitude estimators read set.
pub(crate) fn measurements(t_s: f64, gyro: Vector3<f64>, dmu: Option<DmuFrame>) -> Measurements {
    Measurements {
        t_s,
        sun_angles_rad: None,
        gyro_rad_s: gyro,
        mag_t: Vector3::zeros(),
        gimbal_angle_rad: [0.0; N_UNITS],
        gimbal_rate_rad_s: [0.0; N_UNITS],
        wheel_speed_rad_s: [0.0; N_UNITS],
        supply_pressure_pa: 0.0,
        regulated_pressure_pa: 0.0,
        dmu,
    }
}

/// `timer`: the DMU's free-running timer word (it stands for the packet's identity here).
pub(crate) fn frame(e: &Euler321, timer: u16) -> DmuFrame {
    DmuFrame {
        roll_rad: e.phi,
        pitch_rad: e.theta,
        heading_rad: e.psi,
        rate_rad_s: Vector3::zeros(),
        accel_m_s2: Vector3::zeros(),
        mag_t: Vector3::zeros(),
        temperature_c: 25.0,
        timer,
    }
}

fn cfg() -> DmuPathConfig {
    let c: EstimationConfig = toml::from_str(include_str!("../../../../../assets/fsw_estimation.toml"))
        .unwrap_or_else(|e| panic!("fsw_estimation.toml: {e}"));
    c.dmu_path
}

#[test]
fn eq15_attitude_and_gyro_rates() {
    let mut p = DmuPath::new(&cfg());
    let e = Euler321 { phi: 0.1, theta: -0.05, psi: 1.2 };
    let w = Vector3::new(0.01, -0.02, 0.03);
    let out = p.tick(&measurements(0.0, w, Some(frame(&e, 0))));
    let err = attitude_error(&out.q, &quat_from_euler(&e));
    println!("DMU path: q = {:?}, error vs Eq. 15 = {err:e} rad", out.q.coords.as_slice());
    assert!(err < 1e-15 && out.valid && !out.stale);
    assert_eq!(out.omega, w);
    assert!((out.q.norm() - 1.0).abs() < 1e-15);
}

#[test]
fn missing_frames_hold_and_count() {
    let c = cfg();
    let mut p = DmuPath::new(&c);
    let first = p.tick(&measurements(0.0, Vector3::zeros(), None));
    assert!(!first.valid && first.stale && first.frames_missing == 1);
    let e = Euler321 { phi: 0.2, theta: 0.1, psi: -0.3 };
    let good = p.tick(&measurements(0.005, Vector3::x(), Some(frame(&e, 1))));
    let nan = Euler321 { phi: f64::NAN, ..e };
    let bad_gyro = Vector3::new(f64::INFINITY, 0.0, 0.0);
    let mut out = p.tick(&measurements(0.010, bad_gyro, Some(frame(&nan, 2))));
    assert_eq!(out.q, good.q, "a frame with a NaN angle must hold the last good attitude");
    assert_eq!(out.omega, Vector3::x(), "a non-finite gyro sample must hold the last good rate");
    let n = c.stale_after_missing_frames;
    for k in 0..n {
        out = p.tick(&measurements(0.015 + f64::from(k) * 0.005, Vector3::x(), None));
    }
    println!("after {} missing frames: stale = {}, missing = {}", n + 1, out.stale, out.frames_missing);
    assert!(out.stale && out.consecutive_missing == n + 1 && out.frames_missing == u64::from(n) + 2);
    assert_eq!(out.q, good.q);
    assert_eq!(out.gyro_rejected, 1);
    let back = p.tick(&measurements(1.0, Vector3::x(), Some(frame(&e, 3))));
    assert!(!back.stale && back.consecutive_missing == 0);
}
