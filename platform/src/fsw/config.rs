//! The flight software's configuration: `assets/flight.toml`, which names the nominal rig model
//! (`nominal_rig`), the control parameters (`control`) and the estimator parameters (`estimation`).
//! The flight software never reads the simulated rig's truth.

use super::calibration::CalibrationConfig;
use super::commands::CommandLimits;
use super::control::ControlConfig;
use super::control::stabilizer::{gains_toml, validate_gains};
use super::estimation::EstimationConfig;
use super::modes::{InterlocksConfig, ModesConfig};
use super::momentum::MomentumConfig;
use super::nominal::NominalRig;
use super::sequencer::SequencerConfig;
use crate::config::check::positive;
use crate::config::{self, ConfigError, invalid};
use serde::Deserialize;
use shared::rig::GainSet;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExecutiveConfig {
    pub period_s: f64,
}

/// `[moi_id]`: the excite-then-stabilise cycles of the identification run.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MoiIdConfig {
    pub excite_s: f64,
    pub stabilise_s: f64,
    pub excitation_amplitude_n_m: [f64; 3],
    pub excitation_frequency_hz: [f64; 3],
}

/// `[wheels]`: wheel-speed management around the steering laws.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WheelsConfig {
    pub bias_gain_per_s: f64,
    pub speed_hold_gain_per_s: f64,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct FlightFile {
    nominal_rig: PathBuf,
    control: PathBuf,
    estimation: PathBuf,
    executive: ExecutiveConfig,
    calibration: CalibrationConfig,
    modes: ModesConfig,
    interlocks: InterlocksConfig,
    moi_id: MoiIdConfig,
    wheels: WheelsConfig,
    sequencer: SequencerConfig,
    momentum: MomentumConfig,
    #[serde(with = "gains_toml")]
    thruster_gains: GainSet,
    commands: CommandLimits,
}

impl FlightFile {
    /// The configuration, with the files `nominal_rig`, `control` and `estimation` name, loaded.
    fn with(self, nominal_rig: NominalRig, control: ControlConfig, estimation: EstimationConfig) -> FlightConfig {
        FlightConfig {
            nominal_rig,
            control,
            estimation,
            executive: self.executive,
            calibration: self.calibration,
            modes: self.modes,
            interlocks: self.interlocks,
            moi_id: self.moi_id,
            wheels: self.wheels,
            sequencer: self.sequencer,
            momentum: self.momentum,
            thruster_gains: self.thruster_gains,
            commands: self.commands,
        }
    }
}

/// The loaded flight configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightConfig {
    /// What the flight software knows of the rig (`nominal_rig`, the rig-file format).
    pub nominal_rig: NominalRig,
    pub control: ControlConfig,
    pub estimation: EstimationConfig,
    pub executive: ExecutiveConfig,
    pub calibration: CalibrationConfig,
    pub modes: ModesConfig,
    pub interlocks: InterlocksConfig,
    pub moi_id: MoiIdConfig,
    pub wheels: WheelsConfig,
    pub sequencer: SequencerConfig,
    pub momentum: MomentumConfig,
    /// Eq. 11 gains of thruster mode.
    pub thruster_gains: GainSet,
    /// The bounds operator commands are held to.
    pub commands: CommandLimits,
}

impl FlightConfig {
    pub const DEFAULT_TOML: &'static str = include_str!("../../../assets/flight.toml");

    /// The shipped configuration (its files are compiled in and checked by a test).
    pub fn default_flight() -> FlightConfig {
        let f: FlightFile =
            config::parse_toml(Self::DEFAULT_TOML).unwrap_or_else(|e| panic!("assets/flight.toml: {e}"));
        let estimation = EstimationConfig::parse(EstimationConfig::DEFAULT_TOML)
            .unwrap_or_else(|e| panic!("assets/fsw_estimation.toml: {e}"));
        let cfg = f.with(NominalRig::default_nominal(), ControlConfig::default_control(), estimation);
        cfg.validate().unwrap_or_else(|e| panic!("assets/flight.toml: {e}"));
        cfg
    }

    /// Loads `path` and the files it names (relative to it); an error names the file it is in.
    pub fn load(path: &Path) -> Result<FlightConfig, ConfigError> {
        let f: FlightFile = config::load_toml(path, config::parse_toml)?;
        let base = path.parent().unwrap_or(Path::new("."));
        let nominal_rig = NominalRig::load(&base.join(&f.nominal_rig))?;
        let control = config::load_toml(&base.join(&f.control), ControlConfig::parse)?;
        let estimation = config::load_toml(&base.join(&f.estimation), EstimationConfig::parse)?;
        let cfg = f.with(nominal_rig, control, estimation);
        cfg.validate().map_err(|e| ConfigError::InFile { path: path.to_path_buf(), error: Box::new(e) })?;
        Ok(cfg)
    }

    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("executive.period_s", self.executive.period_s)?;
        if (self.executive.period_s - self.estimation.moi.period_s).abs() > 1e-12 {
            return Err(invalid!(
                "executive.period_s ({}) and the estimator's moi.period_s ({}) must agree",
                self.executive.period_s,
                self.estimation.moi.period_s
            ));
        }
        self.calibration.validate()?;
        self.modes.validate()?;
        self.interlocks.validate()?;
        self.control.validate_at(self.executive.period_s)?;
        self.estimation.validate()?;
        let m = &self.moi_id;
        positive("moi_id.excite_s", m.excite_s)?;
        positive("moi_id.stabilise_s", m.stabilise_s)?;
        for i in 0..3 {
            if !(m.excitation_amplitude_n_m[i].is_finite() && m.excitation_amplitude_n_m[i] >= 0.0) {
                return Err(invalid!("moi_id.excitation_amplitude_n_m[{i}] must be finite and >= 0"));
            }
            positive(&format!("moi_id.excitation_frequency_hz[{i}]"), m.excitation_frequency_hz[i])?;
        }
        validate_gains(&self.thruster_gains).map_err(|e| invalid!("thruster_gains: {e}"))?;
        positive("wheels.bias_gain_per_s", self.wheels.bias_gain_per_s)?;
        self.sequencer.validate(self.interlocks.wheel_overspeed_rpm, self.interlocks.gimbal_travel_trip_deg)?;
        self.momentum.validate()?;
        self.commands.validate()?;
        positive("wheels.speed_hold_gain_per_s", self.wheels.speed_hold_gain_per_s)
    }
}
