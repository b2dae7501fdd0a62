//! Checks the ground station makes before it sends a command, so an operator sees why a value
//! is wrong instead of a rejected ack. The flight software checks again (it is the authority);
//! these only refuse what it would refuse, or what is inside a safety margin of it.

use shared::attitude::{Euler321, quat_from_euler, tilt};
use shared::mode::GainSet;

/// Margin kept below the platform's tilt interlock for a set-point [deg]: a target at the trip
/// level would trip it on the first overshoot.
pub const TILT_MARGIN_DEG: f64 = 5.0;

/// A number typed in a field; the error names the field.
pub fn parse_field(name: &str, text: &str) -> Result<f64, String> {
    let t = text.trim();
    match t.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(format!("{name}: `{t}` is not a finite number")),
        Err(_) => Err(format!("{name}: `{t}` is not a number")),
    }
}

/// Parses three fields named `names`.
pub fn parse3(names: [&str; 3], texts: &[String; 3]) -> Result<[f64; 3], String> {
    Ok([parse_field(names[0], &texts[0])?, parse_field(names[1], &texts[1])?, parse_field(names[2], &texts[2])?])
}

/// The condition of paper Eq. 11 on the stabilising controller's gains: G_p and G_r positive
/// definite, and 0 < λmax(G_p) ≤ 2γ. The gains are diagonal (as in the paper), so positive
/// definite means every diagonal entry finite and > 0, and λmax(G_p) is the largest entry.
pub fn check_gains(g: &GainSet) -> Result<(), String> {
    const AXES: [&str; 3] = ["x", "y", "z"];
    for (name, d) in [("G_p", &g.gp), ("G_r", &g.gr)] {
        for k in 0..3 {
            if !d[k].is_finite() || d[k] <= 0.0 {
                return Err(format!(
                    "{name} {} = {} : {name} must be positive definite, every diagonal entry > 0 (Eq. 11)",
                    AXES[k], d[k]
                ));
            }
        }
    }
    if !g.gamma.is_finite() {
        return Err(format!("γ = {} is not a finite number", g.gamma));
    }
    let lmax = g.gp.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if lmax > 2.0 * g.gamma {
        return Err(format!(
            "λmax(G_p) = {lmax} exceeds 2γ = {}: Eq. 11 needs 0 < λmax(G_p) ≤ 2γ (raise γ to at least {} or lower G_p)",
            2.0 * g.gamma,
            lmax / 2.0
        ));
    }
    Ok(())
}

/// Tilt from level of a 3-2-1 Euler set-point [deg] (ψ does not tilt the platform), the same
/// measure the flight software's tilt interlock uses (`shared::attitude::tilt`, Eq. 8).
pub fn target_tilt_deg(euler_deg: [f64; 3]) -> f64 {
    let e =
        Euler321 { phi: euler_deg[0].to_radians(), theta: euler_deg[1].to_radians(), psi: euler_deg[2].to_radians() };
    tilt(&quat_from_euler(&e)).to_degrees()
}

/// A set-point the UI lets out: its tilt below the platform's tilt limit less
/// [`TILT_MARGIN_DEG`]. `tilt_limit_deg` is `None` before the platform's hello, and then
/// nothing can be checked, so nothing is sent.
pub fn check_target(euler_deg: [f64; 3], tilt_limit_deg: Option<f64>) -> Result<(), String> {
    let Some(limit) = tilt_limit_deg else {
        return Err("the platform's tilt limit is not known yet (no hello from the platform)".into());
    };
    let allowed = limit - TILT_MARGIN_DEG;
    let t = target_tilt_deg(euler_deg);
    if t.is_nan() || t >= allowed {
        return Err(format!(
            "tilt {t:.1}° is at or beyond {allowed:.1}° (the {limit:.1}° tilt interlock less a {TILT_MARGIN_DEG:.0}° margin)"
        ));
    }
    Ok(())
}

