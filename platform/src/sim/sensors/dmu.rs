//! The DMU (Crossbow DMU-AHRS; paper "Sensors", Table 1): accelerometers, rate sensors and
//! magnetometers behind a DSP that also outputs roll, pitch (±90°) and heading (±180°). It is
//! digital: its frames reach the on-board computer over RS-232.
//!
//! Model: each sensor triad has its own range, resolution (the DMU's internal 12-bit
//! conversion: Table 1's 0.001 g, 0.073 °/s, 0.0006 gauss are the ±2 g, ±150 °/s, ±1.25 gauss
//! spans over 4096 counts) and noise; the Euler angles are the true 3-2-1 angles (Eq. 5) with
//! noise. The accelerometers sit at `location_body_m` from the centre of rotation and sense the
//! specific force `f = ω̇ × r + ω × (ω × r) − g K_B` (K_B: inertial vertical in body, Eq. 8;
//! inertial Z is down, so a level DMU reads `f_z = −1 g`).
//!
//! The bytes on the wire are the Crossbow angle-mode packet of the driver side
//! ([`crate::hardware::dmu`]): this model encodes them with the same codec the flight software's
//! calibration decodes them with.

use super::analog::{Quantiser, saturate};
use super::daq::round_i64;
use super::errors::TriadErrors;
use super::noise::raw_sigma_for_quantised;
use crate::config::{ConfigError, check, invalid};
use crate::hardware::dmu::{DMU_FRAME_LEN, DmuCodec, DmuFrame, DmuWire};
use crate::sim::model::effects::Effects;
use nalgebra::{Quaternion, Vector3};
use serde::{Deserialize, Serialize};
use shared::attitude::{euler_from_quat, k_body};
use shared::units::{DEG_TO_RAD, GAUSS_TO_T};
use std::f64::consts::PI;

/// `[sensors.dmu]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DmuConfig {
    /// The accelerometers' position from the centre of rotation, body axes [m].
    pub location_body_m: [f64; 3],
    /// Wire word full scale as a multiple of each sensor's range (see the frame layout).
    pub wire_full_scale_factor: f64,
    /// The packet's timer word ticks this often [µs].
    pub timer_tick_us: f64,
    /// The unit sends a packet this often [s] (this model: one per control period).
    pub packet_period_s: f64,
    /// The unit's temperature sensor reads this (the lab's air) [°C].
    pub temperature_c: f64,
    pub accelerometer: DmuAccelerometerConfig,
    pub rate_gyro: DmuRateGyroConfig,
    pub magnetometer: DmuMagnetometerConfig,
    pub attitude: DmuAttitudeConfig,
}

/// `[sensors.dmu.accelerometer]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DmuAccelerometerConfig {
    pub range_g: f64,
    pub resolution_g: f64,
    /// Table 1's 1σ of the (quantised) output at rest [g].
    pub noise_1sigma_g: f64,
    pub bias_g: [f64; 3],
    pub scale_factor_error: [f64; 3],
    pub misalignment_rad: [f64; 3],
}

/// `[sensors.dmu.rate_gyro]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DmuRateGyroConfig {
    pub range_deg_s: f64,
    pub resolution_deg_s: f64,
    /// Table 1's 1σ of the (quantised) output at rest [°/s].
    pub noise_1sigma_deg_s: f64,
    pub bias_deg_s: [f64; 3],
    pub scale_factor_error: [f64; 3],
    pub misalignment_rad: [f64; 3],
}

/// `[sensors.dmu.magnetometer]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DmuMagnetometerConfig {
    pub range_gauss: f64,
    pub resolution_gauss: f64,
    /// Table 1's 1σ of the (quantised) output at rest [gauss].
    pub noise_1sigma_gauss: f64,
    pub bias_gauss: [f64; 3],
    pub scale_factor_error: [f64; 3],
    pub misalignment_rad: [f64; 3],
}

/// `[sensors.dmu.attitude]`: the DSP's 3-2-1 Euler angles. Heading always spans ±180°.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DmuAttitudeConfig {
    /// Roll and pitch range, ±value [deg].
    pub roll_pitch_range_deg: f64,
    /// Internal resolution of the angles [deg]; 0 = only the wire word's.
    pub resolution_deg: f64,
    pub roll_pitch_noise_1sigma_deg: f64,
    pub heading_noise_1sigma_deg: f64,
    /// Roll, pitch, heading biases [deg].
    pub bias_deg: [f64; 3],
}

const KEY: &str = "sensors.dmu";

/// The triad checks, with each key's unit suffix: `[range, resolution, 1σ]` and
/// `[bias, scale-factor errors, misalignment]`.
fn check_triad(key: &str, unit: &str, values: [f64; 3], errors: [&[f64; 3]; 3]) -> Result<(), ConfigError> {
    let [range, res, sigma] = values;
    let [bias, sf, mis] = errors;
    check::positive(&format!("{key}.range_{unit}"), range)?;
    check::non_negative(&format!("{key}.resolution_{unit}"), res)?;
    check::non_negative(&format!("{key}.noise_1sigma_{unit}"), sigma)?;
    check::all_finite(&format!("{key}.bias_{unit}"), bias)?;
    check::scale_factor_errors(&format!("{key}.scale_factor_error"), sf)?;
    check::all_finite(&format!("{key}.misalignment_rad"), mis)
}

