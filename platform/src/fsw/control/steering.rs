//! Steering laws: which actuator commands deliver a torque demand `τ` [N m, body axes] on the
//! platform, for each actuator mode of the VSCMG cluster (paper "CMGs/VSCMGs": CMG, VSCMG or RW
//! mode).
//!
//! Torque the cluster puts on the platform (paper Eq. 1, the terms moved to the right-hand side;
//! the same signs as `model::eom`), leaving out the gyroscopic and inertia-rate terms in ω:
//!
//! ```text
//! τ = −A_t [I_ws Ω]ᵈ γ̇ − A_s I_ws Ω̇  =  D γ̇ + E Ω̇,   D = −A_t [I_ws Ω]ᵈ,  E = −A_s I_ws
//! ```
//!
//! - RW mode (gimbals locked): `τ = −A_s u_s` for the wheel motor torques `u_s`; minimum-norm
//!   `u_s = −A_s† τ`.
//! - CMG mode (wheels at constant speed): `τ = D γ̇`; the singularity-robust inverse of
//!   Nakazawa / Bedrossian, `γ̇ = Dᵀ (D Dᵀ + λ 1)⁻¹ τ`, `λ = λ₀ h̄² exp(−μ δ)`.
//! - VSCMG mode: `τ = Q η`, `Q = [D E]`, `η = (γ̇, Ω̇)`; the weighted minimum-norm solution of
//!   Schaub & Junkins, `η = W Qᵀ (Q W Qᵀ)⁻¹ τ`, with the wheel weight `W_s = W_s0 exp(−μ_w δ)`
//!   growing as the CMG part becomes singular.
//!
//! `δ = det(D Dᵀ / h̄²)` is Schaub & Junkins' normalised singularity measure, `h̄² = mean_k (I_ws Ω)²`:
//! it depends on the gimbal geometry only (for the rig's cluster with equal wheel speeds: 1.33³ = 2.37
//! at γ = 0, 0.52 at the 28° CMG operating angle, 0 at a singularity), so the same `λ₀, μ, μ_w` hold at any wheel speed. (Bedrossian
//! writes `λ = λ₀ exp(−μ det(D Dᵀ))` in absolute units; normalising by `h̄` is that law with the
//! constants scaled to the wheel momentum.) The absolute measure `m = √det(D Dᵀ)` [(N m s)³] is
//! reported for telemetry.
//!
//! Limits: the commands are scaled down together (the torque direction is kept) so that no gimbal
//! exceeds `max_gimbal_rate_deg_s` and no wheel `max_wheel_accel_rad_s2`.
//!
//! Gimbal travel: [`cmg_null_motion`] and [`vscmg_null_motion`] add the part of a preferred motion
//! (gimbals back to their operating angle, wheels back to their operating speed) that puts no
//! torque on the platform, `(1 − W Qᵀ (Q W Qᵀ)⁻¹ Q) η_pref` (Schaub & Junkins' null motion), so the
//! gimbals stay near the operating angle in normal operation; what the null space cannot undo
//! (momentum the platform handed the cluster) the momentum dump does (`fsw::momentum`).

use super::right_inverse::{gram, min_norm_solve_rank_safe, weighted_damped_solve, weighted_solve_rank_safe};
use crate::config::{ConfigError, invalid};
use crate::fsw::nominal::UnitGeometry;
use nalgebra::{Matrix3x4, SMatrix, SVector, Vector3, Vector4};
use serde::{Deserialize, Serialize};
use shared::rig::N_UNITS;
use shared::units::DEG_TO_RAD;

