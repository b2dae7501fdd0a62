//! The paper's attitude path: the DMU's roll, pitch and heading turned into Euler parameters with
//! Eq. 15 ("Since the on-board sensors provide Euler angles as the attitude signals, the following
//! equations were used to convert the Euler angles to the Euler parameters"), and the body rates
//! straight from the RG02 rate gyro (no bias correction, as the paper's controller used them).
//!
//! Robustness: a missing DMU frame (or one with a non-finite angle) holds the last good
//! attitude and is counted; a non-finite gyro sample holds the last good rate and is counted.

use crate::fsw::measurements::Measurements;
use crate::sensors::dmu::DmuFrame;
use nalgebra::{Quaternion, Vector3};
use serde::{Deserialize, Serialize};
use shared::attitude::{Euler321, quat_from_euler};

/// `[dmu_path]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DmuPathConfig {
    /// Consecutive missing DMU frames after which the held attitude is flagged stale.
    pub stale_after_missing_frames: u32,
}

impl DmuPathConfig {
    pub fn validate(&self) -> Result<(), String> {
        if self.stale_after_missing_frames == 0 {
            return Err("dmu_path.stale_after_missing_frames must be at least 1, got 0".into());
        }
        Ok(())
    }
}

/// One tick's output of the DMU path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DmuPathEstimate {
    /// Euler parameters of `R^{BI}` (Eq. 15), scalar first; identity until the first frame.
    pub q: Quaternion<f64>,
    /// The DMU's Euler angles behind `q` (the last good frame's).
    pub euler: Euler321,
    /// RG02 body rates [rad/s] (last good sample).
    pub omega: Vector3<f64>,
    /// A DMU frame has been received since start.
    pub valid: bool,
    /// More than `stale_after_missing_frames` consecutive frames are missing.
    pub stale: bool,
    /// Frames missing or rejected since start, and in a row now.
    pub frames_missing: u64,
    pub consecutive_missing: u32,
    /// Non-finite gyro samples replaced by the last good one since start.
    pub gyro_rejected: u64,
}

/// The DMU path's state: the last good values and the counters.
#[derive(Debug, Clone, PartialEq)]
pub struct DmuPath {
    stale_after: u32,
    out: DmuPathEstimate,
}

fn frame_is_finite(f: &DmuFrame) -> bool {
    f.roll_rad.is_finite() && f.pitch_rad.is_finite() && f.heading_rad.is_finite()
}

impl DmuPath {
    pub fn new(cfg: &DmuPathConfig) -> DmuPath {
        DmuPath {
            stale_after: cfg.stale_after_missing_frames,
            out: DmuPathEstimate {
                q: Quaternion::identity(),
                euler: Euler321::default(),
                omega: Vector3::zeros(),
                valid: false,
                stale: true,
                frames_missing: 0,
                consecutive_missing: 0,
                gyro_rejected: 0,
            },
        }
    }

    /// One 200 Hz tick.
    pub fn tick(&mut self, m: &Measurements) -> DmuPathEstimate {
        let o = &mut self.out;
        match m.dmu.as_ref().filter(|f| frame_is_finite(f)) {
            Some(f) => {
                let e = Euler321 { phi: f.roll_rad, theta: f.pitch_rad, psi: f.heading_rad };
                o.euler = e;
                o.q = quat_from_euler(&e);
                o.valid = true;
                o.consecutive_missing = 0;
            }
            None => {
                o.frames_missing += 1;
                o.consecutive_missing = o.consecutive_missing.saturating_add(1);
            }
        }
        o.stale = !o.valid || o.consecutive_missing > self.stale_after;
        if m.gyro_rad_s.iter().all(|v| v.is_finite()) {
            o.omega = m.gyro_rad_s;
        } else {
            o.gyro_rejected += 1;
        }
        *o
    }

    pub fn estimate(&self) -> &DmuPathEstimate {
        &self.out
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::fsw::estimation::config::EstimationConfig;
    use crate::model::cluster::N_UNITS;
    use shared::attitude::attitude_error;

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

    pub(crate) fn frame(e: &Euler321, counter: u16) -> DmuFrame {
        DmuFrame {
            roll_rad: e.phi,
            pitch_rad: e.theta,
            heading_rad: e.psi,
            rate_rad_s: Vector3::zeros(),
            accel_m_s2: Vector3::zeros(),
            mag_t: Vector3::zeros(),
            counter,
        }
    }

    fn cfg() -> DmuPathConfig {
        let c: EstimationConfig = toml::from_str(include_str!("../../../../assets/fsw_estimation.toml"))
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
}
