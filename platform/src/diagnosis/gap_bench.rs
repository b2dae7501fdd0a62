//! `platform gap-bench`: the diagnosis proven blind. For each library effect, and for several
//! seeds, the simulated rig (every effect on, Table 1's sensor noise) records a training session
//! and held-out sessions — with different command series — with that effect on at a known value,
//! while the reference model lacks it; the diagnosis must name it, find its parameters and close
//! the held-out gap. Null runs (nothing withheld) must flag nothing; pairs withheld together must
//! both be found.
//!
//! The recordings are the telemetry frames the batch runner produces (what a session records),
//! taken from its observer instead of through a file, so a bench of a hundred runs does not write
//! gigabytes.

use super::config::DiagnosisConfig;
use super::evaluate::{Dataset, Prepared, noise_sigma};
use super::library::{Effect, GyroErrors, ModelSpec};
use super::log::Log;
use crate::batch::{BatchOptions, run};
use crate::config::RigConfig;
use crate::experiment::{Experiment, Step};
use crate::fsw::config::FlightConfig;
use crate::hardware::simulated::InitialState;
use anyhow::{Context, Result, anyhow, bail};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use shared::mode::{Command, Mode};
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

/// `assets/gap_bench.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GapBenchConfig {
    pub train_duration_s: f64,
    pub holdout_duration_s: f64,
    pub holdout_recordings: usize,
    pub seeds: u64,
    pub null_runs: u64,
    pub pairs: Vec<[String; 2]>,
    pub triples: Vec<[String; 3]>,
    pub truth: BTreeMap<String, Vec<f64>>,
}

impl GapBenchConfig {
    pub const DEFAULT_TOML: &'static str = include_str!("../../../assets/gap_bench.toml");

    pub fn default_config() -> GapBenchConfig {
        Self::parse(Self::DEFAULT_TOML).unwrap_or_else(|e| panic!("assets/gap_bench.toml is invalid: {e}"))
    }

    pub fn parse(text: &str) -> Result<GapBenchConfig> {
        let c: GapBenchConfig = toml::from_str(text).map_err(|e| anyhow!("{}", e.to_string().trim_end()))?;
        for e in Effect::ALL {
            let v = c.truth.get(e.name()).ok_or_else(|| anyhow!("truth.{}: missing", e.name()))?;
            if v.len() != e.n_params() {
                bail!(
                    "truth.{}: {} values, the effect has {} ({:?})",
                    e.name(),
                    v.len(),
                    e.n_params(),
                    e.param_names()
                );
            }
        }
        for k in c.truth.keys() {
            Effect::from_name(k).ok_or_else(|| anyhow!("truth.{k}: no such effect"))?;
        }
        for p in c.pairs.iter().map(|p| p.as_slice()).chain(c.triples.iter().map(|t| t.as_slice())) {
            for n in p {
                Effect::from_name(n).ok_or_else(|| anyhow!("pairs: no such effect `{n}`"))?;
            }
        }
        if !(c.train_duration_s > 0.0 && c.holdout_duration_s > 0.0 && c.holdout_recordings > 0) {
            bail!("train_duration_s, holdout_duration_s and holdout_recordings must be positive");
        }
        Ok(c)
    }

    pub fn truth_of(&self, e: Effect) -> Vec<f64> {
        self.truth.get(e.name()).cloned().unwrap_or_default()
    }
}

