//! The paper's attitude path: the DMU's roll, pitch and heading turned into Euler parameters with
//! Eq. 15 ("Since the on-board sensors provide Euler angles as the attitude signals, the following
//! equations were used to convert the Euler angles to the Euler parameters"), and the body rates
//! straight from the RG02 rate gyro (no bias correction, as the paper's controller used them).
//!
//! Robustness: a missing DMU frame (or one with a non-finite angle) holds the last good
//! attitude and is counted; a non-finite gyro sample holds the last good rate and is counted.

use crate::config::{ConfigError, invalid};
use crate::fsw::measurements::Measurements;
use crate::hardware::dmu::DmuFrame;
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
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.stale_after_missing_frames == 0 {
            return Err(invalid!("dmu_path.stale_after_missing_frames must be at least 1, got 0"));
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
pub(crate) mod tests;
