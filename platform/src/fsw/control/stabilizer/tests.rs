use super::*;
use crate::fsw::control::ControlConfig;
use crate::fsw::control::steering::actuator_axes;
use crate::fsw::nominal::UnitGeometry;
use crate::sim::config::RigConfig;
use crate::sim::model::eom::{Drive, RigidState};
use crate::sim::model::integrator::{OdeState, rk4};
use nalgebra::{Matrix3, Unit, UnitQuaternion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shared::attitude::{Euler321, dcm_bi, quat_from_euler, quat_rate};
use shared::units::{DEG_TO_RAD, RPM_TO_RAD_S};
use std::f64::consts::FRAC_PI_2;

/// The sim's units as the flight software's geometry (the steering laws take [`UnitGeometry`]).
fn geometry(units: &[crate::sim::model::cluster::Unit; N_UNITS]) -> [UnitGeometry; N_UNITS] {
    units.map(|u| UnitGeometry {
        gimbal_axis: u.gimbal_axis,
        spin_axis_0: u.spin_axis_0,
        transverse_axis_0: u.transverse_axis_0,
        wheel_spin: u.wheel_spin,
    })
}

/// The paper's control period (200 Hz), the step of the RK4 loops below.
const DT: f64 = 0.005;

fn gains() -> GainSet {
    ControlConfig::default_control().stabilizer
}

fn rotation(axis: Vector3<f64>, angle_deg: f64) -> Quaternion<f64> {
    *UnitQuaternion::from_axis_angle(&Unit::new_normalize(axis), angle_deg * DEG_TO_RAD).quaternion()
}

fn angle_deg(alpha: &Quaternion<f64>) -> f64 {
    2.0 * alpha.imag().norm().atan2(alpha.w.abs()) / DEG_TO_RAD
}

#[test]
fn paper_gains_validate_and_violations_are_refused_with_the_reason() {
    let g = gains();
    println!("fragment gains: G_p = {:?} N m, G_r = {:?} N m s/rad, gamma = {} N m", g.gp, g.gr, g.gamma);
    assert_eq!(g.gp, [6.3, 6.3, 7.2], "paper values");
    assert_eq!(g.gr, [5.0, 5.0, 8.0], "paper values");
    assert_eq!(g.gamma, 5.0, "paper value");
    validate_gains(&g).unwrap();
    type Spoil = fn(&mut GainSet);
    let bad: [(&str, &[&str], Spoil); 5] = [
        ("gp_nm[2]", &["10.5", "2 * gamma_nm = 10", "lambda_max"], |g| g.gp[2] = 10.5),
        ("gp_nm[0]", &["-1", "positive definite"], |g| g.gp[0] = -1.0),
        ("gr_nm_s_per_rad[1]", &["0", "positive definite"], |g| g.gr[1] = 0.0),
        ("gamma_nm", &["NaN"], |g| g.gamma = f64::NAN),
        ("gp_nm[1]", &["NaN"], |g| g.gp[1] = f64::NAN),
    ];
    for (key, words, spoil) in bad {
        let mut g2 = g;
        spoil(&mut g2);
        let err = validate_gains(&g2).unwrap_err().to_string();
        println!("{key}: {err}");
        assert!(err.contains(key), "error for {key} does not name it: {err}");
        for w in words {
            assert!(err.contains(w), "error for {key} does not say {w:?}: {err}");
        }
    }
    // On the bound is allowed (Eq. 11: lambda_max <= 2 gamma).
    let mut edge = g;
    edge.gp[2] = 10.0;
    validate_gains(&edge).unwrap();
}

#[test]
fn eq11_is_zero_on_target_opposes_errors_and_ignores_the_quaternion_sign() {
    let g = gains();
    let id = Quaternion::identity();
    assert_eq!(control_torque(&g, &id, &Vector3::zeros()), Vector3::zeros());
    let w = Vector3::new(0.01, -0.02, 0.03);
    let u_rate = control_torque(&g, &id, &w);
    assert!((u_rate - Vector3::new(-0.05, 0.1, -0.24)).norm() < 1e-15, "pure rate: -G_r w, got {u_rate:?}");
    for axis in [Vector3::x(), Vector3::y(), Vector3::z(), Vector3::new(1.0, -2.0, 0.5).normalize()] {
        let a = rotation(axis, 10.0);
        let u = control_torque(&g, &a, &Vector3::zeros());
        let u_neg = control_torque(&g, &(-a), &Vector3::zeros());
        println!("10 deg about {:?}: u = {:?} N m", axis.as_slice(), u.as_slice());
        assert!(u.dot(&axis) < 0.0, "torque must oppose the error");
        assert!((u - u_neg).norm() < 1e-15, "alpha and -alpha are the same attitude");
    }
    // A 350 deg rotation is a -10 deg one: the short way.
    let long = rotation(Vector3::x(), 350.0);
    let u = control_torque(&g, &long, &Vector3::zeros());
    assert!(u.x > 0.0, "short way: push back through 360, got {u:?}");
}

#[test]
fn bad_inputs_give_a_finite_torque() {
    let g = gains();
    let w = Vector3::new(0.01, 0.0, 0.0);
    let nan_q = Quaternion::new(f64::NAN, 0.0, 0.0, 0.0);
    assert_eq!(control_torque(&g, &nan_q, &w), -Vector3::new(0.05, 0.0, 0.0), "rate damping kept");
    assert_eq!(control_torque(&g, &Quaternion::new(0.0, 0.0, 0.0, 0.0), &w), -Vector3::new(0.05, 0.0, 0.0));
    assert_eq!(
        control_torque(&g, &rotation(Vector3::x(), 5.0), &Vector3::new(f64::INFINITY, 0.0, 0.0)),
        Vector3::zeros()
    );
    let rig = RigConfig::default_rig();
    let (a_s, _) = actuator_axes(&geometry(rig.cluster().units()), &[FRAC_PI_2; N_UNITS]);
    let cmd = wheel_accel_command(&g, &rotation(Vector3::x(), 5.0), &w, &a_s, &[4.2e-3; 4], &[f64::NAN, 0.0, 0.0, 0.0]);
    println!("Eq. 14 with a NaN wheel speed: {cmd:?}");
    assert!(cmd.iter().all(|v| v.is_finite()) && cmd.iter().any(|v| *v != 0.0));
    let cmd = wheel_accel_command(&g, &rotation(Vector3::x(), 5.0), &w, &a_s, &[f64::NAN; 4], &[0.0; 4]);
    assert_eq!(cmd, [0.0; 4]);
}

#[test]
fn attitude_error_is_the_rotation_from_target_to_body() {
    let q_b = quat_from_euler(&Euler321 { phi: 0.2, theta: -0.1, psi: 1.0 });
    let q_t = quat_from_euler(&Euler321 { phi: 0.0, theta: 0.05, psi: 0.7 });
    let a = attitude_error(&q_b, &q_t);
    let r_bt = dcm_bi(&q_b) * dcm_bi(&q_t).transpose();
    let d = (dcm_bi(&a) - r_bt).norm();
    println!("|R(alpha) - R_BI R_TI^T| = {d:e}, alpha = {a:?}");
    assert!(d < 1e-14);
    assert!(a.w >= 0.0 && (a.norm() - 1.0).abs() < 1e-15);
    assert!(angle_deg(&attitude_error(&q_b, &q_b)) < 1e-12);
    assert_eq!(attitude_error(&q_b, &(-q_t)), a, "target sign does not matter");
    // Kinematics: with a fixed target the error moves like the body, alpha' = 1/2 alpha (x) (0, w).
    let w = Vector3::new(0.03, -0.01, 0.02);
    let h = 1e-6;
    let q_b1 = (q_b + quat_rate(&q_b, &w) * h).normalize();
    let num = (attitude_error(&q_b1, &q_t) - a) / h;
    let err = (num - quat_rate(&a, &w)).norm();
    println!("error kinematics residual {err:e}");
    assert!(err < 1e-6);
}

/// `V̇ = ωᵀJω̇ + ∂W/∂α · α̇` along Eq. 10–11 with this project's kinematics (`quat_rate`), which
/// the Lyapunov proof needs equal to `−ωᵀG_rω`. Also shows that the paper's printed `ᾱ×` sign
/// does not give it (module doc).
#[test]
fn lyapunov_derivative_is_minus_rate_damping() {
    let g = gains();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut worst = 0.0_f64;
    let mut worst_printed_sign = 0.0_f64;
    for _ in 0..1000 {
        let q = Quaternion::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let a = short_way(&q).unwrap();
        let w = Vector3::new(rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3));
        let ad = quat_rate(&a, &w);
        let gp = Vector3::from(g.gp);
        // dW/dt = abar^T G_p abar' - gamma (1 - a4) a4'
        let w_dot = a.imag().dot(&gp.component_mul(&ad.imag())) - g.gamma * (1.0 - a.w) * ad.w;
        // omega^T J omega' = omega^T (u - w x Jw) = omega^T u for any J.
        let u = control_torque(&g, &a, &w);
        let v_dot = w.dot(&u) + w_dot;
        let target = -w.dot(&Vector3::from(g.gr).component_mul(&w));
        worst = worst.max((v_dot - target).abs());
        // The paper's print: (abar x + a4) G_p abar.
        let gpa = gp.component_mul(&a.imag());
        let u_print = -0.5 * (gpa * a.w + a.imag().cross(&gpa) + a.imag() * (g.gamma * (1.0 - a.w)))
            - Vector3::from(g.gr).component_mul(&w);
        worst_printed_sign = worst_printed_sign.max((w.dot(&u_print) + w_dot - target).abs());
    }
    println!("max |V' + w^T G_r w| over 1000 states: this law {worst:e}, paper's printed sign {worst_printed_sign:e}");
    assert!(worst < 1e-14);
    assert!(worst_printed_sign > 1e-3, "with G_p non-scalar the sign matters");
}

