//! Sim-to-real gap diagnosis (`platform diagnose`, docs/diagnosis.md): where a reference model and
//! recordings of the rig disagree, which unmodelled effect causes it, and how far adding it closes
//! the gap on recordings the fit never saw.
//!
//! Data flow: recordings ([`log`]) → windows re-simulated from estimated states ([`evaluate`]) →
//! candidates from the [`library`] fitted by Levenberg–Marquardt ([`fit`]) and accepted or refused
//! on held-out recordings ([`search`]) → the where-table ([`where_table`]), sensor checks
//! ([`consistency`]) → JSON and an HTML page ([`report`]). [`gap_bench`] proves it blind.

pub mod change;
pub mod cli;
pub mod config;
pub mod consistency;
pub mod evaluate;
pub mod fit;
pub mod friction_curve;
pub mod gap_bench;
pub mod independent;
pub mod library;
pub mod log;
pub mod report;
pub mod sanity;
pub mod search;
pub mod split;
pub mod where_table;
pub mod write_model;

use anyhow::{Result, anyhow, bail};
use config::DiagnosisConfig;
use evaluate::{Dataset, Prepared, noise_sigma};
use library::ModelSpec;
use log::{CHANNELS, Log, N_CH};
use serde::Serialize;
use std::collections::BTreeMap;
use std::time::Instant;

/// Per channel: held-out RMS before and after, in display units.
#[derive(Debug, Clone, Serialize)]
pub struct ChannelRow {
    pub channel: String,
    pub unit: String,
    /// The white-noise σ the residuals are divided by.
    pub noise_sigma: f64,
    /// Held-out simulation RMS of the reference model.
    pub holdout_rms_reference: f64,
    /// ... after each accepted effect, in order.
    pub holdout_rms_after: Vec<f64>,
    /// Held-out mean r² the corrected model scores on its own bootstrap data (the floor).
    pub achievable_floor: f64,
    /// Fraction of this channel's gap above its achievable floor closed by all accepted changes
    /// (`None`: the reference is within 5 % of the floor on this channel).
    pub gap_closed: Option<f64>,
}

/// How far the accepted changes shrink the gap, against an honest floor.
#[derive(Debug, Clone, Serialize)]
pub struct HowFar {
    /// Held-out mean normalised r² of the reference model.
    pub reference_cost: f64,
    /// ... of the corrected model (the reference with every accepted change).
    pub corrected_cost: f64,
    /// Pure white noise scores 1.
    pub noise_floor: f64,
    /// What the corrected model scores on data simulated from itself around the same windows with
    /// the measured noise (parametric bootstrap): start-state errors and noise, no model error.
    pub achievable_floor: f64,
    /// Standard uncertainty of the floor: the noise's scatter of a held-out cost (the spread between
    /// the bootstrap's draws, window by window) and the bootstrap's systematic error, combined; a
    /// cost within 2 of these of the floor cannot be told from it.
    pub achievable_floor_se: f64,
    /// (reference − corrected) / (reference − achievable floor); `None` when the reference has no
    /// gap above that floor.
    pub gap_closed: Option<f64>,
    /// The share with the floor at ± 2 standard errors.
    pub gap_closed_interval: Option<[f64; 2]>,
    pub note: String,
}

/// The figures of the run.
#[derive(Debug, Clone, Serialize)]
pub struct RunInfo {
    pub wall_s: f64,
    pub simulations: usize,
    pub training_windows: usize,
    pub holdout_windows: usize,
    pub threads: usize,
}

/// Told what the diagnosis is doing as it goes; an error (a cancel) stops it with that error.
pub type Progress<'a> = &'a dyn Fn(&str) -> Result<()>;

