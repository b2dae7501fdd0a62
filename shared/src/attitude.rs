//! Attitude math shared by the platform and the ground station.
//!
//! Convention (DESIGN.md): the attitude quaternion is scalar first and is the Euler-parameter
//! vector of the direction cosine matrix `R^{BI}` that maps inertial components into body
//! components (paper Eq. 5, 12). Inertial Z points down. Euler angles are the paper's 3-2-1
//! sequence (ψ about Z, then θ about y', then φ about x'').

use nalgebra::{Matrix3, Quaternion, Vector3};

/// Skew-symmetric matrix `[x×]` of the paper's notation section.
pub fn skew(x: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -x.z, x.y, x.z, 0.0, -x.x, -x.y, x.x, 0.0)
}

/// 3-2-1 Euler angles (φ roll, θ pitch, ψ yaw) in radians.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Euler321 {
    pub phi: f64,
    pub theta: f64,
    pub psi: f64,
}

/// Direction cosine matrix `R^{BI}` from the Euler parameters (the DCM whose Eq. 5 form is in
/// Euler angles). `v_B = R^{BI} v_I`.
pub fn dcm_bi(q: &Quaternion<f64>) -> Matrix3<f64> {
    let (b0, b1, b2, b3) = (q.w, q.i, q.j, q.k);
    Matrix3::new(
        b0 * b0 + b1 * b1 - b2 * b2 - b3 * b3,
        2.0 * (b1 * b2 + b0 * b3),
        2.0 * (b1 * b3 - b0 * b2),
        2.0 * (b1 * b2 - b0 * b3),
        b0 * b0 - b1 * b1 + b2 * b2 - b3 * b3,
        2.0 * (b2 * b3 + b0 * b1),
        2.0 * (b1 * b3 + b0 * b2),
        2.0 * (b2 * b3 - b0 * b1),
        b0 * b0 - b1 * b1 - b2 * b2 + b3 * b3,
    )
}

/// Paper Eq. 5: `R^{BI}` written directly in the 3-2-1 Euler angles.
pub fn dcm_bi_from_euler(e: &Euler321) -> Matrix3<f64> {
    let (sf, cf) = e.phi.sin_cos();
    let (st, ct) = e.theta.sin_cos();
    let (sp, cp) = e.psi.sin_cos();
    Matrix3::new(
        ct * cp,
        ct * sp,
        -st,
        sf * st * cp - cf * sp,
        sf * st * sp + cf * cp,
        sf * ct,
        cf * st * cp + sf * sp,
        cf * st * sp - sf * cp,
        cf * ct,
    )
}

/// Paper Eq. 15: Euler angles → Euler parameters (scalar first: α4, α1, α2, α3).
pub fn quat_from_euler(e: &Euler321) -> Quaternion<f64> {
    let (sf, cf) = (0.5 * e.phi).sin_cos();
    let (st, ct) = (0.5 * e.theta).sin_cos();
    let (sp, cp) = (0.5 * e.psi).sin_cos();
    Quaternion::new(
        cf * ct * cp + sf * st * sp,
        sf * ct * cp - cf * st * sp,
        cf * st * cp + sf * ct * sp,
        cf * ct * sp - sf * st * cp,
    )
}

/// Inverse of Eq. 5: the 3-2-1 angles read off `R^{BI}` (θ clamped at ±90° for robustness).
pub fn euler_from_quat(q: &Quaternion<f64>) -> Euler321 {
    let r = dcm_bi(q);
    Euler321 {
        phi: r[(1, 2)].atan2(r[(2, 2)]),
        theta: (-r[(0, 2)]).clamp(-1.0, 1.0).asin(),
        psi: r[(0, 1)].atan2(r[(0, 0)]),
    }
}

/// Paper Eq. 8: the inertial vertical (Z down) in body components, `{K}_B`, from the Euler
/// parameters. Equal to the third column of `R^{BI}`.
pub fn k_body(q: &Quaternion<f64>) -> Vector3<f64> {
    let (b0, b1, b2, b3) = (q.w, q.i, q.j, q.k);
    Vector3::new(2.0 * (b1 * b3 - b0 * b2), 2.0 * (b2 * b3 + b0 * b1), b0 * b0 - b1 * b1 - b2 * b2 + b3 * b3)
}

/// Paper Eq. 8 written in Euler angles.
pub fn k_body_from_euler(e: &Euler321) -> Vector3<f64> {
    Vector3::new(-e.theta.sin(), e.phi.sin() * e.theta.cos(), e.phi.cos() * e.theta.cos())
}

/// Euler-parameter kinematics: `q̇ = ½ q ⊗ (0, ω)` for the body rate ω in body components.
/// Equivalent to Eq. 6 for the Euler angles, without its singularity at θ = ±90°.
pub fn quat_rate(q: &Quaternion<f64>, omega: &Vector3<f64>) -> Quaternion<f64> {
    let w = Quaternion::new(0.0, omega.x, omega.y, omega.z);
    (q * w) * 0.5
}

/// Paper Eq. 6: Euler-angle rates from the body rates (p, q, r).
pub fn euler_rates(e: &Euler321, omega: &Vector3<f64>) -> Vector3<f64> {
    let (sf, cf) = e.phi.sin_cos();
    let (tt, ct) = (e.theta.tan(), e.theta.cos());
    Vector3::new(
        omega.x + sf * tt * omega.y + cf * tt * omega.z,
        cf * omega.y - sf * omega.z,
        (sf * omega.y + cf * omega.z) / ct,
    )
}

/// Rotation angle (rad) between two attitudes, independent of the quaternions' signs.
pub fn attitude_error(a: &Quaternion<f64>, b: &Quaternion<f64>) -> f64 {
    let d = a.conjugate() * b;
    let v = Vector3::new(d.i, d.j, d.k).norm();
    2.0 * v.atan2(d.w.abs())
}

/// Tilt of the body z axis from the inertial vertical (rad): what the air bearing's ±30° stops
/// limit.
pub fn tilt(q: &Quaternion<f64>) -> f64 {
    k_body(q).z.clamp(-1.0, 1.0).acos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq5_and_eq15_agree() {
        let e = Euler321 { phi: 0.3, theta: -0.4, psi: 2.0 };
        let q = quat_from_euler(&e);
        let d = dcm_bi(&q) - dcm_bi_from_euler(&e);
        println!("|Eq.5 - DCM(Eq.15)| = {:e}", d.norm());
        assert!(d.norm() < 1e-14);
        let back = euler_from_quat(&q);
        assert!((back.phi - e.phi).abs() < 1e-12);
        assert!((back.theta - e.theta).abs() < 1e-12);
        assert!((back.psi - e.psi).abs() < 1e-12);
        assert!((k_body(&q) - k_body_from_euler(&e)).norm() < 1e-14);
    }

    #[test]
    fn quaternion_rate_matches_eq6() {
        let e = Euler321 { phi: 0.2, theta: 0.1, psi: -0.5 };
        let w = Vector3::new(0.01, -0.02, 0.03);
        let h = 1e-6;
        let q0 = quat_from_euler(&e);
        let q1 = q0 + quat_rate(&q0, &w) * h;
        let e1 = euler_from_quat(&q1.normalize());
        let num = Vector3::new(e1.phi - e.phi, e1.theta - e.theta, e1.psi - e.psi) / h;
        let ana = euler_rates(&e, &w);
        println!("Eq.6 vs quaternion kinematics: {:e}", (num - ana).norm());
        assert!((num - ana).norm() < 1e-6);
    }
}
