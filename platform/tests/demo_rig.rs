//! The shipped demo rig of "Model vs rig" (`assets/demo-rig.toml`): the nominal rig plus a
//! centre-of-mass offset, written as `extends = "nominal"` and the keys that differ. It must show
//! a gap and never trip by itself: left in Idle from a level start for 10 minutes it stays far
//! inside the tilt interlock.

use platform::executive::batch::{BatchOptions, run};
use platform::executive::experiment::Experiment;
use platform::fsw::config::FlightConfig;
use platform::hardware::simulated::InitialState;
use platform::sim::config::RigConfig;
use shared::telemetry::Telemetry;
use std::path::Path;

fn demo() -> RigConfig {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/demo-rig.toml");
    RigConfig::load(&p).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn the_demo_rig_is_the_nominal_rig_with_its_centre_of_mass_elsewhere() {
    let (demo, nominal) = (demo(), RigConfig::default_rig());
    println!("demo rig cm_offset_m {:?}, nominal {:?}", demo.platform.cm_offset_m, nominal.platform.cm_offset_m);
    assert_ne!(demo.platform.cm_offset_m, nominal.platform.cm_offset_m);
    let mut same = demo.clone();
    same.platform.cm_offset_m = nominal.platform.cm_offset_m;
    assert_eq!(same, nominal, "nothing else differs");
}

#[test]
fn the_demo_rig_stays_inside_the_tilt_interlock_for_ten_minutes_in_idle() {
    let flight = FlightConfig::default_flight();
    let exp = Experiment {
        name: "demo-rig-idle".into(),
        description: String::new(),
        duration_s: 600.0,
        seed: 1,
        rig: demo(),
        flight: None,
        // As `platform serve` starts it: level, gimbals at the RW lock, in Idle.
        initial: InitialState { gimbal_deg: [90.0; 4], ..Default::default() },
        steps: Vec::new(),
    };
    let mut tilt: Vec<(f64, f64)> = Vec::new();
    let mut obs = |t: &Telemetry| tilt.push((t.t_s, t.health.tilt_rad.to_degrees()));
    run(&exp, &flight, BatchOptions { out_dir: None, progress: false, observer: Some(&mut obs) }).expect("batch run");
    let max = tilt.iter().map(|p| p.1).fold(0.0, f64::max);
    for minute in 0..10 {
        let m = tilt.iter().filter(|p| (p.0 / 60.0) as usize == minute).map(|p| p.1).fold(0.0, f64::max);
        println!("minute {minute}: largest tilt {m:.1}°");
    }
    let trip = flight.interlocks.tilt_trip_deg;
    println!("largest tilt over 10 min in Idle {max:.1}° (interlock trips at {trip}°)");
    assert!(max > 5.0, "the rig swings: the gravity torque of its offset shows");
    assert!(max < trip - 5.0, "at least 5° from the trip level");
}
