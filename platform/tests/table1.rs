//! Table 1 reproduced: the simulated sensors on a stationary platform show Table 1's 1σ noise
//! and resolution once their outputs are calibrated back with the nominal scale factors; plus
//! the sensors' behaviour at their limits, determinism and the DMU frame.

use nalgebra::{Quaternion, Vector3};
use platform::hardware::dmu::{DMU_FRAME_LEN, DmuCodec, DmuFrame, DmuFrameError, FrameGap, frame_gap};
use platform::sim::model::effects::Effects;
use platform::sim::sensors::daq::DaqConfig;
use platform::sim::sensors::{Readings, Sensors, SensorsConfig, Truth};
use proptest::prelude::*;
use shared::attitude::{Euler321, dcm_bi, quat_from_euler};
use shared::units::{DEG_TO_RAD, GAUSS_TO_T, PSI_TO_PA, RPM_TO_RAD_S};
use std::f64::consts::PI;

fn load() -> (SensorsConfig, DaqConfig) {
    let rig = platform::sim::config::RigConfig::default_rig();
    (rig.sensors, rig.daq)
}

fn euler_deg(phi: f64, theta: f64, psi: f64) -> Quaternion<f64> {
    quat_from_euler(&Euler321 { phi: phi * DEG_TO_RAD, theta: theta * DEG_TO_RAD, psi: psi * DEG_TO_RAD })
}

/// Weyl-sequence fractions `frac(k·a)`: run k's true values sit at well-spread positions
/// between two output levels, so the pooled spread is the average over that position which the
/// model matches to Table 1 (see `noise.rs`; it matters where 1σ is below one count: the FM02 and
/// the pressure transducers).
fn weyl(k: usize, a: f64) -> f64 {
    (k as f64 * a).fract()
}
const GOLDEN: f64 = 0.618_033_988_749_895;
const SQRT2: f64 = std::f64::consts::SQRT_2;
const SQRT3: f64 = 1.732_050_807_568_877_2;
const SQRT5: f64 = 2.236_067_977_499_79;

/// Stationary platform number `k`: tilted by up to 2° (lamp in the field), heading 0–10°,
/// constant wheel speeds and pressures; each run moves the true values by a fraction of a step.
fn stationary(k: usize) -> Truth {
    let f = weyl(k, GOLDEN);
    Truth {
        t_s: 0.0,
        q: euler_deg(-2.0 + 4.0 * weyl(k, SQRT2), -2.0 + 4.0 * weyl(k, SQRT3), 10.0 * weyl(k, SQRT5)),
        omega: Vector3::zeros(),
        omega_dot: Vector3::zeros(),
        gamma: [10.0, -20.0, 30.0, -40.0].map(|g: f64| (g + f * 0.1563) * DEG_TO_RAD),
        gamma_dot: [0.0; 4],
        wheel_speed: [1000.0, -1500.0, 2000.0, -2500.0].map(|w: f64| (w + f * 3.0) * RPM_TO_RAD_S),
        supply_pressure_pa: (1800.0 + f * 2.929) * PSI_TO_PA,
        regulated_pressure_pa: (100.0 + f * 1.394) * PSI_TO_PA,
    }
}

/// One output channel calibrated back to Table 1's units with the nominal scale factors.
struct Channel {
    name: String,
    unit: &'static str,
    /// Table 1 (or, for rows the paper lacks, the configured "chosen" value).
    sigma: f64,
    resolution: Option<f64>,
    /// Allowed relative deviation of the observed resolution.
    res_tol: f64,
    source: &'static str,
    read: Box<dyn Fn(&Readings) -> f64>,
}