/// A seeded command series. It starts with the gimbals at the CMG operating angle and the wheels
/// at a momentum-free 1500 rpm: VSCMG then CMG set-point steps (gimbal motion, servo lag), then cycles of RW with a
/// wheel bias (viscous friction, braking), RW with the wheels near zero (stiction, Stribeck,
/// dead-zone) and thrusters (pulsed firing). Set-points, excitations and biases are drawn from
/// `seed`. (CMG modes come first because RW mode locks the gimbals at 90°, 5° from the travel trip;
/// the flight software slews the gimbals there in VSCMG mode when the series asks for RW.)
pub fn command_series(seed: u64, duration_s: f64, operating_gimbal_deg: f64) -> (InitialState, Vec<Step>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut steps = Vec::new();
    let mut at = |t: f64, c: Command| steps.push(Step { t_s: t, command: c });
    let target = |rng: &mut ChaCha8Rng, tilt: f64, yaw: f64| Command::SetAttitudeTarget {
        euler_deg: [rng.random_range(-tilt..tilt), rng.random_range(-tilt..tilt), rng.random_range(-yaw..yaw)],
    };
    let excite = |rng: &mut ChaCha8Rng, d: f64| Command::Excitation {
        amplitude_n_m: std::array::from_fn(|_| rng.random_range(0.02..0.06)),
        frequency_hz: rng.random_range(0.1..0.35),
        duration_s: d,
    };
    // No automatic momentum dumps: their thruster firing inside the RW and CMG cycles gave null
    // runs false positives (aero_drag, gyro_scale, inertia_error on a trial seed); the series keeps
    // the wheels inside their trips by its own design, mostly.
    at(0.0, Command::SetAutoDump { enabled: false });
    at(0.0, Command::SetMode { mode: Mode::Vscmg, confirm: false });
    for dt in [0.5, 6.0, 12.0] {
        at(dt, target(&mut rng, 2.0, 12.0));
    }
    at(18.0, Command::SetMode { mode: Mode::Cmg, confirm: false });
    for dt in [18.5, 24.0, 30.0] {
        at(dt, target(&mut rng, 2.0, 12.0));
    }
    let mut t = 36.0;
    while t < duration_s {
        // RW with a bias: viscous friction, braking (commands opposing the speed), gyroscopic terms.
        let bias = rng.random_range(400.0..700.0) * if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        at(t, Command::SetMode { mode: Mode::Rw, confirm: false });
        at(t, Command::SetWheelBias { rpm: bias });
        at(t + 3.0, target(&mut rng, 5.0, 30.0));
        at(t + 5.0, excite(&mut rng, 7.0));
        at(t + 13.0, target(&mut rng, 4.0, 20.0));
        t += 20.0;
        // RW, wheels near zero: stiction, Stribeck, dead-zone, Coulomb sign changes.
        at(t, Command::SetWheelBias { rpm: 0.0 });
        at(t + 0.5, target(&mut rng, 5.0, 30.0));
        at(t + 2.0, excite(&mut rng, 8.0));
        at(t + 11.0, target(&mut rng, 5.0, 30.0));
        at(t + 16.0, target(&mut rng, 3.0, 10.0));
        t += 20.0;
        // Thrusters: pulsed firing (thrust magnitude, delays).
        at(t, Command::SetMode { mode: Mode::Thrusters, confirm: true });
        at(t + 1.0, target(&mut rng, 4.0, 30.0));
        at(t + 8.0, target(&mut rng, 4.0, 30.0));
        t += 16.0;
    }
    steps.retain(|s| s.t_s < duration_s);
    // The wheels in the cluster's momentum-free pattern (+, −, +, −), the gimbals at the CMG
    // operating angle (assets/flight.toml [sequencer]), so VSCMG starts without a slew.
    let initial = InitialState {
        wheel_rpm: [1500.0, -1500.0, 1500.0, -1500.0],
        gimbal_deg: [operating_gimbal_deg; 4],
        ..InitialState::default()
    };
    (initial, steps)
}

/// Records one session of the series `series_seed` on `rig` (sensor noise seeded by `noise_seed`).
pub fn record(
    rig: &RigConfig,
    flight: &FlightConfig,
    series_seed: u64,
    noise_seed: u64,
    duration_s: f64,
    name: &str,
) -> Result<Log> {
    let (initial, steps) = command_series(series_seed, duration_s, flight.sequencer.operating_gimbal_deg);
    let exp = Experiment {
        name: name.to_string(),
        description: "gap-bench recording".into(),
        duration_s,
        seed: noise_seed,
        rig: rig.clone(),
        flight: None,
        initial,
        steps,
    };
    let mut frames = Vec::with_capacity((duration_s / flight.executive.period_s) as usize + 1);
    let mut obs = |t: &shared::telemetry::Telemetry| frames.push(*t);
    let summary = run(&exp, flight, BatchOptions { out_dir: None, progress: false, observer: Some(&mut obs) })
        .with_context(|| format!("recording {name}"))?;
    // IACS_GAP_BENCH_EVENTS=1 prints each recording's events (mode changes, trips, dumps).
    if std::env::var("IACS_GAP_BENCH_EVENTS").is_ok_and(|v| v == "1") {
        for e in &summary.events {
            eprintln!("{name} {:8.3} {:?} {}", e.t_s, e.kind, e.message);
        }
    }
    Log::from_telemetry(name, &frames)
}

