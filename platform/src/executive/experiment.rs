//! Scripted experiments: `platform run --experiment FILE.toml`. A file names the rig, its initial
//! state, a duration and a timeline of operator commands (timed mode changes, set-points, gain
//! changes, estimation start/stop); the batch runner plays it closed loop on the simulated rig.
//! The format is in `docs/experiments.md`.

use crate::config::{self, ConfigError, invalid};
use crate::hardware::simulated::InitialState;
use crate::hardware::simulated::SimulatedRigConfig as RigConfig;
use serde::{Deserialize, Serialize};
use shared::mode::Command;
use std::path::{Path, PathBuf};

/// One timed command.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Step {
    /// When to send it [s of rig time].
    pub t_s: f64,
    /// The command, as the operator would send it (`{ command = "set_mode", mode = "rw" }`).
    #[serde(rename = "do")]
    pub command: Command,
}

/// The file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ExperimentFile {
    name: String,
    #[serde(default)]
    description: String,
    duration_s: f64,
    #[serde(default = "default_seed")]
    seed: u64,
    /// The simulated rig's true configuration (relative to the experiment file); default: the
    /// shipped `assets/iacs.toml`.
    #[serde(default)]
    rig: Option<PathBuf>,
    /// Overrides of the true rig's platform: CM offset [m] (the gravity torque of Eq. 3).
    #[serde(default)]
    cm_offset_m: Option<[f64; 3]>,
    /// Flight software configuration; default: the shipped `assets/flight.toml`.
    #[serde(default)]
    flight: Option<PathBuf>,
    #[serde(default)]
    initial: InitialState,
    #[serde(default)]
    at: Vec<Step>,
}

fn default_seed() -> u64 {
    1
}

/// A loaded, checked experiment.
#[derive(Debug, Clone)]
pub struct Experiment {
    pub name: String,
    pub description: String,
    pub duration_s: f64,
    pub seed: u64,
    pub rig: RigConfig,
    pub flight: Option<PathBuf>,
    pub initial: InitialState,
    /// Commands in time order.
    pub steps: Vec<Step>,
}

impl Experiment {
    pub fn load(path: &Path) -> Result<Experiment, ConfigError> {
        let base = path.parent().unwrap_or(Path::new("."));
        config::load_toml(path, |text| Self::parse(text, base))
    }

    /// Parses an experiment; relative paths in it are taken from `base`.
    pub fn parse(text: &str, base: &Path) -> Result<Experiment, ConfigError> {
        let f: ExperimentFile = config::parse_toml(text)?;
        if !(f.duration_s.is_finite() && f.duration_s > 0.0 && f.duration_s <= 7.0 * 86400.0) {
            return Err(invalid!("duration_s must be positive and at most a week, got {}", f.duration_s));
        }
        f.initial.validate().map_err(|e| invalid!("[initial]: {e}"))?;
        let mut rig = match &f.rig {
            Some(p) => RigConfig::load(&base.join(p))?,
            None => RigConfig::default_rig(),
        };
        if let Some(r) = f.cm_offset_m {
            if r.iter().any(|v| !v.is_finite() || v.abs() > 0.1) {
                return Err(invalid!("cm_offset_m must be finite and within 0.1 m, got {r:?}"));
            }
            rig.platform.cm_offset_m = r;
        }
        let mut steps = f.at;
        for (i, s) in steps.iter().enumerate() {
            if !(s.t_s.is_finite() && s.t_s >= 0.0 && s.t_s <= f.duration_s) {
                return Err(invalid!(
                    "at[{i}] ({}): t_s must be within [0, duration_s = {}], got {}",
                    s.command.name(),
                    f.duration_s,
                    s.t_s
                ));
            }
        }
        steps.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
        Ok(Experiment {
            name: f.name,
            description: f.description,
            duration_s: f.duration_s,
            seed: f.seed,
            rig,
            flight: f.flight.map(|p| base.join(p)),
            initial: f.initial,
            steps,
        })
    }
}