/// `[steering]`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SteeringConfig {
    /// Largest gimbal-rate command [deg/s].
    pub max_gimbal_rate_deg_s: f64,
    /// Largest wheel-acceleration command in VSCMG mode [rad/s²].
    pub max_wheel_accel_rad_s2: f64,
    /// `λ₀` of the singularity-robust inverse, relative to `h̄²` (dimensionless).
    pub sr_lambda0: f64,
    /// `μ` of the singularity-robust inverse, on the normalised measure `δ` (dimensionless).
    pub sr_mu: f64,
    /// `W_s0`: VSCMG wheel weight at a singularity, relative to the gimbal weight's scale.
    pub vscmg_wheel_weight0: f64,
    /// `W_g`: VSCMG gimbal weight.
    pub vscmg_gimbal_weight: f64,
    /// `μ_w`: how fast the wheel weight falls away from a singularity, on `δ` (dimensionless).
    pub vscmg_mu: f64,
    /// Soft travel limit [deg]: no gimbal-rate command may carry a gimbal past it
    /// ([`travel_guard`]), inside the interlock's trip.
    pub soft_travel_limit_deg: f64,
}

impl SteeringConfig {
    pub fn validate(&self) -> Result<(), ConfigError> {
        let positive = [
            ("max_gimbal_rate_deg_s", self.max_gimbal_rate_deg_s),
            ("max_wheel_accel_rad_s2", self.max_wheel_accel_rad_s2),
            ("sr_lambda0", self.sr_lambda0),
            ("vscmg_wheel_weight0", self.vscmg_wheel_weight0),
            ("vscmg_gimbal_weight", self.vscmg_gimbal_weight),
            ("soft_travel_limit_deg", self.soft_travel_limit_deg),
        ];
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid!("steering.{key} = {v}: must be finite and > 0"));
            }
        }
        for (key, v) in [("sr_mu", self.sr_mu), ("vscmg_mu", self.vscmg_mu)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(invalid!("steering.{key} = {v}: must be finite and >= 0"));
            }
        }
        Ok(())
    }

    /// Largest gimbal-rate command [rad/s].
    pub fn max_gimbal_rate_rad_s(&self) -> f64 {
        self.max_gimbal_rate_deg_s * DEG_TO_RAD
    }
}

/// The spin and transverse axis matrices `A_s(γ)`, `A_t(γ)` (columns, body frame) of Eq. 1 at
/// the gimbal angles `gamma` [rad] ([`UnitGeometry::axes`]).
pub fn actuator_axes(units: &[UnitGeometry; N_UNITS], gamma: &[f64; N_UNITS]) -> (Matrix3x4<f64>, Matrix3x4<f64>) {
    let mut a_s = Matrix3x4::zeros();
    let mut a_t = Matrix3x4::zeros();
    for k in 0..N_UNITS {
        let (sg, cg) = gamma[k].sin_cos();
        let (s, t) = units[k].axes(sg, cg);
        a_s.set_column(k, &s);
        a_t.set_column(k, &t);
    }
    (a_s, a_t)
}

/// RW mode: the wheel motor torques `u_s` [N m] whose reaction on the platform, `−A_s u_s`, is
/// `torque_demand`, of minimum norm (`u_s = −A_s† τ`, damped if `A_s` loses rank). Non-finite input
/// commands zero torque.
pub fn rw_wheel_torques(torque_demand: &Vector3<f64>, a_s: &Matrix3x4<f64>) -> [f64; N_UNITS] {
    match min_norm_solve_rank_safe(a_s, torque_demand) {
        Some(u) => [-u[0], -u[1], -u[2], -u[3]],
        None => [0.0; N_UNITS],
    }
}

/// The CMG output matrix `D = −A_t [I_ws Ω]ᵈ` (τ = D γ̇) and `h̄² = mean_k (I_ws,k Ω_k)²`.
#[inline]
pub fn cmg_output_matrix(
    a_t: &Matrix3x4<f64>,
    i_ws: &[f64; N_UNITS],
    wheel_speed: &[f64; N_UNITS],
) -> (Matrix3x4<f64>, f64) {
    let mut d = *a_t;
    let mut h2 = 0.0;
    for k in 0..N_UNITS {
        let h = i_ws[k] * wheel_speed[k];
        d.column_mut(k).scale_mut(-h);
        h2 += h * h;
    }
    (d, h2 / N_UNITS as f64)
}

