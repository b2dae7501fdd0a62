use super::*;
use crate::fsw::control::ControlConfig;
use crate::sim::config::RigConfig;
use crate::sim::model::eom::{Drive, RigidState};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shared::units::RPM_TO_RAD_S;
use std::f64::consts::FRAC_PI_2;

fn cfg() -> SteeringConfig {
    ControlConfig::default_control().steering
}

fn units() -> [UnitGeometry; N_UNITS] {
    geometry(RigConfig::default_rig().cluster().units())
}

/// The sim's units as the flight software's geometry (the steering laws take [`UnitGeometry`]).
fn geometry(units: &[crate::sim::model::cluster::Unit; N_UNITS]) -> [UnitGeometry; N_UNITS] {
    units.map(|u| UnitGeometry {
        gimbal_axis: u.gimbal_axis,
        spin_axis_0: u.spin_axis_0,
        transverse_axis_0: u.transverse_axis_0,
        wheel_spin: u.wheel_spin,
    })
}

fn i_ws() -> [f64; N_UNITS] {
    units().map(|u| u.wheel_spin)
}

/// Table 2's CMG operating speed.
const SPEED: f64 = 3000.0 * RPM_TO_RAD_S;

/// An internal singularity of the rig's cluster (assets/iacs.toml: gimbal axes in the platform's
/// plane), inside the ±100° gimbal travel: units 1 and 3 at γ = atan √2 = 54.74° have their output
/// axes vertical, and units 2 and 4 never torque about x, so the gimbals cannot make any torque
/// about x.
const SINGULAR: [f64; N_UNITS] = [0.955_316_618_124_509_3, 0.0, 0.955_316_618_124_509_3, 0.0];

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::from(a)
}

/// `D γ̇ + E Ω̇` for the commands (the torque on the platform, module doc).
fn delivered(
    a_s: &Matrix3x4<f64>,
    a_t: &Matrix3x4<f64>,
    gd: &[f64; 4],
    od: &[f64; 4],
    speed: &[f64; 4],
) -> Vector3<f64> {
    let iw = i_ws();
    let (d, _) = cmg_output_matrix(a_t, &iw, speed);
    let mut tau = d * Vector4::from(*gd);
    for k in 0..N_UNITS {
        tau -= a_s.column(k) * (iw[k] * od[k]);
    }
    tau
}

#[test]
fn fragment_validates_and_bad_values_are_named() {
    let c = cfg();
    c.validate().unwrap();
    assert_eq!(c.max_gimbal_rate_deg_s, 22.0, "Table 1 gimbal rate range");
    type Spoil = fn(&mut SteeringConfig);
    let bad: [(&str, Spoil); 4] = [
        ("max_gimbal_rate_deg_s", |c| c.max_gimbal_rate_deg_s = 0.0),
        ("sr_lambda0", |c| c.sr_lambda0 = f64::NAN),
        ("vscmg_mu", |c| c.vscmg_mu = -1.0),
        ("vscmg_wheel_weight0", |c| c.vscmg_wheel_weight0 = f64::INFINITY),
    ];
    for (key, spoil) in bad {
        let mut c2 = c;
        spoil(&mut c2);
        let err = c2.validate().unwrap_err().to_string();
        println!("{key}: {err}");
        assert!(err.contains(&format!("steering.{key}")), "{err}");
    }
}

/// The signs of `D` and `E` against the plant: at ω = 0 Eq. 1 reads `J ω̇ = −A_t I_ws [Ω]ᵈ γ̇ −
/// A_s I_ws Ω̇ − A_g I_cg γ̈`; with the gimbals locked (γ̈ = 0) and any wheel torques, the plant's
/// `J(γ) ω̇` must equal `D γ̇ + E Ω̇` with its own Ω̇.
#[test]
fn d_and_e_have_the_signs_of_the_plant_eq1() {
    let cluster = RigConfig::default_rig().cluster();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut worst = 0.0_f64;
    for _ in 0..50 {
        let mut x = RigidState::at_rest();
        x.gamma = std::array::from_fn(|_| rng.random_range(-1.5..1.5));
        x.gamma_dot = std::array::from_fn(|_| rng.random_range(-0.3..0.3));
        x.wheel_speed = std::array::from_fn(|_| rng.random_range(-400.0..400.0));
        let drive = Drive {
            u_s: std::array::from_fn(|_| rng.random_range(-0.2..0.2)),
            gimbal_locked: [true; N_UNITS],
            ..Drive::default()
        };
        let acc = cluster.accelerations(&x, &drive);
        let (a_s, a_t) = actuator_axes(&geometry(cluster.units()), &x.gamma);
        let plant = cluster.inertia(&x.gamma) * acc.omega_dot;
        let model = delivered(&a_s, &a_t, &x.gamma_dot, &acc.wheel_accel, &x.wheel_speed);
        worst = worst.max((plant - model).norm() / plant.norm());
    }
    println!("max relative |J w' (plant) - (D g' + E W')| = {worst:e}");
    assert!(worst < 1e-12);
}

