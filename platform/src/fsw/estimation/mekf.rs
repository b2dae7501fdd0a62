//! Multiplicative extended Kalman filter (Lefferts, Markley & Shuster, "Kalman filtering for
//! spacecraft attitude estimation", 1982; gyro noise model of Farrenkopf, 1978): the attitude from the RG02 rate gyro, the sun sensor and the FM02 magnetometer (paper "Sensors":
//! "these measurements can be processed with the rate measurements to find the relative
//! orientation of IACS platform").
//!
//! State: the Euler parameters `q̂` of `R^{BI}` (scalar first) and the gyro bias `b̂`; the filter
//! runs on the 6-element error state `(δθ, δb)` with the true attitude `q = q̂ ⊗ δq(δθ)`, so that
//! `R^{BI} = (1 − [δθ×]) R̂^{BI}` (body-frame small rotation) and `b = b̂ + δb`.
//!
//! - Propagation (every tick, period `h`): `ω̂ = ω_gyro − b̂` (mean of the last two samples),
//!   `q̂ ← q̂ ⊗ exp(ω̂h/2)` (exact for constant `ω̂`, the kinematics of `shared::attitude::quat_rate`),
//!   `P ← Φ P Φᵀ + Q` with `Φ = [[R(−ω̂h), −h(1 − [ω̂h×]/2)], [0, 1]]` and Farrenkopf's discrete
//!   `Q` (`Q₁₁ = (σ_v²h + σ_u²h³/3) 1`, `Q₁₂ = −σ_u²h²/2 1`, `Q₂₂ = σ_u²h 1`) from the angle random
//!   walk `σ_v = σ_gyro √h` (Table 1's 1σ per sample) and the bias random walk `σ_u`.
//! - Updates: sun-sensor angles `αᵢ = atan2(s·aᵢ, s·b)` with `s = R̂ s_I` (the lamp, when
//!   present), and the magnetometer vector `m = R̂ B_I`, each with its Table 1 σ; the Joseph form
//!   keeps `P` symmetric positive definite, then `δθ` is folded into `q̂` (renormalised).
//! - Robustness: non-finite or out-of-field measurements are skipped; an innovation whose
//!   normalised square `εᵀS⁻¹ε` exceeds the χ² gate is rejected; a non-finite gyro sample is
//!   replaced by the last good one; after `reinit_after_rejections` rejections in a row the filter
//!   re-initialises (keeping `b̂`). Every case is counted.
//! - Initialisation: TRIAD on the first tick with both the lamp and a valid field (sun primary:
//!   the lamp direction is geometry, the indoor field is distorted by steel), else the DMU's
//!   Euler angles (Eq. 15).

use super::all_finite;
use super::triad::{SunHead, triad};
use crate::config::{ConfigError, check, invalid};
use crate::fsw::measurements::Measurements;
use crate::hardware::dmu::DmuFrame;
use nalgebra::{Matrix3, Matrix6, Quaternion, SMatrix, SVector, Vector3, Vector6};
use serde::{Deserialize, Serialize};
use shared::attitude::{Euler321, dcm_bi, quat_from_euler, skew};
use shared::units::{DEG_TO_RAD, GAUSS_TO_T};

/// Largest `| |v| − 1 |` accepted for a configured unit vector (the estimator's vectors are
/// computed, so tighter than the sensors' typed ones).
pub(crate) const UNIT_TOL: f64 = 1e-6;

/// `[mekf]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MekfConfig {
    /// Propagation step: the executive's fixed tick [s].
    pub period_s: f64,
    /// RG02 1σ noise of one sample [°/s].
    pub gyro_noise_1sigma_deg_s: f64,
    /// Gyro bias random walk `σ_u` [°/s/√s].
    pub gyro_bias_random_walk_deg_s_per_sqrt_s: f64,
    /// 1σ of the attitude from TRIAD, per axis [deg].
    pub initial_attitude_1sigma_deg: f64,
    /// 1σ of the attitude from the DMU's Euler angles, per axis [deg].
    pub dmu_initial_attitude_1sigma_deg: f64,
    /// 1σ of the gyro bias at start, per axis [°/s].
    pub initial_bias_1sigma_deg_s: f64,
    /// Sun-sensor 1σ per axis [deg].
    pub sun_noise_1sigma_deg: f64,
    /// Half-width of the sun sensor's field [deg]: angles beyond are not valid measurements.
    pub sun_field_of_view_deg: f64,
    /// Sun-sensor head boresight and first axis, body axes (unit vectors, axis ⟂ boresight).
    pub sun_boresight_body: [f64; 3],
    pub sun_axis1_body: [f64; 3],
    /// Direction to the lamp, inertial axes (Z down), unit vector.
    pub lamp_direction_inertial: [f64; 3],
    /// FM02 1σ noise per axis [gauss].
    pub mag_noise_1sigma_gauss: f64,
    /// 1σ of the lab field model itself per axis [gauss], added to the noise in quadrature.
    pub mag_reference_1sigma_gauss: f64,
    /// The lab's magnetic field, inertial axes (Z down) [T].
    pub magnetic_field_inertial_t: [f64; 3],
    /// Smallest angle between the two TRIAD observations [deg].
    pub triad_min_separation_deg: f64,
    /// χ² gates on the normalised innovation square: 2 degrees of freedom (sun), 3 (field).
    pub gate_chi2_sun: f64,
    pub gate_chi2_mag: f64,
    /// Gated rejections in a row (no update accepted) after which the filter re-initialises.
    pub reinit_after_rejections: u32,
}