/// Singularity measures of `D`: `(m, δ) = (√det(D Dᵀ), det(D Dᵀ) / h̄⁶)`; δ = 0 when the wheels
/// carry no momentum.
#[inline]
pub fn singularity_measures(d: &Matrix3x4<f64>, h_bar2: f64) -> (f64, f64) {
    let det = gram(d, &Vector4::repeat(1.0)).determinant().max(0.0);
    let delta = if h_bar2 > 0.0 && h_bar2.is_finite() { det / (h_bar2 * h_bar2 * h_bar2) } else { 0.0 };
    (det.sqrt(), if delta.is_finite() { delta } else { 0.0 })
}

/// CMG steering output.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CmgCommand {
    /// Gimbal-rate commands γ̇_c [rad/s].
    pub gamma_dot: [f64; N_UNITS],
    /// `m = √det(D Dᵀ)` [(N m s)³].
    pub singularity: f64,
    /// `δ = det(D Dᵀ / h̄²)`.
    pub singularity_normalised: f64,
    /// The damping `λ` used [(N m s)²].
    pub damping: f64,
    /// Factor (≤ 1) the commands were scaled by to respect the rate limit.
    pub rate_scale: f64,
}

/// CMG mode, singularity-robust inverse (Nakazawa; Bedrossian): `γ̇ = Dᵀ (D Dᵀ + λ 1)⁻¹ τ`,
/// `λ = λ₀ h̄² exp(−μ δ)`. Never unbounded: `|γ̇| ≤ |τ| / (2√λ)` before the rate limit, and the
/// torque error `λ (D Dᵀ + λ 1)⁻¹ τ` is never longer than `τ`.
///
/// Non-finite input, or wheels without momentum, command zero rates.
pub fn cmg_steering(
    cfg: &SteeringConfig,
    tau: &Vector3<f64>,
    a_t: &Matrix3x4<f64>,
    i_ws: &[f64; N_UNITS],
    wheel_speed: &[f64; N_UNITS],
) -> CmgCommand {
    let (d, h_bar2) = cmg_output_matrix(a_t, i_ws, wheel_speed);
    let zero = CmgCommand { rate_scale: 1.0, ..CmgCommand::default() };
    if !(h_bar2.is_finite() && h_bar2 > 0.0 && tau.iter().all(|v| v.is_finite()) && d.iter().all(|v| v.is_finite())) {
        return zero;
    }
    let (m, delta) = singularity_measures(&d, h_bar2);
    let lambda = cfg.sr_lambda0 * h_bar2 * (-cfg.sr_mu * delta).exp();
    let Some(x) = weighted_damped_solve(&d, &Vector4::repeat(1.0), lambda, tau) else {
        return CmgCommand { singularity: m, singularity_normalised: delta, damping: lambda, ..zero };
    };
    let biggest = x.amax();
    let scale = if biggest > cfg.max_gimbal_rate_rad_s() { cfg.max_gimbal_rate_rad_s() / biggest } else { 1.0 };
    CmgCommand {
        gamma_dot: (x * scale).into(),
        singularity: m,
        singularity_normalised: delta,
        damping: lambda,
        rate_scale: scale,
    }
}

/// VSCMG steering output.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VscmgCommand {
    /// Gimbal-rate commands γ̇_c [rad/s].
    pub gamma_dot: [f64; N_UNITS],
    /// Wheel-acceleration commands Ω̇_c [rad/s²] (to the wheel servo, Fig. 13).
    pub wheel_accel: [f64; N_UNITS],
    /// `m = √det(D Dᵀ)` of the CMG part [(N m s)³].
    pub singularity: f64,
    /// `δ = det(D Dᵀ / h̄²)`.
    pub singularity_normalised: f64,
    /// The wheel weight `W_s` used.
    pub wheel_weight: f64,
    /// Factor (≤ 1) the commands were scaled by to respect the rate and acceleration limits.
    pub rate_scale: f64,
}

