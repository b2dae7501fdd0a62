//! The rig configuration: `assets/iacs.toml`. Every number the paper gives is a default there,
//! commented with its table or section; numbers it does not give say how they were chosen.
//!
//! Loading is strict: unknown keys, wrong types, missing keys and out-of-range values are errors
//! that name the file, the line and the key.

use crate::config::{self, ConfigError, check, invalid};
use crate::sim::model::actuator_delay::ActuatorDelayConfig;
use crate::sim::model::aero_drag::AeroDragConfig;
use crate::sim::model::air_bearing::AirBearingConfig;
use crate::sim::model::cluster::{Cluster, Unit};
use crate::sim::model::effects::Effects;
use crate::sim::model::gimbal_servo::GimbalServoConfig;
use crate::sim::model::thrusters::TrcsConfig;
use crate::sim::model::wheel_drive::WheelDriveConfig;
use crate::sim::sensors::SensorsConfig;
use crate::sim::sensors::daq::DaqConfig;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use shared::rig::N_UNITS;
use std::path::Path;

/// `[integrator]`: fixed-step RK4 at the control period, with sub-steps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegratorConfig {
    /// Control period of the on-board computer [s] (paper: 200 Hz).
    pub control_period_s: f64,
    /// RK4 sub-steps per control period, for the fast drive dynamics.
    pub substeps: u32,
}

/// `[platform]`: the rigid platform about the centre of rotation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlatformConfig {
    /// `ᴮI` of Eq. 2: platform plus the units' point masses [kg m²], row-major.
    pub inertia_kg_m2: [[f64; 3]; 3],
    /// Total mass [kg].
    pub mass_kg: f64,
    /// Centre of mass relative to the centre of rotation, body frame (z down when level) [m].
    pub cm_offset_m: [f64; 3],
    /// Local gravity [m/s²].
    pub gravity_m_s2: f64,
}

/// `[drive_interface]`: how the amplifiers read the DAC's voltages (the rig's truth).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveInterfaceConfig {
    /// Wheel amplifier input scale [N m per V].
    pub wheel_torque_n_m_per_v: f64,
    /// Gimbal servo input scale [deg/s per V].
    pub gimbal_rate_deg_s_per_v: f64,
}

impl DriveInterfaceConfig {
    pub fn validate(&self) -> Result<(), ConfigError> {
        check::all_positive(&[
            ("drive_interface.wheel_torque_n_m_per_v", self.wheel_torque_n_m_per_v),
            ("drive_interface.gimbal_rate_deg_s_per_v", self.gimbal_rate_deg_s_per_v),
        ])
    }
}

/// One `[[vscmg]]` unit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VscmgUnitConfig {
    pub gimbal_axis: [f64; 3],
    pub spin_axis_at_gamma0: [f64; 3],
    pub transverse_axis_at_gamma0: [f64; 3],
    pub wheel_spin_inertia_kg_m2: f64,
    pub wheel_transverse_inertia_kg_m2: f64,
    /// Gimbal frame inertia about its spin, transverse and gimbal axes [kg m²].
    pub gimbal_inertia_stg_kg_m2: [f64; 3],
}

/// The whole rig.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigConfig {
    pub integrator: IntegratorConfig,
    pub effects: Effects,
    pub platform: PlatformConfig,
    pub actuator_delay: ActuatorDelayConfig,
    pub aero_drag: AeroDragConfig,
    pub air_bearing: AirBearingConfig,
    pub vscmg: Vec<VscmgUnitConfig>,
    pub wheel_drive: WheelDriveConfig,
    pub gimbal_servo: GimbalServoConfig,
    pub thrusters: TrcsConfig,
    pub daq: DaqConfig,
    pub drive_interface: DriveInterfaceConfig,
    pub sensors: SensorsConfig,
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

impl RigConfig {
    /// The default rig: `assets/iacs.toml`, compiled in so tests and tools work from any folder.
    pub const DEFAULT_TOML: &'static str = include_str!("../../../assets/iacs.toml");

    pub fn default_rig() -> RigConfig {
        // The shipped file is checked by a test, so this cannot fail in a release.
        Self::parse(Self::DEFAULT_TOML).unwrap_or_else(|e| panic!("assets/iacs.toml is invalid: {e}"))
    }

    /// Reads a rig file; it may be the nominal rig plus what differs (`extends = "nominal"`,
    /// [`config::resolve_extends`]).
    pub fn load(path: &Path) -> Result<RigConfig, ConfigError> {
        config::load_toml_extending(path, Self::DEFAULT_TOML, Self::parse)
    }

