//! Calibrated measurements: what the flight software knows of the rig in one tick, SI units,
//! body axes. Produced by the calibration from raw driver inputs with the flight software's own
//! (possibly wrong) coefficients.

use crate::hardware::dmu::DmuFrame;
use nalgebra::Vector3;
use shared::rig::N_UNITS;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurements {
    pub t_s: f64,
    /// Sun-sensor deviation angles `αᵢ = atan2(s·aᵢ, s·b)` [rad] (see `sensors::sun_sensor`),
    /// `None` when the lamp is outside the field (sun-present discrete low).
    pub sun_angles_rad: Option<[f64; 2]>,
    /// RG02 rate gyro, body rates p, q, r [rad/s].
    pub gyro_rad_s: Vector3<f64>,
    /// FM02 magnetometer, body axes [T].
    pub mag_t: Vector3<f64>,
    /// Gimbal potentiometers γ [rad] and gimbal rate signals γ̇ [rad/s].
    pub gimbal_angle_rad: [f64; N_UNITS],
    pub gimbal_rate_rad_s: [f64; N_UNITS],
    /// Wheel tachometers Ω [rad/s].
    pub wheel_speed_rad_s: [f64; N_UNITS],
    /// Pressure transducers [Pa] (gauge).
    pub supply_pressure_pa: f64,
    pub regulated_pressure_pa: f64,
    /// The DMU's decoded frame; `None` when the frame failed its checks this tick.
    pub dmu: Option<DmuFrame>,
}