impl DmuConfig {
    pub fn validate(&self) -> Result<(), ConfigError> {
        check::all_finite(&format!("{KEY}.location_body_m"), &self.location_body_m)?;
        check::positive(&format!("{KEY}.wire_full_scale_factor"), self.wire_full_scale_factor)?;
        if self.wire_full_scale_factor < 1.0 {
            return Err(invalid!(
                "{KEY}.wire_full_scale_factor must be at least 1 (a word must span the range), got {}",
                self.wire_full_scale_factor
            ));
        }
        let a = &self.accelerometer;
        check_triad(
            "sensors.dmu.accelerometer",
            "g",
            [a.range_g, a.resolution_g, a.noise_1sigma_g],
            [&a.bias_g, &a.scale_factor_error, &a.misalignment_rad],
        )?;
        let w = &self.rate_gyro;
        check_triad(
            "sensors.dmu.rate_gyro",
            "deg_s",
            [w.range_deg_s, w.resolution_deg_s, w.noise_1sigma_deg_s],
            [&w.bias_deg_s, &w.scale_factor_error, &w.misalignment_rad],
        )?;
        let m = &self.magnetometer;
        check_triad(
            "sensors.dmu.magnetometer",
            "gauss",
            [m.range_gauss, m.resolution_gauss, m.noise_1sigma_gauss],
            [&m.bias_gauss, &m.scale_factor_error, &m.misalignment_rad],
        )?;
        let e = &self.attitude;
        let k = "sensors.dmu.attitude";
        check::positive(&format!("{k}.roll_pitch_range_deg"), e.roll_pitch_range_deg)?;
        if e.roll_pitch_range_deg > 180.0 {
            return Err(invalid!("{k}.roll_pitch_range_deg must be at most 180, got {}", e.roll_pitch_range_deg));
        }
        check::non_negative(&format!("{k}.resolution_deg"), e.resolution_deg)?;
        check::non_negative(&format!("{k}.roll_pitch_noise_1sigma_deg"), e.roll_pitch_noise_1sigma_deg)?;
        check::non_negative(&format!("{k}.heading_noise_1sigma_deg"), e.heading_noise_1sigma_deg)?;
        check::all_finite(&format!("{k}.bias_deg"), &e.bias_deg)?;
        check::positive(&format!("{KEY}.timer_tick_us"), self.timer_tick_us)?;
        check::positive(&format!("{KEY}.packet_period_s"), self.packet_period_s)?;
        check::all_finite(&format!("{KEY}.temperature_c"), &[self.temperature_c])
    }

    /// What the packet's decoder must know of this unit.
    pub fn wire(&self, gravity_m_s2: f64) -> DmuWire {
        DmuWire {
            wire_full_scale_factor: self.wire_full_scale_factor,
            rate_range_deg_s: self.rate_gyro.range_deg_s,
            accel_range_g: self.accelerometer.range_g,
            mag_range_gauss: self.magnetometer.range_gauss,
            gravity_m_s2,
            timer_tick_us: self.timer_tick_us,
            packet_period_s: self.packet_period_s,
        }
    }
}

/// One DMU output axis: noise, range, internal resolution (all SI).
#[derive(Debug, Clone, Copy, PartialEq)]
struct DigitalAxis {
    range: f64,
    resolution: Quantiser,
    sigma: f64,
    quantise: bool,
}

impl DigitalAxis {
    /// `quantised_sigma`: Table 1's 1σ, converted to raw noise as for the analog channels.
    fn new(range: f64, resolution: f64, quantised_sigma: f64, effects: &Effects) -> Self {
        let sigma = if effects.sensor_noise { raw_sigma_for_quantised(quantised_sigma, resolution) } else { 0.0 };
        DigitalAxis { range, resolution: Quantiser::new(resolution), sigma, quantise: effects.quantisation }
    }
    #[inline]
    fn read(&self, x: f64, z: f64) -> f64 {
        let x = saturate(x + self.sigma * z, -self.range, self.range);
        if self.quantise { self.resolution.apply(x) } else { x }
    }
}

/// `x` wrapped into `[−π, π]`.
#[inline]
fn wrap_pi(x: f64) -> f64 {
    x - 2.0 * PI * round_i64(x / (2.0 * PI)) as f64
}

/// Standard-normal draws one DMU sample takes: 3 angles, then 3 each for rates, force, field.
pub(crate) const DMU_DRAWS: usize = 12;

#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Dmu {
    location: Vector3<f64>,
    gravity: f64,
    accel_errors: TriadErrors,
    accel: DigitalAxis,
    rate_errors: TriadErrors,
    rate: DigitalAxis,
    mag_errors: TriadErrors,
    mag: DigitalAxis,
    roll_pitch: DigitalAxis,
    heading_sigma: f64,
    angle_resolution: Quantiser,
    angle_bias: [f64; 3],
    quantise: bool,
    codec: DmuCodec,
    temperature_c: f64,
}

