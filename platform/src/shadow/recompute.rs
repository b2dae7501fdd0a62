//! The shadow of a session recorded without one (a `platform run` batch session, or a serve
//! started with `--no-shadow`), computed afresh for its replay (docs/shadow.md, "Replay"): the
//! platform's current model re-simulated on the session's recorded telemetry by the same
//! [`ShadowRunner`] the live shadow uses, on a thread of its own and far faster than real time.
//! Its frames are marked `recomputed` and can be taken while the rest are still being computed.

use super::ShadowConfig;
use super::runner::ShadowRunner;
use crate::diagnosis::config::DiagnosisConfig;
use crate::diagnosis::library::ModelSpec;
use crate::session::Session;
use shared::shadow::ShadowFrame;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

/// What a recomputation runs: the model, its name, the shadow's settings, the rig's period.
#[derive(Clone)]
pub struct RecomputeSetup {
    pub model: ModelSpec,
    pub name: String,
    pub config: ShadowConfig,
    pub period_s: f64,
}

/// A shadow being (or done being) recomputed for one session.
pub struct Recomputed {
    frames: Mutex<Vec<ShadowFrame>>,
    done: AtomicBool,
    /// Why it stopped early, if it did (an unreadable frame, a model the shadow refuses).
    error: Mutex<Option<String>>,
}

impl Recomputed {
    /// Starts recomputing the shadow of the session at `path` with `setup`.
    pub fn start(path: PathBuf, setup: RecomputeSetup) -> std::io::Result<Arc<Recomputed>> {
        let r = Arc::new(Recomputed {
            frames: Mutex::new(Vec::new()),
            done: AtomicBool::new(false),
            error: Mutex::new(None),
        });
        let out = r.clone();
        std::thread::Builder::new().name("shadow-recompute".into()).spawn(move || {
            if let Err(e) = out.run(&path, &setup) {
                eprintln!("shadow recompute: {e}");
                *lock(&out.error) = Some(e);
            }
            out.done.store(true, Ordering::Release);
        })?;
        Ok(r)
    }

    /// The shadow runner fed every tick of the session: its sessions record the flight
    /// software's frames every few ticks, so the flight software is re-run on the recorded raw
    /// inputs to give every tick back, as the diagnosis does (`executive::rerun`).
    fn run(&self, path: &Path, setup: &RecomputeSetup) -> Result<(), String> {
        let diag = DiagnosisConfig::default_config();
        let mut runner = ShadowRunner::new(&setup.model, &setup.name, setup.period_s, &setup.config, &diag)?;
        let session = Session::open(path).map_err(|e| e.to_string())?;
        let cpu0 = super::thread::thread_cpu_s();
        let mut t0 = None;
        let mut batch = Vec::new();
        crate::executive::rerun::for_each_tick(&session, |f| {
            let start = *t0.get_or_insert(f.t_s);
            if let Some(mut s) = runner.push(f) {
                s.recomputed = true;
                // The recomputation's own CPU, the flight software's re-run included.
                s.cpu_fraction = (super::thread::thread_cpu_s() - cpu0) / (f.t_s - start).max(1e-9);
                batch.push(s);
                // Handed over a few at a time, so a replay can show the first ones at once.
                if batch.len() >= 16 {
                    lock(&self.frames).append(&mut batch);
                }
            }
        })
        // With its causes ("…: the flight configuration it was flown with: cannot read …").
        .map_err(|e| format!("{e:#}"))?;
        lock(&self.frames).append(&mut batch);
        Ok(())
    }

    /// Whether every frame has been computed.
    pub fn is_done(&self) -> bool {
        self.done.load(Ordering::Acquire)
    }

    /// Why the recomputation stopped early, if it did.
    pub fn error(&self) -> Option<String> {
        lock(&self.error).clone()
    }

    /// Frames computed so far.
    pub fn len(&self) -> usize {
        lock(&self.frames).len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The frame at or before `t_s`.
    pub fn at_or_before(&self, t_s: f64) -> Option<ShadowFrame> {
        let f = lock(&self.frames);
        let n = f.partition_point(|s| s.t_s <= t_s);
        n.checked_sub(1).map(|i| f[i].clone())
    }

    /// The frames with `after_s < t <= upto_s`, in time order.
    pub fn between(&self, after_s: f64, upto_s: f64) -> Vec<ShadowFrame> {
        let f = lock(&self.frames);
        let a = f.partition_point(|s| s.t_s <= after_s);
        let b = f.partition_point(|s| s.t_s <= upto_s);
        f[a..b.max(a)].to_vec()
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}
