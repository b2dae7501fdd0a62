//! The shadow on frames of the simulated rig: a model equal to the rig stays in the noise band; a
//! rig with an effect the model lacks shows the gap on the channels it touches.

use super::*;
use crate::diagnosis::config::DiagnosisConfig;
use crate::diagnosis::gap_bench::command_series;
use crate::diagnosis::library::ModelSpec;
use crate::executive::batch::{BatchOptions, run};
use crate::executive::experiment::Experiment;
use crate::fsw::config::FlightConfig;
use crate::sim::config::RigConfig;
use shared::channels::{CHANNELS, GYRO, N_CH, WHEEL};
use shared::shadow::ShadowFrame;
use shared::telemetry::Telemetry;

/// Telemetry of `seconds` of the gap-bench command series (CMG, VSCMG, then RW) on `rig`.
fn frames(rig: &RigConfig, seconds: f64) -> Vec<Telemetry> {
    let flight = FlightConfig::default_flight();
    let (initial, steps) = command_series(3, seconds, flight.sequencer.operating_gimbal_deg);
    let exp = Experiment {
        name: "shadow-test".into(),
        description: String::new(),
        duration_s: seconds,
        seed: 11,
        rig: rig.clone(),
        flight: None,
        initial,
        steps,
    };
    let mut out = Vec::new();
    let mut obs = |t: &Telemetry| out.push(*t);
    run(&exp, &flight, BatchOptions { out_dir: None, progress: false, observer: Some(&mut obs) }).expect("batch run");
    out
}

fn shadow_of(frames: &[Telemetry], model: &RigConfig) -> Vec<ShadowFrame> {
    let diag = DiagnosisConfig::default_config();
    let cfg = ShadowConfig::default_config();
    let dt = FlightConfig::default_flight().executive.period_s;
    let mut r = ShadowRunner::new(&ModelSpec::from_rig(model.clone()), "test", dt, &cfg, &diag).expect("runner");
    frames.iter().filter_map(|f| r.push(f)).collect()
}

fn print(label: &str, f: &ShadowFrame) {
    println!("{label}: t = {:.1} s, horizon {:.0} s, band {}", f.t_s, f.horizon_s, f.noise_band_mean_r2);
    for c in 0..N_CH {
        println!("  {:<16} mean r² {:8.2}  share {:6.3}", CHANNELS[c].name, f.mean_r2[c], f.share[c]);
    }
    for r in &f.regimes {
        println!("  cell {:<22} {:<16} share {:6.3} mean r² {:.2}", r.regime, r.channel, r.share, r.mean_r2);
    }
}

#[test]
fn a_model_equal_to_the_rig_stays_in_the_noise_band() {
    let rig = RigConfig::default_rig();
    let out = shadow_of(&frames(&rig, 80.0), &rig);
    let last = out.last().expect("shadow frames");
    print("null rig", last);
    assert!(last.horizon_s > 50.0, "the horizon fills: {}", last.horizon_s);
    let worst = (0..N_CH).max_by(|a, b| last.mean_r2[*a].total_cmp(&last.mean_r2[*b])).unwrap_or(0);
    assert!(
        last.mean_r2.iter().all(|m| *m <= last.noise_band_mean_r2),
        "{} has mean r² {:.2} over the band {}",
        CHANNELS[worst].name,
        last.mean_r2[worst],
        last.noise_band_mean_r2
    );
    assert_eq!(last.worst_channel(), None);
    assert_eq!(last.dropped_frames, 0);
    // Frames come at the configured rate, each with the series since the one before.
    let span = last.t_s - out[0].t_s;
    let rate = (out.len() - 1) as f64 / span;
    let samples: usize = out.iter().skip(1).map(|f| f.series.len()).sum();
    println!("{} frames at {rate:.2} Hz, {:.1} series samples/s", out.len(), samples as f64 / span);
    assert!((rate - 4.0).abs() < 0.1, "publish rate {rate}");
    assert!((samples as f64 / span - 10.0).abs() < 0.3, "series rate");
}

#[test]
fn tripled_viscous_friction_shows_on_the_wheels_and_the_rates() {
    let model = RigConfig::default_rig();
    let mut rig = model.clone();
    for b in &mut rig.wheel_drive.friction.viscous_nm_s_per_rad {
        *b *= 3.0;
    }
    let out = shadow_of(&frames(&rig, 80.0), &model);
    let last = out.last().expect("shadow frames");
    print("viscous friction tripled", last);
    let touched = |c: usize| (GYRO..GYRO + 3).contains(&c) || (WHEEL..WHEEL + 4).contains(&c);
    let worst = last.worst_channel().expect("a channel above the band");
    assert!(touched(worst), "worst channel {}", CHANNELS[worst].name);
    for c in WHEEL..WHEEL + 4 {
        assert!(last.mean_r2[c] > last.noise_band_mean_r2, "{} {:.2}", CHANNELS[c].name, last.mean_r2[c]);
    }
    let share: f64 = (0..N_CH).filter(|c| touched(*c)).map(|c| last.share[c]).sum();
    println!("wheel speeds and gyro carry {:.1} % of the unexplained error", 100.0 * share);
    assert!(share > 0.8);
    let top = last.regimes.first().expect("regime cells");
    assert!(
        top.channel.starts_with("wheel_speed") || top.channel.starts_with("gyro"),
        "top cell {} / {}",
        top.regime,
        top.channel
    );
}

#[test]
fn a_gap_in_the_frames_is_counted_and_the_shadow_starts_again() {
    let rig = RigConfig::default_rig();
    let mut f = frames(&rig, 30.0);
    f.drain(2000..2150);
    let out = shadow_of(&f, &rig);
    let last = out.last().expect("shadow frames");
    println!(
        "dropped {} frames; last frame at {:.1} s, window from {:.1} s",
        last.dropped_frames, last.t_s, last.window_t0_s
    );
    assert_eq!(last.dropped_frames, 150);
    assert!(last.t_s > 29.0, "the shadow went on after the gap: {}", last.t_s);
    // No second start-up skip: the rig's estimator did not restart, only the shadow did.
    let after = out.iter().find(|s| s.t_s > 10.75).expect("a frame after the gap");
    println!("first frame after the gap: t = {:.2} s, window from {:.2} s", after.t_s, after.window_t0_s);
    assert!(after.window_t0_s >= 10.75 && after.t_s < 11.5);
}
