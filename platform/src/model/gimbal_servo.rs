//! The gimbal rate servo of each VSCMG: paper "Gimbal Motor Modeling", Fig. 7.
//!
//! The unit takes a gimbal-rate command `γ̇_c` and its internal servo makes the rate follow the
//! paper's first-order fit `γ̇/γ̇_c = K/(τs + 1)` (K = 1.0102, τ = 0.6617 s). The model reproduces
//! that closed loop while the gimbal still feels the real torques of Eq. 1's gimbal equation
//! (gyroscopic reactions `I_ws Ω ω_t` up to ~0.2 N m):
//!
//! ```text
//! reference (the Fig. 7 fit):  ṙ = (K·sat(γ̇_c) − r)/τ          sat: ±22 °/s (Table 1)
//! travel cap near ±100°:       r* = min(r, k_lim (γ_max − γ)), r* = max(r*, −k_lim (γ_max + γ))
//! rate loop (PI + feed-forward): u = I_cg (ṙ* + k_p e + k_i ∫e),  e = r* − γ̇,  |u| ≤ u_max
//! travel stop beyond ±γ_max:   one-sided spring–damper −k (γ − γ_max) − c γ̇ (pushes only)
//! ```
//!
//! `k_p = 2ω_b`, `k_i = ω_b²` put both rate-error poles at the loop bandwidth ω_b, far above 1/τ,
//! so with the feed-forward `γ̇` follows `r` (the fit) and a constant disturbance is rejected with
//! no steady error. The integral is frozen while the motor is saturated (anti-windup). The travel
//! cap (effect gimbal_stops) is how the servo "stops driving outward at the limit"; the stop torque
//! acts only when something overpowers the servo.
//!
//! The states `r` and `∫e` are integrated by the plant's RK4 together with the rigid body
//! ([`GimbalServoState`], [`GimbalServo::derivative`]). With effect gimbal_lag off the plant imposes
//! `γ̇ = ` [`GimbalServo::ideal_rate`] instead.

use super::cluster::N_UNITS;
use super::effects::Effects;
use super::integrator::OdeState;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// `[gimbal_servo]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GimbalServoConfig {
    /// Gain `K` of the first-order fit, per unit (Fig. 7).
    pub gain: [f64; N_UNITS],
    /// Time constant `τ` of the first-order fit, per unit [s] (Fig. 7).
    pub time_constant_s: [f64; N_UNITS],
    /// Gimbal rate range, the saturation of the command [deg/s] (Table 1).
    pub max_rate_deg_s: f64,
    /// Gimbal travel `±γ_max` [deg] (paper "Overview", Table 1).
    pub travel_limit_deg: f64,
    /// `k_lim`: outward rate allowed near the limit per radian of travel left [1/s].
    pub limit_approach_gain_per_s: f64,
    /// `ω_b` of the internal rate loop [rad/s].
    pub rate_loop_bandwidth_rad_s: f64,
    /// Gimbal motor torque limit `u_max` [N m].
    pub max_torque_nm: f64,
    /// Travel-stop stiffness `k` [N m/rad].
    pub stop_stiffness_nm_per_rad: f64,
    /// Travel-stop damping `c` [N m s/rad].
    pub stop_damping_nm_s_per_rad: f64,
}

impl GimbalServoConfig {
    pub fn validate(&self) -> Result<(), String> {
        for (key, values) in
            [("gimbal_servo.gain", &self.gain), ("gimbal_servo.time_constant_s", &self.time_constant_s)]
        {
            if let Some(v) = values.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
                return Err(format!("{key}: values must be finite and > 0, got {v}"));
            }
        }
        let positive = [
            ("gimbal_servo.max_rate_deg_s", self.max_rate_deg_s),
            ("gimbal_servo.limit_approach_gain_per_s", self.limit_approach_gain_per_s),
            ("gimbal_servo.rate_loop_bandwidth_rad_s", self.rate_loop_bandwidth_rad_s),
            ("gimbal_servo.max_torque_nm", self.max_torque_nm),
            ("gimbal_servo.stop_stiffness_nm_per_rad", self.stop_stiffness_nm_per_rad),
        ];
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{key}: must be finite and > 0, got {v}"));
            }
        }
        if !(self.travel_limit_deg.is_finite() && self.travel_limit_deg > 0.0 && self.travel_limit_deg < 180.0) {
            return Err(format!("gimbal_servo.travel_limit_deg: must be in (0, 180), got {}", self.travel_limit_deg));
        }
        if !(self.stop_damping_nm_s_per_rad.is_finite() && self.stop_damping_nm_s_per_rad >= 0.0) {
            return Err(format!(
                "gimbal_servo.stop_damping_nm_s_per_rad: must be finite and >= 0, got {}",
                self.stop_damping_nm_s_per_rad
            ));
        }
        Ok(())
    }
}

