//! What the flight software knows of the rig: the nominal geometry its laws are written for,
//! read from the rig file `assets/flight.toml` names (`nominal_rig`, in the format of
//! `assets/iacs.toml`). It is the flight software's own view, not the plant's: it takes only
//! the keys below and nothing of the simulated rig's model, so the same flight software flies a
//! rig whose physics it has never seen (another process, the real boards).
//!
//! - the units' geometry (Eq. 1–2: gimbal axis `g`, spin and transverse axes `s₀`, `t₀` at
//!   γ = 0) and their wheel spin inertia `I_ws`, for steering (Eq. 12–14) and null motion;
//! - each valve's torque at its set level, `r × d · F_ref · level` (Fig. 3, Fig. 4), for PWPM;
//! - the gimbal servo's first-order time constant (Fig. 7), for the command lead;
//! - the DMU's packet scales (`[sensors.dmu]`), for the decoder on the driver side;
//! - the air bearing's tilt stop and the lamp direction, which the ground station draws.
//!
//! The file's other keys are the plant's and are checked where a plant is built from it.

use crate::config::{self, ConfigError, check, invalid};
use crate::hardware::dmu::DmuWire;
use nalgebra::Vector3;
use serde::Deserialize;
use shared::rig::{N_THRUSTERS, N_UNITS};
use shared::units::DEG_TO_RAD;
use std::path::Path;

/// One VSCMG unit as the steering laws see it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitGeometry {
    pub gimbal_axis: Vector3<f64>,
    pub spin_axis_0: Vector3<f64>,
    pub transverse_axis_0: Vector3<f64>,
    /// Wheel inertia about its spin axis, `I_ws` [kg m²].
    pub wheel_spin: f64,
}

impl UnitGeometry {
    /// Spin and transverse axes at gimbal angle γ from its sine and cosine (Eq. 1:
    /// `s = cos γ s₀ + sin γ t₀`, `t = cos γ t₀ − sin γ s₀`).
    #[inline]
    pub fn axes(&self, sin_g: f64, cos_g: f64) -> (Vector3<f64>, Vector3<f64>) {
        let s = self.spin_axis_0 * cos_g + self.transverse_axis_0 * sin_g;
        let t = self.transverse_axis_0 * cos_g - self.spin_axis_0 * sin_g;
        (s, t)
    }
}

/// The flight software's nominal rig.
#[derive(Debug, Clone, PartialEq)]
pub struct NominalRig {
    pub units: [UnitGeometry; N_UNITS],
    /// Torque of each valve when open at its set level [N m], body axes.
    pub valve_torque_n_m: [[f64; 3]; N_THRUSTERS],
    /// Each gimbal rate servo's first-order time constant (Fig. 7) [s].
    pub gimbal_servo_time_constant_s: [f64; N_UNITS],
    /// The DMU packet's scales.
    pub dmu: DmuWire,
    /// The air bearing's tilt stop [deg].
    pub tilt_limit_deg: f64,
    /// The lamp's direction, inertial frame (unit vector).
    pub lamp_direction_inertial: [f64; 3],
}

// The keys taken from the rig file: serde ignores the plant's other keys in these sections.
#[derive(Deserialize)]
struct View {
    platform: PlatformView,
    vscmg: Vec<UnitView>,
    thrusters: ThrustersView,
    gimbal_servo: GimbalServoView,
    air_bearing: AirBearingView,
    sensors: SensorsView,
}
#[derive(Deserialize)]
struct PlatformView {
    gravity_m_s2: f64,
}
#[derive(Deserialize)]
struct UnitView {
    gimbal_axis: [f64; 3],
    spin_axis_at_gamma0: [f64; 3],
    transverse_axis_at_gamma0: [f64; 3],
    wheel_spin_inertia_kg_m2: f64,
}
#[derive(Deserialize)]
struct ThrustersView {
    thrust_ref_n: f64,
    set_level: [f64; N_THRUSTERS],
    rim_radius_m: f64,
    height_m: f64,
    azimuth_deg: [f64; N_THRUSTERS],
    force_direction: [[f64; 3]; N_THRUSTERS],
}
#[derive(Deserialize)]
struct GimbalServoView {
    time_constant_s: [f64; N_UNITS],
}
#[derive(Deserialize)]
struct AirBearingView {
    tilt_limit_deg: f64,
}
#[derive(Deserialize)]
struct SensorsView {
    dmu: DmuView,
    environment: EnvironmentView,
}
#[derive(Deserialize)]
struct DmuView {
    wire_full_scale_factor: f64,
    timer_tick_us: f64,
    accelerometer: RangeG,
    rate_gyro: RangeDegS,
    magnetometer: RangeGauss,
}
#[derive(Deserialize)]
struct RangeG {
    range_g: f64,
}
#[derive(Deserialize)]
struct RangeDegS {
    range_deg_s: f64,
}
#[derive(Deserialize)]
struct RangeGauss {
    range_gauss: f64,
}
#[derive(Deserialize)]
struct EnvironmentView {
    lamp_direction_inertial: [f64; 3],
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

impl NominalRig {
    /// The shipped rig file's (`assets/iacs.toml`, compiled in).
    pub fn default_nominal() -> NominalRig {
        const TEXT: &str = include_str!("../../../assets/iacs.toml");
        Self::parse(TEXT).unwrap_or_else(|e| panic!("assets/iacs.toml: {e}"))
    }