impl MekfConfig {
    pub fn validate(&self) -> Result<(), ConfigError> {
        let k = |name: &str| format!("mekf.{name}");
        check::positive(&k("period_s"), self.period_s)?;
        check::positive(&k("gyro_noise_1sigma_deg_s"), self.gyro_noise_1sigma_deg_s)?;
        check::non_negative(&k("gyro_bias_random_walk_deg_s_per_sqrt_s"), self.gyro_bias_random_walk_deg_s_per_sqrt_s)?;
        check::positive(&k("initial_attitude_1sigma_deg"), self.initial_attitude_1sigma_deg)?;
        check::positive(&k("dmu_initial_attitude_1sigma_deg"), self.dmu_initial_attitude_1sigma_deg)?;
        check::positive(&k("initial_bias_1sigma_deg_s"), self.initial_bias_1sigma_deg_s)?;
        check::positive(&k("sun_noise_1sigma_deg"), self.sun_noise_1sigma_deg)?;
        check::positive(&k("sun_field_of_view_deg"), self.sun_field_of_view_deg)?;
        if self.sun_field_of_view_deg >= 90.0 {
            return Err(invalid!("mekf.sun_field_of_view_deg must be below 90, got {}", self.sun_field_of_view_deg));
        }
        check::unit_vector(&k("sun_boresight_body"), &self.sun_boresight_body, UNIT_TOL)?;
        check::unit_vector(&k("sun_axis1_body"), &self.sun_axis1_body, UNIT_TOL)?;
        let cos = Vector3::from(self.sun_boresight_body).dot(&Vector3::from(self.sun_axis1_body));
        if cos.abs() > UNIT_TOL {
            return Err(invalid!("mekf.sun_axis1_body must be perpendicular to mekf.sun_boresight_body (cos = {cos})"));
        }
        check::unit_vector(&k("lamp_direction_inertial"), &self.lamp_direction_inertial, UNIT_TOL)?;
        check::positive(&k("mag_noise_1sigma_gauss"), self.mag_noise_1sigma_gauss)?;
        check::non_negative(&k("mag_reference_1sigma_gauss"), self.mag_reference_1sigma_gauss)?;
        check::all_finite(&k("magnetic_field_inertial_t"), &self.magnetic_field_inertial_t)?;
        let field = Vector3::from(self.magnetic_field_inertial_t);
        if field.norm() == 0.0 {
            return Err(invalid!("mekf.magnetic_field_inertial_t must not be zero"));
        }
        check::positive(&k("triad_min_separation_deg"), self.triad_min_separation_deg)?;
        if self.triad_min_separation_deg >= 90.0 {
            return Err(invalid!(
                "mekf.triad_min_separation_deg must be below 90, got {}",
                self.triad_min_separation_deg
            ));
        }
        let sep = field.normalize().cross(&Vector3::from(self.lamp_direction_inertial)).norm();
        if sep < (self.triad_min_separation_deg * DEG_TO_RAD).sin() {
            return Err(invalid!(
                "mekf.lamp_direction_inertial and mekf.magnetic_field_inertial_t are within \
                 mekf.triad_min_separation_deg ({} deg) of parallel: TRIAD cannot use them",
                self.triad_min_separation_deg
            ));
        }
        check::positive(&k("gate_chi2_sun"), self.gate_chi2_sun)?;
        check::positive(&k("gate_chi2_mag"), self.gate_chi2_mag)?;
        if self.reinit_after_rejections == 0 {
            return Err(invalid!("mekf.reinit_after_rejections must be at least 1, got 0"));
        }
        Ok(())
    }
}