/// What is withheld in one run.
#[derive(Debug, Clone, PartialEq)]
pub enum Withheld {
    Null,
    One(Effect),
    /// Two or three effects withheld together.
    Many(Vec<Effect>),
}

impl Withheld {
    pub fn effects(&self) -> Vec<Effect> {
        match self {
            Withheld::Null => vec![],
            Withheld::One(e) => vec![*e],
            Withheld::Many(v) => v.clone(),
        }
    }
    pub fn label(&self) -> String {
        match self {
            Withheld::Null => "null".into(),
            Withheld::One(e) => e.name().into(),
            Withheld::Many(v) => v.iter().map(|e| e.name()).collect::<Vec<_>>().join("+"),
        }
    }
}

/// One run's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct RunResult {
    pub withheld: String,
    pub seed: u64,
    /// Accepted effects, in order.
    pub found: Vec<String>,
    /// The first accepted effect is the withheld one (single effects).
    pub top1_hit: bool,
    /// Every withheld effect was accepted (pairs, triples).
    pub all_found: bool,
    /// Per withheld effect found: ‖θ̂ − θ‖ / ‖θ‖.
    pub parameter_error: BTreeMap<String, f64>,
    /// Held-out gap closed relative to the true model: (C_ref − C_aug) / (C_ref − C_true).
    pub holdout_gap_closed: f64,
    pub reference_cost: f64,
    pub augmented_cost: f64,
    pub true_cost: f64,
    pub diagnose_s: f64,
}

/// Runs one case: records, diagnoses, scores against the truth.
pub fn run_case(
    withheld: &Withheld,
    seed: u64,
    bench: &GapBenchConfig,
    cfg: &DiagnosisConfig,
    train_s: f64,
    holdout_s: f64,
    dump: Option<&Path>,
) -> Result<RunResult> {
    let nominal = RigConfig::default_rig();
    let flight = FlightConfig::default_flight();
    let mut rig = nominal.clone();
    let mut reference = ModelSpec { rig: nominal.clone(), gyro: GyroErrors::default() };
    let mut truth_model = reference.clone();
    for e in withheld.effects() {
        let theta = bench.truth_of(e);
        e.inject(&theta, &mut rig);
        e.apply(&theta, &mut truth_model);
        e.remove(&mut reference);
    }
    // Seeds: the series of the training and held-out recordings differ; so does the noise.
    let base = 1000 * seed + 7;
    let train = vec![record(&rig, &flight, base, base + 1, train_s, &format!("train-s{seed}"))?];
    let holdout: Vec<Log> = (0..bench.holdout_recordings as u64)
        .map(|i| record(&rig, &flight, base + 10 + i, base + 20 + i, holdout_s, &format!("holdout{}-s{seed}", i + 1)))
        .collect::<Result<_>>()?;
    let started = Instant::now();
    let out = super::diagnose(&train, &holdout, &reference, "gap-bench reference", cfg, &|_| {})?;
    let diagnose_s = started.elapsed().as_secs_f64();
    if let Some(dir) = dump {
        std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create", dir.display()))?;
        super::report::write_json(&out, &dir.join(format!("{}-seed{seed}.json", withheld.label())))?;
    }
    let d = &out.diagnosis;
    let found: Vec<String> = d.accepted.iter().map(|a| a.effect.clone()).collect();
    let wanted = withheld.effects();
    let top1_hit = match withheld {
        Withheld::One(e) => found.first().map(String::as_str) == Some(e.name()),
        _ => false,
    };
    let all_found = wanted.iter().all(|e| found.iter().any(|f| f == e.name()));
    let mut parameter_error = BTreeMap::new();
    for e in &wanted {
        if let Some(a) = d.accepted.iter().find(|a| a.effect == e.name()) {
            let truth = bench.truth_of(*e);
            let est: Vec<f64> =
                e.param_names().iter().map(|n| a.parameters.get(n).copied().unwrap_or(f64::NAN)).collect();
            let num: f64 = est.iter().zip(&truth).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
            let den: f64 = truth.iter().map(|b| b * b).sum::<f64>().sqrt();
            parameter_error.insert(e.name().to_string(), num / den.max(1e-300));
        }
    }
    // The true model's held-out cost: the floor that no model of this family can beat.
    let sigma = noise_sigma(&train, &cfg.noise_floor);
    let hold_ds = Dataset::new(&holdout, &cfg.windows, sigma, cfg.windows.holdout_max_windows * holdout.len());
    let prep = |m: &ModelSpec| Prepared::new(m).map_err(|e| anyhow!("{e}"));
    let c_true = hold_ds.stats(&prep(&truth_model)?).normalised();
    // The diagnosis scored the reference on the same held-out windows with the same σ.
    let c_ref = d.holdout_cost[0];
    let c_aug = d.holdout_cost.last().copied().unwrap_or(c_ref);
    let gap = c_ref - c_true;
    Ok(RunResult {
        withheld: withheld.label(),
        seed,
        found,
        top1_hit,
        all_found,
        parameter_error,
        holdout_gap_closed: if gap > 1e-9 { (c_ref - c_aug) / gap } else { f64::NAN },
        reference_cost: c_ref,
        augmented_cost: c_aug,
        true_cost: c_true,
        diagnose_s,
    })
}

