//! The `platform diagnose` and `platform gap-bench` commands.

use super::config::DiagnosisConfig;
use super::gap_bench::{self, GapBenchConfig, RunResult, Withheld};
use super::library::{Effect, GyroErrors, ModelSpec};
use super::log::Log;
use super::report;
use crate::config::RigConfig;
use anyhow::{Result, anyhow, bail};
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
    let (rig, name) = match &a.model {
        Some(p) => (RigConfig::load(p)?, p.display().to_string()),
        None => (RigConfig::default_rig(), "nominal (assets/iacs.toml)".to_string()),
    };
    if a.holdout.is_empty() {
        bail!(
            "diagnose: give held-out recordings with --holdout (recorded with different commands than the training ones)"
        );
    }
    let train = load_all(&a.recordings)?;
    let holdout = load_all(&a.holdout)?;
    let reference = ModelSpec { rig, gyro: GyroErrors::default() };
    let bar = spinner(a.quiet);
    let progress = |m: &str| {
        if let Some(b) = &bar {
            b.set_message(m.to_string());
        }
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
    if d.accepted.is_empty() {
        println!("no effect accepted: nothing beats the null-run threshold on every held-out recording");
    }
    for acc in &d.accepted {
        println!(
            "accepted {} (round {}): held-out improvement {:.2} %, gap closed {:.1} %",
            acc.effect,
            acc.round,
            100.0 * acc.holdout_improvement,
            100.0 * acc.holdout_gap_closed
        );
        for (k, v) in &acc.parameters {
            let i = acc.interval.get(k).copied().unwrap_or([f64::NAN; 2]);
            println!("    {k} = {v:.5e}  (95 %: {:.4e} .. {:.4e})", i[0], i[1]);
        }
    }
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
    if let Some(dir) = &a.report {
        report::write_html(&out, &holdout, &cfg, dir)?;
        println!("{}", dir.join("index.html").display());
    }
    Ok(())
}

/// Arguments of `platform gap-bench`.
#[derive(Debug, clap::Args)]
pub struct GapBenchArgs {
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
    let effects: Vec<Effect> = match &a.effects {
        // `--effects ""`: no single effects (only null runs, pairs and triples).
        Some(list) if list.trim().is_empty() => Vec::new(),
        Some(list) => list
            .split(',')
            .map(|n| Effect::from_name(n.trim()).ok_or_else(|| anyhow!("--effects: no library effect `{}`", n.trim())))
            .collect::<Result<_>>()?,
        None => Effect::ALL.to_vec(),
    };
    let mut cases: Vec<(Withheld, u64)> = Vec::new();
    for e in &effects {
        cases.extend((a.first_seed..a.first_seed + seeds).map(|s| (Withheld::One(*e), s)));
    }
    cases.extend((a.first_seed..a.first_seed + nulls).map(|s| (Withheld::Null, 100_000 + s)));
    if !a.no_pairs {
        let sets = bench.pairs.iter().map(|p| p.to_vec()).chain(bench.triples.iter().map(|t| t.to_vec()));
        for (i, set) in sets.enumerate() {
            let effects: Vec<Effect> = set.iter().filter_map(|n| Effect::from_name(n)).collect();
            cases.extend(
                (a.first_seed..a.first_seed + seeds)
                    .map(|s| (Withheld::Many(effects.clone()), 200_000 * (i as u64 + 1) + s)),
            );
        }
    }
    let bar = indicatif::ProgressBar::new(cases.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg:40} [{bar:30}] {pos}/{len} runs, {elapsed}, eta {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut runs: Vec<RunResult> = Vec::new();
    for (w, s) in &cases {
        bar.set_message(format!("{} seed {s}", w.label()));
        let r = gap_bench::run_case(w, *s, &bench, &cfg, train_s, holdout_s, a.dump.as_deref())?;
        let line = format!(
            "{:<40} seed {:>3}: found [{}] param err {:?} gap closed {:.2} ({:.1} s)",
            r.withheld,
            r.seed,
            r.found.join(", "),
            r.parameter_error.values().map(|v| format!("{:.1}%", 100.0 * v)).collect::<Vec<_>>(),
            r.holdout_gap_closed,
            r.diagnose_s
        );
        // A hidden bar (output not a terminal) prints nothing: print the line then.
        if bar.is_hidden() {
            println!("{line}");
        } else {
            bar.println(line);
        }
        runs.push(r);
        bar.inc(1);
    }
    bar.finish_and_clear();
    let mut labels: Vec<String> = Vec::new();
    for (w, _) in &cases {
        if *w != Withheld::Null && !labels.contains(&w.label()) {
            labels.push(w.label());
        }
    }
    let rows: Vec<_> = labels.iter().map(|l| gap_bench::summarise(l, &runs)).collect();
    let nulls: Vec<RunResult> = runs.iter().filter(|r| r.withheld == "null").cloned().collect();
    println!(
        "gap-bench: {train_s} s training, {} x {holdout_s} s held out, {} seeds, Table 1 sensor noise \
         (top-1/all: first accepted = withheld, or all of a set found; param err: median ||est - true|| / ||true||; \
         <=10 %: runs within 10 %; gap closed: median held-out (C_ref - C_aug) / (C_ref - C_true))",
        bench.holdout_recordings, seeds
    );
    print!("{}", gap_bench::table(&rows, &nulls));
    if let Some(p) = &a.json {
        gap_bench::write_json(p, &rows, &runs)?;
        println!("{}", p.display());
    }
    Ok(())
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
    Ok(())
}

/// `platform export --diagnosis-csv FILE`: a session in the diagnosis CSV format.
pub fn export_csv(session: &Path, out: &Path) -> Result<()> {
    let log = Log::from_session(session)?;
    log.write_csv(out)?;
    println!("{}", out.display());
    Ok(())
}