fn channels(cfg: &SensorsConfig) -> Vec<Channel> {
    let mut out = Vec::new();
    let mut add = |name: String,
                   unit: &'static str,
                   sigma: f64,
                   resolution: Option<f64>,
                   res_tol: f64,
                   source: &'static str,
                   read: Box<dyn Fn(&Readings) -> f64>| {
        out.push(Channel { name, unit, sigma, resolution, res_tol, source, read })
    };
    let s = cfg.sun_sensor.clone();
    for i in 0..2 {
        let s = s.clone();
        // Table 1's 0.05 deg cannot be one ADC count at 44 mV/deg (0.0555 deg, see sensors.toml).
        add(
            format!("sun sensor axis {}", i + 1),
            "deg",
            0.05,
            Some(0.05),
            0.12,
            "Table 1",
            Box::new(move |r| (r.sun[i].volts - s.centre_v) / s.scale_v_per_deg),
        );
    }
    for i in 0..3 {
        let k = cfg.rate_gyro.scale_v_per_deg_s;
        add(
            format!("RG02 rate gyro {}", ["x", "y", "z"][i]),
            "deg/s",
            0.027,
            Some(0.029),
            0.1,
            "Table 1",
            Box::new(move |r| r.rate_gyro[i].volts / k),
        );
    }
    for i in 0..3 {
        let k = cfg.magnetometer.scale_v_per_gauss;
        add(
            format!("FM02 magnetometer {}", ["x", "y", "z"][i]),
            "gauss",
            0.0002,
            Some(0.0005),
            0.1,
            "Table 1",
            Box::new(move |r| r.magnetometer[i].volts / k),
        );
    }
    let g = cfg.environment.gravity_m_s2;
    for i in 0..3 {
        let axis = ["x", "y", "z"][i];
        add(
            format!("DMU accelerometer {axis}"),
            "g",
            0.0015,
            Some(0.001),
            0.1,
            "Table 1",
            Box::new(move |r| r.dmu.accel_m_s2[i] / g),
        );
        add(
            format!("DMU rate gyro {axis}"),
            "deg/s",
            0.17,
            Some(0.073),
            0.1,
            "Table 1",
            Box::new(move |r| r.dmu.rate_rad_s[i] / DEG_TO_RAD),
        );
        add(
            format!("DMU magnetometer {axis}"),
            "gauss",
            0.001,
            Some(0.0006),
            0.1,
            "Table 1",
            Box::new(move |r| r.dmu.mag_t[i] / GAUSS_TO_T),
        );
    }
    let att = cfg.dmu.attitude.clone();
    add(
        "DMU roll".into(),
        "deg",
        att.roll_pitch_noise_1sigma_deg,
        None,
        0.0,
        "chosen",
        Box::new(|r| r.dmu.roll_rad / DEG_TO_RAD),
    );
    add(
        "DMU pitch".into(),
        "deg",
        att.roll_pitch_noise_1sigma_deg,
        None,
        0.0,
        "chosen",
        Box::new(|r| r.dmu.pitch_rad / DEG_TO_RAD),
    );
    add(
        "DMU heading".into(),
        "deg",
        att.heading_noise_1sigma_deg,
        None,
        0.0,
        "chosen",
        Box::new(|r| r.dmu.heading_rad / DEG_TO_RAD),
    );
    for u in 0..4 {
        let k = cfg.gimbal_potentiometer.scale_v_per_deg;
        add(
            format!("gimbal position {}", u + 1),
            "deg",
            0.6,
            Some(0.1563),
            0.1,
            "Table 1",
            Box::new(move |r| r.gimbal_angle[u].volts / k),
        );
        let k = cfg.gimbal_rate.scale_v_per_deg_s;
        add(
            format!("gimbal rate {}", u + 1),
            "deg/s",
            0.25,
            Some(0.02),
            0.1,
            "Table 1",
            Box::new(move |r| r.gimbal_rate[u].volts / k),
        );
        let k = cfg.tachometer.scale_v_per_rpm;
        add(
            format!("wheel tachometer {}", u + 1),
            "rpm",
            33.0,
            Some(3.0),
            0.1,
            "Table 1",
            Box::new(move |r| r.wheel_speed[u].volts / k),
        );
    }
    let p = cfg.supply_pressure.clone();
    add(
        "supply pressure".into(),
        "psi",
        1.582,
        Some(2.929),
        0.1,
        "Table 1",
        Box::new(move |r| (r.supply_pressure.volts - p.zero_v) / p.scale_v_per_psi),
    );
    let p = cfg.regulated_pressure.clone();
    add(
        "regulated pressure".into(),
        "psi",
        0.696,
        Some(1.394),
        0.1,
        "Table 1",
        Box::new(move |r| (r.regulated_pressure.volts - p.zero_v) / p.scale_v_per_psi),
    );
    out
}