/// The bench's summary rows.
#[derive(Debug, Clone, Serialize)]
pub struct EffectRow {
    pub effect: String,
    pub runs: usize,
    pub top1_hit_rate: f64,
    pub median_parameter_error: f64,
    /// Fraction of the runs' found effects whose parameters are within 10 % of the truth.
    pub parameters_within_10_percent: f64,
    pub median_holdout_gap_closed: f64,
    pub median_diagnose_s: f64,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Summarises runs of one withheld label.
pub fn summarise(label: &str, runs: &[RunResult]) -> EffectRow {
    let mine: Vec<&RunResult> = runs.iter().filter(|r| r.withheld == label).collect();
    let n = mine.len().max(1) as f64;
    EffectRow {
        effect: label.to_string(),
        runs: mine.len(),
        top1_hit_rate: mine.iter().filter(|r| r.top1_hit || (label.contains('+') && r.all_found)).count() as f64 / n,
        median_parameter_error: median(mine.iter().flat_map(|r| r.parameter_error.values().copied()).collect()),
        parameters_within_10_percent: {
            let errs: Vec<f64> = mine.iter().flat_map(|r| r.parameter_error.values().copied()).collect();
            errs.iter().filter(|e| **e <= 0.10).count() as f64 / errs.len().max(1) as f64
        },
        median_holdout_gap_closed: median(mine.iter().map(|r| r.holdout_gap_closed).collect()),
        median_diagnose_s: median(mine.iter().map(|r| r.diagnose_s).collect()),
    }
}

/// The printed table.
pub fn table(rows: &[EffectRow], nulls: &[RunResult]) -> String {
    let mut s = format!(
        "{:<40} {:>5} {:>9} {:>11} {:>9} {:>11} {:>9}\n",
        "withheld", "runs", "top-1/all", "param err", "<=10 %", "gap closed", "diag [s]"
    );
    for r in rows {
        s += &format!(
            "{:<40} {:>5} {:>8.0}% {:>10.1}% {:>8.0}% {:>10.1}% {:>9.1}\n",
            r.effect,
            r.runs,
            100.0 * r.top1_hit_rate,
            100.0 * r.median_parameter_error,
            100.0 * r.parameters_within_10_percent,
            100.0 * r.median_holdout_gap_closed,
            r.median_diagnose_s
        );
    }
    let fp = nulls.iter().filter(|r| !r.found.is_empty()).count();
    s += &format!(
        "null runs: {} of {} flagged an effect (false-positive rate {:.1} %){}\n",
        fp,
        nulls.len(),
        100.0 * fp as f64 / nulls.len().max(1) as f64,
        nulls
            .iter()
            .filter(|r| !r.found.is_empty())
            .map(|r| format!(" [seed {}: {}]", r.seed, r.found.join(",")))
            .collect::<String>()
    );
    s
}

/// Writes results as JSON.
pub fn write_json(path: &Path, rows: &[EffectRow], runs: &[RunResult]) -> Result<()> {
    let v = serde_json::json!({ "summary": rows, "runs": runs });
    std::fs::write(path, serde_json::to_string_pretty(&v)?).with_context(|| format!("{}: cannot write", path.display()))
}
