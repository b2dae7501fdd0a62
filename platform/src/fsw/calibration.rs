//! Calibration: raw driver inputs (volts, DMU bytes) to engineering units, and engineering-unit
//! commands back to DAC volts, with the flight software's own coefficients (`[calibration]` in
//! `assets/flight.toml`), which may differ from the rig's truth: that is how a miscalibrated
//! sensor looks from the inside.

use super::measurements::Measurements;
use crate::config::{ConfigError, invalid};
use crate::hardware::dmu::{DmuCodec, DmuWire, FrameGap, frame_gap};
use crate::hardware::{RawInputs, RawOutputs};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use shared::rig::N_UNITS;
use shared::units::{DEG_TO_RAD, GAUSS_TO_T, PSI_TO_PA, RPM_TO_RAD_S};

/// A linear channel: `value = (volts − zero_v) / scale_per_unit − bias`, in the unit the key says.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Linear {
    pub zero_v: f64,
    pub scale_v_per_unit: f64,
}

impl Linear {
    fn validate(&self, key: &str) -> Result<(), ConfigError> {
        if !self.zero_v.is_finite() {
            return Err(invalid!("calibration.{key}.zero_v must be finite, got {}", self.zero_v));
        }
        if !(self.scale_v_per_unit.is_finite() && self.scale_v_per_unit != 0.0) {
            return Err(invalid!(
                "calibration.{key}.scale_v_per_unit must be finite and nonzero, got {}",
                self.scale_v_per_unit
            ));
        }
        Ok(())
    }
    #[inline]
    fn apply(&self, v: f64) -> f64 {
        (v - self.zero_v) / self.scale_v_per_unit
    }
}

/// `[calibration]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationConfig {
    /// Sun sensor, per axis [V per deg].
    pub sun_sensor_deg: Linear,
    /// RG02 rate gyro [V per deg/s].
    pub rate_gyro_deg_s: Linear,
    /// Gyro biases removed after scaling [deg/s].
    pub rate_gyro_bias_deg_s: [f64; 3],
    /// FM02 magnetometer [V per gauss].
    pub magnetometer_gauss: Linear,
    /// Gimbal potentiometers [V per deg].
    pub gimbal_angle_deg: Linear,
    /// Gimbal rate signals [V per deg/s].
    pub gimbal_rate_deg_s: Linear,
    /// Tachometers [V per rpm].
    pub tachometer_rpm: Linear,
    /// Pressure transducers [V per psi].
    pub supply_pressure_psi: Linear,
    pub regulated_pressure_psi: Linear,
    /// DAC command scales the flight software assumes [N m per V], [deg/s per V].
    pub wheel_torque_n_m_per_v: f64,
    pub gimbal_rate_deg_s_per_v: f64,
}

impl CalibrationConfig {
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.sun_sensor_deg.validate("sun_sensor_deg")?;
        self.rate_gyro_deg_s.validate("rate_gyro_deg_s")?;
        self.magnetometer_gauss.validate("magnetometer_gauss")?;
        self.gimbal_angle_deg.validate("gimbal_angle_deg")?;
        self.gimbal_rate_deg_s.validate("gimbal_rate_deg_s")?;
        self.tachometer_rpm.validate("tachometer_rpm")?;
        self.supply_pressure_psi.validate("supply_pressure_psi")?;
        self.regulated_pressure_psi.validate("regulated_pressure_psi")?;
        if self.rate_gyro_bias_deg_s.iter().any(|b| !b.is_finite()) {
            return Err(invalid!("calibration.rate_gyro_bias_deg_s must be finite"));
        }
        for (k, v) in [
            ("wheel_torque_n_m_per_v", self.wheel_torque_n_m_per_v),
            ("gimbal_rate_deg_s_per_v", self.gimbal_rate_deg_s_per_v),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid!("calibration.{k} must be positive, got {v}"));
            }
        }
        Ok(())
    }
}

/// Calibration plus the DMU packet decoder (the driver side's wire format), which also tells
/// a new packet from a repeated one and counts the packets that never came, by the packet's
/// timer word.
#[derive(Debug, Clone)]
pub struct Calibration {
    cfg: CalibrationConfig,
    dmu: DmuCodec,
    /// The DMU's packet period in its timer's ticks.
    period_ticks: f64,
    last_timer: Option<u16>,
    pub dmu_counts: DmuCounts,
}

