//! Right inverses of a 3×N actuator matrix `M` (torque = `M x`, N ≥ 3 actuators): the solution of
//! `M x = b` that the pseudo-inverse of Eq. 14 and the steering laws pick.
//!
//! One formula covers all of them, the weighted, damped minimum-norm solution
//!
//! ```text
//! x = W Mᵀ (M W Mᵀ + λ 1₃)⁻¹ b
//! ```
//!
//! `W = 1`, `λ = 0`: the Moore–Penrose pseudo-inverse `Mᵀ(M Mᵀ)⁻¹` of a full-row-rank `M` (the
//! `(·)†` of Eq. 14); `λ > 0`: the singularity-robust (damped least-squares) inverse of
//! Nakazawa / Bedrossian; `W ≠ 1`: the weighted minimum-norm solution of Schaub & Junkins' VSCMG
//! steering. Only a 3×3 symmetric system is solved, on the stack.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// Normalised determinant `det(G) / (tr G / 3)³ ∈ [0, 1]` (1: isotropic, 0: rank lost) below which
/// [`min_norm_solve_rank_safe`] starts damping. A numerical tolerance, not a tuning: 1e-6 is a
/// condition number of order 1e3 in the squared matrix, far from any healthy actuator geometry.
pub const RANK_LOSS_TOLERANCE: f64 = 1e-6;

/// Damping added at full rank loss, relative to `tr G / 3`: enough to keep `G + λ1` invertible
/// in double precision, small enough not to matter for the remaining directions.
pub const RANK_LOSS_DAMPING: f64 = 1e-6;

/// `x = W Mᵀ (M W Mᵀ + λ 1)⁻¹ b` with `W = diag(w)`. `None` when `M W Mᵀ + λ 1` is not positive
/// definite (rank lost with `λ = 0`, or non-finite entries): the caller decides what to command.
#[inline]
pub fn weighted_damped_solve<const N: usize>(
    m: &SMatrix<f64, 3, N>,
    w: &SVector<f64, N>,
    lambda: f64,
    b: &Vector3<f64>,
) -> Option<SVector<f64, N>> {
    let g = gram(m, w) + Matrix3::identity() * lambda;
    let chol = g.cholesky()?;
    let y = chol.solve(b);
    let x = SVector::<f64, N>::from_fn(|k, _| w[k] * m.column(k).dot(&y));
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// `M W Mᵀ` for `W = diag(w)`.
#[inline]
pub fn gram<const N: usize>(m: &SMatrix<f64, 3, N>, w: &SVector<f64, N>) -> Matrix3<f64> {
    let mut g = Matrix3::zeros();
    for k in 0..N {
        let c = m.column(k);
        g += c * c.transpose() * w[k];
    }
    g
}

/// Normalised determinant `det(G) / (tr G / 3)³` of a symmetric positive semi-definite `G`
/// (AM–GM puts it in [0, 1]); 0 for a zero matrix.
#[inline]
pub fn normalised_det(g: &Matrix3<f64>) -> f64 {
    let s = g.trace() / 3.0;
    if s > 0.0 && s.is_finite() { (g.determinant() / (s * s * s)).clamp(0.0, 1.0) } else { 0.0 }
}

/// Weighted minimum-norm solution `W Mᵀ (M W Mᵀ + λ 1)⁻¹ b`, damped only when `M W Mᵀ` loses
/// rank, as [`min_norm_solve_rank_safe`] (which is this with `W = 1`). `None` only for non-finite
/// input or an all-zero `M W Mᵀ`.
#[inline]
pub fn weighted_solve_rank_safe<const N: usize>(
    m: &SMatrix<f64, 3, N>,
    w: &SVector<f64, N>,
    b: &Vector3<f64>,
) -> Option<SVector<f64, N>> {
    let g = gram(m, w);
    let d = normalised_det(&g);
    let lambda = if d < RANK_LOSS_TOLERANCE {
        RANK_LOSS_DAMPING * g.trace() / 3.0 * (1.0 - d / RANK_LOSS_TOLERANCE)
    } else {
        0.0
    };
    weighted_damped_solve(m, w, lambda, b)
}

/// Minimum-norm solution of `M x = b` (`Mᵀ(M Mᵀ)⁻¹ b`, the pseudo-inverse of Eq. 14), damped only
/// when `M` loses rank: `λ = RANK_LOSS_DAMPING · (tr G / 3) · (1 − d / RANK_LOSS_TOLERANCE)` for a
/// normalised determinant `d` below the tolerance, zero otherwise (so a healthy `M` gets the exact
/// pseudo-inverse and the damping grows continuously as rank is lost). `None` only for non-finite
/// input or an all-zero `M`.
#[inline]
pub fn min_norm_solve_rank_safe<const N: usize>(m: &SMatrix<f64, 3, N>, b: &Vector3<f64>) -> Option<SVector<f64, N>> {
    weighted_solve_rank_safe(m, &SVector::<f64, N>::repeat(1.0), b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3x4, Vector4};

    fn pyramid_like() -> Matrix3x4<f64> {
        Matrix3x4::new(0.8, 0.0, -0.8, 0.0, 0.0, 0.8, 0.0, -0.8, 0.6, 0.6, 0.6, 0.6)
    }

    #[test]
    fn pseudo_inverse_is_exact_and_minimum_norm() {
        let m = pyramid_like();
        let b = Vector3::new(0.1, -0.2, 0.3);
        let x = min_norm_solve_rank_safe(&m, &b).unwrap();
        let residual = (m * x - b).norm();
        // Any other solution differs by a null-space vector and is longer.
        let e1 = Vector4::x();
        let null = e1 - min_norm_solve_rank_safe(&m, &(m * e1)).unwrap();
        println!("pinv residual {residual:e}, |x| {:.6}, null-space check |M n| = {:e}", x.norm(), (m * null).norm());
        assert!(residual < 1e-14);
        assert!((m * null).norm() < 1e-14 && null.norm() > 0.1);
        assert!(x.dot(&null).abs() < 1e-14, "pseudo-inverse solution must be orthogonal to the null space");
        assert!((x + null * 0.1).norm() > x.norm());
    }

    #[test]
    fn rank_loss_is_damped_not_divided_by_zero() {
        // All columns in the x-y plane: no z torque possible.
        let m = Matrix3x4::new(1.0, 0.0, -1.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0);
        let b = Vector3::new(0.1, 0.0, 0.1);
        assert!(weighted_damped_solve(&m, &Vector4::repeat(1.0), 0.0, &b).is_none());
        let x = min_norm_solve_rank_safe(&m, &b).unwrap();
        let r = m * x - b;
        println!("rank-2 M: x = {:?}, residual {:?}", x.as_slice(), r.as_slice());
        assert!(x.iter().all(|v| v.is_finite()) && x.norm() < 1.0);
        // The reachable part (x) is delivered, the unreachable part (z) is not.
        assert!(r.x.abs() < 1e-6 && (r.z + 0.1).abs() < 1e-12);
        assert!(min_norm_solve_rank_safe(&Matrix3x4::zeros(), &b).is_none());
    }
}