/// The smallest nonzero difference between distinct output levels.
fn observed_resolution(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    values.windows(2).map(|w| w[1] - w[0]).filter(|d| *d > 0.0).fold(f64::INFINITY, f64::min)
}

#[test]
fn table1_reproduced() {
    let (cfg, daq) = load();
    let mut sensors = Sensors::new(&cfg, &daq, Effects::ALL, 2004).unwrap();
    let chans = channels(&cfg);
    // 100 stationary runs of 200 samples (1 s each at 200 Hz): 20000 samples.
    let (runs, per_run) = (100, 200);
    let mut all: Vec<Vec<f64>> = vec![Vec::with_capacity(runs * per_run); chans.len()];
    let mut pooled_var = vec![0.0; chans.len()];
    for k in 0..runs {
        let mut truth = stationary(k);
        let mut run: Vec<Vec<f64>> = vec![Vec::with_capacity(per_run); chans.len()];
        for n in 0..per_run {
            truth.t_s = n as f64 / 200.0;
            let r = sensors.sample(&truth);
            assert!(r.sun_present, "lamp must stay in the field (run {k})");
            for (c, v) in chans.iter().zip(run.iter_mut()) {
                v.push((c.read)(&r));
            }
        }
        for (i, v) in run.iter().enumerate() {
            let m = v.iter().sum::<f64>() / v.len() as f64;
            pooled_var[i] += v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len() - 1) as f64 / runs as f64;
            all[i].extend_from_slice(v);
        }
    }
    println!(
        "{:<22} {:>6} {:>10} {:>10} {:>7}   {:>10} {:>10} {:>7}  source",
        "sensor", "unit", "1σ expect", "1σ meas", "dev", "res expect", "res meas", "dev"
    );
    let mut failures = Vec::new();
    for (i, c) in chans.iter().enumerate() {
        let sigma = pooled_var[i].sqrt();
        let dev = sigma / c.sigma - 1.0;
        let res = observed_resolution(&mut all[i]);
        let (res_s, res_dev) = match c.resolution {
            Some(e) => (format!("{e:>10.5}"), format!("{:>+6.1}%", 100.0 * (res / e - 1.0))),
            None => ("         —".into(), "      ".into()),
        };
        println!(
            "{:<22} {:>6} {:>10.5} {:>10.5} {:>+6.1}%   {} {:>10.5} {}  {}",
            c.name,
            c.unit,
            c.sigma,
            sigma,
            100.0 * dev,
            res_s,
            res,
            res_dev,
            c.source
        );
        if dev.abs() > 0.1 {
            failures.push(format!("{}: 1σ {sigma} vs {}", c.name, c.sigma));
        }
        if let Some(e) = c.resolution
            && (res / e - 1.0).abs() > c.res_tol
        {
            failures.push(format!("{}: resolution {res} vs {e}", c.name));
        }
    }
    println!("(sun sensor resolution: one ADC count at 44 mV/deg is 0.0555 deg; Table 1 rounds it to 0.05)");
    assert!(failures.is_empty(), "{failures:#?}");
}

/// A moving truth, so every code path of the sensors is exercised.
fn moving(n: usize) -> Truth {
    let t = n as f64 / 200.0;
    Truth {
        t_s: t,
        q: euler_deg(2.0 * (0.3 * t).sin(), 1.5 * (0.2 * t).cos(), 5.0 * (0.1 * t).sin()),
        omega: Vector3::new(0.01 * t.cos(), -0.02, 0.03 * t.sin()),
        omega_dot: Vector3::new(0.001, 0.0, -0.002),
        gamma: [0.1 * t.sin(), -0.2, 0.3 * t.cos(), 0.0],
        gamma_dot: [0.1 * t.cos(), 0.0, -0.3 * t.sin(), 0.0],
        wheel_speed: [300.0, -200.0 + t, 100.0, 50.0],
        supply_pressure_pa: (1800.0 - t) * PSI_TO_PA,
        regulated_pressure_pa: 100.0 * PSI_TO_PA,
    }
}