/// An excitation the link accepts: frequency and duration > 0 (docs/protocol.md); the flight
/// software's own limits are its to enforce.
pub fn check_excitation(frequency_hz: f64, duration_s: f64) -> Result<(), String> {
    if frequency_hz <= 0.0 {
        return Err(format!("frequency {frequency_hz} Hz must be > 0"));
    }
    if duration_s <= 0.0 {
        return Err(format!("duration {duration_s} s must be > 0"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gains(gp: [f64; 3], gr: [f64; 3], gamma: f64) -> GainSet {
        GainSet { gp, gr, gamma }
    }

    #[test]
    fn eq11_condition_on_gains() {
        // The paper's gains: λmax(G_p) = 7.2 ≤ 2γ = 10.
        let paper = gains([6.3, 6.3, 7.2], [5.0, 5.0, 8.0], 5.0);
        println!("paper gains: {:?}", check_gains(&paper));
        assert!(check_gains(&paper).is_ok());
        // λmax = 10 = 2γ: the boundary is allowed (≤).
        assert!(check_gains(&gains([10.0, 1.0, 1.0], [1.0; 3], 5.0)).is_ok());
        let too_big = check_gains(&gains([12.0, 6.3, 7.2], [5.0, 5.0, 8.0], 5.0)).unwrap_err();
        println!("gp 12, γ 5: {too_big}");
        assert!(too_big.contains("λmax(G_p) = 12") && too_big.contains("2γ = 10"));
        let not_pd = check_gains(&gains([6.3, 0.0, 7.2], [5.0; 3], 5.0)).unwrap_err();
        println!("gp y 0: {not_pd}");
        assert!(not_pd.starts_with("G_p y = 0"));
        let gr_neg = check_gains(&gains([1.0; 3], [5.0, 5.0, -1.0], 5.0)).unwrap_err();
        assert!(gr_neg.starts_with("G_r z = -1"));
        assert!(check_gains(&gains([f64::NAN, 1.0, 1.0], [1.0; 3], 5.0)).is_err());
        assert!(check_gains(&gains([1.0; 3], [1.0; 3], f64::INFINITY)).is_err());
        // γ negative: 2γ < λmax > 0.
        assert!(check_gains(&gains([1.0; 3], [1.0; 3], -1.0)).is_err());
    }

    #[test]
    fn set_point_tilt_margin() {
        // 25° interlock → 20° allowed. φ = 15°, θ = 14°: cos tilt = cos15·cos14, tilt ≈ 20.5°.
        let t = target_tilt_deg([15.0, 14.0, 80.0]);
        println!("tilt of φ15 θ14 ψ80: {t:.3}°");
        assert!((t - (15f64.to_radians().cos() * 14f64.to_radians().cos()).acos().to_degrees()).abs() < 1e-9);
        assert!(check_target([15.0, 14.0, 80.0], Some(25.0)).is_err());
        assert!(check_target([15.0, 10.0, 179.0], Some(25.0)).is_ok());
        // ψ alone never tilts.
        assert!(check_target([0.0, 0.0, 170.0], Some(25.0)).is_ok());
        let e = check_target([0.0, 20.0, 0.0], Some(25.0)).unwrap_err();
        println!("θ 20 with a 25° limit: {e}");
        assert!(e.contains("20.0°"));
        assert!(check_target([0.0, 0.0, 0.0], None).is_err());
    }

    #[test]
    fn fields_parse_or_name_themselves() {
        assert_eq!(parse_field("γ", " 5 "), Ok(5.0));
        let e = parse_field("G_p x", "abc").unwrap_err();
        println!("{e}");
        assert_eq!(e, "G_p x: `abc` is not a number");
        assert!(parse_field("γ", "inf").is_err());
        assert!(parse_field("γ", "NaN").is_err());
        assert!(check_excitation(0.0, 1.0).is_err());
        assert!(check_excitation(0.2, 0.0).is_err());
        assert!(check_excitation(0.2, 60.0).is_ok());
    }
}
