//! Something to replay from a fresh start: a `platform serve` whose sessions folder holds no
//! recording yet records one first, the shipped `assets/experiments/stabilize.toml` (the paper's
//! Figs 18–21 levelling) in batch, named `demo-stabilize-…` and described as a demo, so the
//! Replay panel of a first-time user lists a finished session beside the live one.
//! `--no-demo-session` skips it, and so does a platform flying anything but its own simulated
//! rig (a lab's archive of real sessions gets no simulated one).

use crate::executive::batch::{BatchOptions, run};
use crate::executive::experiment::Experiment;
use crate::fsw::config::FlightConfig;
use anyhow::{Context, Result, anyhow};
use std::path::{Path, PathBuf};

/// The experiment the demo session flies.
const EXPERIMENT: &str = include_str!("../../../assets/experiments/stabilize.toml");
/// Its file, for the description.
const EXPERIMENT_FILE: &str = "assets/experiments/stabilize.toml";

/// Records the demo session into `dir` when it holds no `.mcap` file; its path, or None when
/// there was something to replay already.
pub fn record_if_empty(dir: &Path) -> Result<Option<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create the sessions folder", dir.display()))?;
    let has_one = std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot list the sessions folder", dir.display()))?
        .flatten()
        .any(|e| e.path().extension().is_some_and(|x| x == "mcap"));
    if has_one {
        return Ok(None);
    }
    let mut exp = Experiment::parse(EXPERIMENT, Path::new(".")).map_err(|e| anyhow!("{EXPERIMENT_FILE}: {e}"))?;
    exp.name = format!("demo-{}", exp.name);
    exp.description = format!(
        "Demo session, recorded by platform serve at its first start in an empty sessions folder ({EXPERIMENT_FILE}): {}",
        exp.description
    );
    // The shipped flight software, as the session's metadata says (`flight: default`).
    let flight = FlightConfig::default_flight();
    let s = run(&exp, &flight, BatchOptions { out_dir: Some(dir), progress: false, observer: None })
        .map_err(|e| anyhow!("the demo session ({EXPERIMENT_FILE}): {e:#}"))?;
    Ok(s.session)
}

#[cfg(test)]
mod tests;
