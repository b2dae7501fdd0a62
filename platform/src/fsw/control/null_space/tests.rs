use super::*;
use crate::sim::config::RigConfig;

/// The sim's units as the flight software's geometry (the steering laws take [`UnitGeometry`]).
fn geometry(units: &[crate::sim::model::cluster::Unit; N_UNITS]) -> [UnitGeometry; N_UNITS] {
    units.map(|u| UnitGeometry {
        gimbal_axis: u.gimbal_axis,
        spin_axis_0: u.spin_axis_0,
        transverse_axis_0: u.transverse_axis_0,
        wheel_spin: u.wheel_spin,
    })
}

#[test]
fn the_null_vector_is_a_unit_vector_the_momentum_matrix_sends_to_zero() {
    let rig = RigConfig::default_rig();
    let units = geometry(rig.cluster().units());
    let i_ws = units.map(|u| u.wheel_spin);
    for gamma_deg in [-60.0f64, 0.0, 30.0, 90.0] {
        let m = spin_momentum_matrix(&units, &i_ws, &[gamma_deg.to_radians(); N_UNITS]);
        let n = null_vector(&m);
        let residual = (m * n).norm() / m.norm();
        println!("gamma {gamma_deg:5.1} deg: n = {:?}, |M n| / |M| = {residual:.2e}", n.as_slice());
        assert!((n.norm() - 1.0).abs() < 1e-12, "unit length");
        assert!(residual < 1e-12, "in the null space");
        assert!(n[n.iamax()] > 0.0, "largest component positive (the sign convention)");
    }
}