#[test]
fn same_seed_gives_bit_identical_readings() {
    let (cfg, daq) = load();
    let mut a = Sensors::new(&cfg, &daq, Effects::ALL, 42).unwrap();
    let mut b = Sensors::new(&cfg, &daq, Effects::ALL, 42).unwrap();
    let mut c = Sensors::new(&cfg, &daq, Effects::ALL, 43).unwrap();
    let mut differ = 0;
    for n in 0..2000 {
        let t = moving(n);
        let (ra, rb, rc) = (a.sample(&t), b.sample(&t), c.sample(&t));
        // Debug prints every f64 exactly (shortest round-trip form), so equal text is equal bits.
        assert_eq!(format!("{ra:?}"), format!("{rb:?}"), "sample {n}");
        if format!("{ra:?}") != format!("{rc:?}") {
            differ += 1;
        }
    }
    println!("seed 42 twice: 2000/2000 samples identical; seed 43: {differ}/2000 differ");
    assert!(differ > 1900);
}

#[test]
fn effects_off_gives_the_ideal_sensor() {
    let (mut cfg, daq) = load();
    cfg.rate_gyro.bias_deg_s = [0.5, -0.5, 0.2];
    cfg.magnetometer.scale_factor_error = [0.01, 0.0, -0.02];
    let ideal = Effects { sensor_noise: false, sensor_errors: false, quantisation: false, ..Effects::ALL };
    let mut s = Sensors::new(&cfg, &daq, ideal, 1).unwrap();
    let t = moving(777);
    let r = s.sample(&t);
    let b = dcm_bi(&t.q) * Vector3::from(cfg.environment.magnetic_field_inertial_t);
    let mut worst: f64 = 0.0;
    for i in 0..3 {
        worst = worst.max((r.rate_gyro[i].volts / cfg.rate_gyro.scale_v_per_deg_s - t.omega[i] / DEG_TO_RAD).abs());
        worst = worst.max((r.magnetometer[i].volts / cfg.magnetometer.scale_v_per_gauss - b[i] / GAUSS_TO_T).abs());
        worst = worst.max((r.dmu.rate_rad_s[i] - t.omega[i]).abs());
        worst = worst.max((r.dmu.mag_t[i] - b[i]).abs() / GAUSS_TO_T);
    }
    for u in 0..4 {
        worst = worst
            .max((r.gimbal_angle[u].volts / cfg.gimbal_potentiometer.scale_v_per_deg - t.gamma[u] / DEG_TO_RAD).abs());
        worst = worst
            .max((r.wheel_speed[u].volts / cfg.tachometer.scale_v_per_rpm - t.wheel_speed[u] / RPM_TO_RAD_S).abs());
    }
    let p = (r.supply_pressure.volts - cfg.supply_pressure.zero_v) / cfg.supply_pressure.scale_v_per_psi;
    worst = worst.max((p - t.supply_pressure_pa / PSI_TO_PA).abs());
    let e = shared::attitude::euler_from_quat(&t.q);
    worst = worst.max((r.dmu.roll_rad - e.phi).abs().max((r.dmu.heading_rad - e.psi).abs()));
    println!("noise, errors and quantisation off: worst |reading − truth| = {worst:e} (engineering units)");
    assert!(worst < 1e-9);
    // With errors on, the configured gyro bias appears (noise and quantisation still off).
    let mut s = Sensors::new(&cfg, &daq, Effects { sensor_errors: true, ..ideal }, 1).unwrap();
    let r = s.sample(&t);
    let bias = r.rate_gyro[0].volts / cfg.rate_gyro.scale_v_per_deg_s - t.omega[0] / DEG_TO_RAD;
    println!("gyro x bias with sensor errors on: {bias:.6} deg/s (configured 0.5)");
    assert!((bias - 0.5).abs() < 1e-9);
}