/// Continuous states of one unit's servo, integrated with the plant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GimbalServoState {
    /// Reference rate `r`, the output of the first-order fit [rad/s].
    pub reference: f64,
    /// Integral of the rate error `∫e dt` [rad].
    pub integral: f64,
}

impl GimbalServoState {
    /// A servo at rest holding rate `gamma_dot` with no disturbance.
    pub fn settled(gamma_dot: f64) -> Self {
        GimbalServoState { reference: gamma_dot, integral: 0.0 }
    }

    /// `self + h · d`, the step the integrator needs.
    #[inline]
    pub fn add_scaled(&self, d: &Self, h: f64) -> Self {
        GimbalServoState { reference: self.reference + d.reference * h, integral: self.integral + d.integral * h }
    }
}

impl OdeState for GimbalServoState {
    #[inline]
    fn add_scaled(&self, d: &Self, h: f64) -> Self {
        GimbalServoState::add_scaled(self, d, h)
    }
}

/// The four gimbal servos with their parameters and switches.
#[derive(Debug, Clone, PartialEq)]
pub struct GimbalServo {
    gain: [f64; N_UNITS],
    time_constant: [f64; N_UNITS],
    max_rate: f64,
    travel: f64,
    limit_gain: f64,
    k_p: f64,
    k_i: f64,
    max_torque: f64,
    stop_stiffness: f64,
    stop_damping: f64,
    stops_on: bool,
}

/// What the rate loop computes at one evaluation.
struct Loop {
    reference_rate: f64,
    error: f64,
    unsaturated: f64,
}

impl GimbalServo {
    /// Validates `cfg`; uses the switch gimbal_stops (travel cap and stop; off: unlimited travel).
    pub fn new(cfg: &GimbalServoConfig, effects: &Effects) -> Result<GimbalServo, String> {
        cfg.validate()?;
        let w = cfg.rate_loop_bandwidth_rad_s;
        Ok(GimbalServo {
            gain: cfg.gain,
            time_constant: cfg.time_constant_s,
            max_rate: cfg.max_rate_deg_s * PI / 180.0,
            travel: cfg.travel_limit_deg * PI / 180.0,
            limit_gain: cfg.limit_approach_gain_per_s,
            k_p: 2.0 * w,
            k_i: w * w,
            max_torque: cfg.max_torque_nm,
            stop_stiffness: cfg.stop_stiffness_nm_per_rad,
            stop_damping: cfg.stop_damping_nm_s_per_rad,
            stops_on: effects.gimbal_stops,
        })
    }

    /// Travel limit `γ_max` [rad].
    pub fn travel_limit(&self) -> f64 {
        self.travel
    }
    /// Rate range [rad/s].
    pub fn max_rate(&self) -> f64 {
        self.max_rate
    }

    /// The command saturated to the rate range; a non-finite command counts as zero.
    #[inline]
    fn saturate(&self, rate_cmd: f64) -> f64 {
        if rate_cmd.is_finite() { rate_cmd.clamp(-self.max_rate, self.max_rate) } else { 0.0 }
    }

    /// The rate allowed at `gamma` near the travel limits, capping `rate` (and its derivative `rate_dot`,
    /// the feed-forward): `min(rate, k_lim (γ_max − γ))`, `max(·, −k_lim (γ_max + γ))`.
    #[inline]
    fn cap(&self, rate: f64, rate_dot: f64, gamma: f64, gamma_dot: f64) -> (f64, f64) {
        if !self.stops_on {
            return (rate, rate_dot);
        }
        let upper = self.limit_gain * (self.travel - gamma);
        let lower = -self.limit_gain * (self.travel + gamma);
        if rate > upper {
            (upper, -self.limit_gain * gamma_dot)
        } else if rate < lower {
            (lower, -self.limit_gain * gamma_dot)
        } else {
            (rate, rate_dot)
        }
    }