#[test]
fn rw_torques_deliver_the_demand_on_the_plant() {
    let cluster = RigConfig::default_rig().cluster();
    let gamma = [FRAC_PI_2; N_UNITS];
    let (a_s, _) = actuator_axes(&geometry(cluster.units()), &gamma);
    let tau = Vector3::new(0.05, -0.1, 0.08);
    let u = rw_wheel_torques(&tau, &a_s);
    let residual = (-(a_s * Vector4::from(u)) - tau).norm();
    // Plant, RW mode at rest: (J - sum I_ws s s^T) w' = -A_s u_s (the wheels' own reaction).
    let mut x = RigidState::at_rest();
    x.gamma = gamma;
    let acc = cluster.accelerations(&x, &Drive { u_s: u, gimbal_locked: [true; N_UNITS], ..Drive::default() });
    let mut m = cluster.inertia(&gamma);
    for (k, unit) in cluster.units().iter().enumerate() {
        m -= a_s.column(k) * a_s.column(k).transpose() * unit.wheel_spin;
    }
    let plant = m * acc.omega_dot;
    println!(
        "RW: u_s = {u:?} N m, |-A_s u - tau| = {residual:e}, plant torque {:?} vs {:?}",
        plant.as_slice(),
        tau.as_slice()
    );
    assert!(residual < 1e-15);
    assert!((plant - tau).norm() < 1e-12);
    // Minimum norm: no null-space component (all four wheels' null vector is orthogonal).
    let null = Vector4::x() - min_norm_solve_rank_safe(&a_s, &(a_s * Vector4::x())).unwrap();
    assert!(null.norm() > 0.1 && (a_s * null).norm() < 1e-14);
    assert!(Vector4::from(u).dot(&null).abs() < 1e-15);
    assert_eq!(rw_wheel_torques(&Vector3::new(f64::NAN, 0.0, 0.0), &a_s), [0.0; 4]);
}

#[test]
fn cmg_sr_inverse_delivers_the_demand_away_from_singularity() {
    let c = cfg();
    let cluster = RigConfig::default_rig().cluster();
    let speed = [SPEED; N_UNITS];
    let gamma = [0.0, 0.2, -0.1, 0.3];
    let (a_s, a_t) = actuator_axes(&geometry(cluster.units()), &gamma);
    let tau = Vector3::new(0.1, -0.05, 0.08);
    let cmd = cmg_steering(&c, &tau, &a_t, &i_ws(), &speed);
    let got = delivered(&a_s, &a_t, &cmd.gamma_dot, &[0.0; 4], &speed);
    let rel = (got - tau).norm() / tau.norm();
    println!(
        "CMG at gamma {gamma:?}: gamma_dot {:?} rad/s, delta {:.3}, m {:.3e} (N m s)^3, lambda {:.2e}, residual {rel:e}",
        cmd.gamma_dot, cmd.singularity_normalised, cmd.singularity, cmd.damping
    );
    assert!(rel < 1e-9);
    assert_eq!(cmd.rate_scale, 1.0);
    // Sign on the plant: gimbals locked at these rates, wheels free, at rest: J w' + A_s I_ws W' = tau.
    let mut x = RigidState::at_rest();
    x.gamma = gamma;
    x.gamma_dot = cmd.gamma_dot;
    x.wheel_speed = speed;
    let acc = cluster.accelerations(&x, &Drive { gimbal_locked: [true; N_UNITS], ..Drive::default() });
    let mut plant = cluster.inertia(&gamma) * acc.omega_dot;
    for (k, u) in cluster.units().iter().enumerate() {
        plant += a_s.column(k) * (u.wheel_spin * acc.wheel_accel[k]);
    }
    println!("plant torque {:?} N m for demand {:?}", plant.as_slice(), tau.as_slice());
    assert!((plant - tau).norm() / tau.norm() < 1e-9);
}