#[derive(Clone, Copy)]
struct Body {
    q: Quaternion<f64>,
    w: Vector3<f64>,
}

impl OdeState for Body {
    fn add_scaled(&self, d: &Self, h: f64) -> Self {
        Body { q: self.q + d.q * h, w: self.w + d.w * h }
    }
}

/// Eq. 10 with Eq. 11 sampled at 200 Hz (torque held over each 5 ms RK4 step). Returns the error
/// angle [deg] each second, the peak torque norm and the final rate.
fn rigid_closed_loop(
    g: &GainSet,
    j: &Matrix3<f64>,
    b0: Body,
    q_t: &Quaternion<f64>,
    t_end: f64,
) -> (Vec<f64>, f64, f64) {
    let j_inv = j.try_inverse().unwrap();
    let mut x = b0;
    let mut per_second = vec![angle_deg(&attitude_error(&x.q, q_t))];
    let mut peak = 0.0_f64;
    let n = (t_end / DT).round() as usize;
    let per_s = (1.0 / DT).round() as usize;
    for i in 1..=n {
        let u = control_torque(g, &attitude_error(&x.q, q_t), &x.w);
        peak = peak.max(u.norm());
        x = rk4(&x, DT, |s| Body { q: quat_rate(&s.q, &s.w), w: j_inv * (u - s.w.cross(&(j * s.w))) });
        x.q = x.q.normalize();
        if i % per_s == 0 {
            per_second.push(angle_deg(&attitude_error(&x.q, q_t)));
        }
    }
    (per_second, peak, x.w.norm())
}