/// Everything `platform diagnose` finds (the `--json` document).
#[derive(Debug, Clone, Serialize)]
pub struct Diagnosis {
    pub reference_model: String,
    pub training: Vec<String>,
    pub holdout: Vec<String>,
    pub accepted: Vec<search::AcceptedEffect>,
    pub candidates: Vec<search::CandidateScore>,
    /// The where-table of the reference model (the gap) and of the augmented one (what remains).
    #[serde(rename = "where")]
    pub where_: Vec<where_table::WhereTable>,
    pub channels: Vec<ChannelRow>,
    pub consistency: Vec<consistency::ConsistencyCheck>,
    /// Held-out mean normalised cost: the reference, then after each accepted effect.
    pub holdout_cost: Vec<f64>,
    pub how_far: HowFar,
    /// Per wheel, the torque the reference and the corrected model leave unexplained, against
    /// wheel speed (training recordings).
    pub friction_curves: Vec<friction_curve::FrictionCurve>,
    pub thresholds: BTreeMap<String, f64>,
    pub run: RunInfo,
    /// Warnings about the recordings (sanity checks before fitting, and others).
    pub warnings: Vec<String>,
}

/// What the report's plots need beyond the JSON.
pub struct Outcome {
    pub diagnosis: Diagnosis,
    pub reference: ModelSpec,
    pub augmented: ModelSpec,
    /// The accepted changes with their parameters, in order (what built `augmented`).
    pub applied: Vec<search::Applied>,
    pub sigma: [f64; N_CH],
}

/// Diagnoses `train` (fitting) against `holdout` (scoring) with the reference model `reference`.
pub fn diagnose(
    train: &[Log],
    holdout: &[Log],
    reference: &ModelSpec,
    reference_name: &str,
    cfg: &DiagnosisConfig,
    progress: Progress,
) -> Result<Outcome> {
    let started = Instant::now();
    if train.is_empty() {
        bail!("diagnose: no training recordings");
    }
    if holdout.is_empty() {
        bail!("diagnose: no held-out recordings (give --holdout, recorded with different commands)");
    }
    let period = reference.rig.integrator.control_period_s;
    for l in train.iter().chain(holdout) {
        if (l.dt_s - period).abs() > 1e-3 * period {
            bail!(
                "{}: sampled every {} s but the model's control period is {period} s (integrator.control_period_s)",
                l.source,
                l.dt_s
            );
        }
    }
    // Unit errors refuse the recordings here, before any fit (sanity.rs); the rest are warnings.
    let mut warnings = sanity::check(train, &reference.rig, &cfg.sanity)?;
    warnings.extend(sanity::check(holdout, &reference.rig, &cfg.sanity)?);
    let sigma = noise_sigma(train, &cfg.noise_floor);
    let train_ds = Dataset::new(train, &cfg.windows, sigma, cfg.windows.fit_max_windows);
    let hold_ds = Dataset::new(holdout, &cfg.windows, sigma, cfg.windows.holdout_max_windows * holdout.len());
    for (ds, what) in [(&train_ds, "training"), (&hold_ds, "held-out")] {
        if ds.windows.is_empty() {
            bail!(
                "the {what} recordings are too short: each needs more than {} s (windows.skip_start_s + windows.length_s)",
                cfg.windows.skip_start_s + cfg.windows.length_s
            );
        }
    }
    warnings.extend(evidence_warnings(train, &train_ds, &hold_ds, cfg));
    let found = search::search(&train_ds, &hold_ds, reference, cfg, progress)?;
    warnings.extend(found.stopped.clone());
    let augmented = search::build_model(reference, &found.accepted);
    progress("where-table")?;
    let ref_p = Prepared::new(reference).map_err(|e| anyhow!("reference model: {e}"))?;
    let aug_p = Prepared::new(&augmented).map_err(|e| anyhow!("augmented model: {e}"))?;
    let flags: Vec<_> = holdout.iter().map(|l| where_table::regime_flags(l, &cfg.regimes)).collect();
    let where_ = vec![
        where_table::where_table("reference", &ref_p, &hold_ds, &flags),
        where_table::where_table("augmented", &aug_p, &hold_ds, &flags),
    ];
    progress("achievable floor (bootstrap)")?;
    let (floor, floor_se) = hold_ds.bootstrap_floor(&aug_p, cfg.floor.draws);
    let hs = &found.holdout_stats;
    let how_far = how_far(hs, &floor, floor_se, cfg);
    let mut accepted = found.report;
    let gap = how_far.reference_cost - how_far.achievable_floor.min(how_far.corrected_cost);
    for (i, a) in accepted.iter_mut().enumerate() {
        a.holdout_gap_closed = how_far.gap_closed.map(|_| (hs[i].normalised() - hs[i + 1].normalised()) / gap);
    }
    if how_far.gap_closed.is_none() {
        warnings.push(how_far.note.clone());
    }
    let channels = (0..N_CH)
        .map(|c| {
            let info = CHANNELS[c];
            let rms = |s: &evaluate::Stats| s.rms_si(c, &sigma) * info.to_display;
            let per = |s: &evaluate::Stats| s.sum_sq[c] / s.samples.max(1) as f64;
            let (before, after, fl) = (per(&hs[0]), hs.last().map(per).unwrap_or(per(&hs[0])), per(&floor));
            ChannelRow {
                channel: info.name.to_string(),
                unit: info.unit.to_string(),
                noise_sigma: sigma[c] * info.to_display,
                holdout_rms_reference: rms(&hs[0]),
                holdout_rms_after: hs[1..].iter().map(rms).collect(),
                achievable_floor: fl,
                gap_closed: (before > 1.05 * fl).then(|| (before - after) / (before - fl)),
            }
        })
        .collect();
    progress("friction curves")?;
    let friction_curves = [("reference", &ref_p), ("corrected", &aug_p)]
        .into_iter()
        .flat_map(|(n, p)| friction_curve::friction_curves(n, p, &train_ds, &reference.rig, &cfg.friction_curve))
        .collect();
    let rig = &reference.rig;
    let all: Vec<Log> = train.iter().chain(holdout).cloned().collect();
    let cc = &cfg.consistency;
    let mut consistency = vec![consistency::gyro_vs_attitude(&all, cc)];
    consistency.extend(consistency::magnetometer_norm(&all, rig, cc));
    consistency.extend(consistency::sun_vs_attitude(&all, rig, cc));
    let a = &cfg.accept;
    let thresholds = BTreeMap::from([
        ("min_holdout_improvement".to_string(), a.min_holdout_improvement),
        ("min_each_holdout_improvement".to_string(), a.min_each_holdout_improvement),
        ("bound_margin".to_string(), a.bound_margin),
    ]);
    let diagnosis = Diagnosis {
        reference_model: reference_name.to_string(),
        training: train.iter().map(|l| l.name.clone()).collect(),
        holdout: holdout.iter().map(|l| l.name.clone()).collect(),
        accepted,
        candidates: found.candidates,
        where_,
        channels,
        consistency,
        holdout_cost: hs.iter().map(|s| s.normalised()).collect(),
        how_far,
        friction_curves,
        thresholds,
        run: RunInfo {
            wall_s: started.elapsed().as_secs_f64(),
            simulations: found.simulations,
            training_windows: train_ds.windows.len(),
            holdout_windows: hold_ds.windows.len(),
            threads: rayon::current_num_threads(),
        },
        warnings,
    };
    Ok(Outcome { diagnosis, reference: reference.clone(), augmented, applied: found.accepted, sigma })
}