#[test]
fn cmg_sr_inverse_stays_bounded_at_a_singularity() {
    let c = cfg();
    let speed = [SPEED; N_UNITS];
    let iw = i_ws();
    let (a_s, a_t) = actuator_axes(&units(), &SINGULAR);
    let (d, h2) = cmg_output_matrix(&a_t, &iw, &speed);
    let tau = Vector3::new(0.1, 0.05, 0.02);
    let cmd = cmg_steering(&c, &tau, &a_t, &iw, &speed);
    let got = delivered(&a_s, &a_t, &cmd.gamma_dot, &[0.0; 4], &speed);
    let err = got - tau;
    let unscaled = Vector4::from(cmd.gamma_dot).norm() / cmd.rate_scale;
    println!(
        "singular gamma {SINGULAR:?}: delta {:.1e}, lambda/h^2 {:.4}, gamma_dot {:?} rad/s (scale {:.3}, unscaled |g'| {unscaled:.3}), torque error {:?} N m",
        cmd.singularity_normalised,
        cmd.damping / h2,
        cmd.gamma_dot,
        cmd.rate_scale,
        err.as_slice()
    );
    assert!(cmd.singularity_normalised < 1e-12 && cmd.singularity < 1e-6);
    assert!(cmd.gamma_dot.iter().all(|g| g.is_finite() && g.abs() <= c.max_gimbal_rate_rad_s() * (1.0 + 1e-12)));
    assert!(unscaled <= tau.norm() / (2.0 * cmd.damping.sqrt()) * (1.0 + 1e-9), "damped LS bound");
    assert!(err.norm() <= tau.norm(), "the SR inverse never makes the error longer than the demand");
    // No gimbal torque about x exists here; the y-z part is delivered up to the damping
    // (checked on an in-plane demand so that the rate limit does not scale it).
    assert!((err.x + tau.x).abs() < 1e-9, "x torque is unreachable: error is the whole x demand");
    let tau_yz = Vector3::new(0.0, 0.05, 0.02);
    let c_yz = cmg_steering(&c, &tau_yz, &a_t, &iw, &speed);
    let e_yz = delivered(&a_s, &a_t, &c_yz.gamma_dot, &[0.0; 4], &speed) - tau_yz;
    println!(
        "in-plane demand {:?}: relative error {:.2e} (scale {})",
        tau_yz.as_slice(),
        e_yz.norm() / tau_yz.norm(),
        c_yz.rate_scale
    );
    assert!(e_yz.norm() < 0.05 * tau_yz.norm());
    // Without damping the same geometry a hair off the singularity asks for huge rates.
    let near: [f64; 4] = std::array::from_fn(|k| SINGULAR[k] + [1e-5, -1e-5, 2e-5, 0.0][k]);
    let (_, a_t_near) = actuator_axes(&units(), &near);
    let (d_near, _) = cmg_output_matrix(&a_t_near, &iw, &speed);
    let plain = weighted_damped_solve(&d_near, &Vector4::repeat(1.0), 0.0, &tau).unwrap();
    let sr = cmg_steering(&c, &tau, &a_t_near, &iw, &speed);
    println!(
        "1e-5 rad off the singularity: plain pseudo-inverse |g'| = {:.1} rad/s, SR inverse max |g'| = {:.3} rad/s",
        plain.norm(),
        Vector4::from(sr.gamma_dot).amax()
    );
    assert!(plain.norm() > 100.0 * c.max_gimbal_rate_rad_s());
    assert!(Vector4::from(sr.gamma_dot).amax() <= c.max_gimbal_rate_rad_s() * (1.0 + 1e-12));
    assert!(singularity_measures(&d, h2).1 < 1e-12);
}