#[test]
fn outputs_saturate_at_their_ranges() {
    let (mut cfg, daq) = load();
    // A 1 gauss field, beyond the FM02's ±0.5 gauss but inside the DMU's ±1.25 gauss.
    cfg.environment.magnetic_field_inertial_t = [0.0, 0.0, 1.0 * GAUSS_TO_T];
    let mut s = Sensors::new(&cfg, &daq, Effects::ALL, 5).unwrap();
    for sign in [1.0, -1.0] {
        let t = Truth {
            t_s: 0.0,
            q: Quaternion::identity(),
            omega: Vector3::repeat(sign * 200.0 * DEG_TO_RAD),
            omega_dot: Vector3::repeat(sign * 1000.0),
            gamma: [sign * 120.0 * DEG_TO_RAD; 4],
            gamma_dot: [sign * 40.0 * DEG_TO_RAD; 4],
            wheel_speed: [sign * 7000.0 * RPM_TO_RAD_S; 4],
            supply_pressure_pa: sign * 6000.0 * PSI_TO_PA,
            regulated_pressure_pa: sign * 1500.0 * PSI_TO_PA,
        };
        let r = s.sample(&t);
        let mut checks = vec![];
        for i in 0..3 {
            checks.push(("RG02", r.rate_gyro[i].volts / cfg.rate_gyro.scale_v_per_deg_s, sign * 30.0, 0.03));
            checks.push(("DMU rate", r.dmu.rate_rad_s[i] / DEG_TO_RAD, sign * 150.0, 0.08));
            // The specific force's components have mixed signs; each is far beyond ±2 g.
            let a = r.dmu.accel_m_s2[i] / cfg.environment.gravity_m_s2;
            checks.push(("DMU accel", a, 2.0 * a.signum(), 0.0011));
        }
        checks.push(("FM02 z", r.magnetometer[2].volts / cfg.magnetometer.scale_v_per_gauss, 0.5, 0.0005));
        for u in 0..4 {
            checks.push((
                "gimbal pot",
                r.gimbal_angle[u].volts / cfg.gimbal_potentiometer.scale_v_per_deg,
                sign * 100.0,
                0.16,
            ));
            checks.push(("gimbal rate", r.gimbal_rate[u].volts / cfg.gimbal_rate.scale_v_per_deg_s, sign * 22.0, 0.02));
            checks.push(("tachometer", r.wheel_speed[u].volts / cfg.tachometer.scale_v_per_rpm, sign * 6000.0, 3.1));
        }
        let (sp, rp) = (&cfg.supply_pressure, &cfg.regulated_pressure);
        let lo_hi = |x: f64, hi: f64| if sign > 0.0 { hi } else { x };
        checks.push(("supply", (r.supply_pressure.volts - sp.zero_v) / sp.scale_v_per_psi, lo_hi(0.0, 5000.0), 2.93));
        checks.push((
            "regulated",
            (r.regulated_pressure.volts - rp.zero_v) / rp.scale_v_per_psi,
            lo_hi(0.0, 1000.0),
            1.4,
        ));
        for (name, got, limit, lsb) in checks {
            println!("{name:<12} input beyond range ({sign:+}): reads {got:+.4}, limit {limit:+}");
            assert!((got - limit).abs() <= lsb, "{name}: {got} vs limit {limit}");
        }
    }
}

