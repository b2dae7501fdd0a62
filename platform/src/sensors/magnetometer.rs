//! The FM02-0101 three-axis fluxgate magnetometer (Humphrey; paper "Sensors", Table 1): the lab's
//! constant magnetic field in body axes, ±0.5 gauss, read by the PCI-6023E.

use super::analog::{AnalogChannel, AnalogTriad, ChannelSpec};
use super::check;
use super::daq::{Converter, DaqConfig};
use super::errors::TriadErrors;
use crate::model::effects::Effects;
use serde::{Deserialize, Serialize};
use shared::units::GAUSS_TO_T;

/// `[sensors.magnetometer]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MagnetometerConfig {
    /// Measurement range, ±value [gauss].
    pub range_gauss: f64,
    /// Nominal scale factor [V/gauss].
    pub scale_v_per_gauss: f64,
    /// The sensor's own resolution ahead of the ADC [gauss]; 0 = continuous analog output.
    pub resolution_gauss: f64,
    /// Table 1's 1σ of the (quantised) output at rest [gauss].
    pub noise_1sigma_gauss: f64,
    /// PCI-6023E input range selected for these channels, ±value [V].
    pub adc_range_v: f64,
    pub bias_gauss: [f64; 3],
    pub scale_factor_error: [f64; 3],
    /// Sensor axes relative to the body axes, small rotation vector [rad].
    pub misalignment_rad: [f64; 3],
}

const KEY: &str = "sensors.magnetometer";

impl MagnetometerConfig {
    pub fn validate(&self) -> Result<(), String> {
        check::positive(&format!("{KEY}.range_gauss"), self.range_gauss)?;
        check::positive(&format!("{KEY}.scale_v_per_gauss"), self.scale_v_per_gauss)?;
        check::non_negative(&format!("{KEY}.resolution_gauss"), self.resolution_gauss)?;
        check::non_negative(&format!("{KEY}.noise_1sigma_gauss"), self.noise_1sigma_gauss)?;
        check::positive(&format!("{KEY}.adc_range_v"), self.adc_range_v)?;
        check::all_finite(&format!("{KEY}.bias_gauss"), &self.bias_gauss)?;
        check::scale_factor_errors(&format!("{KEY}.scale_factor_error"), &self.scale_factor_error)?;
        check::all_finite(&format!("{KEY}.misalignment_rad"), &self.misalignment_rad)
    }

    pub fn validate_with(&self, daq: &DaqConfig) -> Result<(), String> {
        daq.check_adc_range(&format!("{KEY}.adc_range_v"), self.adc_range_v)?;
        check::within_adc(KEY, self.range_gauss * self.scale_v_per_gauss, self.adc_range_v)
    }

    pub(crate) fn build(&self, daq: &DaqConfig, effects: &Effects) -> AnalogTriad {
        let spec = ChannelSpec {
            zero_v: 0.0,
            scale_v_per_si: self.scale_v_per_gauss / GAUSS_TO_T,
            lo_si: -self.range_gauss * GAUSS_TO_T,
            hi_si: self.range_gauss * GAUSS_TO_T,
            v_min: f64::NEG_INFINITY,
            v_max: f64::INFINITY,
            resolution_si: self.resolution_gauss * GAUSS_TO_T,
            quantised_sigma_si: self.noise_1sigma_gauss * GAUSS_TO_T,
            adc: Converter::new(daq.adc_bits, self.adc_range_v),
        };
        let ch = AnalogChannel::new(spec, effects.sensor_noise, effects.quantisation);
        AnalogTriad {
            errors: TriadErrors::new(
                self.bias_gauss.map(|b| b * GAUSS_TO_T),
                self.scale_factor_error,
                self.misalignment_rad,
                effects.sensor_errors,
            ),
            channels: [ch; 3],
        }
    }
}