#[test]
fn vscmg_delivers_the_demand_and_weights_shift_to_wheels_near_singularity() {
    let c = cfg();
    let speed = [SPEED; N_UNITS];
    let iw = i_ws();
    let tau = Vector3::new(0.08, -0.04, 0.05);
    let mut shares = vec![];
    println!("path from gamma = 0 to the singularity {SINGULAR:?}:");
    for s in [0.0, 0.5, 0.8, 0.9, 0.95, 1.0] {
        let gamma: [f64; 4] = std::array::from_fn(|k| s * SINGULAR[k]);
        let (a_s, a_t) = actuator_axes(&units(), &gamma);
        let cmd = vscmg_steering(&c, &tau, &a_s, &a_t, &iw, &speed);
        let wheel_part = delivered(&a_s, &a_t, &[0.0; 4], &cmd.wheel_accel, &speed);
        let total = delivered(&a_s, &a_t, &cmd.gamma_dot, &cmd.wheel_accel, &speed);
        let rel = (total - tau).norm() / tau.norm();
        let share = wheel_part.norm() / tau.norm();
        println!(
            "  s = {s:.2}: delta {:.3e}, W_s {:.3e}, wheel share of torque {share:.4}, gamma_dot {:?}, wheel accel {:?}, residual {rel:.1e}, scale {:.3}",
            cmd.singularity_normalised,
            cmd.wheel_weight,
            cmd.gamma_dot.map(|v| (v * 1e4).round() / 1e4),
            cmd.wheel_accel.map(|v| (v * 100.0).round() / 100.0),
            cmd.rate_scale
        );
        assert!(rel < 1e-9, "VSCMG must deliver the demand (full rank through the wheels)");
        assert_eq!(cmd.rate_scale, 1.0);
        shares.push((cmd.wheel_weight, share));
    }
    let (w0, share0) = shares[0];
    let (w1, share1) = *shares.last().unwrap();
    assert!(share0 < 0.01, "away from singularity the gimbals do the work: wheel share {share0}");
    assert!(share1 > 0.5, "at the singularity the wheels carry the unreachable x torque: share {share1}");
    assert!(w1 > 1e3 * w0);
    assert!((w1 - c.vscmg_wheel_weight0).abs() < 1e-9);
}

#[test]
fn limits_scale_commands_and_keep_the_torque_direction() {
    let c = cfg();
    let speed = [SPEED; N_UNITS];
    let iw = i_ws();
    let gamma = [0.1, -0.2, 0.3, 0.0];
    let (a_s, a_t) = actuator_axes(&units(), &gamma);
    let tau = Vector3::new(3.0, 1.0, -2.0);
    let cmg = cmg_steering(&c, &tau, &a_t, &iw, &speed);
    let got = delivered(&a_s, &a_t, &cmg.gamma_dot, &[0.0; 4], &speed);
    let max = Vector4::from(cmg.gamma_dot).amax();
    println!(
        "CMG: demand {:?} N m -> {:?} N m, scale {:.4}, max rate {:.4} rad/s",
        tau.as_slice(),
        got.as_slice(),
        cmg.rate_scale,
        max
    );
    assert!(cmg.rate_scale < 1.0 && (max - c.max_gimbal_rate_rad_s()).abs() < 1e-12);
    assert!(got.normalize().cross(&tau.normalize()).norm() < 1e-9);
    let v = vscmg_steering(&c, &tau, &a_s, &a_t, &iw, &speed);
    let got = delivered(&a_s, &a_t, &v.gamma_dot, &v.wheel_accel, &speed);
    let g_ratio = Vector4::from(v.gamma_dot).amax() / c.max_gimbal_rate_rad_s();
    let a_ratio = Vector4::from(v.wheel_accel).amax() / c.max_wheel_accel_rad_s2;
    println!(
        "VSCMG: -> {:?} N m, scale {:.4}, gimbal {g_ratio:.4} / wheel {a_ratio:.4} of their limits",
        got.as_slice(),
        v.rate_scale
    );
    assert!(
        v.rate_scale < 1.0
            && ((g_ratio.max(a_ratio)) - 1.0).abs() < 1e-12
            && g_ratio <= 1.0 + 1e-12
            && a_ratio <= 1.0 + 1e-12
    );
    assert!(got.normalize().cross(&tau.normalize()).norm() < 1e-9);
}

