//! The rig's sensors and analog data acquisition (paper "Sensors", Table 1, "On-board Computer
//! and I/O Boards").
//!
//! Each 200 Hz sample takes the plant's [`Truth`] and returns the [`Readings`] the on-board
//! computer receives: ADC codes and volts of the analog sensors (sun sensor, RG02 rate gyro, FM02
//! magnetometer, gimbal potentiometers and rate signals, wheel tachometers, pressure
//! transducers), read by the PCI-6023E, and the DMU's RS-232 frame. Converting volts back to
//! engineering units is the flight software's calibration, with the nominal scale factors in
//! this config; the rig's "true" sensor differs from them by the configured errors.
//!
//! Per channel: deterministic errors (bias, scale factor, misalignment; `Effects::sensor_errors`)
//! → Gaussian noise (`sensor_noise`) → saturation at the sensor's range → the sensor's own
//! resolution and the ADC's 12-bit quantisation (`quantisation`). Table 1's 1σ values are
//! spreads of quantised data, so the raw noise is derived from them (module [`noise`]).
//!
//! Not modelled: the Earth's rotation rate (0.004 °/s, far below the gyros' 1σ), sampling skew
//! between multiplexed ADC channels, sensor bandwidth and temperature drift.

mod analog;
pub mod daq;
pub mod dmu;
pub(crate) mod errors;
pub mod gimbal_sensors;
pub mod magnetometer;
pub mod noise;
pub mod pressure;
pub mod rate_gyro;
pub mod sun_sensor;
pub mod tachometer;

use crate::config::{ConfigError, check};
use crate::hardware::dmu::{DMU_FRAME_LEN, DmuFrame};
use crate::sim::model::effects::Effects;
use daq::{AdcSample, DaqConfig};
use dmu::{DMU_DRAWS, Dmu, DmuConfig};
use gimbal_sensors::{GimbalPotentiometerConfig, GimbalRateConfig};
use magnetometer::MagnetometerConfig;
use nalgebra::{Quaternion, Vector3};
use pressure::{PressureTransducer, PressureTransducerConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rate_gyro::RateGyroConfig;
use serde::{Deserialize, Serialize};
use shared::attitude::dcm_bi;
use shared::rig::N_UNITS;
use sun_sensor::SunSensorConfig;
use tachometer::TachometerConfig;

/// Tolerance on a configured unit vector's norm (config values are typed by hand).
const UNIT_TOL: f64 = 1e-3;

/// What the sensors see, one 200 Hz sample, SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Truth {
    pub t_s: f64,
    /// Euler parameters of `R^{BI}`, scalar first (DESIGN.md).
    pub q: Quaternion<f64>,
    /// Body rate, body axes [rad/s].
    pub omega: Vector3<f64>,
    /// Body angular acceleration, body axes [rad/s²] (the DMU accelerometers' tangential term).
    pub omega_dot: Vector3<f64>,
    /// Gimbal angles [rad] and rates [rad/s].
    pub gamma: [f64; N_UNITS],
    pub gamma_dot: [f64; N_UNITS],
    /// Wheel speeds relative to their gimbals [rad/s].
    pub wheel_speed: [f64; N_UNITS],
    /// Gauge pressures of the thruster system [Pa].
    pub supply_pressure_pa: f64,
    pub regulated_pressure_pa: f64,
}

/// What the on-board computer receives in one sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Readings {
    pub t_s: f64,
    /// Sun sensor axis 1 and axis 2 outputs.
    pub sun: [AdcSample; 2],
    /// The sun-present discrete: false when the lamp is outside the field (then both outputs
    /// sit at `no_light_v`).
    pub sun_present: bool,
    /// RG02-3201 body-rate channels x, y, z.
    pub rate_gyro: [AdcSample; 3],
    /// FM02 magnetometer channels x, y, z.
    pub magnetometer: [AdcSample; 3],
    /// Gimbal potentiometers, VSCMG 1–4.
    pub gimbal_angle: [AdcSample; N_UNITS],
    /// Gimbal-rate signals, VSCMG 1–4.
    pub gimbal_rate: [AdcSample; N_UNITS],
    /// Wheel tachometers, VSCMG 1–4.
    pub wheel_speed: [AdcSample; N_UNITS],
    pub supply_pressure: AdcSample,
    pub regulated_pressure: AdcSample,
    /// The DMU frame as parsed from `dmu_bytes` (with quantisation off: the DMU's exact values).
    pub dmu: DmuFrame,
    /// The DMU frame as sent on the serial line.
    pub dmu_bytes: [u8; DMU_FRAME_LEN],
}