/// VSCMG mode, weighted minimum-norm steering (Schaub & Junkins): `η = W Qᵀ (Q W Qᵀ)⁻¹ τ`,
/// `Q = [D E]`, `W = diag(W_g …, W_s …)`, `W_s = W_s0 exp(−μ_w δ)`.
///
/// The weights are relative to each actuator's full range: `η` is solved for in units of
/// `(max gimbal rate, max wheel acceleration)`, i.e. the physical weight matrix is
/// `diag(W_g γ̇_max², W_s Ω̇_max²)`, so `W_s0 = W_g` means "a full-rate gimbal and a full-
/// acceleration wheel cost the same". Away from a singularity (δ large) `W_s → 0` and the gimbals
/// do the work (CMG torque is cheap in wheel energy); near one, the wheels take over the direction
/// the gimbals cannot give. Non-finite input commands zero.
pub fn vscmg_steering(
    cfg: &SteeringConfig,
    tau: &Vector3<f64>,
    a_s: &Matrix3x4<f64>,
    a_t: &Matrix3x4<f64>,
    i_ws: &[f64; N_UNITS],
    wheel_speed: &[f64; N_UNITS],
) -> VscmgCommand {
    let zero = VscmgCommand { rate_scale: 1.0, ..VscmgCommand::default() };
    let (d, h_bar2) = cmg_output_matrix(a_t, i_ws, wheel_speed);
    let finite = |m: &Matrix3x4<f64>| m.iter().all(|v| v.is_finite());
    if !(h_bar2.is_finite()
        && tau.iter().all(|v| v.is_finite())
        && finite(a_s)
        && finite(&d)
        && i_ws.iter().all(|v| v.is_finite()))
    {
        return zero;
    }
    let (m, delta) = singularity_measures(&d, h_bar2);
    let (q, w, w_s) = vscmg_weighted_q(cfg, &d, delta, a_s, i_ws);
    let (g_max, a_max) = (cfg.max_gimbal_rate_rad_s(), cfg.max_wheel_accel_rad_s2);
    let Some(x) = weighted_solve_rank_safe(&q, &w, tau) else {
        return VscmgCommand { singularity: m, singularity_normalised: delta, wheel_weight: w_s, ..zero };
    };
    let biggest = x.amax();
    let scale = if biggest > 1.0 { 1.0 / biggest } else { 1.0 };
    VscmgCommand {
        gamma_dot: std::array::from_fn(|k| x[k] * scale * g_max),
        wheel_accel: std::array::from_fn(|k| x[k + N_UNITS] * scale * a_max),
        singularity: m,
        singularity_normalised: delta,
        wheel_weight: w_s,
        rate_scale: scale,
    }
}

/// `Q = [D E]` scaled to full range (columns: the torque of a full-rate gimbal, of a full-
/// acceleration wheel), the weights `W` and the wheel weight `W_s` at the measure `δ`.
fn vscmg_weighted_q(
    cfg: &SteeringConfig,
    d: &Matrix3x4<f64>,
    delta: f64,
    a_s: &Matrix3x4<f64>,
    i_ws: &[f64; N_UNITS],
) -> (SMatrix<f64, 3, 8>, SVector<f64, 8>, f64) {
    let w_s = cfg.vscmg_wheel_weight0 * (-cfg.vscmg_mu * delta).exp();
    let (g_max, a_max) = (cfg.max_gimbal_rate_rad_s(), cfg.max_wheel_accel_rad_s2);
    let q = SMatrix::<f64, 3, 8>::from_fn(|r, c| {
        if c < N_UNITS { d[(r, c)] * g_max } else { -a_s[(r, c - N_UNITS)] * i_ws[c - N_UNITS] * a_max }
    });
    let w = SVector::<f64, 8>::from_fn(|c, _| if c < N_UNITS { cfg.vscmg_gimbal_weight } else { w_s });
    (q, w, w_s)
}

/// The part of `pref` that `q` maps to no torque: `pref − W qᵀ (q W qᵀ)⁻¹ q pref`. Where `q`
/// loses rank the rank-safe solve keeps the result bounded; non-finite input gives zero.
pub fn null_motion<const N: usize>(
    q: &SMatrix<f64, 3, N>,
    w: &SVector<f64, N>,
    pref: &SVector<f64, N>,
) -> SVector<f64, N> {
    if !(pref.iter().all(|v| v.is_finite()) && q.iter().all(|v| v.is_finite())) {
        return SVector::zeros();
    }
    match weighted_solve_rank_safe(q, w, &(q * pref)) {
        Some(x) => pref - x,
        None => SVector::zeros(),
    }
}

