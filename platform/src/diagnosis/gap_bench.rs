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

use super::change::{Change, Kind};
use super::config::DiagnosisConfig;
use super::evaluate::{Dataset, Prepared, noise_sigma};
use super::library::{Effect, ModelSpec};
use super::log::Log;
use crate::config::{self, ConfigError, invalid};
use crate::executive::batch::{BatchOptions, run};
use crate::executive::experiment::{Experiment, Step};
use crate::fsw::config::FlightConfig;
use crate::hardware::simulated::InitialState;
use crate::sim::config::RigConfig;
use anyhow::{Context, Result, anyhow};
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
    /// The nominal-reference tier's cases.
    pub nominal: Vec<NominalCase>,
    /// Its null runs.
    pub nominal_null_runs: u64,
}

/// A case of the nominal-reference tier: the rig is the nominal model with `change` made.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NominalCase {
    /// The case's name in tables and file names.
    pub name: String,
    /// A change label: `effect` (added), `effect:mis_set`, `effect:over_modelled`.
    pub change: String,
    /// Its parameters (the library's order, SI; none for over_modelled).
    pub values: Vec<f64>,
}

impl NominalCase {
    pub fn parse(&self) -> Result<Change, ConfigError> {
        let c = Change::from_label(&self.change).ok_or_else(|| {
            invalid!("nominal: `{}` is not a change (effect, effect:mis_set, effect:over_modelled)", self.change)
        })?;
        if c.n_params() != self.values.len() {
            return Err(invalid!(
                "nominal `{}`: {} values, it has {} ({:?})",
                self.change,
                self.values.len(),
                c.n_params(),
                c.param_names()
            ));
        }
        Ok(c)
    }
}

impl GapBenchConfig {
    pub const DEFAULT_TOML: &'static str = include_str!("../../../assets/gap_bench.toml");

    pub fn default_config() -> GapBenchConfig {
        Self::parse(Self::DEFAULT_TOML).unwrap_or_else(|e| panic!("assets/gap_bench.toml is invalid: {e}"))
    }

