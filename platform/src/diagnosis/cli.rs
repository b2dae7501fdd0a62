//! The `platform diagnose` and `platform gap-bench` commands.

use super::config::DiagnosisConfig;
use super::gap_bench::{self, GapBenchConfig, RunResult, Scenario, Withheld};
use super::library::{Effect, ModelSpec};
use super::log::Log;
use super::report;
use crate::sim::config::RigConfig;
use anyhow::{Result, anyhow, bail};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

fn spinner(quiet: bool) -> Option<indicatif::ProgressBar> {
    if quiet {
        return None;
    }
    let b = indicatif::ProgressBar::new_spinner();
    b.set_style(
        indicatif::ProgressStyle::with_template("{spinner} {elapsed} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
    );
    b.enable_steady_tick(std::time::Duration::from_millis(200));
    Some(b)
}

/// Arguments of `platform diagnose`.
#[derive(Debug, clap::Args)]
pub struct DiagnoseArgs {
    /// Training recordings: sessions (.mcap) or CSV logs (.csv, docs/diagnosis.md).
    #[arg(required = true)]
    pub recordings: Vec<PathBuf>,
    /// Held-out recordings (different command series), same formats.
    #[arg(long, num_args = 1.., required = true)]
    pub holdout: Vec<PathBuf>,
    /// Reference model: a rig configuration TOML (default: assets/iacs.toml, the nominal rig).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Diagnosis settings (default: assets/diagnosis.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Write an HTML report with plots into this folder.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Write the machine-readable result here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write the corrected rig configuration here: the reference's TOML with every accepted change
    /// written in, each commented with what was found.
    #[arg(long)]
    pub write_model: Option<PathBuf>,
    /// No progress display.
    #[arg(long)]
    pub quiet: bool,
}

fn load_all(paths: &[PathBuf]) -> Result<Vec<Log>> {
    paths.iter().map(|p| Log::load(p)).collect()
}

pub fn diagnose(a: DiagnoseArgs) -> Result<()> {
    let cfg = match &a.config {
        Some(p) => DiagnosisConfig::load(p)?,
        None => DiagnosisConfig::default_config(),
    };
    let (rig, name, text) = match &a.model {
        Some(p) => (RigConfig::load(p)?, p.display().to_string(), RigConfig::resolved_text(p)?),
        None => {
            (RigConfig::default_rig(), "nominal (assets/iacs.toml)".to_string(), RigConfig::DEFAULT_TOML.to_string())
        }
    };
    if a.holdout.is_empty() {
        bail!(
            "diagnose: give held-out recordings with --holdout (recorded with different commands than the training ones)"
        );
    }
    let train = load_all(&a.recordings)?;
    let holdout = load_all(&a.holdout)?;
    let reference = ModelSpec::from_rig(rig);
    let bar = spinner(a.quiet);
    let progress = |m: &str| {
        if let Some(b) = &bar {
            b.set_message(m.to_string());
        }
        Ok(())
    };
    let out = super::diagnose(&train, &holdout, &reference, &name, &cfg, &progress)?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let d = &out.diagnosis;
    println!(
        "reference {}: held-out mean r² {:.4} ({} training windows, {} held-out, {} simulations, {:.1} s)",
        d.reference_model,
        d.holdout_cost[0],
        d.run.training_windows,
        d.run.holdout_windows,
        d.run.simulations,
        d.run.wall_s
    );
    for w in &d.warnings {
        println!("warning: {w}");
    }
    if d.accepted.is_empty() {
        println!("no change accepted: nothing beats the null-run threshold on every held-out recording");
    }
    for acc in &d.accepted {
        let closed = acc.holdout_gap_closed.map(|g| format!("{:.1} % of the gap closed", 100.0 * g));
        println!(
            "accepted {} (round {}): held-out improvement {:.2} %{}",
            acc.label,
            acc.round,
            100.0 * acc.holdout_improvement,
            closed.map(|c| format!(", {c}")).unwrap_or_default()
        );
        println!("    {}", acc.advice);
        for alt in &acc.alternatives {
            println!(
                "    nearly as good: {} (held-out improvement {:.2} %)",
                alt.change,
                100.0 * alt.holdout_improvement
            );
        }
    }
    println!("how far: {}", d.how_far.note);
    if let Some(w) = d.where_.first() {
        println!("where (reference model), largest shares of the unexplained error:");
        for r in w.by_regime.iter().take(5) {
            println!("    {:<22} {:<16} {:>6.1} %  mean r² {:.2}", r.regime, r.channel, 100.0 * r.share, r.mean_r2);
        }
    }
    for c in d.consistency.iter().filter(|c| c.flagged) {
        println!("sensor check {}: {}", c.check, c.note);
    }
    if let Some(p) = &a.json {
        report::write_json(&out, p)?;
        println!("{}", p.display());
    }
    if let Some(p) = &a.write_model {
        let names: Vec<String> = a.recordings.iter().chain(&a.holdout).map(|p| p.display().to_string()).collect();
        let (text, _) = super::write_model::corrected_model(&text, &out.reference, &out.applied, &d.accepted, &names)?;
        super::write_model::write(p, &text)?;
        println!("corrected model: {}", p.display());
    }
    if let Some(dir) = &a.report {
        report::write_html(&out, &holdout, &cfg, dir)?;
        println!("{}", dir.join("index.html").display());
    }
    Ok(())
}

/// Arguments of `platform gap-bench`.
#[derive(Debug, clap::Args)]
pub struct GapBenchArgs {
    /// Which tier: `withheld` (the reference is the nominal model minus the withheld effects),
    /// `nominal` (the reference is the full nominal model; the rig differs by a mis-set parameter,
    /// an effect it lacks or one too many) or `independent` (recordings from Basilisk, physics that
    /// is not ours; docs/independent-physics.md).
    #[arg(long, default_value = "withheld")]
    pub tier: String,
    /// Independent tier: the folder of recordings (made by scripts/independent-recordings.sh,
    /// which is run into it first when it holds no cases.json).
    #[arg(long)]
    pub recordings: Option<PathBuf>,
    /// Independent tier: the reduced set (`--quick` of the script).
    #[arg(long)]
    pub quick: bool,
    /// Seeds per withheld effect or set (default: assets/gap_bench.toml).
    #[arg(long)]
    pub seeds: Option<u64>,
    /// Null runs, nothing withheld (default: assets/gap_bench.toml).
    #[arg(long)]
    pub nulls: Option<u64>,
    /// Comma-separated library names (default: all; "" for none: only null runs and sets).
    #[arg(long)]
    pub effects: Option<String>,
    /// No pairs or triples.
    #[arg(long)]
    pub no_pairs: bool,
    /// Training recording length [s] (default: assets/gap_bench.toml).
    #[arg(long)]
    pub train_s: Option<f64>,
    /// Held-out recording length [s].
    #[arg(long)]
    pub holdout_s: Option<f64>,
    /// Write the table and every run as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Diagnosis settings (default: assets/diagnosis.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Instead: time the diagnosis of a 10-minute session.
    #[arg(long)]
    pub speed: bool,
    /// Write each run's diagnosis (JSON) into this folder.
    #[arg(long)]
    pub dump: Option<PathBuf>,
    /// Number the seeds from here (fresh recordings, e.g. to re-check a calibration).
    #[arg(long, default_value_t = 1)]
    pub first_seed: u64,
}

pub fn gap_bench(a: GapBenchArgs) -> Result<()> {
    let cfg = match &a.config {
        Some(p) => DiagnosisConfig::load(p)?,
        None => DiagnosisConfig::default_config(),
    };
    let bench = GapBenchConfig::default_config();
    if a.speed {
        return speed(&bench, &cfg);
    }
    let seeds = a.seeds.unwrap_or(bench.seeds);
    let nulls = a.nulls.unwrap_or(bench.null_runs);
    let train_s = a.train_s.unwrap_or(bench.train_duration_s);
    let holdout_s = a.holdout_s.unwrap_or(bench.holdout_duration_s);
    let mut cases: Vec<(Scenario, u64)> = Vec::new();
    match a.tier.as_str() {
        "withheld" => {}
        "nominal" => {
            for c in &bench.nominal {
                if a.effects
                    .as_ref()
                    .is_some_and(|l| !l.split(',').any(|n| c.change.starts_with(n.trim()) || c.name == n.trim()))
                {
                    continue;
                }
                let sc = Scenario::nominal(Some(c))?;
                cases.extend((a.first_seed..a.first_seed + seeds).map(|s| (sc.clone(), 300_000 + s)));
            }
            let n = a.nulls.unwrap_or(bench.nominal_null_runs);
            let null = Scenario::nominal(None)?;
            cases.extend((a.first_seed..a.first_seed + n).map(|s| (null.clone(), 400_000 + s)));
            return run_cases(&cases, &bench, &cfg, train_s, holdout_s, &a, "nominal reference");
        }
        "independent" => {
            let opts = super::independent::BenchOptions {
                recordings: a.recordings.clone(),
                quick: a.quick,
                dump: a.dump.clone(),
                json: a.json.clone(),
            };
            return super::independent::bench(&opts, &cfg);
        }
        t => bail!("--tier: `{t}` is not a tier (withheld, nominal, independent)"),
    }
    let effects: Vec<Effect> = match &a.effects {
        // `--effects ""`: no single effects (only null runs, pairs and triples).
        Some(list) if list.trim().is_empty() => Vec::new(),
        Some(list) => list
            .split(',')
            .map(|n| Effect::from_name(n.trim()).ok_or_else(|| anyhow!("--effects: no library effect `{}`", n.trim())))
            .collect::<Result<_>>()?,
        None => Effect::ALL.to_vec(),
    };
    for e in &effects {
        let sc = Scenario::withheld(&Withheld::One(*e), &bench);
        cases.extend((a.first_seed..a.first_seed + seeds).map(|s| (sc.clone(), s)));
    }
    let null = Scenario::withheld(&Withheld::Null, &bench);
    cases.extend((a.first_seed..a.first_seed + nulls).map(|s| (null.clone(), 100_000 + s)));
    if !a.no_pairs {
        let sets = bench.pairs.iter().map(|p| p.to_vec()).chain(bench.triples.iter().map(|t| t.to_vec()));
        for (i, set) in sets.enumerate() {
            let effects: Vec<Effect> = set.iter().filter_map(|n| Effect::from_name(n)).collect();
            let sc = Scenario::withheld(&Withheld::Many(effects), &bench);
            cases.extend((a.first_seed..a.first_seed + seeds).map(|s| (sc.clone(), 200_000 * (i as u64 + 1) + s)));
        }
    }
    run_cases(&cases, &bench, &cfg, train_s, holdout_s, &a, "withheld effects")
}

/// Runs the simulated tiers' cases and prints the table.
fn run_cases(
    cases: &[(Scenario, u64)],
    bench: &GapBenchConfig,
    cfg: &DiagnosisConfig,
    train_s: f64,
    holdout_s: f64,
    a: &GapBenchArgs,
    tier: &str,
) -> Result<()> {
    let seeds = a.seeds.unwrap_or(bench.seeds);
    let bar = indicatif::ProgressBar::new(cases.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg:40} [{bar:30}] {pos}/{len} runs, {elapsed}, eta {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    // Cases in parallel across the cores (each is seeded, so the results do not depend on the
    // order they finish in; the table keeps the cases' order). The diagnosis inside each also
    // uses rayon: nested work shares the one pool.
    let runs: Vec<RunResult> = cases
        .par_iter()
        .map(|(sc, s)| -> Result<RunResult> {
            let r = gap_bench::run_scenario(sc, *s, bench, cfg, train_s, holdout_s, a.dump.as_deref())?;
            let line = r.summary();
            // A hidden bar (output not a terminal) prints nothing: print the line then.
            if bar.is_hidden() {
                println!("{line}");
            } else {
                bar.println(line);
            }
            bar.inc(1);
            Ok(r)
        })
        .collect::<Result<_>>()?;
    bar.finish_and_clear();
    gap_bench::print_table(
        cases.iter().map(|(sc, _)| (sc.label.clone(), sc.expected.is_empty())),
        &runs,
        a.json.as_deref(),
        &format!(
            "gap-bench, {tier} tier: {train_s} s training, {} x {holdout_s} s held out, {seeds} seeds, Table 1 sensor noise",
            bench.holdout_recordings
        ),
    )
}

/// The speed benchmark: a 10-minute training session (plus held-out ones) diagnosed end to end.
fn speed(bench: &GapBenchConfig, cfg: &DiagnosisConfig) -> Result<()> {
    let started = Instant::now();
    let r = gap_bench::run_case(
        &Withheld::One(Effect::CoulombFriction),
        1,
        bench,
        cfg,
        600.0,
        bench.holdout_duration_s,
        None,
    )?;
    println!(
        "diagnosis of a 600 s training session + {} x {} s held out: {:.1} s on {} threads (target 20 s on 2 cores; ratio {:.2}); found [{}]; recording took {:.1} s",
        bench.holdout_recordings,
        bench.holdout_duration_s,
        r.diagnose_s,
        rayon::current_num_threads(),
        r.diagnose_s / 20.0,
        r.found.join(", "),
        started.elapsed().as_secs_f64() - r.diagnose_s
    );
    // What `diagnose` over the link does with the live rig's last 10 minutes: one recording,
    // split into interleaved blocks (shared::protocol::Split), the same withheld effect.
    let sc = Scenario::withheld(&Withheld::One(Effect::CoulombFriction), bench);
    let flight = crate::fsw::config::FlightConfig::default_flight();
    let log = gap_bench::record(&sc.rig, &flight, 1, 101, 600.0, "live-span")?;
    let (train, holdout) =
        super::split::split(&log, shared::protocol::Split::Interleaved, shared::protocol::SPLIT_BLOCK_S);
    let t = Instant::now();
    // Where the time goes: each progress message opens a stage ("round 1: screening", "round 1:
    // fitting", "where-table", ...) that lasts until the next one.
    let stages: std::sync::Mutex<Vec<(String, f64)>> = std::sync::Mutex::new(Vec::new());
    let mark = |msg: &str| {
        // "round 1: screening gyro_scale (3/20)" is the stage "round 1: screening".
        let stage = if msg.starts_with("round") {
            msg.split(' ').take(3).collect::<Vec<_>>().join(" ")
        } else {
            msg.to_string()
        };
        let mut v = stages.lock().unwrap_or_else(|p| p.into_inner());
        let now = t.elapsed().as_secs_f64();
        if v.last().is_none_or(|(s, _)| *s != stage) {
            v.push((stage, now));
        }
        Ok(())
    };
    let out = super::diagnose(&train, &holdout, &sc.reference, "gap-bench reference", cfg, &mark)?;
    let total = t.elapsed().as_secs_f64();
    let v = stages.into_inner().unwrap_or_else(|p| p.into_inner());
    let mut by: Vec<(String, f64)> = Vec::new();
    for (i, (s, t0)) in v.iter().enumerate() {
        let t1 = v.get(i + 1).map_or(total, |n| n.1);
        match by.iter_mut().find(|(n, _)| n == s) {
            Some(e) => e.1 += t1 - t0,
            None => by.push((s.clone(), t1 - t0)),
        }
    }
    let first = v.first().map_or(total, |f| f.1);
    println!("  where the time goes ({} simulations of the windows):", out.diagnosis.run.simulations);
    println!("  {:<40} {:>6.2} s", "preparing (sanity checks, windows)", first);
    for (s, d) in &by {
        println!("  {s:<40} {d:>6.2} s");
    }
    let found: Vec<&str> = out.diagnosis.accepted.iter().map(|a| a.label.as_str()).collect();
    println!(
        "diagnosis of a 600 s span split interleaved ({} training and {} held-out blocks of {} s), as `diagnose` over the link: {:.1} s (target 6 s; ratio {:.2}); found [{}]",
        train.len(),
        holdout.len(),
        shared::protocol::SPLIT_BLOCK_S,
        t.elapsed().as_secs_f64(),
        t.elapsed().as_secs_f64() / 6.0,
        found.join(", ")
    );
    Ok(())
}

/// `platform export --diagnosis-csv FILE`: a session in the diagnosis CSV format.
pub fn export_csv(session: &Path, out: &Path) -> Result<()> {
    let log = Log::from_session(session)?;
    log.write_csv(out)?;
    println!("{}", out.display());
    Ok(())
}
