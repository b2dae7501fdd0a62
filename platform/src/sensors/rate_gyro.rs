//! The RG02-3201 three-axis rate gyro (Humphrey; paper "Sensors", Table 1): body rates, ±30 °/s
//! ↔ ±2.5 V, read by the PCI-6023E.

use super::analog::{AnalogChannel, AnalogTriad, ChannelSpec};
use super::check;
use super::daq::{Converter, DaqConfig};
use super::errors::TriadErrors;
use crate::model::effects::Effects;
use serde::{Deserialize, Serialize};
use shared::units::DEG_TO_RAD;

/// `[sensors.rate_gyro]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RateGyroConfig {
    /// Measurement range, ±value [°/s].
    pub range_deg_s: f64,
    /// Nominal scale factor [V/(°/s)] (the flight software's calibration).
    pub scale_v_per_deg_s: f64,
    /// The sensor's own resolution ahead of the ADC [°/s]; 0 = continuous analog output.
    pub resolution_deg_s: f64,
    /// Table 1's 1σ of the (quantised) output at rest [°/s].
    pub noise_1sigma_deg_s: f64,
    /// PCI-6023E input range selected for these channels, ±value [V].
    pub adc_range_v: f64,
    pub bias_deg_s: [f64; 3],
    pub scale_factor_error: [f64; 3],
    /// Sensor axes relative to the body axes, small rotation vector [rad].
    pub misalignment_rad: [f64; 3],
}

const KEY: &str = "sensors.rate_gyro";

impl RateGyroConfig {
    pub fn validate(&self) -> Result<(), String> {
        check::positive(&format!("{KEY}.range_deg_s"), self.range_deg_s)?;
        check::positive(&format!("{KEY}.scale_v_per_deg_s"), self.scale_v_per_deg_s)?;
        check::non_negative(&format!("{KEY}.resolution_deg_s"), self.resolution_deg_s)?;
        check::non_negative(&format!("{KEY}.noise_1sigma_deg_s"), self.noise_1sigma_deg_s)?;
        check::positive(&format!("{KEY}.adc_range_v"), self.adc_range_v)?;
        check::all_finite(&format!("{KEY}.bias_deg_s"), &self.bias_deg_s)?;
        check::scale_factor_errors(&format!("{KEY}.scale_factor_error"), &self.scale_factor_error)?;
        check::all_finite(&format!("{KEY}.misalignment_rad"), &self.misalignment_rad)
    }

    pub fn validate_with(&self, daq: &DaqConfig) -> Result<(), String> {
        daq.check_adc_range(&format!("{KEY}.adc_range_v"), self.adc_range_v)?;
        check::within_adc(KEY, self.range_deg_s * self.scale_v_per_deg_s, self.adc_range_v)
    }

    pub(crate) fn build(&self, daq: &DaqConfig, effects: &Effects) -> AnalogTriad {
        let spec = ChannelSpec {
            zero_v: 0.0,
            scale_v_per_si: self.scale_v_per_deg_s / DEG_TO_RAD,
            lo_si: -self.range_deg_s * DEG_TO_RAD,
            hi_si: self.range_deg_s * DEG_TO_RAD,
            v_min: f64::NEG_INFINITY,
            v_max: f64::INFINITY,
            resolution_si: self.resolution_deg_s * DEG_TO_RAD,
            quantised_sigma_si: self.noise_1sigma_deg_s * DEG_TO_RAD,
            adc: Converter::new(daq.adc_bits, self.adc_range_v),
        };
        let ch = AnalogChannel::new(spec, effects.sensor_noise, effects.quantisation);
        AnalogTriad {
            errors: TriadErrors::new(
                self.bias_deg_s.map(|b| b * DEG_TO_RAD),
                self.scale_factor_error,
                self.misalignment_rad,
                effects.sensor_errors,
            ),
            channels: [ch; 3],
        }
    }
}