    /// Gimbal rate to impose when the gimbal_lag effect is off: the saturated command, capped near
    /// the travel limits when gimbal_stops is on.
    pub fn ideal_rate(&self, rate_cmd: f64, gamma: f64) -> f64 {
        self.cap(self.saturate(rate_cmd), 0.0, gamma, 0.0).0
    }

    /// `ṙ` of the Fig. 7 first-order fit.
    #[inline]
    fn reference_rate(&self, unit: usize, st: &GimbalServoState, rate_cmd: f64) -> f64 {
        (self.gain[unit] * self.saturate(rate_cmd) - st.reference) / self.time_constant[unit]
    }

    #[inline]
    fn rate_loop(
        &self,
        unit: usize,
        st: &GimbalServoState,
        rate_cmd: f64,
        gamma: f64,
        gamma_dot: f64,
        i_cg: f64,
    ) -> Loop {
        let r_dot = self.reference_rate(unit, st, rate_cmd);
        let (r, ff) = self.cap(st.reference, r_dot, gamma, gamma_dot);
        let error = r - gamma_dot;
        let unsaturated = i_cg * (ff + self.k_p * error + self.k_i * st.integral);
        Loop { reference_rate: r_dot, error, unsaturated }
    }

    /// Time derivative of the servo states for unit `unit`, with gimbal angle `gamma` [rad], rate
    /// `gamma_dot` [rad/s] and gimbal inertia `i_cg` (`I_cg` of Eq. 2) [kg m²].
    #[inline]
    pub fn derivative(
        &self,
        unit: usize,
        st: &GimbalServoState,
        rate_cmd: f64,
        gamma: f64,
        gamma_dot: f64,
        i_cg: f64,
    ) -> GimbalServoState {
        let l = self.rate_loop(unit, st, rate_cmd, gamma, gamma_dot, i_cg);
        // Conditional integration: no integration that would push further into saturation.
        let winding =
            (l.unsaturated > self.max_torque && l.error > 0.0) || (l.unsaturated < -self.max_torque && l.error < 0.0);
        GimbalServoState { reference: l.reference_rate, integral: if winding { 0.0 } else { l.error } }
    }

    /// Net gimbal torque `u_g` [N m] of Eq. 1's gimbal equation: the servo motor torque (limited to
    /// `±u_max`) plus the travel-stop torque.
    #[inline]
    pub fn torque(
        &self,
        unit: usize,
        st: &GimbalServoState,
        rate_cmd: f64,
        gamma: f64,
        gamma_dot: f64,
        i_cg: f64,
    ) -> f64 {
        let l = self.rate_loop(unit, st, rate_cmd, gamma, gamma_dot, i_cg);
        l.unsaturated.clamp(-self.max_torque, self.max_torque) + self.stop_torque(gamma, gamma_dot)
    }

    /// Travel-stop torque: a one-sided spring–damper beyond `±γ_max` that only pushes back inward;
    /// zero inside the travel or with gimbal_stops off.
    #[inline]
    pub fn stop_torque(&self, gamma: f64, gamma_dot: f64) -> f64 {
        if !self.stops_on {
            return 0.0;
        }
        let spring_damper = |pen: f64| -self.stop_stiffness * pen - self.stop_damping * gamma_dot;
        if gamma > self.travel {
            spring_damper(gamma - self.travel).min(0.0)
        } else if gamma < -self.travel {
            spring_damper(gamma + self.travel).max(0.0)
        } else {
            0.0
        }
    }

