//! The null space of the wheels' momentum matrix `A_s I_ws` (3×4): wheel accelerations along
//! its null vector change no momentum, so they put no torque on the platform. RW mode biases the
//! wheel speeds along it (DESIGN: the null-space bias) and the sequencer spins the wheels up and
//! down along it.

use super::steering::actuator_axes;
use crate::fsw::nominal::UnitGeometry;
use nalgebra::{Matrix3x4, Vector4};
use shared::rig::N_UNITS;

/// Unit null vector of `M` (3×4, rank 3): the generalised cross product of its rows, sign fixed
/// so that its largest component is positive. Wheel accelerations along it make no torque.
pub fn null_vector(m: &Matrix3x4<f64>) -> Vector4<f64> {
    let minor = |skip: usize| {
        // The three columns other than `skip` (no allocation: this runs every tick).
        let cols: [usize; 3] = std::array::from_fn(|c| if c < skip { c } else { c + 1 });
        nalgebra::Matrix3::from_fn(|r, c| m[(r, cols[c])]).determinant()
    };
    let n = Vector4::new(minor(0), -minor(1), minor(2), -minor(3));
    let n = n / n.norm();
    if n[n.iamax()] < 0.0 { -n } else { n }
}

/// `A_s I_ws` at the gimbal angles `gamma`: the wheels' momentum per unit speed (columns).
pub fn spin_momentum_matrix(
    units: &[UnitGeometry; N_UNITS],
    i_ws: &[f64; N_UNITS],
    gamma: &[f64; N_UNITS],
) -> Matrix3x4<f64> {
    let (mut mm, _) = actuator_axes(units, gamma);
    for k in 0..N_UNITS {
        mm.column_mut(k).scale_mut(i_ws[k]);
    }
    mm
}

#[cfg(test)]
mod tests;