impl Dmu {
    pub fn new(cfg: &DmuConfig, gravity_m_s2: f64, effects: &Effects) -> Dmu {
        let (a, w, m, e) = (&cfg.accelerometer, &cfg.rate_gyro, &cfg.magnetometer, &cfg.attitude);
        let on = effects.sensor_errors;
        let g = gravity_m_s2;
        let angle_resolution = e.resolution_deg * DEG_TO_RAD;
        Dmu {
            location: Vector3::from(cfg.location_body_m),
            gravity: g,
            accel_errors: TriadErrors::new(a.bias_g.map(|b| b * g), a.scale_factor_error, a.misalignment_rad, on),
            accel: DigitalAxis::new(a.range_g * g, a.resolution_g * g, a.noise_1sigma_g * g, effects),
            rate_errors: TriadErrors::new(
                w.bias_deg_s.map(|b| b * DEG_TO_RAD),
                w.scale_factor_error,
                w.misalignment_rad,
                on,
            ),
            rate: DigitalAxis::new(
                w.range_deg_s * DEG_TO_RAD,
                w.resolution_deg_s * DEG_TO_RAD,
                w.noise_1sigma_deg_s * DEG_TO_RAD,
                effects,
            ),
            mag_errors: TriadErrors::new(
                m.bias_gauss.map(|b| b * GAUSS_TO_T),
                m.scale_factor_error,
                m.misalignment_rad,
                on,
            ),
            mag: DigitalAxis::new(
                m.range_gauss * GAUSS_TO_T,
                m.resolution_gauss * GAUSS_TO_T,
                m.noise_1sigma_gauss * GAUSS_TO_T,
                effects,
            ),
            roll_pitch: DigitalAxis::new(
                e.roll_pitch_range_deg * DEG_TO_RAD,
                angle_resolution,
                e.roll_pitch_noise_1sigma_deg * DEG_TO_RAD,
                effects,
            ),
            heading_sigma: if effects.sensor_noise {
                raw_sigma_for_quantised(e.heading_noise_1sigma_deg * DEG_TO_RAD, angle_resolution)
            } else {
                0.0
            },
            angle_resolution: Quantiser::new(angle_resolution),
            angle_bias: if on { e.bias_deg.map(|b| b * DEG_TO_RAD) } else { [0.0; 3] },
            quantise: effects.quantisation,
            codec: DmuCodec::new(&cfg.wire(gravity_m_s2)),
            temperature_c: cfg.temperature_c,
        }
    }

    /// One packet at rig time `t_s`: the DMU's values (as parsed by the computer when
    /// quantisation is on, the unquantised values when it is off) and the bytes on the wire.
    pub fn read(
        &mut self,
        t_s: f64,
        q: &Quaternion<f64>,
        omega: &Vector3<f64>,
        omega_dot: &Vector3<f64>,
        field_body_t: &Vector3<f64>,
        z: &[f64; DMU_DRAWS],
    ) -> (DmuFrame, [u8; DMU_FRAME_LEN]) {
        let e = euler_from_quat(q);
        let r = &self.location;
        let f = omega_dot.cross(r) + omega.cross(&omega.cross(r)) - k_body(q) * self.gravity;
        let triad = |errors: &TriadErrors, axis: &DigitalAxis, v: &Vector3<f64>, z: &[f64]| {
            let m = errors.apply(v);
            Vector3::new(axis.read(m.x, z[0]), axis.read(m.y, z[1]), axis.read(m.z, z[2]))
        };
        let heading = wrap_pi(e.psi + self.angle_bias[2] + self.heading_sigma * z[2]);
        let frame = DmuFrame {
            roll_rad: self.roll_pitch.read(e.phi + self.angle_bias[0], z[0]),
            pitch_rad: self.roll_pitch.read(e.theta + self.angle_bias[1], z[1]),
            heading_rad: if self.quantise { wrap_pi(self.angle_resolution.apply(heading)) } else { heading },
            rate_rad_s: triad(&self.rate_errors, &self.rate, omega, &z[3..6]),
            accel_m_s2: triad(&self.accel_errors, &self.accel, &f, &z[6..9]),
            mag_t: triad(&self.mag_errors, &self.mag, field_body_t, &z[9..12]),
            temperature_c: self.temperature_c,
            timer: self.codec.timer_at(t_s),
        };
        let bytes = self.codec.encode(&frame);
        let parsed = if self.quantise { self.codec.words(&bytes) } else { frame };
        (parsed, bytes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_pi_stays_in_range() {
        for x in [-7.0, -PI, -1.0, 0.0, 3.0, PI, 10.0] {
            let w = wrap_pi(x);
            assert!((-PI..=PI).contains(&w), "{x} → {w}");
            assert!(((x - w) / (2.0 * PI) - ((x - w) / (2.0 * PI)).round()).abs() < 1e-12);
        }
    }
}