#[test]
fn sun_sensor_has_no_signal_outside_its_field() {
    let (cfg, daq) = load();
    let mut s = Sensors::new(&cfg, &daq, Effects::ALL, 9).unwrap();
    let b = Vector3::from(cfg.sun_sensor.boresight_body);
    let a1 = Vector3::from(cfg.sun_sensor.axis1_body);
    let a2 = b.cross(&a1);
    let lamp = Vector3::from(cfg.environment.lamp_direction_inertial);
    let fov = cfg.sun_sensor.field_of_view_deg;
    let (mut inside, mut outside) = (0, 0);
    let mut edge = (f64::INFINITY, f64::NEG_INFINITY); // largest |α| seen present, smallest absent
    for yaw in (-40..=40).map(|d| d as f64 * 1.0 + 0.5) {
        for pitch in [-25.5, -19.5, 0.0, 19.5, 25.5] {
            let q = euler_deg(0.0, pitch, yaw);
            let sb = dcm_bi(&q) * lamp;
            let alpha = [sb.dot(&a1).atan2(sb.dot(&b)), sb.dot(&a2).atan2(sb.dot(&b))].map(|a| a / DEG_TO_RAD);
            let expect = sb.dot(&b) > 0.0 && alpha.iter().all(|a| a.abs() <= fov);
            let r = s.sample(&Truth { q, ..stationary(0) });
            assert_eq!(r.sun_present, expect, "yaw {yaw} pitch {pitch}: α = {alpha:?}");
            let worst = alpha[0].abs().max(alpha[1].abs());
            if r.sun_present {
                inside += 1;
                edge.1 = edge.1.max(worst);
                for v in &r.sun {
                    assert!((cfg.sun_sensor.output_min_v..=cfg.sun_sensor.output_max_v).contains(&v.volts));
                }
            } else {
                outside += 1;
                edge.0 = edge.0.min(worst);
                for v in &r.sun {
                    assert!((v.volts - cfg.sun_sensor.no_light_v).abs() < 1e-12, "no-light output {}", v.volts);
                }
            }
        }
    }
    println!(
        "sun sensor: {inside} attitudes with signal (largest deviation {:.2}°), {outside} without (smallest {:.2}°); field ±{fov}°",
        edge.1, edge.0
    );
    assert!(inside > 50 && outside > 50);
    assert!(edge.1 <= fov && edge.0 > fov);
    // Lamp behind the sensor: no signal.
    let r = s.sample(&Truth { q: euler_deg(0.0, 0.0, 180.0), ..stationary(0) });
    assert!(!r.sun_present);
}

fn codec() -> DmuCodec {
    let (cfg, _) = load();
    DmuCodec::new(&cfg.dmu.wire(cfg.environment.gravity_m_s2))
}

fn sample_frame() -> DmuFrame {
    DmuFrame {
        roll_rad: 0.1,
        pitch_rad: -0.2,
        heading_rad: 3.0,
        rate_rad_s: Vector3::new(0.01, -0.5, 2.0),
        accel_m_s2: Vector3::new(0.3, -1.0, -9.81),
        mag_t: Vector3::new(2.4e-5, -1.7e-6, 4.3e-5),
        temperature_c: 25.0,
        timer: 65535,
    }
}

fn max_error_in_lsb(c: &DmuCodec, a: &DmuFrame, b: &DmuFrame) -> f64 {
    let va = [a.roll_rad, a.pitch_rad, a.heading_rad];
    let vb = [b.roll_rad, b.pitch_rad, b.heading_rad];
    let mut worst: f64 = 0.0;
    for i in 0..3 {
        // Angles are compared modulo a turn: +180° goes on the wire as −180°.
        let d = (va[i] - vb[i]).rem_euclid(2.0 * PI);
        worst = worst.max(d.min(2.0 * PI - d) / c.lsb(i).unwrap());
        worst = worst.max((a.rate_rad_s[i] - b.rate_rad_s[i]).abs() / c.lsb(3 + i).unwrap());
        worst = worst.max((a.accel_m_s2[i] - b.accel_m_s2[i]).abs() / c.lsb(6 + i).unwrap());
        worst = worst.max((a.mag_t[i] - b.mag_t[i]).abs() / c.lsb(9 + i).unwrap());
    }
    worst
}

