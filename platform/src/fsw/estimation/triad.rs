//! Attitude from two vector observations (TRIAD, Black 1964; Shuster & Oh 1981): the MEKF's
//! initial attitude from the lamp direction (sun sensor) and the lab field (magnetometer).
//! Also the sun-sensor geometry: the lamp direction in body axes from the deviation angles.

use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};

/// The sun sensor head's body-fixed axes (see `sensors::sun_sensor`): boresight `b`, first axis
/// `a₁ ⟂ b`, second axis `a₂ = b × a₁`. The deviation angles are `αᵢ = atan2(s·aᵢ, s·b)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SunHead {
    pub boresight: Vector3<f64>,
    pub axes: [Vector3<f64>; 2],
}

impl SunHead {
    /// Orthonormal head axes from a boresight and a first axis (Gram–Schmidt, as the sensor model).
    pub fn new(boresight: &Vector3<f64>, axis1: &Vector3<f64>) -> SunHead {
        let b = boresight.normalize();
        let a1 = (axis1 - b * b.dot(axis1)).normalize();
        SunHead { boresight: b, axes: [a1, b.cross(&a1)] }
    }

    /// The deviation angles of a body direction `s` and `s·b` (the lamp is in front when positive).
    #[inline]
    pub fn angles(&self, s: &Vector3<f64>) -> ([f64; 2], f64) {
        let z = s.dot(&self.boresight);
        ([s.dot(&self.axes[0]).atan2(z), s.dot(&self.axes[1]).atan2(z)], z)
    }

    /// The unit lamp direction in body axes seen at deviation angles `α`: from `tan αᵢ = s·aᵢ / s·b`,
    /// `s ∝ b + tan α₁ a₁ + tan α₂ a₂`.
    #[inline]
    pub fn direction(&self, alpha: &[f64; 2]) -> Vector3<f64> {
        (self.boresight + self.axes[0] * alpha[0].tan() + self.axes[1] * alpha[1].tan()).normalize()
    }
}

/// The Euler parameters (scalar first, `w ≥ 0`) of a rotation matrix `R^{BI}` in the
/// convention of `shared::attitude::dcm_bi` (which is the transpose of nalgebra's rotation
/// matrix of the same quaternion).
pub fn quat_from_dcm_bi(c: &Matrix3<f64>) -> Quaternion<f64> {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(c.transpose())).into_inner();
    if q.w < 0.0 { -q } else { q }
}

/// TRIAD: the attitude `R^{BI}` that maps `r₁` exactly onto `b₁` and `r₂` onto `b₂` as well as the
/// first pair allows (the primary pair `1` is trusted more). `None` when either pair is closer
/// than `min_separation_sin` (sine of the angle between its vectors) to parallel, or non-finite.
pub fn triad(
    b1: &Vector3<f64>,
    b2: &Vector3<f64>,
    r1: &Vector3<f64>,
    r2: &Vector3<f64>,
    min_separation_sin: f64,
) -> Option<Quaternion<f64>> {
    let frame = |v1: &Vector3<f64>, v2: &Vector3<f64>| -> Option<Matrix3<f64>> {
        let t1 = v1.try_normalize(0.0)?;
        let c = t1.cross(&v2.try_normalize(0.0)?);
        let n = c.norm();
        if n.is_nan() || n < min_separation_sin {
            return None;
        }
        let t2 = c.normalize();
        Some(Matrix3::from_columns(&[t1, t2, t1.cross(&t2)]))
    };
    let mb = frame(b1, b2)?;
    let mr = frame(r1, r2)?;
    let q = quat_from_dcm_bi(&(mb * mr.transpose()));
    q.coords.iter().all(|v| v.is_finite()).then_some(q)
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::attitude::{Euler321, attitude_error, dcm_bi, quat_from_euler};

    #[test]
    fn dcm_round_trip_in_the_shared_convention() {
        for e in [
            Euler321 { phi: 0.3, theta: -0.4, psi: 2.0 },
            Euler321 { phi: 3.0, theta: 0.1, psi: -3.0 },
            Euler321 { phi: 0.0, theta: 1.5, psi: 0.5 },
        ] {
            let q = quat_from_euler(&e);
            let back = quat_from_dcm_bi(&dcm_bi(&q));
            println!("{e:?}: round-trip error {:e} rad", attitude_error(&q, &back));
            assert!(attitude_error(&q, &back) < 1e-12);
            assert!(back.w >= 0.0);
        }
    }

    #[test]
    fn triad_recovers_the_attitude() {
        let q = quat_from_euler(&Euler321 { phi: 0.15, theta: -0.1, psi: 0.25 });
        let c = dcm_bi(&q);
        let (r1, r2) = (Vector3::new(0.98, 0.0, -0.17), Vector3::new(2.4e-5, -1.7e-6, 4.3e-5));
        let est = triad(&(c * r1), &(c * r2), &r1, &r2, 0.1).unwrap_or_else(|| panic!("TRIAD failed"));
        println!("TRIAD error {:e} rad", attitude_error(&q, &est));
        assert!(attitude_error(&q, &est) < 1e-12);
        assert!(triad(&r1, &r1, &r1, &r2, 0.1).is_none(), "parallel observations");
        assert!(triad(&(r1 * f64::NAN), &r2, &r1, &r2, 0.1).is_none(), "NaN observation");
    }

    #[test]
    fn sun_head_direction_inverts_the_angles() {
        let head = SunHead::new(&Vector3::new(0.9848, 0.0, -0.1736), &Vector3::y());
        let s = Vector3::new(0.95, 0.2, -0.25).normalize();
        let (alpha, z) = head.angles(&s);
        let back = head.direction(&alpha);
        println!("alpha = {alpha:?} rad, |s - s(alpha)| = {:e}", (back - s).norm());
        assert!(z > 0.0 && (back - s).norm() < 1e-14);
        assert!((head.axes[1] - head.boresight.cross(&head.axes[0])).norm() < 1e-15);
    }
}