/// Whether a held-out `cost` is above the achievable floor `floor` by more than the floor's
/// uncertainty (2 standard errors, or `floor.min_gap_above_floor` of it), and that standard
/// error: the noise's scatter `noise_se` and the bootstrap's own systematic error (measured on
/// the gap-bench's tiers, `floor.systematic_uncertainty`).
pub fn gap_above_floor(cost: f64, floor: f64, noise_se: f64, cfg: &DiagnosisConfig) -> (bool, f64) {
    let se = noise_se.hypot(cfg.floor.systematic_uncertainty);
    (cost - floor > (cfg.floor.min_gap_above_floor * floor).max(2.0 * se), se)
}

/// The reference's and the corrected model's held-out costs against the floors.
fn how_far(hs: &[evaluate::Stats], floor: &evaluate::Stats, noise_se: f64, cfg: &DiagnosisConfig) -> HowFar {
    let reference_cost = hs[0].normalised();
    let corrected_cost = hs.last().map(|s| s.normalised()).unwrap_or(reference_cost);
    let achievable_floor = floor.normalised();
    // Within 2 standard errors of the floor (or the configured fraction), the reference has no gap.
    let (has_gap, se) = gap_above_floor(reference_cost, achievable_floor, noise_se, cfg);
    // The floor is an estimate: a corrected model below it has closed the whole gap, not more.
    let share = |fl: f64| {
        let gap = reference_cost - fl.min(corrected_cost);
        if gap > 0.0 { ((reference_cost - corrected_cost) / gap).clamp(0.0, 1.0) } else { 1.0 }
    };
    let gap_closed = has_gap.then(|| share(achievable_floor));
    let gap_closed_interval = has_gap.then(|| [share(achievable_floor - 2.0 * se), share(achievable_floor + 2.0 * se)]);
    let note = match (gap_closed, gap_closed_interval) {
        (Some(g), Some([lo, hi])) => format!(
            "held-out mean r²: reference {reference_cost:.4}, corrected {corrected_cost:.4}, achievable floor \
             {achievable_floor:.4} ± {se:.4} (noise alone 1): {:.1} % of the gap above the achievable floor closed \
             ({:.0}–{:.0} % with the floor ± 2 standard errors){}",
            100.0 * g,
            100.0 * lo,
            100.0 * hi,
            if corrected_cost <= achievable_floor + 2.0 * se { "; the corrected model is at the floor" } else { "" }
        ),
        _ => format!(
            "the reference model has no held-out gap above the achievable floor (reference {reference_cost:.4}, \
             floor {achievable_floor:.4} ± {se:.4}, noise alone 1): nothing to close, no share is given"
        ),
    };
    HowFar {
        reference_cost,
        corrected_cost,
        noise_floor: 1.0,
        achievable_floor,
        achievable_floor_se: se,
        gap_closed,
        gap_closed_interval,
        note,
    }
}