/// Where the attitude was (last) initialised from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MekfInit {
    Triad,
    Dmu,
}

/// What happened to the measurements, since start.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MekfCounters {
    pub sun_accepted: u64,
    /// Rejected by the χ² gate.
    pub sun_rejected: u64,
    /// Non-finite, outside the field, or lamp predicted behind the head.
    pub sun_invalid: u64,
    pub mag_accepted: u64,
    pub mag_rejected: u64,
    pub mag_invalid: u64,
    /// Non-finite gyro samples replaced by the last good one.
    pub gyro_invalid: u64,
    pub initialisations: u64,
    /// Gated rejections since the last accepted update.
    pub consecutive_rejections: u32,
}

/// One tick's output of the MEKF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MekfEstimate {
    /// Euler parameters of `R^{BI}`, scalar first, unit norm; identity before initialisation.
    pub q: Quaternion<f64>,
    /// Gyro minus the estimated bias [rad/s].
    pub omega: Vector3<f64>,
    /// Estimated gyro bias [rad/s].
    pub bias: Vector3<f64>,
    /// 3σ of the attitude error about the body axes [rad] (`3 √P_ii`).
    pub attitude_3sigma_rad: Vector3<f64>,
    /// 3σ of the bias error [rad/s].
    pub bias_3sigma_rad_s: Vector3<f64>,
    /// Normalised innovation squares of this tick's updates (NaN when none).
    pub nis_sun: f64,
    pub nis_mag: f64,
    pub init: Option<MekfInit>,
    pub counters: MekfCounters,
}

