//! `platform bench --sessions`: how large a real session is per minute of rig time and how fast
//! a batch run records it, by chunk compression. The run is the tour of every mode
//! (`assets/experiments/all_modes.toml`: RW, CMG and VSCMG through their sequences, thrusters,
//! MoI-ID refused, idle) on the simulated rig with every effect on, all six channels recorded as
//! `platform serve` records them. Printed, not asserted (timing); each file is re-opened and
//! must hold every message the run wrote.

use crate::executive::batch::{self, BatchOptions, run_recording_with};
use crate::executive::experiment::Experiment;
use crate::fsw::config::FlightConfig;
use crate::session::{ChunkCompression, RecorderConfig, Session};
use anyhow::{Context, Result, bail};
use std::collections::BTreeMap;
use std::path::Path;

/// The tour, compiled in so the benchmark runs from any folder.
const TOUR: &str = include_str!("../../../assets/experiments/all_modes.toml");

/// Issue 13's target for a minute of rig time [MB].
const TARGET_MB_PER_MIN: f64 = 5.0;

/// Issue 13's target for batch recording [multiples of real time].
const TARGET_RECORDING_X: f64 = 2000.0;

/// One recording's figures.
pub struct SessionSize {
    pub compression: ChunkCompression,
    pub file_bytes: u64,
    pub rig_s: f64,
    /// Batch recording speed, multiples of real time.
    pub realtime_factor: f64,
    /// Uncompressed message bytes per topic.
    pub topic_bytes: BTreeMap<String, u64>,
}

impl SessionSize {
    pub fn mb_per_min(&self) -> f64 {
        self.file_bytes as f64 / 1e6 / (self.rig_s / 60.0)
    }
}

/// The tour, parsed.
fn tour() -> Result<Experiment> {
    Ok(Experiment::parse(TOUR, Path::new("assets/experiments"))?)
}

/// Records the tour with `compression` into `dir` and measures the file.
pub fn measure(dir: &Path, compression: ChunkCompression) -> Result<SessionSize> {
    let exp = tour()?;
    let flight = FlightConfig::default_flight();
    let rc = RecorderConfig { compression, ..RecorderConfig::default() };
    let opts = BatchOptions { out_dir: Some(dir), progress: false, observer: None };
    let run = run_recording_with(&exp, &flight, opts, &rc)?;
    let path = run.session.clone().context("the batch run wrote no session")?;
    let session = Session::open(&path)?;
    let mut topic_bytes = BTreeMap::new();
    let mut messages = 0u64;
    for m in session.all_raw_messages() {
        let m = m?;
        let topic = session.channels().iter().find(|c| c.id == m.channel_id).map_or("?", |c| c.topic.as_str());
        *topic_bytes.entry(topic.to_string()).or_insert(0) += m.data.len() as u64;
        messages += 1;
    }
    if messages != session.total_messages() || !session.is_complete() {
        bail!("{}: {messages} messages read back of {} indexed", path.display(), session.total_messages());
    }
    Ok(SessionSize {
        compression,
        file_bytes: session.file_bytes(),
        rig_s: run.sim_s,
        realtime_factor: run.realtime_factor(),
        topic_bytes,
    })
}

/// The benchmark in a fresh folder under the system's temp dir, deleted afterwards.
pub fn run() -> Result<()> {
    let dir = std::env::temp_dir().join(format!("iacs-bench-sessions-{}", std::process::id()));
    let result = table(&dir);
    let _ = std::fs::remove_dir_all(&dir);
    result
}

fn table(dir: &Path) -> Result<()> {
    let sizes: Vec<SessionSize> = [ChunkCompression::None, ChunkCompression::Lz4, ChunkCompression::Zstd]
        .into_iter()
        .map(|c| measure(dir, c))
        .collect::<Result<_>>()?;
    // The same tour unrecorded: recording adds work to the loop, so this is its ceiling.
    let bare = batch::run(
        &tour()?,
        &FlightConfig::default_flight(),
        BatchOptions { out_dir: None, progress: false, observer: None },
    )?;
    let none = &sizes[0];
    println!("session size and batch recording speed, the all-modes tour ({:.0} s of rig time):", none.rig_s);
    println!("  {:<6} {:>10} {:>10} {:>10} {:>14}", "chunks", "MB", "MB/min", "vs none", "recording");
    for s in &sizes {
        println!(
            "  {:<6} {:>10.2} {:>10.2} {:>9.1}x {:>12.0}x real time{}",
            format!("{:?}", s.compression).to_lowercase(),
            s.file_bytes as f64 / 1e6,
            s.mb_per_min(),
            none.file_bytes as f64 / s.file_bytes as f64,
            s.realtime_factor,
            if s.mb_per_min() <= TARGET_MB_PER_MIN { "" } else { "  (over the 5 MB/min target)" }
        );
    }
    println!(
        "  the tour unrecorded (the ceiling of any recording): {:.0}x real time; the target {TARGET_RECORDING_X:.0}x is {:.2}x of it",
        bare.realtime_factor(),
        TARGET_RECORDING_X / bare.realtime_factor()
    );
    let total: u64 = none.topic_bytes.values().sum();
    println!("  uncompressed message bytes by topic:");
    for (topic, b) in &none.topic_bytes {
        println!(
            "    {topic:<14} {:>8.2} MB/min ({:>4.1} %)",
            *b as f64 / 1e6 / (none.rig_s / 60.0),
            100.0 * *b as f64 / total as f64
        );
    }
    Ok(())
}