#[test]
fn dmu_frame_round_trip_and_corruption() {
    let c = codec();
    let f = sample_frame();
    let bytes = c.encode(&f);
    assert_eq!(bytes.len(), DMU_FRAME_LEN);
    let back = c.decode(&bytes).unwrap();
    let err = max_error_in_lsb(&c, &f, &back);
    println!("DMU frame round trip: worst error {err:.3} LSB; bytes {bytes:02x?}");
    assert!(err <= 0.5 + 1e-9);
    assert_eq!(back.timer, f.timer);
    assert_eq!(c.encode(&back), bytes, "decoded frames re-encode to the same bytes");

    let mut bad = bytes;
    bad[5] ^= 0x10;
    let e = c.decode(&bad).unwrap_err();
    println!("one flipped bit: {e}");
    assert!(matches!(e, DmuFrameError::Checksum { .. }));
    let mut bad = bytes;
    bad[0] = 0x55;
    assert!(matches!(c.decode(&bad), Err(DmuFrameError::Header { got: 0x55, .. })));
    let e = c.decode(&bytes[..20]).unwrap_err();
    println!("truncated: {e}");
    assert_eq!(e, DmuFrameError::Length { expected: DMU_FRAME_LEN, got: 20 });
    assert!(c.decode(&[]).is_err());

    // The readings carry the frame as parsed from their own bytes.
    let (cfg, daq) = load();
    let mut s = Sensors::new(&cfg, &daq, Effects::ALL, 3).unwrap();
    let r0 = s.sample(&moving(10));
    let r1 = s.sample(&moving(11));
    assert_eq!(c.decode(&r1.dmu_bytes).unwrap(), r1.dmu);
    // One period apart by the packet's timer word (it counts down, 0.79 µs a tick).
    let period_ticks = (r1.t_s - r0.t_s) / c.timer_tick_s();
    println!("timer {} -> {} ({period_ticks:.1} ticks a period)", r0.dmu.timer, r1.dmu.timer);
    assert_eq!(frame_gap(r0.dmu.timer, r1.dmu.timer, period_ticks), FrameGap::Next { lost: 0 });
}

proptest! {
    #[test]
    fn dmu_decode_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..40)) {
        let c = codec();
        if let Ok(f) = c.decode(&bytes) {
            let again = c.encode(&f);
            prop_assert_eq!(again.as_slice(), bytes.as_slice());
        }
    }

    #[test]
    fn dmu_frames_in_range_round_trip(
        roll in -1.5f64..1.5, pitch in -1.5f64..1.5, heading in -PI..PI,
        w in proptest::array::uniform3(-2.6f64..2.6), a in proptest::array::uniform3(-19.0f64..19.0),
        m in proptest::array::uniform3(-1.2e-4f64..1.2e-4), timer in any::<u16>(),
    ) {
        let c = codec();
        let f = DmuFrame {
            roll_rad: roll, pitch_rad: pitch, heading_rad: heading,
            rate_rad_s: Vector3::from(w), accel_m_s2: Vector3::from(a), mag_t: Vector3::from(m), temperature_c: 25.0, timer,
        };
        let back = c.decode(&c.encode(&f)).unwrap();
        prop_assert!(max_error_in_lsb(&c, &f, &back) <= 0.5 + 1e-9);
        prop_assert_eq!(back.timer, timer);
    }
}

#[test]
fn config_errors_name_their_key() {
    let (cfg, daq) = load();
    cfg.validate_with(&daq).unwrap();
    let mut c = cfg.clone();
    c.rate_gyro.adc_range_v = 2.5;
    let e = Sensors::new(&c, &daq, Effects::ALL, 0).unwrap_err().to_string();
    println!("{e}");
    assert!(e.contains("sensors.rate_gyro.adc_range_v"));
    let mut c = cfg.clone();
    c.tachometer.scale_v_per_rpm = 0.01; // 6000 rpm would be 60 V
    let e = c.validate_with(&daq).unwrap_err().to_string();
    println!("{e}");
    assert!(e.contains("sensors.tachometer"));
    let mut c = cfg.clone();
    c.dmu.magnetometer.noise_1sigma_gauss = f64::NAN;
    let e = c.validate().unwrap_err().to_string();
    println!("{e}");
    assert!(e.contains("sensors.dmu.magnetometer.noise_1sigma_gauss"));
    let mut c = cfg.clone();
    c.sun_sensor.axis1_body = [1.0, 0.0, 0.0];
    assert!(c.validate().unwrap_err().to_string().contains("sensors.sun_sensor.axis1_body"));
    let mut c = cfg;
    c.supply_pressure.scale_factor_error = -2.0;
    assert!(c.validate().unwrap_err().to_string().contains("sensors.supply_pressure.scale_factor_error"));
    let bad = platform::sim::config::RigConfig::DEFAULT_TOML
        .replace("range_deg_s = 30.0", "range_deg_s = 30.0\nrange_typo = 1.0");
    let err = platform::sim::config::RigConfig::parse(&bad).unwrap_err().to_string();
    println!("{err}");
    assert!(err.contains("range_typo"), "unknown keys are errors that name the key");
}