#[test]
fn closed_loop_rigid_body_converges_from_10_and_20_deg() {
    let g = gains();
    let j = RigConfig::default_rig().platform_inertia();
    let cases = [
        (
            "10 deg tilt about x+y, level target",
            rotation(Vector3::new(1.0, 1.0, 0.0), 10.0),
            Quaternion::identity(),
            Vector3::zeros(),
        ),
        (
            "20 deg tilt about x-0.5y + yaw rate, level target",
            rotation(Vector3::new(1.0, -0.5, 0.0), 20.0),
            Quaternion::identity(),
            Vector3::new(0.0, 0.0, 0.05),
        ),
        (
            "20 deg roll, target yawed 30 deg",
            rotation(Vector3::x(), 20.0),
            rotation(Vector3::z(), 30.0),
            Vector3::new(0.01, -0.01, 0.0),
        ),
    ];
    for (name, q0, q_t, w0) in cases {
        let (trace, peak, w_end) = rigid_closed_loop(&g, &j, Body { q: q0, w: w0 }, &q_t, 60.0);
        println!(
            "{name}: error {:.2} deg at 0 s, {:.3} at 10 s, {:.4} at 20 s, {:.2e} at 40 s, {:.2e} at 60 s; peak |u| {peak:.3} N m, final |w| {w_end:.1e} rad/s",
            trace[0], trace[10], trace[20], trace[40], trace[60]
        );
        assert!(trace[0] > 9.9);
        assert!(trace[20] < 0.1 * trace[0], "not converging: {:.3} deg at 20 s", trace[20]);
        assert!(trace[60] < 1e-3, "not converged: {:.2e} deg at 60 s", trace[60]);
        assert!(w_end < 1e-5);
    }
}