/// `[sensors.environment]`: what the lab provides to the sensors.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LabEnvironmentConfig {
    /// Direction from the platform to the sun-sensor lamp, inertial axes (Z down), unit vector.
    pub lamp_direction_inertial: [f64; 3],
    /// The lab's magnetic field, inertial axes (Z down) [T].
    pub magnetic_field_inertial_t: [f64; 3],
    /// Gravity, also the `g` of the accelerometer's units [m/s²].
    pub gravity_m_s2: f64,
}

impl LabEnvironmentConfig {
    pub fn validate(&self) -> Result<(), ConfigError> {
        check::unit_vector("sensors.environment.lamp_direction_inertial", &self.lamp_direction_inertial, UNIT_TOL)?;
        check::all_finite("sensors.environment.magnetic_field_inertial_t", &self.magnetic_field_inertial_t)?;
        check::positive("sensors.environment.gravity_m_s2", self.gravity_m_s2)
    }
}

/// `[sensors]`: every sensor's range, resolution, noise, errors and nominal scale factors.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SensorsConfig {
    pub environment: LabEnvironmentConfig,
    pub sun_sensor: SunSensorConfig,
    pub rate_gyro: RateGyroConfig,
    pub magnetometer: MagnetometerConfig,
    pub dmu: DmuConfig,
    pub gimbal_potentiometer: GimbalPotentiometerConfig,
    pub gimbal_rate: GimbalRateConfig,
    pub tachometer: TachometerConfig,
    pub supply_pressure: PressureTransducerConfig,
    pub regulated_pressure: PressureTransducerConfig,
}

impl SensorsConfig {
    /// Checks every section on its own.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.environment.validate()?;
        self.sun_sensor.validate()?;
        self.rate_gyro.triad().validate()?;
        self.magnetometer.triad().validate()?;
        self.dmu.validate()?;
        self.gimbal_potentiometer.bipolar().validate()?;
        self.gimbal_rate.bipolar().validate()?;
        self.tachometer.bipolar().validate()?;
        self.supply_pressure.validate("sensors.supply_pressure")?;
        self.regulated_pressure.validate("sensors.regulated_pressure")
    }

    /// [`Self::validate`] plus the checks against the I/O boards: each channel's ADC range is one
    /// the PCI-6023E offers and holds the channel's full output.
    pub fn validate_with(&self, daq: &DaqConfig) -> Result<(), ConfigError> {
        self.validate()?;
        daq.validate()?;
        self.sun_sensor.validate_with(daq)?;
        self.rate_gyro.triad().validate_with(daq)?;
        self.magnetometer.triad().validate_with(daq)?;
        self.gimbal_potentiometer.bipolar().validate_with(daq)?;
        self.gimbal_rate.bipolar().validate_with(daq)?;
        self.tachometer.bipolar().validate_with(daq)?;
        self.supply_pressure.validate_with("sensors.supply_pressure", daq)?;
        self.regulated_pressure.validate_with("sensors.regulated_pressure", daq)
    }
}

/// Standard-normal draws per sample, in a fixed order so that a seed gives the same noise
/// whichever effects are on.
const N_DRAWS: usize = 2 + 3 + 3 + 3 * N_UNITS + 2 + DMU_DRAWS;