    pub fn parse(text: &str) -> Result<GapBenchConfig, ConfigError> {
        let c: GapBenchConfig = config::parse_toml(text)?;
        for e in Effect::ALL {
            let v = c.truth.get(e.name()).ok_or_else(|| invalid!("truth.{}: missing", e.name()))?;
            if v.len() != e.n_params() {
                return Err(invalid!(
                    "truth.{}: {} values, the effect has {} ({:?})",
                    e.name(),
                    v.len(),
                    e.n_params(),
                    e.param_names()
                ));
            }
        }
        for k in c.truth.keys() {
            Effect::from_name(k).ok_or_else(|| invalid!("truth.{k}: no such effect"))?;
        }
        for p in c.pairs.iter().map(|p| p.as_slice()).chain(c.triples.iter().map(|t| t.as_slice())) {
            for n in p {
                Effect::from_name(n).ok_or_else(|| invalid!("pairs: no such effect `{n}`"))?;
            }
        }
        for n in &c.nominal {
            n.parse()?;
        }
        if !(c.train_duration_s > 0.0 && c.holdout_duration_s > 0.0 && c.holdout_recordings > 0) {
            return Err(invalid!("train_duration_s, holdout_duration_s and holdout_recordings must be positive"));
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

/// One case of a tier: the simulated rig's true configuration, the reference model the diagnosis
/// is given, the true model (the reference corrected exactly) and the changes it should find.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub label: String,
    pub rig: RigConfig,
    pub reference: ModelSpec,
    pub truth: ModelSpec,
    pub expected: Vec<(Change, Vec<f64>)>,
}

impl Scenario {
    /// The withheld tier: the reference is the nominal rig minus the withheld effects; the rig has
    /// them at the bench's true values.
    pub fn withheld(w: &Withheld, bench: &GapBenchConfig) -> Scenario {
        let nominal = RigConfig::default_rig();
        let mut rig = nominal.clone();
        let mut reference = ModelSpec::from_rig(nominal);
        let mut truth = reference.clone();
        let mut expected = Vec::new();
        for e in w.effects() {
            let theta = bench.truth_of(e);
            e.inject(&theta, &mut rig);
            e.apply(&theta, &mut truth);
            e.remove(&mut reference);
            expected.push((Change::new(e, Kind::Missing), theta));
        }
        Scenario { label: w.label(), rig, reference, truth, expected }
    }

    /// The nominal-reference tier: the reference is the full nominal model; the rig is the nominal
    /// with `change` made (a parameter mis-set, an effect it lacks, or one it has that the model
    /// lacks). `None`: a null run, the rig is the nominal.
    pub fn nominal(case: Option<&NominalCase>) -> Result<Scenario> {
        let reference = ModelSpec::from_rig(RigConfig::default_rig());
        let Some(case) = case else {
            return Ok(Scenario {
                label: "nominal:null".into(),
                rig: reference.rig.clone(),
                reference: reference.clone(),
                truth: reference,
                expected: vec![],
            });
        };
        let change = case.parse()?;
        let mut truth = reference.clone();
        change.apply(&case.values, &mut truth);
        Ok(Scenario {
            label: format!("nominal:{}", case.name),
            rig: truth.to_rig(),
            reference,
            truth,
            expected: vec![(change, case.values.clone())],
        })
    }
}

/// One run's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct RunResult {
    pub withheld: String,
    pub seed: u64,
    /// The changes it should find (labels).
    pub expected: Vec<String>,
    /// Accepted changes (labels), in order.
    pub found: Vec<String>,
    /// The first accepted change is the expected one (single changes).
    pub top1_hit: bool,
    /// Every expected change was accepted (pairs, triples).
    pub all_found: bool,
    /// Per expected change found: the largest per-parameter relative error |θ̂ − θ| / |θ| over its
    /// parameters with a nonzero truth.
    pub parameter_error: BTreeMap<String, f64>,
    /// ... and each parameter's.
    pub parameter_errors: BTreeMap<String, BTreeMap<String, f64>>,
    /// Accepted changes with a free parameter whose interval holds its null value (should be none).
    pub insignificant: Vec<String>,
    /// Held-out gap closed relative to the true model: (C_ref − C_aug) / (C_ref − C_true).
    pub holdout_gap_closed: f64,
    /// The tool's own figure: (C_ref − C_aug) / (C_ref − achievable floor); NaN when it gives none.
    pub holdout_gap_closed_vs_floor: f64,
    pub reference_cost: f64,
    pub augmented_cost: f64,
    pub true_cost: f64,
    pub achievable_floor: f64,
    pub warnings: Vec<String>,
    pub diagnose_s: f64,
}

impl RunResult {
    /// One line: what was found, the per-parameter errors, the shares and costs, the time.
    pub fn summary(&self) -> String {
        format!(
            "{:<36} seed {:>6}: found [{}], per-parameter errors {:?}, closed {:.3} vs true / {:.3} vs floor \
             (reference {:.4}, corrected {:.4}, true {:.4}, floor {:.4}), {:.1} s",
            self.withheld,
            self.seed,
            self.found.join(", "),
            self.parameter_errors,
            self.holdout_gap_closed,
            self.holdout_gap_closed_vs_floor,
            self.reference_cost,
            self.augmented_cost,
            self.true_cost,
            self.achievable_floor,
            self.diagnose_s
        )
    }
}

/// Runs one case of the withheld tier: records, diagnoses, scores against the truth.
pub fn run_case(
    withheld: &Withheld,
    seed: u64,
    bench: &GapBenchConfig,
    cfg: &DiagnosisConfig,
    train_s: f64,
    holdout_s: f64,
    dump: Option<&Path>,
) -> Result<RunResult> {
    run_scenario(&Scenario::withheld(withheld, bench), seed, bench, cfg, train_s, holdout_s, dump)
}

/// Records the scenario's rig (training and held-out series of `seed`) and diagnoses it.
pub fn run_scenario(
    sc: &Scenario,
    seed: u64,
    bench: &GapBenchConfig,
    cfg: &DiagnosisConfig,
    train_s: f64,
    holdout_s: f64,
    dump: Option<&Path>,
) -> Result<RunResult> {
    let flight = FlightConfig::default_flight();
    // Seeds: the series of the training and held-out recordings differ; so does the noise.
    let base = 1000 * seed + 7;
    let train = vec![record(&sc.rig, &flight, base, base + 1, train_s, &format!("train-s{seed}"))?];
    let holdout: Vec<Log> = (0..bench.holdout_recordings as u64)
        .map(|i| {
            record(&sc.rig, &flight, base + 10 + i, base + 20 + i, holdout_s, &format!("holdout{}-s{seed}", i + 1))
        })
        .collect::<Result<_>>()?;
    score_recordings(sc, seed, &train, &holdout, cfg, dump)
}

/// Diagnoses recordings of a scenario's rig against its reference and scores the answer.
pub fn score_recordings(
    sc: &Scenario,
    seed: u64,
    train: &[Log],
    holdout: &[Log],
    cfg: &DiagnosisConfig,
    dump: Option<&Path>,
) -> Result<RunResult> {
    let started = Instant::now();
    let out = super::diagnose(train, holdout, &sc.reference, "gap-bench reference", cfg, &|_| Ok(()))?;
    let diagnose_s = started.elapsed().as_secs_f64();
    if let Some(dir) = dump {
        std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create", dir.display()))?;
        let name = sc.label.replace(':', "-");
        super::report::write_json(&out, &dir.join(format!("{name}-seed{seed}.json")))?;
    }
    let d = &out.diagnosis;
    let found: Vec<String> = d.accepted.iter().map(|a| a.label.clone()).collect();
    let top1_hit = sc.expected.len() == 1 && found.first() == Some(&sc.expected[0].0.label());
    let all_found = sc.expected.iter().all(|(c, _)| found.contains(&c.label()));
    let mut parameter_error = BTreeMap::new();
    let mut parameter_errors = BTreeMap::new();
    for (c, truth) in &sc.expected {
        let Some(a) = d.accepted.iter().find(|a| a.label == c.label()) else { continue };
        let mut per = BTreeMap::new();
        for (n, t) in c.param_names().iter().zip(truth) {
            if *t != 0.0 {
                let est = a.parameters.get(n).copied().unwrap_or(f64::NAN);
                per.insert(n.clone(), ((est - t) / t).abs());
            }
        }
        parameter_error.insert(c.label(), per.values().copied().fold(0.0, f64::max));
        parameter_errors.insert(c.label(), per);
    }
    let insignificant = d
        .accepted
        .iter()
        .filter(|a| {
            let Some(c) = Change::from_label(&a.label) else { return false };
            let nulls = c.null_values(&sc.reference);
            c.param_names().iter().zip(nulls).any(|(n, null)| match (null, a.interval.get(n)) {
                (Some(v), Some(iv)) => !a.held.contains(n) && iv[0] <= v && v <= iv[1],
                _ => false,
            })
        })
        .map(|a| a.label.clone())
        .collect();
    // The true model's held-out cost: the floor that no model of this family can beat.
    let sigma = noise_sigma(train, &cfg.noise_floor);
    let hold_ds = Dataset::new(holdout, &cfg.windows, sigma, cfg.windows.holdout_max_windows * holdout.len());
    let prep = |m: &ModelSpec| Prepared::new(m).map_err(|e| anyhow!("{e}"));
    let c_true = hold_ds.stats(&prep(&sc.truth)?).normalised();
    // The diagnosis scored the reference on the same held-out windows with the same σ.
    let c_ref = d.holdout_cost[0];
    let c_aug = d.holdout_cost.last().copied().unwrap_or(c_ref);
    let gap = c_ref - c_true;
    Ok(RunResult {
        withheld: sc.label.clone(),
        seed,
        expected: sc.expected.iter().map(|(c, _)| c.label()).collect(),
        found,
        top1_hit,
        all_found,
        parameter_error,
        parameter_errors,
        insignificant,
        holdout_gap_closed: if gap > 1e-9 { (c_ref - c_aug) / gap } else { f64::NAN },
        holdout_gap_closed_vs_floor: d.how_far.gap_closed.unwrap_or(f64::NAN),
        reference_cost: c_ref,
        augmented_cost: c_aug,
        true_cost: c_true,
        achievable_floor: d.how_far.achievable_floor,
        warnings: d.warnings.clone(),
        diagnose_s,
    })
}

/// The bench's summary rows.
#[derive(Debug, Clone, Serialize)]
pub struct EffectRow {
    pub effect: String,
    pub runs: usize,
    pub top1_hit_rate: f64,
    /// Median over runs of the largest per-parameter relative error.
    pub median_parameter_error: f64,
    /// Fraction of the runs' found changes whose every parameter is within 10 % of the truth.
    pub parameters_within_10_percent: f64,
    pub median_holdout_gap_closed: f64,
    pub median_gap_closed_vs_floor: f64,
    /// Runs that accepted a change with an interval holding its null value.
    pub insignificant_runs: usize,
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

/// Summarises runs of one label.
pub fn summarise(label: &str, runs: &[RunResult]) -> EffectRow {
    let mine: Vec<&RunResult> = runs.iter().filter(|r| r.withheld == label).collect();
    let n = mine.len().max(1) as f64;
    let errs: Vec<f64> = mine.iter().flat_map(|r| r.parameter_error.values().copied()).collect();
    EffectRow {
        effect: label.to_string(),
        runs: mine.len(),
        top1_hit_rate: mine.iter().filter(|r| r.top1_hit || (r.expected.len() > 1 && r.all_found)).count() as f64 / n,
        median_parameter_error: median(errs.clone()),
        parameters_within_10_percent: errs.iter().filter(|e| **e <= 0.10).count() as f64 / errs.len().max(1) as f64,
        median_holdout_gap_closed: median(mine.iter().map(|r| r.holdout_gap_closed).collect()),
        median_gap_closed_vs_floor: median(mine.iter().map(|r| r.holdout_gap_closed_vs_floor).collect()),
        insignificant_runs: mine.iter().filter(|r| !r.insignificant.is_empty()).count(),
        median_diagnose_s: median(mine.iter().map(|r| r.diagnose_s).collect()),
    }
}

/// The printed table (`nulls`: the runs with nothing to find).
pub fn table(rows: &[EffectRow], nulls: &[RunResult]) -> String {
    let mut s = format!(
        "{:<44} {:>5} {:>9} {:>9} {:>7} {:>9} {:>9} {:>6} {:>8}\n",
        "case", "runs", "top-1/all", "param err", "<=10 %", "closed/C*", "closed/fl", "insig", "diag [s]"
    );
    for r in rows {
        s += &format!(
            "{:<44} {:>5} {:>8.0}% {:>8.1}% {:>6.0}% {:>8.1}% {:>8.1}% {:>6} {:>8.1}\n",
            r.effect,
            r.runs,
            100.0 * r.top1_hit_rate,
            100.0 * r.median_parameter_error,
            100.0 * r.parameters_within_10_percent,
            100.0 * r.median_holdout_gap_closed,
            100.0 * r.median_gap_closed_vs_floor,
            r.insignificant_runs,
            r.median_diagnose_s
        );
    }
    let fp = nulls.iter().filter(|r| !r.found.is_empty()).count();
    s += &format!(
        "null runs: {} of {} flagged a change (false-positive rate {:.1} %){}\n",
        fp,
        nulls.len(),
        100.0 * fp as f64 / nulls.len().max(1) as f64,
        nulls
            .iter()
            .filter(|r| !r.found.is_empty())
            .map(|r| format!(" [{} seed {}: {}]", r.withheld, r.seed, r.found.join(",")))
            .collect::<String>()
    );
    s
}

/// Writes results as JSON.
pub fn write_json(path: &Path, rows: &[EffectRow], runs: &[RunResult]) -> Result<()> {
    let v = serde_json::json!({ "summary": rows, "runs": runs });
    std::fs::write(path, serde_json::to_string_pretty(&v)?).with_context(|| format!("{}: cannot write", path.display()))
}

/// Prints a tier's table: one row per label (in order), null runs (no expected change) below.
pub fn print_table(
    labels: impl Iterator<Item = (String, bool)>,
    runs: &[RunResult],
    json: Option<&Path>,
    head: &str,
) -> Result<()> {
    let mut rows_of: Vec<String> = Vec::new();
    let mut null_labels: Vec<String> = Vec::new();
    for (l, null) in labels {
        let v = if null { &mut null_labels } else { &mut rows_of };
        if !v.contains(&l) {
            v.push(l);
        }
    }
    let rows: Vec<_> = rows_of.iter().map(|l| summarise(l, runs)).collect();
    let nulls: Vec<RunResult> = runs.iter().filter(|r| null_labels.contains(&r.withheld)).cloned().collect();
    println!(
        "{head} (top-1/all: first accepted = expected, or all of a set found; param err: median of the largest \
         per-parameter |est - true| / |true|; <=10 %: found changes with every parameter within 10 %; closed/C*: median \
         held-out (C_ref - C_aug) / (C_ref - C_true); closed/fl: the tool's own share against its achievable floor; \
         insig: runs that accepted a parameter whose interval holds its null value)"
    );
    print!("{}", table(&rows, &nulls));
    if let Some(p) = json {
        write_json(p, &rows, runs)?;
        println!("{}", p.display());
    }
    Ok(())
}