    /// Whether the gimbal is against a travel stop.
    pub fn in_contact(&self, gamma: f64) -> bool {
        self.stops_on && gamma.abs() > self.travel
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::integrator::rk4;

    /// `I_cg = I_gg + I_wt = 3.0e-3 + 2.2e-3` [kg m²] (the rig's cluster configuration).
    const I_CG: f64 = 5.2e-3;
    /// The plant's default sub-step [s].
    const H: f64 = 0.5e-3;
    const DEG: f64 = PI / 180.0;

    fn config() -> GimbalServoConfig {
        crate::config::RigConfig::default_rig().gimbal_servo
    }

    fn servo(effects: Effects) -> GimbalServo {
        GimbalServo::new(&config(), &effects).unwrap()
    }

    /// One gimbal on a platform held still: `I_cg γ̈ = u_g + d`.
    #[derive(Clone, Copy)]
    struct Gimbal {
        gamma: f64,
        gamma_dot: f64,
        servo: GimbalServoState,
    }

    impl OdeState for Gimbal {
        fn add_scaled(&self, d: &Self, h: f64) -> Self {
            Gimbal {
                gamma: self.gamma + d.gamma * h,
                gamma_dot: self.gamma_dot + d.gamma_dot * h,
                servo: self.servo.add_scaled(&d.servo, h),
            }
        }
    }

    fn step(s: &GimbalServo, x: &Gimbal, rate_cmd: f64, disturbance: f64) -> Gimbal {
        rk4(x, H, |y| Gimbal {
            gamma: y.gamma_dot,
            gamma_dot: (s.torque(0, &y.servo, rate_cmd, y.gamma, y.gamma_dot, I_CG) + disturbance) / I_CG,
            servo: s.derivative(0, &y.servo, rate_cmd, y.gamma, y.gamma_dot, I_CG),
        })
    }

    #[test]
    fn fragment_is_valid() {
        config().validate().unwrap();
        let mut cfg = config();
        cfg.time_constant_s[2] = 0.0;
        let e = cfg.validate().unwrap_err();
        println!("{e}");
        assert!(e.contains("time_constant_s"));
        let mut cfg = config();
        cfg.travel_limit_deg = 200.0;
        assert!(cfg.validate().unwrap_err().contains("travel_limit_deg"));
        assert!(GimbalServo::new(&cfg, &Effects::ALL).is_err());
    }

    /// Fig. 7: a series of rate steps under a gyroscopic-like disturbance (0.1 N m plus a slow
    /// 0.02 N m swing) stays within 2 % of each step of the first-order fit K/(τs + 1).
    #[test]
    fn step_series_follows_the_first_order_fit() {
        let s = servo(Effects::ALL);
        let cfg = config();
        let (k, tau) = (cfg.gain[0], cfg.time_constant_s[0]);
        let disturbance = |t: f64| 0.1 + 0.02 * (2.0 * PI * 0.1 * t).sin();
        let mut x = Gimbal { gamma: 0.0, gamma_dot: 0.0, servo: GimbalServoState::settled(0.0) };
        // The disturbance arrives at t = 0 with the servo holding zero rate: it settles first.
        let mut t = 0.0;
        let mut peak_transient: f64 = 0.0;
        while t < 1.0 {
            x = step(&s, &x, 0.0, disturbance(t));
            t += H;
            peak_transient = peak_transient.max(x.gamma_dot.abs());
        }
        println!(
            "disturbance step 0.1 N m at zero command: peak rate {:.3} deg/s, after 1 s {:.5} deg/s",
            peak_transient / DEG,
            x.gamma_dot / DEG
        );
        let steps_deg_s = [10.0, -15.0, 5.0];
        // Settled to within the 2 % criterion of the first step (the slow swing leaves a small error).
        assert!(x.gamma_dot.abs() < 0.02 * steps_deg_s[0] * DEG);
        let segment_s = 4.0;
        let mut fit = x.gamma_dot;
        let mut previous = 0.0;
        println!("   t [s] | command | gimbal rate | first-order fit  [deg/s]");
        for cmd_deg in steps_deg_s {
            let cmd = cmd_deg * DEG;
            let decay = (-H / tau).exp();
            let mut max_err: f64 = 0.0;
            let mut ts = 0.0;
            let mut n = 0;
            while ts < segment_s {
                x = step(&s, &x, cmd, disturbance(t));
                fit = k * cmd + (fit - k * cmd) * decay;
                t += H;
                ts += H;
                n += 1;
                max_err = max_err.max((x.gamma_dot - fit).abs());
                if n % 1000 == 0 {
                    println!("{t:8.2} | {cmd_deg:+7.1} | {:+11.4} | {:+11.4}", x.gamma_dot / DEG, fit / DEG);
                }
            }
            let jump = (cmd_deg - previous).abs();
            println!(
                "step to {cmd_deg:+} deg/s (jump {jump} deg/s): max |rate - fit| = {:.4} deg/s, allowed {:.3}",
                max_err / DEG,
                0.02 * jump
            );
            assert!(max_err / DEG <= 0.02 * jump);
            previous = cmd_deg;
        }
    }

    /// Commands beyond ±22 °/s are saturated: the rate settles at K · 22 °/s.
    #[test]
    fn rate_command_is_saturated() {
        let s = servo(Effects::ALL);
        let mut x = Gimbal { gamma: -60.0 * DEG, gamma_dot: 0.0, servo: GimbalServoState::settled(0.0) };
        for _ in 0..(5.0 / H) as usize {
            x = step(&s, &x, 40.0 * DEG, 0.0);
        }
        let expected = config().gain[0] * config().max_rate_deg_s;
        println!("command 40 deg/s: rate after 5 s {:.4} deg/s, expected K*22 = {expected:.4}", x.gamma_dot / DEG);
        assert!((x.gamma_dot / DEG - expected).abs() < 0.01 * expected);
    }

    /// At ±100° the servo stops driving outward: a full-rate command parks the gimbal at the limit
    /// without touching the stop; with gimbal_stops off it travels on.
    #[test]
    fn servo_stops_at_the_travel_limit() {
        for (effects, name) in [(Effects::ALL, "stops on"), (Effects::NONE, "stops off")] {
            let s = servo(effects);
            for sign in [1.0, -1.0] {
                let mut x = Gimbal { gamma: sign * 90.0 * DEG, gamma_dot: 0.0, servo: GimbalServoState::settled(0.0) };
                let mut peak: f64 = 0.0;
                let mut contact = false;
                for _ in 0..(5.0 / H) as usize {
                    x = step(&s, &x, sign * 22.0 * DEG, sign * 0.1);
                    peak = peak.max(x.gamma.abs());
                    contact |= s.in_contact(x.gamma);
                }
                println!(
                    "{name}, command {:+} deg/s from {:+} deg: peak |gamma| {:.4} deg, final {:+.4} deg, contact {contact}",
                    sign * 22.0,
                    sign * 90.0,
                    peak / DEG,
                    x.gamma / DEG
                );
                if effects.gimbal_stops {
                    assert!(!contact && peak <= s.travel_limit() && x.gamma.abs() > s.travel_limit() - 0.05 * DEG);
                } else {
                    assert!(!contact && x.gamma.abs() > 150.0 * DEG);
                }
            }
        }
    }

    /// A disturbance the motor cannot hold (0.8 N m > 0.5 N m) pushes the gimbal into the stop,
    /// which holds it at the penetration where the spring balances the excess.
    #[test]
    fn travel_stop_holds_an_overpowered_gimbal() {
        let s = servo(Effects::ALL);
        let cfg = config();
        let d = 0.8;
        let mut x = Gimbal { gamma: 99.0 * DEG, gamma_dot: 0.0, servo: GimbalServoState::settled(0.0) };
        for _ in 0..(3.0 / H) as usize {
            x = step(&s, &x, 0.0, d);
        }
        let pen = x.gamma - s.travel_limit();
        let expected = (d - cfg.max_torque_nm) / cfg.stop_stiffness_nm_per_rad;
        println!(
            "0.8 N m outward: penetration {:.4} deg (expected (d - u_max)/k = {:.4} deg), rate {:.2e} deg/s, contact {}",
            pen / DEG,
            expected / DEG,
            x.gamma_dot / DEG,
            s.in_contact(x.gamma)
        );
        assert!(s.in_contact(x.gamma) && (pen / expected - 1.0).abs() < 0.02 && x.gamma_dot.abs() < 1e-3 * DEG);
        // The stop only pushes: moving inward inside the penetration it never pulls outward.
        assert!(s.stop_torque(s.travel_limit() + 1e-3, -10.0) <= 0.0);
        assert!(s.stop_torque(-s.travel_limit() - 1e-3, 10.0) >= 0.0);
    }

    #[test]
    fn ideal_rate_saturates_and_caps() {
        let s = servo(Effects::ALL);
        let cases = [(10.0, 0.0, 10.0), (30.0, 0.0, 22.0), (-30.0, 0.0, -22.0), (f64::NAN, 0.0, 0.0)];
        for (cmd, gamma, expected) in cases {
            let r = s.ideal_rate(cmd * DEG, gamma) / DEG;
            println!("ideal rate for {cmd} deg/s at {gamma} deg: {r} deg/s");
            assert!((r - expected).abs() < 1e-12);
        }
        let at_limit = s.ideal_rate(20.0 * DEG, s.travel_limit());
        let inward = s.ideal_rate(-20.0 * DEG, s.travel_limit());
        println!("at +100 deg: outward {at_limit}, inward {} deg/s", inward / DEG);
        assert!(at_limit == 0.0 && (inward / DEG + 20.0).abs() < 1e-12);
        assert_eq!(servo(Effects::NONE).ideal_rate(20.0 * DEG, s.travel_limit()), 20.0 * DEG);
    }
}
