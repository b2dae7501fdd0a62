//! The VSCMG cluster's geometry and inertias: the matrices `A_g`, `A_s(γ)`, `A_t(γ)` and the
//! whole-spacecraft inertia `J(γ)` of paper Eq. 2.
//!
//! Each unit has a gimbal axis `g` fixed in the body and spin/transverse axes that turn with
//! the gimbal angle γ: `s(γ) = cos γ s₀ + sin γ t₀`, `t(γ) = −sin γ s₀ + cos γ t₀`
//! (Schaub & Junkins, as in Ref. 3 of the paper). `(s, t, g)` is right-handed.

use crate::config::{ConfigError, invalid};
use nalgebra::{Matrix3, Vector3};
use shared::rig::N_UNITS;

/// One VSCMG: axes at γ = 0 (body frame) and the inertias of its wheel and gimbal frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unit {
    pub gimbal_axis: Vector3<f64>,
    pub spin_axis_0: Vector3<f64>,
    pub transverse_axis_0: Vector3<f64>,
    /// Wheel inertia about its spin axis, `I_ws` [kg m²].
    pub wheel_spin: f64,
    /// Wheel inertia about either transverse axis (the wheel is axisymmetric), `I_wt = I_wg`.
    pub wheel_transverse: f64,
    /// Gimbal-frame inertias about s, t, g: `I_gs`, `I_gt`, `I_gg` [kg m²].
    pub gimbal_spin: f64,
    pub gimbal_transverse: f64,
    pub gimbal_gimbal: f64,
}

impl Unit {
    /// `I_cs = I_gs + I_ws` (Eq. 2).
    pub fn i_cs(&self) -> f64 {
        self.gimbal_spin + self.wheel_spin
    }
    /// `I_ct = I_gt + I_wt` (Eq. 2).
    pub fn i_ct(&self) -> f64 {
        self.gimbal_transverse + self.wheel_transverse
    }
    /// `I_cg = I_gg + I_wg` (Eq. 2).
    pub fn i_cg(&self) -> f64 {
        self.gimbal_gimbal + self.wheel_transverse
    }
    /// Spin and transverse axes at gimbal angle γ, from its sine and cosine.
    #[inline]
    pub fn axes(&self, sin_g: f64, cos_g: f64) -> (Vector3<f64>, Vector3<f64>) {
        let s = self.spin_axis_0 * cos_g + self.transverse_axis_0 * sin_g;
        let t = self.transverse_axis_0 * cos_g - self.spin_axis_0 * sin_g;
        (s, t)
    }
}

/// Rigid platform plus the VSCMG cluster.
#[derive(Debug, Clone, PartialEq)]
pub struct Cluster {
    /// `ᴮI`: platform plus the units' point masses, about the centre of rotation [kg m²].
    pub(crate) platform_inertia: Matrix3<f64>,
    pub(crate) units: [Unit; N_UNITS],
    /// `ᴮI + Σ I_ct (1 − g gᵀ)`: the part of the reduced mass matrix that does not turn with γ
    /// (see `eom`), kept so each evaluation adds only the `s sᵀ` terms.
    pub(crate) m_fixed: Matrix3<f64>,
    /// `I_cg g gᵀ` per unit, added back when a gimbal is locked.
    pub(crate) ggt_icg: [Matrix3<f64>; N_UNITS],
}

impl Cluster {
    pub fn new(platform_inertia: Matrix3<f64>, units: [Unit; N_UNITS]) -> Cluster {
        let mut m_fixed = platform_inertia;
        for u in &units {
            let ggt = u.gimbal_axis * u.gimbal_axis.transpose();
            m_fixed += (Matrix3::identity() - ggt) * u.i_ct();
        }
        let ggt_icg =
            std::array::from_fn(|k| units[k].gimbal_axis * units[k].gimbal_axis.transpose() * units[k].i_cg());
        Cluster { platform_inertia, units, m_fixed, ggt_icg }
    }

    pub fn platform_inertia(&self) -> &Matrix3<f64> {
        &self.platform_inertia
    }

    pub fn units(&self) -> &[Unit; N_UNITS] {
        &self.units
    }

    /// Paper Eq. 2: `J(γ) = ᴮI + A_s I_cs A_sᵀ + A_t I_ct A_tᵀ + A_g I_cg A_gᵀ`.
    pub fn inertia(&self, gamma: &[f64; N_UNITS]) -> Matrix3<f64> {
        let mut j = self.platform_inertia;
        for (u, &g) in self.units.iter().zip(gamma) {
            let (s, t) = u.axes(g.sin(), g.cos());
            j += s * s.transpose() * u.i_cs()
                + t * t.transpose() * u.i_ct()
                + u.gimbal_axis * u.gimbal_axis.transpose() * u.i_cg();
        }
        j
    }

    /// Checks that each unit's axes form a right-handed orthonormal triad `(s₀, t₀, g)`.
    pub fn check_axes(&self) -> Result<(), ConfigError> {
        for (k, u) in self.units.iter().enumerate() {
            let tol = 1e-6;
            let norms = [u.gimbal_axis.norm(), u.spin_axis_0.norm(), u.transverse_axis_0.norm()];
            if norms.iter().any(|n| (n - 1.0).abs() > tol) {
                return Err(invalid!("unit {}: axes must be unit vectors, norms {norms:?}", k + 1));
            }
            let g = u.spin_axis_0.cross(&u.transverse_axis_0);
            if (g - u.gimbal_axis).norm() > tol {
                return Err(invalid!(
                    "unit {}: (spin, transverse, gimbal) must be right-handed and orthogonal: s0 x t0 = {:?}, gimbal axis {:?}",
                    k + 1,
                    g.as_slice(),
                    u.gimbal_axis.as_slice()
                ));
            }
            let inertias = [u.wheel_spin, u.wheel_transverse, u.gimbal_spin, u.gimbal_transverse, u.gimbal_gimbal];
            if inertias.iter().any(|i| !(i.is_finite() && *i > 0.0)) {
                return Err(invalid!("unit {}: inertias must be positive, got {inertias:?}", k + 1));
            }
        }
        Ok(())
    }
}

impl Cluster {
    /// The units as the flight software's steering laws see them (its own nominal type).
    pub fn geometry(&self) -> [crate::fsw::nominal::UnitGeometry; N_UNITS] {
        self.units.map(|u| crate::fsw::nominal::UnitGeometry {
            gimbal_axis: u.gimbal_axis,
            spin_axis_0: u.spin_axis_0,
            transverse_axis_0: u.transverse_axis_0,
            wheel_spin: u.wheel_spin,
        })
    }
}