/// Outcome of one measurement update.
enum Update {
    Accepted(f64),
    Rejected(f64),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Mekf {
    h: f64,
    /// Discrete process noise: `σ_v²` [rad²/s] and `σ_u²` [rad²/s³].
    sv2: f64,
    su2: f64,
    p0_att_triad: f64,
    p0_att_dmu: f64,
    p0_bias: f64,
    r_sun: f64,
    r_mag: f64,
    fov: f64,
    head: SunHead,
    lamp_i: Vector3<f64>,
    field_i: Vector3<f64>,
    min_sep_sin: f64,
    gate_sun: f64,
    gate_mag: f64,
    reinit_after: u32,
    q: Quaternion<f64>,
    bias: Vector3<f64>,
    p: Matrix6<f64>,
    last_gyro: Vector3<f64>,
    out: MekfEstimate,
}

/// `δq(δθ)` for a rotation vector `θ`: `(cos(|θ|/2), sin(|θ|/2) θ/|θ|)`.
#[inline]
fn rotation_quat(theta: &Vector3<f64>) -> Quaternion<f64> {
    let a = theta.norm();
    if a < 1e-9 {
        // Second-order series; the normalisation that follows absorbs the rest.
        let v = theta * 0.5;
        Quaternion::new(1.0 - 0.125 * a * a, v.x, v.y, v.z)
    } else {
        let (s, c) = (0.5 * a).sin_cos();
        let v = theta * (s / a);
        Quaternion::new(c, v.x, v.y, v.z)
    }
}

#[inline]
fn normalised(q: &Quaternion<f64>) -> Quaternion<f64> {
    let q = q / q.norm();
    if q.w < 0.0 { -q } else { q }
}

/// The symmetric matrix whose upper triangle is `f(i, j)`, `i ≤ j`.
#[inline]
fn symmetric_from_upper(f: impl Fn(usize, usize) -> f64) -> Matrix6<f64> {
    let mut m = Matrix6::zeros();
    for j in 0..6 {
        for i in 0..=j {
            let v = f(i, j);
            m[(i, j)] = v;
            m[(j, i)] = v;
        }
    }
    m
}

fn finite3(v: &Vector3<f64>) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl Mekf {
    pub fn new(cfg: &MekfConfig) -> Mekf {
        let h = cfg.period_s;
        let sg = cfg.gyro_noise_1sigma_deg_s * DEG_TO_RAD;
        let su = cfg.gyro_bias_random_walk_deg_s_per_sqrt_s * DEG_TO_RAD;
        let sq = |x: f64| x * x;
        let mut m = Mekf {
            h,
            // A sample's white noise σ_g over the step h is an angle random walk σ_v = σ_g √h.
            sv2: sq(sg) * h,
            su2: sq(su),
            p0_att_triad: sq(cfg.initial_attitude_1sigma_deg * DEG_TO_RAD),
            p0_att_dmu: sq(cfg.dmu_initial_attitude_1sigma_deg * DEG_TO_RAD),
            p0_bias: sq(cfg.initial_bias_1sigma_deg_s * DEG_TO_RAD),
            r_sun: sq(cfg.sun_noise_1sigma_deg * DEG_TO_RAD),
            r_mag: (sq(cfg.mag_noise_1sigma_gauss) + sq(cfg.mag_reference_1sigma_gauss)) * sq(GAUSS_TO_T),
            fov: cfg.sun_field_of_view_deg * DEG_TO_RAD,
            head: SunHead::new(&Vector3::from(cfg.sun_boresight_body), &Vector3::from(cfg.sun_axis1_body)),
            lamp_i: Vector3::from(cfg.lamp_direction_inertial).normalize(),
            field_i: Vector3::from(cfg.magnetic_field_inertial_t),
            min_sep_sin: (cfg.triad_min_separation_deg * DEG_TO_RAD).sin(),
            gate_sun: cfg.gate_chi2_sun,
            gate_mag: cfg.gate_chi2_mag,
            reinit_after: cfg.reinit_after_rejections,
            q: Quaternion::identity(),
            bias: Vector3::zeros(),
            p: Matrix6::zeros(),
            last_gyro: Vector3::zeros(),
            out: MekfEstimate {
                q: Quaternion::identity(),
                omega: Vector3::zeros(),
                bias: Vector3::zeros(),
                attitude_3sigma_rad: Vector3::repeat(f64::INFINITY),
                bias_3sigma_rad_s: Vector3::repeat(f64::INFINITY),
                nis_sun: f64::NAN,
                nis_mag: f64::NAN,
                init: None,
                counters: MekfCounters::default(),
            },
        };
        m.p = m.initial_covariance(m.p0_att_triad);
        m
    }

    fn initial_covariance(&self, p_att: f64) -> Matrix6<f64> {
        Matrix6::from_diagonal(&Vector6::new(p_att, p_att, p_att, self.p0_bias, self.p0_bias, self.p0_bias))
    }

    /// The sun angles when they are a valid measurement: finite and inside the field.
    fn sun_valid(&self, alpha: &Option<[f64; 2]>) -> Option<[f64; 2]> {
        alpha.filter(|a| a.iter().all(|x| x.is_finite() && x.abs() <= self.fov))
    }

    fn mag_valid(m: &Vector3<f64>) -> bool {
        finite3(m) && m.norm() > 0.0
    }

    /// Tries to initialise from TRIAD, else the DMU; true when it did.
    fn initialise(&mut self, sun: Option<[f64; 2]>, mag: Option<&Vector3<f64>>, dmu: Option<&DmuFrame>) -> bool {
        let from_triad = match (sun, mag) {
            (Some(a), Some(m)) => triad(&self.head.direction(&a), m, &self.lamp_i, &self.field_i, self.min_sep_sin),
            _ => None,
        };
        let (q, init, p_att) = if let Some(q) = from_triad {
            (q, MekfInit::Triad, self.p0_att_triad)
        } else if let Some(f) =
            dmu.filter(|f| f.roll_rad.is_finite() && f.pitch_rad.is_finite() && f.heading_rad.is_finite())
        {
            let e = Euler321 { phi: f.roll_rad, theta: f.pitch_rad, psi: f.heading_rad };
            (normalised(&quat_from_euler(&e)), MekfInit::Dmu, self.p0_att_dmu)
        } else {
            return false;
        };
        self.q = q;
        self.p = self.initial_covariance(p_att);
        let c = &mut self.out.counters;
        c.initialisations += 1;
        c.consecutive_rejections = 0;
        self.out.init = Some(init);
        true
    }

    /// Propagation over one period with the bias-corrected rate `w`.
    fn propagate(&mut self, w: &Vector3<f64>) {
        let h = self.h;
        let theta = w * h;
        let dq = rotation_quat(&theta);
        self.q = normalised(&(self.q * dq));
        let phi11 = dcm_bi(&dq);
        let phi12 = (Matrix3::identity() - skew(&theta) * 0.5) * (-h);
        // Φ P Φᵀ in blocks, Φ = [[Φ11, Φ12], [0, 1]].
        let p11 = self.p.fixed_view::<3, 3>(0, 0).into_owned();
        let p12 = self.p.fixed_view::<3, 3>(0, 3).into_owned();
        let p22 = self.p.fixed_view::<3, 3>(3, 3).into_owned();
        let a = phi11 * p11 + phi12 * p12.transpose();
        let b = phi11 * p12 + phi12 * p22;
        let n11 = a * phi11.transpose() + b * phi12.transpose();
        // Farrenkopf's discrete process noise (module doc).
        let (sv2, su2) = (self.sv2, self.su2);
        let q11 = sv2 * h + su2 * h * h * h / 3.0;
        let q12 = -su2 * h * h / 2.0;
        let q22 = su2 * h;
        let id = Matrix3::identity();
        // `P` comes in exactly symmetric (every update mirrors it), so of the new blocks only
        // `P₁₁` needs symmetrising: the others are copies of each other or already symmetric.
        let p11 = n11 + id * q11;
        self.p.fixed_view_mut::<3, 3>(0, 0).copy_from(&((p11 + p11.transpose()) * 0.5));
        self.p.fixed_view_mut::<3, 3>(0, 3).copy_from(&(b + id * q12));
        self.p.fixed_view_mut::<3, 3>(3, 0).copy_from(&(b + id * q12).transpose());
        self.p.fixed_view_mut::<3, 3>(3, 3).copy_from(&(p22 + id * q22));
    }

    /// One gated measurement update with innovation `eps`, attitude sensitivity `h_att` and noise
    /// `r·1`. Sun angles and the field depend on the attitude only, so the full sensitivity is
    /// `H = [h_att, 0]` and every product below skips its zero half; the covariance is the Joseph
    /// form `(1 − KH) P (1 − KH)ᵀ + r K Kᵀ`, evaluated as `A = P − K (P Hᵀ)ᵀ`, then
    /// `A − (A Hᵀ) Kᵀ + r K Kᵀ` (the same products, reassociated: 6×M instead of 6×6).
    fn update<const M: usize>(
        &mut self,
        h_att: &SMatrix<f64, M, 3>,
        eps: &SVector<f64, M>,
        r: f64,
        gate: f64,
    ) -> Option<Update> {
        let ph = self.p.fixed_columns::<3>(0) * h_att.transpose();
        let s = h_att * ph.fixed_rows::<3>(0) + SMatrix::<f64, M, M>::identity() * r;
        let chol = s.cholesky()?;
        let s_inv_eps = chol.solve(eps);
        let nis = eps.dot(&s_inv_eps);
        if nis.is_nan() || nis > gate {
            return Some(Update::Rejected(nis));
        }
        // K = P Hᵀ S⁻¹ (S symmetric).
        let k = ph * chol.inverse();
        let dx = ph * s_inv_eps;
        // Both `A` and the Joseph form are symmetric: each is computed on its upper triangle and
        // mirrored (which also keeps `P` exactly symmetric). `A − (A Hᵀ) Kᵀ + r K Kᵀ` is taken
        // as `A − G Kᵀ` with `G = A Hᵀ − r K`: one 6×6 product instead of two.
        let a = symmetric_from_upper(|i, j| self.p[(i, j)] - k.row(i).dot(&ph.row(j)));
        let g = a.fixed_columns::<3>(0) * h_att.transpose() - k * r;
        let p = symmetric_from_upper(|i, j| a[(i, j)] - g.row(i).dot(&k.row(j)));
        let dtheta = Vector3::new(dx[0], dx[1], dx[2]);
        let q = normalised(&(self.q * rotation_quat(&dtheta)));
        let bias = self.bias + Vector3::new(dx[3], dx[4], dx[5]);
        // A numerical failure must not poison the state: keep the prior.
        if !(all_finite(q.coords.as_slice()) && all_finite(bias.as_slice()) && all_finite(p.as_slice())) {
            return None;
        }
        self.q = q;
        self.bias = bias;
        self.p = p;
        Some(Update::Accepted(nis))
    }

    fn update_sun(&mut self, alpha: &[f64; 2]) -> Option<Update> {
        let s = dcm_bi(&self.q) * self.lamp_i;
        let (pred, z) = self.head.angles(&s);
        if z <= 0.0 {
            return None;
        }
        let mut h = SMatrix::<f64, 2, 3>::zeros();
        for i in 0..2 {
            // ∂ atan2(x, z)/∂s with x = aᵢ·s, z = b·s; then ∂s/∂δθ = [s×], so the row is
            // gᵀ[s×] = (g × s)ᵀ (gᵀ(s × v) = (g × s)·v).
            let a = &self.head.axes[i];
            let x = a.dot(&s);
            let g = (a * z - self.head.boresight * x) / (x * x + z * z);
            h.set_row(i, &g.cross(&s).transpose());
        }
        let eps = SVector::<f64, 2>::new(alpha[0] - pred[0], alpha[1] - pred[1]);
        self.update(&h, &eps, self.r_sun, self.gate_sun)
    }

    fn update_mag(&mut self, m: &Vector3<f64>) -> Option<Update> {
        let pred = dcm_bi(&self.q) * self.field_i;
        self.update(&skew(&pred), &(m - pred), self.r_mag, self.gate_mag)
    }

    /// Books one update's outcome; returns whether it counts as a rejection.
    fn book(outcome: Option<Update>, accepted: &mut u64, rejected: &mut u64, invalid: &mut u64, nis: &mut f64) -> bool {
        match outcome {
            Some(Update::Accepted(d)) => {
                *accepted += 1;
                *nis = d;
                false
            }
            Some(Update::Rejected(d)) => {
                *rejected += 1;
                *nis = d;
                true
            }
            None => {
                *invalid += 1;
                false
            }
        }
    }

    /// One 200 Hz tick: propagate to this tick's time, then update with its measurements.
    pub fn tick(&mut self, m: &Measurements) -> MekfEstimate {
        let gyro_ok = finite3(&m.gyro_rad_s);
        if !gyro_ok {
            self.out.counters.gyro_invalid += 1;
        }
        let gyro = if gyro_ok { m.gyro_rad_s } else { self.last_gyro };
        let sun = self.sun_valid(&m.sun_angles_rad);
        let mag = Self::mag_valid(&m.mag_t).then_some(&m.mag_t);
        self.out.nis_sun = f64::NAN;
        self.out.nis_mag = f64::NAN;
        if self.out.init.is_none() || self.out.counters.consecutive_rejections > self.reinit_after {
            self.out.init = None;
            if self.initialise(sun, mag, m.dmu.as_ref()) {
                self.last_gyro = gyro;
            }
            return self.output(&gyro);
        }
        // The rate over the step: mean of the samples at its two ends.
        self.propagate(&((self.last_gyro + gyro) * 0.5 - self.bias));
        self.last_gyro = gyro;
        let c = &mut self.out.counters;
        if m.sun_angles_rad.is_some() && sun.is_none() {
            c.sun_invalid += 1;
        }
        if mag.is_none() {
            c.mag_invalid += 1;
        }
        let mut rejections = 0;
        let mut accepted = false;
        if let Some(a) = sun {
            let o = self.update_sun(&a);
            let c = &mut self.out.counters;
            accepted |= matches!(o, Some(Update::Accepted(_)));
            rejections += u32::from(Self::book(
                o,
                &mut c.sun_accepted,
                &mut c.sun_rejected,
                &mut c.sun_invalid,
                &mut self.out.nis_sun,
            ));
        }
        if let Some(b) = mag {
            let o = self.update_mag(b);
            let c = &mut self.out.counters;
            accepted |= matches!(o, Some(Update::Accepted(_)));
            rejections += u32::from(Self::book(
                o,
                &mut c.mag_accepted,
                &mut c.mag_rejected,
                &mut c.mag_invalid,
                &mut self.out.nis_mag,
            ));
        }
        let c = &mut self.out.counters;
        if accepted {
            c.consecutive_rejections = 0;
        } else {
            c.consecutive_rejections = c.consecutive_rejections.saturating_add(rejections);
        }
        self.output(&gyro)
    }

    fn output(&mut self, gyro: &Vector3<f64>) -> MekfEstimate {
        let o = &mut self.out;
        if o.init.is_some() {
            o.q = self.q;
            o.bias = self.bias;
            o.omega = gyro - self.bias;
            let d = self.p.diagonal();
            o.attitude_3sigma_rad = Vector3::new(d[0].sqrt(), d[1].sqrt(), d[2].sqrt()) * 3.0;
            o.bias_3sigma_rad_s = Vector3::new(d[3].sqrt(), d[4].sqrt(), d[5].sqrt()) * 3.0;
        } else {
            o.omega = gyro - self.bias;
        }
        *o
    }

    pub fn estimate(&self) -> &MekfEstimate {
        &self.out
    }

    /// The error-state covariance (δθ [rad], δb [rad/s]).
    pub fn covariance(&self) -> &Matrix6<f64> {
        &self.p
    }
}

#[cfg(test)]
mod tests;
