//! Config checks shared by the sensor sections; every message names the offending key.

pub(crate) fn finite(key: &str, x: f64) -> Result<(), String> {
    if x.is_finite() { Ok(()) } else { Err(format!("{key} must be a finite number, got {x}")) }
}

pub(crate) fn positive(key: &str, x: f64) -> Result<(), String> {
    if x.is_finite() && x > 0.0 { Ok(()) } else { Err(format!("{key} must be a positive number, got {x}")) }
}

pub(crate) fn non_negative(key: &str, x: f64) -> Result<(), String> {
    if x.is_finite() && x >= 0.0 { Ok(()) } else { Err(format!("{key} must be a non-negative number, got {x}")) }
}

pub(crate) fn all_finite(key: &str, xs: &[f64]) -> Result<(), String> {
    match xs.iter().find(|x| !x.is_finite()) {
        Some(x) => Err(format!("{key} must hold finite numbers, got {x} in {xs:?}")),
        None => Ok(()),
    }
}

/// Scale-factor errors are fractions; below −1 the sensor's sign would flip.
pub(crate) fn scale_factor_errors(key: &str, xs: &[f64]) -> Result<(), String> {
    match xs.iter().find(|x| !(x.is_finite() && **x > -1.0)) {
        Some(x) => Err(format!("{key} must hold fractions greater than −1, got {x} in {xs:?}")),
        None => Ok(()),
    }
}

/// Tolerance on a configured unit vector's norm (config values are typed by hand).
pub(crate) const UNIT_TOL: f64 = 1e-3;

pub(crate) fn unit_vector(key: &str, v: &[f64; 3]) -> Result<(), String> {
    all_finite(key, v)?;
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if (n - 1.0).abs() > UNIT_TOL { Err(format!("{key} must be a unit vector, norm is {n}")) } else { Ok(()) }
}

/// A voltage a channel produces must lie inside its ADC input range.
pub(crate) fn within_adc(key: &str, volts: f64, range_v: f64) -> Result<(), String> {
    if volts.abs() <= range_v * (1.0 + 1e-12) {
        Ok(())
    } else {
        Err(format!("{key}: the channel reaches {volts} V, outside its ±{range_v} V ADC range"))
    }
}