/// The rig's sensors and ADC, with their seeded noise.
#[derive(Debug, Clone)]
pub struct Sensors {
    rng: ChaCha8Rng,
    lamp_inertial: Vector3<f64>,
    field_inertial: Vector3<f64>,
    sun: sun_sensor::SunSensor,
    rate_gyro: analog::AnalogTriad,
    magnetometer: analog::AnalogTriad,
    gimbal_angle: analog::AnalogBank<N_UNITS>,
    gimbal_rate: analog::AnalogBank<N_UNITS>,
    tachometer: analog::AnalogBank<N_UNITS>,
    supply_pressure: PressureTransducer,
    regulated_pressure: PressureTransducer,
    dmu: Dmu,
}

impl Sensors {
    /// Builds the sensors; the config is checked first ([`SensorsConfig::validate_with`]).
    /// The same `seed` gives bit-identical readings for the same truth sequence.
    pub fn new(cfg: &SensorsConfig, daq: &DaqConfig, effects: Effects, seed: u64) -> Result<Sensors, ConfigError> {
        cfg.validate_with(daq)?;
        Ok(Sensors {
            rng: ChaCha8Rng::seed_from_u64(seed),
            lamp_inertial: Vector3::from(cfg.environment.lamp_direction_inertial).normalize(),
            field_inertial: Vector3::from(cfg.environment.magnetic_field_inertial_t),
            sun: cfg.sun_sensor.build(daq, &effects),
            rate_gyro: cfg.rate_gyro.triad().build(daq, &effects),
            magnetometer: cfg.magnetometer.triad().build(daq, &effects),
            gimbal_angle: cfg.gimbal_potentiometer.bipolar().bank(daq, &effects),
            gimbal_rate: cfg.gimbal_rate.bipolar().bank(daq, &effects),
            tachometer: cfg.tachometer.bipolar().bank(daq, &effects),
            supply_pressure: cfg.supply_pressure.build(daq, &effects),
            regulated_pressure: cfg.regulated_pressure.build(daq, &effects),
            dmu: Dmu::new(&cfg.dmu, cfg.environment.gravity_m_s2, &effects),
        })
    }

    /// One sample of every sensor (allocation-free).
    pub fn sample(&mut self, truth: &Truth) -> Readings {
        let mut z = [0.0; N_DRAWS];
        for v in z.iter_mut() {
            *v = noise::standard_normal(&mut self.rng);
        }
        let r_bi = dcm_bi(&truth.q);
        let lamp_body = r_bi * self.lamp_inertial;
        let field_body = r_bi * self.field_inertial;
        let (sun, sun_present) = self.sun.read(&lamp_body, &[z[0], z[1]]);
        let u = N_UNITS;
        let (zu1, zu2, zu3) = (
            std::array::from_fn(|k| z[8 + k]),
            std::array::from_fn(|k| z[8 + u + k]),
            std::array::from_fn(|k| z[8 + 2 * u + k]),
        );
        let p = 8 + 3 * u;
        let zd: [f64; DMU_DRAWS] = std::array::from_fn(|k| z[p + 2 + k]);
        let (dmu, dmu_bytes) = self.dmu.read(truth.t_s, &truth.q, &truth.omega, &truth.omega_dot, &field_body, &zd);
        Readings {
            t_s: truth.t_s,
            sun,
            sun_present,
            rate_gyro: self.rate_gyro.read(&truth.omega, &[z[2], z[3], z[4]]),
            magnetometer: self.magnetometer.read(&field_body, &[z[5], z[6], z[7]]),
            gimbal_angle: self.gimbal_angle.read(&truth.gamma, &zu1),
            gimbal_rate: self.gimbal_rate.read(&truth.gamma_dot, &zu2),
            wheel_speed: self.tachometer.read(&truth.wheel_speed, &zu3),
            supply_pressure: self.supply_pressure.read(truth.supply_pressure_pa, z[p]),
            regulated_pressure: self.regulated_pressure.read(truth.regulated_pressure_pa, z[p + 1]),
            dmu,
            dmu_bytes,
        }
    }
}
