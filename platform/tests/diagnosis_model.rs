//! The diagnosis against a researcher's full nominal model: it re-fits a mis-set effect and
//! removes a superfluous one (not only adds what is missing), refuses what it cannot tell from
//! zero, warns when the data are too short, measures "how far" against an achievable floor, shows
//! friction as a curve, and writes a corrected model that, diagnosed again, needs nothing more.

use platform::diagnosis::change::Change;
use platform::diagnosis::config::DiagnosisConfig;
use platform::diagnosis::gap_bench::{GapBenchConfig, NominalCase, Scenario, run_scenario};
use platform::diagnosis::library::{Effect, ModelSpec};
use platform::diagnosis::log::Log;
use platform::fsw::config::FlightConfig;
use platform::sim::config::RigConfig;
use std::path::PathBuf;
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("iacs-diagnosis-model-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("tmp dir");
    d
}

/// The nominal-reference tier reduced to CI: a friction mis-set ×0.3, a superfluous dead-zone and
/// a null run, all against the full nominal assets/iacs.toml.
#[test]
#[ignore = "slow"] // over a minute in the debug build: `cargo test -- --ignored`
fn nominal_reference_is_re_fitted_and_pared_back() {
    let bench = GapBenchConfig::default_config();
    let cfg = DiagnosisConfig::default_config();
    let pick = |label: &str| bench.nominal.iter().find(|c| c.name == label).cloned().expect("case in gap_bench.toml");
    let cases: [Option<NominalCase>; 3] = [Some(pick("coulomb_x3")), Some(pick("no_dead_zone")), None];
    let mut failures = Vec::new();
    for c in &cases {
        let sc = Scenario::nominal(c.as_ref()).expect("scenario");
        let r = run_scenario(&sc, 7, &bench, &cfg, bench.train_duration_s, bench.holdout_duration_s, None)
            .expect("gap-bench case");
        println!("{}", r.summary());
        if !r.insignificant.is_empty() {
            failures.push(format!("{}: accepted with an interval holding its null: {:?}", r.withheld, r.insignificant));
        }
        match c {
            None => {
                if !r.found.is_empty() {
                    failures.push(format!("nominal null run flagged {:?}", r.found));
                }
            }
            Some(case) => {
                if !r.top1_hit {
                    failures.push(format!("{}: found {:?}", case.change, r.found));
                }
                if r.parameter_error.get(&case.change).is_none_or(|v| *v > 0.10) && !case.values.is_empty() {
                    failures.push(format!("{}: parameter errors {:?} (10 % allowed)", case.change, r.parameter_errors));
                }
                // The tool's own share against its floor: a complete explanation reads 90 % or more; no
                // share is given only when the gap is within the floor's uncertainty (2 × ~0.008).
                let share = r.holdout_gap_closed_vs_floor;
                if (share.is_nan() && r.reference_cost - r.achievable_floor > 0.02) || share < 0.9 {
                    failures.push(format!(
                        "{}: the tool's own gap closed {share:.3} against its floor {:.4} (reference {:.4}; 0.9 needed)",
                        case.change,
                        r.achievable_floor,
                        r.reference_cost
                    ));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// Short recordings (2 windows of data each) of the nominal rig: a warning that says so, and
/// nothing accepted whose interval holds zero.
#[test]
fn too_little_data_is_said_and_nothing_insignificant_is_accepted() {
    let cfg = DiagnosisConfig::default_config();
    let flight = FlightConfig::default_flight();
    let rig = RigConfig::default_rig();
    let reference = ModelSpec::from_rig(rig.clone());
    let train =
        vec![platform::diagnosis::gap_bench::record(&rig, &flight, 11, 12, 10.0, "short-train").expect("record")];
    let hold = vec![platform::diagnosis::gap_bench::record(&rig, &flight, 13, 14, 10.0, "short-hold").expect("record")];
    let out = platform::diagnosis::diagnose(&train, &hold, &reference, "nominal", &cfg, &|_| Ok(())).expect("diagnose");
    let d = &out.diagnosis;
    println!("warnings: {:#?}", d.warnings);
    println!("accepted: {:?}", d.accepted.iter().map(|a| (&a.label, &a.interval)).collect::<Vec<_>>());
    assert!(d.warnings.iter().any(|w| w.contains("too little training data")), "{:?}", d.warnings);
    for a in &d.accepted {
        let c = Change::from_label(&a.label).expect("label");
        for (n, null) in c.param_names().iter().zip(c.null_values(&reference)) {
            if let (Some(v), Some(iv)) = (null, a.interval.get(n)) {
                assert!(a.held.contains(n) || !(iv[0] <= v && v <= iv[1]), "{} {n}: {iv:?} holds {v}", a.label);
            }
        }
    }
}

/// A friction hump (zero at rest, 3 mN m at 30 rad/s = 286 rpm) shows in the reference's
/// residual-torque curve as drag at its speed, and the diagnosis names it as friction.
#[test]
#[ignore = "slow"] // over a minute in the debug build: `cargo test -- --ignored`
fn friction_hump_is_seen_as_a_curve_and_named_as_friction() {
    let bench = GapBenchConfig::default_config();
    let cfg = DiagnosisConfig::default_config();
    let flight = FlightConfig::default_flight();
    let sc = Scenario::withheld(&platform::diagnosis::gap_bench::Withheld::One(Effect::FrictionHump), &bench);
    let train = vec![platform::diagnosis::gap_bench::record(&sc.rig, &flight, 51, 52, 150.0, "train").expect("record")];
    let hold: Vec<Log> = [61, 62]
        .iter()
        .map(|s| platform::diagnosis::gap_bench::record(&sc.rig, &flight, *s, s + 100, 100.0, "hold").expect("record"))
        .collect();
    let out =
        platform::diagnosis::diagnose(&train, &hold, &sc.reference, "nominal", &cfg, &|_| Ok(())).expect("diagnose");
    let d = &out.diagnosis;
    let found: Vec<&str> = d.accepted.iter().map(|a| a.label.as_str()).collect();
    println!("found {found:?}: {:?}", d.accepted.first().map(|a| &a.advice));
    assert_eq!(found.first().copied(), Some("friction_hump"));
    // Pooled over the four wheels (the hump is the same on each) and both directions: the torque
    // the reference misses, signed to oppose the motion, near rest and at the hump's speed.
    let (mut at_hump, mut n_hump, mut at_rest, mut n_rest) = (0.0, 0usize, 0.0, 0usize);
    for c in d.friction_curves.iter().filter(|c| c.model == "reference") {
        for b in c.bins.iter().filter(|b| b.segments > 0) {
            let mid = 0.5 * (b.lo_rpm + b.hi_rpm);
            println!(
                "wheel {} {:>6.0}..{:<6.0} rpm: {:>3} segments, residual {:+.3} mN m [{:+.3}, {:+.3}]",
                c.wheel,
                b.lo_rpm,
                b.hi_rpm,
                b.segments,
                1e3 * b.residual_torque_nm,
                1e3 * b.interval_nm[0],
                1e3 * b.interval_nm[1]
            );
            let drag = -b.residual_torque_nm * mid.signum() * b.segments as f64;
            if (150.0..=300.0).contains(&mid.abs()) {
                at_hump += drag;
                n_hump += b.segments;
            } else if mid.abs() <= 20.0 {
                at_rest += drag;
                n_rest += b.segments;
            }
        }
    }
    let (hump, rest) = (at_hump / n_hump.max(1) as f64, at_rest / n_rest.max(1) as f64);
    println!(
        "unexplained drag: {:.2} mN m at 150..300 rpm ({n_hump} segments; the hump is 2.5..3.0 there), {:.2} mN m within 20 rpm of rest ({n_rest} segments; the hump is below 0.55 there)",
        1e3 * hump,
        1e3 * rest
    );
    assert!(n_hump >= 10 && hump > 1.5e-3, "{hump}");
    assert!(rest.abs() < hump, "{rest} vs {hump}");
}

/// `--write-model`: the corrected rig TOML, every change commented; diagnosed again on the same
/// recordings it accepts nothing.
#[test]
#[ignore = "slow"] // over a minute in the debug build: `cargo test -- --ignored`
fn written_model_diagnosed_again_needs_nothing() {
    let dir = tmp("write");
    let flight = FlightConfig::default_flight();
    let bench = GapBenchConfig::default_config();
    // The rig: the nominal with Table 3's Coulomb friction x3 (a nominal-tier case).
    let case = bench.nominal.iter().find(|c| c.name == "coulomb_x3").cloned().expect("case");
    let sc = Scenario::nominal(Some(&case)).expect("scenario");
    let mut paths = Vec::new();
    for (i, (series, dur)) in [(31, 150.0), (41, 100.0), (42, 100.0)].into_iter().enumerate() {
        let log = platform::diagnosis::gap_bench::record(&sc.rig, &flight, series, series + 100, dur, &format!("r{i}"))
            .expect("record");
        let p = dir.join(format!("r{i}.csv"));
        log.write_csv(&p).expect("csv");
        paths.push(p);
    }
    let bin = env!("CARGO_BIN_EXE_platform");
    let diagnose = |model: Option<&PathBuf>, write: Option<&PathBuf>| {
        let mut c = Command::new(bin);
        c.arg("diagnose").arg(&paths[0]).arg("--holdout").arg(&paths[1]).arg(&paths[2]).arg("--quiet");
        if let Some(m) = model {
            c.arg("--model").arg(m);
        }
        if let Some(w) = write {
            c.arg("--write-model").arg(w);
        }
        let o = c.output().expect("diagnose");
        let out = String::from_utf8_lossy(&o.stdout).to_string();
        println!("{out}{}", String::from_utf8_lossy(&o.stderr));
        assert!(o.status.success());
        out
    };
    let corrected = dir.join("corrected.toml");
    let first = diagnose(None, Some(&corrected));
    assert!(first.contains("accepted coulomb_friction:mis_set (round 1)"), "{first}");
    let text = std::fs::read_to_string(&corrected).expect("corrected model");
    let comments: Vec<&str> = text.lines().filter(|l| l.contains("# diagnose:")).collect();
    println!("comments in the corrected model: {comments:#?}");
    assert!(comments.iter().any(|l| l.contains("coulomb_friction:mis_set")));
    let rig = RigConfig::parse(&text).expect("the corrected model loads");
    let c = rig.wheel_drive.friction.coulomb_nm;
    println!("corrected coulomb_nm = {c:?} (true {:?})", case.values);
    assert!((c[0] / case.values[0] - 1.0).abs() < 0.1, "{c:?}");
    let second = diagnose(Some(&corrected), None);
    assert!(second.contains("no change accepted"), "{second}");
}