/// CMG null motion: the gimbal rates [rad/s] towards the preferred rates `pref` [rad/s] that
/// put no torque on the platform (`D γ̇ = 0`), capped at `max` [rad/s] (scaled together).
pub fn cmg_null_motion(
    a_t: &Matrix3x4<f64>,
    i_ws: &[f64; N_UNITS],
    wheel_speed: &[f64; N_UNITS],
    pref: &[f64; N_UNITS],
    max: f64,
) -> [f64; N_UNITS] {
    let (d, _) = cmg_output_matrix(a_t, i_ws, wheel_speed);
    capped(null_motion(&d, &Vector4::repeat(1.0), &Vector4::from(*pref)).into(), max)
}

/// VSCMG null motion: gimbal rates [rad/s] and wheel accelerations [rad/s²] towards the
/// preferred `pref_gamma_dot`, `pref_wheel_accel` that put no torque on the platform, weighted
/// as the VSCMG steering weighs them; the gimbal rates capped at `max_gimbal` [rad/s].
#[allow(clippy::too_many_arguments)]
pub fn vscmg_null_motion(
    cfg: &SteeringConfig,
    a_s: &Matrix3x4<f64>,
    a_t: &Matrix3x4<f64>,
    i_ws: &[f64; N_UNITS],
    wheel_speed: &[f64; N_UNITS],
    pref_gamma_dot: &[f64; N_UNITS],
    pref_wheel_accel: &[f64; N_UNITS],
    max_gimbal: f64,
) -> ([f64; N_UNITS], [f64; N_UNITS]) {
    let (d, h_bar2) = cmg_output_matrix(a_t, i_ws, wheel_speed);
    let (_, delta) = singularity_measures(&d, h_bar2);
    let (q, w, _) = vscmg_weighted_q(cfg, &d, delta, a_s, i_ws);
    let (g_max, a_max) = (cfg.max_gimbal_rate_rad_s(), cfg.max_wheel_accel_rad_s2);
    let pref = SVector::<f64, 8>::from_fn(|c, _| {
        if c < N_UNITS { pref_gamma_dot[c] / g_max } else { pref_wheel_accel[c - N_UNITS] / a_max }
    });
    let x = null_motion(&q, &w, &pref);
    let g: [f64; N_UNITS] = std::array::from_fn(|k| x[k] * g_max);
    let biggest = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let scale = if biggest > max_gimbal { max_gimbal / biggest } else { 1.0 };
    (g.map(|v| v * scale), std::array::from_fn(|k| x[k + N_UNITS] * a_max * scale))
}

/// The travel limit in the steering law: each gimbal-rate command is cut so that the gimbal,
/// where it will be once the servo lag `lag_s` [s] has played out (`γ + τ γ̇`), approaches the soft
/// limit `limit` [rad] no faster than `gain` [1/s] times its distance to it. Commands away from the
/// limit pass unchanged. The torque a cut command would have made is lost: the travel interlock
/// would otherwise trip, which loses all of it.
pub fn travel_guard(
    rate: &[f64; N_UNITS],
    gamma: &[f64; N_UNITS],
    gamma_dot: &[f64; N_UNITS],
    lag_s: &[f64; N_UNITS],
    limit: f64,
    gain: f64,
) -> [f64; N_UNITS] {
    std::array::from_fn(|k| {
        let ahead = gamma[k] + lag_s[k] * gamma_dot[k];
        let up = (gain * (limit - ahead)).max(0.0);
        let down = (gain * (-limit - ahead)).min(0.0);
        if !(ahead.is_finite() && rate[k].is_finite()) { 0.0 } else { rate[k].clamp(down, up) }
    })
}

/// `v` scaled down together so that no element exceeds `max` in size.
fn capped(v: [f64; N_UNITS], max: f64) -> [f64; N_UNITS] {
    let biggest = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if biggest > max { v.map(|x| x * max / biggest) } else { v }
}

#[cfg(test)]
mod tests;