/// What the calibration counted of the DMU's packets since start.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DmuCounts {
    /// Packets that failed their header or checksum.
    pub bad: u64,
    /// Ticks whose packet was the last one again (nothing new from the unit).
    pub stale: u64,
    /// Packets the timer says were sent and never arrived.
    pub lost: u64,
}

impl Calibration {
    /// `_period_s`: the control period; the DMU's packets come every `dmu.packet_period_s`,
    /// which may differ (a real unit in continuous mode: ~60 Hz).
    pub fn new(cfg: &CalibrationConfig, dmu: &DmuWire, _period_s: f64) -> Calibration {
        let codec = DmuCodec::new(dmu);
        Calibration {
            cfg: cfg.clone(),
            period_ticks: dmu.packet_period_s / codec.timer_tick_s(),
            dmu: codec,
            last_timer: None,
            dmu_counts: DmuCounts::default(),
        }
    }

    /// Forgets the last DMU packet (a rig that comes back starts a new stream).
    pub fn restart_dmu(&mut self) {
        self.last_timer = None;
    }

    /// DMU frames that failed their header or checksum since start.
    pub fn bad_dmu_frames(&self) -> u64 {
        self.dmu_counts.bad
    }

    /// Volts to SI. A channel whose voltage is not finite gives a non-finite value, which the
    /// estimators reject; a bad DMU frame gives `dmu: None` and is counted.
    pub fn measurements(&mut self, raw: &RawInputs) -> Measurements {
        let c = &self.cfg;
        let dmu = match self.dmu.decode(&raw.dmu_frame) {
            Ok(f) => {
                let gap = self.last_timer.map(|prev| frame_gap(prev, f.timer, self.period_ticks));
                self.last_timer = Some(f.timer);
                match gap {
                    // A repeated packet is no new measurement: the estimators coast.
                    Some(FrameGap::Stale) => {
                        self.dmu_counts.stale += 1;
                        None
                    }
                    Some(FrameGap::Next { lost }) => {
                        self.dmu_counts.lost += u64::from(lost);
                        Some(f)
                    }
                    None => Some(f),
                }
            }
            Err(_) => {
                self.dmu_counts.bad += 1;
                None
            }
        };
        let v3 =
            |v: &[f64; 3], l: &Linear, scale: f64| Vector3::new(l.apply(v[0]), l.apply(v[1]), l.apply(v[2])) * scale;
        let bias = Vector3::from(c.rate_gyro_bias_deg_s) * DEG_TO_RAD;
        Measurements {
            t_s: raw.t_s,
            sun_angles_rad: raw.sun_present.then(|| raw.sun_v.map(|v| c.sun_sensor_deg.apply(v) * DEG_TO_RAD)),
            gyro_rad_s: v3(&raw.gyro_v, &c.rate_gyro_deg_s, DEG_TO_RAD) - bias,
            mag_t: v3(&raw.mag_v, &c.magnetometer_gauss, GAUSS_TO_T),
            gimbal_angle_rad: raw.gimbal_angle_v.map(|v| c.gimbal_angle_deg.apply(v) * DEG_TO_RAD),
            gimbal_rate_rad_s: raw.gimbal_rate_v.map(|v| c.gimbal_rate_deg_s.apply(v) * DEG_TO_RAD),
            wheel_speed_rad_s: raw.tach_v.map(|v| c.tachometer_rpm.apply(v) * RPM_TO_RAD_S),
            supply_pressure_pa: c.supply_pressure_psi.apply(raw.supply_pressure_v) * PSI_TO_PA,
            regulated_pressure_pa: c.regulated_pressure_psi.apply(raw.regulated_pressure_v) * PSI_TO_PA,
            dmu,
        }
    }

    /// Engineering-unit commands to the DAC volts and digital lines. Non-finite commands become 0 V.
    pub fn outputs(
        &self,
        wheel_torque_n_m: &[f64; N_UNITS],
        gimbal_rate_rad_s: &[f64; N_UNITS],
        gimbal_lock: [bool; N_UNITS],
        valves: [bool; shared::rig::N_THRUSTERS],
    ) -> RawOutputs {
        let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
        RawOutputs {
            wheel_torque_v: wheel_torque_n_m.map(|t| finite(t / self.cfg.wheel_torque_n_m_per_v)),
            gimbal_rate_v: gimbal_rate_rad_s.map(|r| finite(r / DEG_TO_RAD / self.cfg.gimbal_rate_deg_s_per_v)),
            gimbal_lock,
            valves,
        }
    }
}
