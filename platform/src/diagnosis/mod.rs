//! Sim-to-real gap diagnosis (`platform diagnose`, docs/diagnosis.md): where a reference model and
//! recordings of the rig disagree, which unmodelled effect causes it, and how far adding it closes
//! the gap on recordings the fit never saw.
//!
//! Data flow: recordings ([`log`]) → windows re-simulated from estimated states ([`evaluate`]) →
//! candidates from the [`library`] fitted by Levenberg–Marquardt ([`fit`]) and accepted or refused
//! on held-out recordings ([`search`]) → the where-table ([`where_table`]), sensor checks
//! ([`consistency`]) → JSON and an HTML page ([`report`]). [`gap_bench`] proves it blind.

pub mod cli;
pub mod config;
pub mod consistency;
pub mod evaluate;
pub mod fit;
pub mod gap_bench;
pub mod library;
pub mod log;
pub mod report;
pub mod sanity;
pub mod search;
pub mod where_table;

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
    /// Fraction of this channel's gap above its noise closed by all accepted effects.
    pub gap_closed: f64,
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
    pub sigma: [f64; N_CH],
}

/// Diagnoses `train` (fitting) against `holdout` (scoring) with the reference model `reference`.
pub fn diagnose(
    train: &[Log],
    holdout: &[Log],
    reference: &ModelSpec,
    reference_name: &str,
    cfg: &DiagnosisConfig,
    progress: &dyn Fn(&str),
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
    let found = search::search(&train_ds, &hold_ds, reference, cfg, progress)?;
    let augmented = search::build_model(reference, &found.accepted);
    progress("where-table");
    let ref_p = Prepared::new(reference).map_err(|e| anyhow!("reference model: {e}"))?;
    let aug_p = Prepared::new(&augmented).map_err(|e| anyhow!("augmented model: {e}"))?;
    let flags: Vec<_> = holdout.iter().map(|l| where_table::regime_flags(l, &cfg.regimes)).collect();
    let where_ = vec![
        where_table::where_table("reference", &ref_p, &hold_ds, &flags),
        where_table::where_table("augmented", &aug_p, &hold_ds, &flags),
    ];
    let hs = &found.holdout_stats;
    let channels = (0..N_CH)
        .map(|c| {
            let info = CHANNELS[c];
            let rms = |s: &evaluate::Stats| s.rms_si(c, &sigma) * info.to_display;
            let before = hs[0].sum_sq[c] / hs[0].samples.max(1) as f64;
            let after = hs.last().map(|s| s.sum_sq[c] / s.samples.max(1) as f64).unwrap_or(before);
            ChannelRow {
                channel: info.name.to_string(),
                unit: info.unit.to_string(),
                noise_sigma: sigma[c] * info.to_display,
                holdout_rms_reference: rms(&hs[0]),
                holdout_rms_after: hs[1..].iter().map(rms).collect(),
                gap_closed: if before > 1.05 { ((before - after) / (before - 1.0)).clamp(-1.0, 1.0) } else { 0.0 },
            }
        })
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
        accepted: found.report,
        candidates: found.candidates,
        where_,
        channels,
        consistency,
        holdout_cost: hs.iter().map(|s| s.normalised()).collect(),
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
    Ok(Outcome { diagnosis, reference: reference.clone(), augmented, sigma })
}