/// Warnings when the recordings are too short or never visit the regime an effect shows in.
fn evidence_warnings(train: &[Log], train_ds: &Dataset, hold_ds: &Dataset, cfg: &DiagnosisConfig) -> Vec<String> {
    let ev = &cfg.evidence;
    let mut w = Vec::new();
    let len = cfg.windows.length_s;
    if train_ds.windows.len() < ev.min_training_windows {
        w.push(format!(
            "too little training data: {} windows of {len} s (the acceptance thresholds were calibrated on \
             at least {}); an accepted effect is weakly supported — record longer sessions",
            train_ds.windows.len(),
            ev.min_training_windows
        ));
    }
    if hold_ds.windows.len() < ev.min_holdout_windows {
        w.push(format!(
            "too little held-out data: {} windows of {len} s (at least {} wanted); the held-out test is weak",
            hold_ds.windows.len(),
            ev.min_holdout_windows
        ));
    }
    // Occupancy of each regime over the training recordings (any channel flagged).
    let mut hits = [0usize; where_table::REGIMES.len()];
    let mut n = 0usize;
    for l in train {
        for f in where_table::regime_flags(l, &cfg.regimes) {
            let any = f.iter().fold(0u8, |a, b| a | b);
            for (i, h) in hits.iter_mut().enumerate() {
                *h += usize::from(any & (1 << i) != 0);
            }
            n += 1;
        }
    }
    let what = [
        (
            "wheel_near_zero",
            "wheel speeds never near zero: stiction and Stribeck friction are not identifiable (run the wheels through zero)",
        ),
        (
            "command_opposes_speed",
            "the wheel command never opposes the wheel speed: the braking torque is not identifiable (decelerate a spinning wheel)",
        ),
        (
            "inside_dead_zone",
            "wheel commands never inside the dead-zone: a dead-zone is not identifiable (small commands near zero)",
        ),
        ("thruster_firing", "no thruster firing: thrust errors are not identifiable (fly a thruster segment)"),
        (
            "gimbal_transient",
            "no gimbal rate steps: the gimbal servo lag is not identifiable (CMG or VSCMG set-point steps)",
        ),
        (
            "large_tilt",
            "the platform never tilts far: a centre-of-mass offset below the pivot is weakly identifiable (tilt set-points of a few degrees)",
        ),
    ];
    for (regime, message) in what {
        if let Some(i) = where_table::REGIMES.iter().position(|r| *r == regime) {
            let frac = hits[i] as f64 / n.max(1) as f64;
            if frac < ev.min_regime_fraction {
                w.push(format!("{message} ({regime}: {:.2} % of the training samples)", 100.0 * frac));
            }
        }
    }
    w
}