#[test]
fn bad_inputs_command_zero() {
    let c = cfg();
    let iw = i_ws();
    let (a_s, a_t) = actuator_axes(&units(), &[0.0; 4]);
    let nan = Vector3::new(f64::NAN, 0.0, 0.0);
    assert_eq!(cmg_steering(&c, &nan, &a_t, &iw, &[SPEED; 4]).gamma_dot, [0.0; 4]);
    assert_eq!(
        cmg_steering(&c, &v3([0.1, 0.0, 0.0]), &a_t, &iw, &[0.0; 4]).gamma_dot,
        [0.0; 4],
        "no momentum, no CMG torque"
    );
    let v = vscmg_steering(&c, &v3([0.1, 0.0, 0.0]), &a_s, &a_t, &iw, &[f64::NAN; 4]);
    assert_eq!((v.gamma_dot, v.wheel_accel), ([0.0; 4], [0.0; 4]));
    // Wheels stopped: VSCMG mode falls back on the wheels alone (delta = 0, W_s = W_s0).
    let v = vscmg_steering(&c, &v3([0.01, 0.0, 0.0]), &a_s, &a_t, &iw, &[0.0; 4]);
    let got = delivered(&a_s, &a_t, &v.gamma_dot, &v.wheel_accel, &[0.0; 4]);
    println!("stopped wheels: wheel accel {:?}, torque {:?}", v.wheel_accel, got.as_slice());
    // Exact up to the rank-loss damping (A_s at gamma = 0 has no z row: right_inverse).
    assert!((got - v3([0.01, 0.0, 0.0])).norm() < 1e-6 * 0.01);
}

/// Null motion towards the operating angle puts no torque on the platform and still moves the
/// gimbals there, in CMG and in VSCMG mode.
#[test]
fn null_motion_makes_no_torque_and_moves_the_gimbals_home() {
    let c = cfg();
    let iw = i_ws();
    let gamma = [0.4, -0.2, 0.3, -0.5];
    let speed = [SPEED, -SPEED, SPEED, -SPEED];
    let (a_s, a_t) = actuator_axes(&units(), &gamma);
    let pref: [f64; 4] = gamma.map(|g| -0.1 * g);
    let max = 2.0 * shared::units::DEG_TO_RAD;
    let g = cmg_null_motion(&a_t, &iw, &speed, &pref, max);
    let torque = delivered(&a_s, &a_t, &g, &[0.0; 4], &speed);
    let towards: f64 = g.iter().zip(&pref).map(|(a, b)| a * b).sum();
    println!("CMG null motion {g:?} rad/s, torque {:?} N m, pref·motion {towards:.3e}", torque.as_slice());
    assert!(torque.norm() < 1e-12, "null motion makes torque");
    assert!(towards > 0.0, "null motion does not go towards the operating angle");
    assert!(g.iter().all(|r| r.abs() <= max + 1e-15));
    let (g, w) = vscmg_null_motion(&c, &a_s, &a_t, &iw, &speed, &pref, &[1.0, 0.0, -1.0, 0.0], max);
    let torque = delivered(&a_s, &a_t, &g, &w, &speed);
    println!("VSCMG null motion gimbals {g:?}, wheels {w:?}, torque {:?} N m", torque.as_slice());
    assert!(torque.norm() < 1e-12);
    assert!(g.iter().zip(&pref).map(|(a, b)| a * b).sum::<f64>() > 0.0);
}

/// The travel guard cuts only commands that would carry a gimbal (lag included) past the soft limit.
#[test]
fn travel_guard_stops_gimbals_at_the_soft_limit() {
    let limit = 92f64.to_radians();
    let lag = [0.66; 4];
    let gamma = [91f64.to_radians(), 0.0, -91f64.to_radians(), 89f64.to_radians()];
    let gamma_dot = [0.1, 0.0, -0.1, 0.0];
    let rate = [0.2, 0.2, -0.2, -0.2];
    let g = travel_guard(&rate, &gamma, &gamma_dot, &lag, limit, 1.0);
    println!("guarded rates {g:?}");
    assert_eq!(g[0], 0.0, "91° moving out at 5.7°/s will pass 92°: no further outward command");
    assert_eq!(g[1], 0.2, "far from the limit: unchanged");
    assert_eq!(g[2], 0.0, "the same on the negative side");
    assert_eq!(g[3], -0.2, "a command away from the limit passes");
    let g = travel_guard(&[0.2; 4], &[88f64.to_radians(); 4], &[0.0; 4], &lag, limit, 1.0);
    assert!((g[0] - 4f64.to_radians()).abs() < 1e-12, "approach at gain times the distance: {g:?}");
}