    pub fn load(path: &Path) -> Result<NominalRig, ConfigError> {
        config::load_toml(path, Self::parse)
    }

    pub fn parse(text: &str) -> Result<NominalRig, ConfigError> {
        let v: View = config::parse_toml(text)?;
        if v.vscmg.len() != N_UNITS {
            return Err(invalid!("[[vscmg]] has {} units; the rig has {N_UNITS}", v.vscmg.len()));
        }
        let units: [UnitGeometry; N_UNITS] = std::array::from_fn(|k| {
            let u = &v.vscmg[k];
            UnitGeometry {
                gimbal_axis: v3(u.gimbal_axis),
                spin_axis_0: v3(u.spin_axis_at_gamma0),
                transverse_axis_0: v3(u.transverse_axis_at_gamma0),
                wheel_spin: u.wheel_spin_inertia_kg_m2,
            }
        });
        for (k, u) in units.iter().enumerate() {
            let n = k + 1;
            for (name, a) in [("gimbal_axis", u.gimbal_axis), ("spin_axis_at_gamma0", u.spin_axis_0)] {
                let off = (a.norm() - 1.0).abs();
                if off.is_nan() || off >= 1e-6 {
                    return Err(invalid!("[[vscmg]] unit {n}: {name} must be a unit vector, |a| = {}", a.norm()));
                }
            }
            check::positive(&format!("[[vscmg]] unit {n}: wheel_spin_inertia_kg_m2"), u.wheel_spin)?;
        }
        let t = &v.thrusters;
        check::positive("thrusters.thrust_ref_n", t.thrust_ref_n)?;
        check::positive("thrusters.rim_radius_m", t.rim_radius_m)?;
        // Fig. 3: thruster i sits on the rim at its azimuth and height; its torque about the
        // centre of rotation is r × d per newton.
        let valve_torque_n_m = std::array::from_fn(|i| {
            let az = t.azimuth_deg[i] * DEG_TO_RAD;
            let r = Vector3::new(t.rim_radius_m * az.cos(), t.rim_radius_m * az.sin(), t.height_m);
            let d = v3(t.force_direction[i]).normalize();
            (r.cross(&d) * t.thrust_ref_n * t.set_level[i]).into()
        });
        let d = &v.sensors.dmu;
        let dmu = DmuWire {
            wire_full_scale_factor: d.wire_full_scale_factor,
            rate_range_deg_s: d.rate_gyro.range_deg_s,
            accel_range_g: d.accelerometer.range_g,
            mag_range_gauss: d.magnetometer.range_gauss,
            gravity_m_s2: v.platform.gravity_m_s2,
            timer_tick_us: d.timer_tick_us,
        };
        check::all_positive(&[
            ("sensors.dmu.wire_full_scale_factor", dmu.wire_full_scale_factor),
            ("sensors.dmu.timer_tick_us", dmu.timer_tick_us),
            ("sensors.dmu.rate_gyro.range_deg_s", dmu.rate_range_deg_s),
            ("sensors.dmu.accelerometer.range_g", dmu.accel_range_g),
            ("sensors.dmu.magnetometer.range_gauss", dmu.mag_range_gauss),
            ("platform.gravity_m_s2", dmu.gravity_m_s2),
            ("air_bearing.tilt_limit_deg", v.air_bearing.tilt_limit_deg),
        ])?;
        for (k, tau) in v.gimbal_servo.time_constant_s.iter().enumerate() {
            check::positive(&format!("gimbal_servo.time_constant_s[{k}]"), *tau)?;
        }
        Ok(NominalRig {
            units,
            valve_torque_n_m,
            gimbal_servo_time_constant_s: v.gimbal_servo.time_constant_s,
            dmu,
            tilt_limit_deg: v.air_bearing.tilt_limit_deg,
            lamp_direction_inertial: v.sensors.environment.lamp_direction_inertial,
        })
    }

    /// The wheels' spin inertias `I_ws` [kg m²].
    pub fn i_ws(&self) -> [f64; N_UNITS] {
        self.units.map(|u| u.wheel_spin)
    }
}