/// Eq. 14 turned back through Eq. 13: `J ω̇ + ω×Jω = −A_s I_ws Ω̇_c − ω × A_s I_ws Ω` must be Eq. 11's `u`.
#[test]
fn eq14_reproduces_the_eq11_torque_through_eq13() {
    let g = gains();
    let rig = RigConfig::default_rig();
    let units = geometry(rig.cluster().units());
    let i_ws = units.map(|u| u.wheel_spin);
    let (a_s, _) = actuator_axes(&units, &[FRAC_PI_2; N_UNITS]);
    let mut m = a_s;
    for k in 0..N_UNITS {
        m.column_mut(k).scale_mut(i_ws[k]);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut worst = 0.0_f64;
    for _ in 0..200 {
        let alpha = rotation(
            Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)),
            rng.random_range(0.0..30.0),
        );
        let w = Vector3::new(rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1));
        let speed: [f64; 4] = std::array::from_fn(|_| rng.random_range(-4000.0..4000.0) * RPM_TO_RAD_S);
        let od = wheel_accel_command(&g, &alpha, &w, &a_s, &i_ws, &speed);
        let torque = -(m * Vector4::from(od)) - w.cross(&(m * Vector4::from(speed)));
        let u = control_torque(&g, &alpha, &w);
        worst = worst.max((torque - u).norm() / u.norm().max(1e-3));
    }
    println!("max relative |Eq.13(Eq.14) - Eq.11| over 200 states: {worst:e}");
    assert!(worst < 1e-12);
}

/// Eq. 14 on the full plant's equations of motion (Eq. 1 with the gimbals locked at 90 deg, RW mode
/// Eq. 4 without gravity), each wheel torque `I_ws Ω̇_c` limited to the 283 mN m peak with the
/// direction kept: the J-free law still brings a 10 deg and a 20 deg tilt to level.
#[test]
fn eq14_closed_loop_on_the_rw_plant_levels_the_platform() {
    let g = gains();
    let rig = RigConfig::default_rig();
    let cluster = rig.cluster();
    let units = geometry(cluster.units());
    let i_ws = units.map(|u| u.wheel_spin);
    let gamma = [FRAC_PI_2; N_UNITS];
    let (a_s, _) = actuator_axes(&units, &gamma);
    let max_torque = rig.wheel_drive.max_torque_nm;
    for (tilt, axis) in [(10.0, Vector3::new(1.0, 0.3, 0.0)), (20.0, Vector3::new(-0.4, 1.0, 0.0))] {
        let mut x = RigidState::at_rest();
        x.q = rotation(axis, tilt);
        x.gamma = gamma;
        x.wheel_speed = [1500.0 * RPM_TO_RAD_S; N_UNITS];
        let mut peak_sat = 0.0_f64;
        let mut trace = vec![];
        for i in 0..(90.0 / DT) as usize {
            let alpha = attitude_error(&x.q, &Quaternion::identity());
            if i % 2000 == 0 {
                trace.push(angle_deg(&alpha));
            }
            let od = wheel_accel_command(&g, &alpha, &x.omega, &a_s, &i_ws, &x.wheel_speed);
            let mut u_s: [f64; 4] = std::array::from_fn(|k| i_ws[k] * od[k]);
            let biggest = u_s.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            peak_sat = peak_sat.max(biggest / max_torque);
            if biggest > max_torque {
                u_s = u_s.map(|v| v * max_torque / biggest);
            }
            let drive = Drive { u_s, gimbal_locked: [true; N_UNITS], ..Drive::default() };
            x = rk4(&x, DT, |s| cluster.derivative(s, &drive));
            x.q = x.q.normalize();
        }
        let end = angle_deg(&attitude_error(&x.q, &Quaternion::identity()));
        println!(
            "RW plant from {tilt} deg: error every 10 s {:?} deg, final {end:.2e} deg, |w| {:.1e}; largest wheel torque demand {peak_sat:.2}x the 283 mN m limit (scaled down above 1)",
            trace.iter().map(|v| (v * 1e3).round() / 1e3).collect::<Vec<_>>(),
            x.omega.norm()
        );
        assert!(end < 0.01, "not levelled: {end} deg");
        assert!(x.omega.norm() < 1e-4);
    }
}
