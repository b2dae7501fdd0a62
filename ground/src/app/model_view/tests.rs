use super::*;
use shared::attitude::{Euler321, dcm_bi, euler_from_quat, quat_from_euler};

fn q_of(phi_deg: f64, theta_deg: f64, psi_deg: f64) -> [f64; 4] {
    let q = quat_from_euler(&Euler321 {
        phi: phi_deg.to_radians(),
        theta: theta_deg.to_radians(),
        psi: psi_deg.to_radians(),
    });
    [q.w, q.i, q.j, q.k]
}

fn euler_deg(q: [f64; 4]) -> [f64; 3] {
    let e = euler_from_quat(&nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]));
    [e.phi.to_degrees(), e.theta.to_degrees(), e.psi.to_degrees()]
}

/// With no magnification the ghost is the model's attitude; magnified, the difference grows by
/// the gain; with the model equal to the measurement, the ghost is the shown attitude.
#[test]
fn the_ghost_turns_by_the_model_error_times_the_gain() {
    let meas = [2.0f64.to_radians(), -1.0f64.to_radians(), 10.0f64.to_radians()];
    let shown = q_of(2.0, -1.0, 10.0);
    let pred = q_of(2.3, -1.0, 10.0);
    let g1 = ghost_attitude(shown, meas, pred, 1.0).expect("ghost");
    let c = dcm_bi(&nalgebra::Quaternion::new(g1[0], g1[1], g1[2], g1[3]))
        - dcm_bi(&nalgebra::Quaternion::new(pred[0], pred[1], pred[2], pred[3]));
    println!("gain 1: ghost {:?} deg, model (2.3, -1, 10) deg; DCM difference {:.1e}", euler_deg(g1), c.norm());
    assert!(c.norm() < 1e-12);
    let g10 = euler_deg(ghost_attitude(shown, meas, pred, 10.0).expect("ghost"));
    println!("gain 10: ghost {g10:?} deg");
    assert!((g10[0] - 5.0).abs() < 0.02 && (g10[1] + 1.0).abs() < 0.05 && (g10[2] - 10.0).abs() < 0.05);
    let same = euler_deg(ghost_attitude(shown, meas, shown, 10.0).expect("ghost"));
    assert!((same[0] - 2.0).abs() < 1e-9 && (same[2] - 10.0).abs() < 1e-9);
    assert_eq!(ghost_attitude(shown, meas, [0.0; 4], 10.0), None, "a zero quaternion draws no ghost");
}
