//! `[shadow]` in `assets/shadow.toml`.

use crate::config::{self, ConfigError, check, invalid};
use serde::Deserialize;
use std::path::Path;

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShadowConfig {
    pub publish_hz: f64,
    pub series_hz: f64,
    pub horizon_s: f64,
    pub sigma_span_s: f64,
    pub noise_band_mean_r2: f64,
    pub regime_cells: usize,
    pub queue_frames: usize,
}

impl ShadowConfig {
    pub const DEFAULT_TOML: &'static str = include_str!("../../../assets/shadow.toml");

    pub fn default_config() -> ShadowConfig {
        Self::parse(Self::DEFAULT_TOML).unwrap_or_else(|e| panic!("assets/shadow.toml is invalid: {e}"))
    }

    pub fn load(path: &Path) -> Result<ShadowConfig, ConfigError> {
        config::load_toml(path, Self::parse)
    }

    pub fn parse(text: &str) -> Result<ShadowConfig, ConfigError> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct File {
            shadow: ShadowConfig,
        }
        let f: File = config::parse_toml(text)?;
        f.shadow.validate()?;
        Ok(f.shadow)
    }

    pub fn validate(&self) -> Result<(), ConfigError> {
        check::all_positive(&[
            ("shadow.publish_hz", self.publish_hz),
            ("shadow.series_hz", self.series_hz),
            ("shadow.horizon_s", self.horizon_s),
            ("shadow.sigma_span_s", self.sigma_span_s),
        ])?;
        if self.publish_hz > 50.0 || self.series_hz > 200.0 || self.series_hz < self.publish_hz {
            return Err(invalid!(
                "shadow.publish_hz must be at most 50 Hz and shadow.series_hz within publish_hz..200 Hz, got {} and {}",
                self.publish_hz,
                self.series_hz
            ));
        }
        if !(self.noise_band_mean_r2.is_finite() && self.noise_band_mean_r2 > 1.0) {
            return Err(invalid!(
                "shadow.noise_band_mean_r2 must be above 1 (1 is white noise alone), got {}",
                self.noise_band_mean_r2
            ));
        }
        if !(10..=100_000).contains(&self.queue_frames) {
            return Err(invalid!("shadow.queue_frames must be 10–100000, got {}", self.queue_frames));
        }
        if !(1..=100).contains(&self.regime_cells) {
            return Err(invalid!("shadow.regime_cells must be 1–100, got {}", self.regime_cells));
        }
        Ok(())
    }
}