    /// The text of a rig file with its `extends` resolved: a whole rig file, self-contained (a
    /// model handed on, written into a report or downloaded must not depend on the folder it
    /// came from).
    pub fn resolved_text(path: &Path) -> Result<String, ConfigError> {
        let text =
            std::fs::read_to_string(path).map_err(|source| ConfigError::Read { path: path.to_path_buf(), source })?;
        let dir = path.parent().unwrap_or(Path::new("."));
        config::resolve_extends(&text, dir, Self::DEFAULT_TOML)
            .map_err(|e| ConfigError::InFile { path: path.to_path_buf(), error: Box::new(e) })
    }

    pub fn parse(text: &str) -> Result<RigConfig, ConfigError> {
        let cfg: RigConfig = config::parse_toml(text)?;
        cfg.validate()?;
        Ok(cfg)
    }

    pub fn validate(&self) -> Result<(), ConfigError> {
        let i = &self.integrator;
        check::positive("integrator.control_period_s", i.control_period_s)?;
        if i.substeps == 0 || i.substeps > 1000 {
            return Err(invalid!("integrator.substeps must be in 1..=1000, got {}", i.substeps));
        }
        let p = &self.platform;
        check::positive("platform.mass_kg", p.mass_kg)?;
        check::non_negative("platform.gravity_m_s2", p.gravity_m_s2)?;
        check::all_finite("platform.cm_offset_m", &p.cm_offset_m)?;
        let j = self.platform_inertia();
        if (j - j.transpose()).norm() > 1e-9 * j.norm() {
            return Err(invalid!("platform.inertia_kg_m2 must be symmetric"));
        }
        if j.cholesky().is_none() {
            return Err(invalid!("platform.inertia_kg_m2 must be positive definite"));
        }
        self.actuator_delay.validate()?;
        self.aero_drag.validate()?;
        self.air_bearing.validate()?;
        if self.vscmg.len() != N_UNITS {
            return Err(invalid!("[[vscmg]] has {} units; the rig has {N_UNITS}", self.vscmg.len()));
        }
        self.cluster().check_axes().map_err(|e| invalid!("[[vscmg]] {e}"))?;
        self.wheel_drive.validate()?;
        self.gimbal_servo.validate()?;
        self.thrusters.validate()?;
        self.daq.validate()?;
        self.drive_interface.validate()?;
        self.sensors.validate_with(&self.daq)?;
        if self.sensors.environment.gravity_m_s2 != self.platform.gravity_m_s2 {
            return Err(invalid!(
                "sensors.environment.gravity_m_s2 ({}) must equal platform.gravity_m_s2 ({}): one lab, one g",
                self.sensors.environment.gravity_m_s2,
                self.platform.gravity_m_s2
            ));
        }
        Ok(())
    }

    pub fn platform_inertia(&self) -> Matrix3<f64> {
        let a = self.platform.inertia_kg_m2;
        Matrix3::new(a[0][0], a[0][1], a[0][2], a[1][0], a[1][1], a[1][2], a[2][0], a[2][1], a[2][2])
    }

    /// `m g r_c` in body components [N m], the vector Eq. 9 estimates as its last three terms.
    pub fn mg_r(&self) -> Vector3<f64> {
        v3(self.platform.cm_offset_m) * (self.platform.mass_kg * self.platform.gravity_m_s2)
    }

    pub fn cluster(&self) -> Cluster {
        let unit = |u: &VscmgUnitConfig| Unit {
            gimbal_axis: v3(u.gimbal_axis),
            spin_axis_0: v3(u.spin_axis_at_gamma0),
            transverse_axis_0: v3(u.transverse_axis_at_gamma0),
            wheel_spin: u.wheel_spin_inertia_kg_m2,
            wheel_transverse: u.wheel_transverse_inertia_kg_m2,
            gimbal_spin: u.gimbal_inertia_stg_kg_m2[0],
            gimbal_transverse: u.gimbal_inertia_stg_kg_m2[1],
            gimbal_gimbal: u.gimbal_inertia_stg_kg_m2[2],
        };
        let units: [Unit; N_UNITS] = std::array::from_fn(|k| {
            self.vscmg.get(k).map(unit).unwrap_or(Unit {
                gimbal_axis: Vector3::z(),
                spin_axis_0: Vector3::x(),
                transverse_axis_0: Vector3::y(),
                wheel_spin: f64::NAN,
                wheel_transverse: f64::NAN,
                gimbal_spin: f64::NAN,
                gimbal_transverse: f64::NAN,
                gimbal_gimbal: f64::NAN,
            })
        });
        Cluster::new(self.platform_inertia(), units)
    }
}
