//! Diagnose and Apply over the link (docs/shadow.md, "Diagnose and Apply"): an operator starts
//! a sim-to-real diagnosis of the live rig's last minutes or a span of a recorded session
//! against the model the shadow runs now; it runs on its own blocking thread (one at a time,
//! cancellable), says how it goes in `diagnosis` messages to every client, writes its HTML report
//! into the reports folder and keeps the corrected model, which `apply_model` hands to the
//! shadow.

use crate::diagnosis::config::DiagnosisConfig;
use crate::diagnosis::library::ModelSpec;
use crate::diagnosis::log::Log;
use crate::diagnosis::{self, report, split, write_model};
use crate::shadow::ModelChange;
use crate::sim::config::RigConfig;
use anyhow::{Result, anyhow, bail};
use shared::protocol::{
    AcceptedChange, DiagnoseSpan, DiagnosisResult, DiagnosisState, DiagnosisStatus, FittedParameter, FrictionCurveView,
    FrictionPoint, SPLIT_BLOCK_S, ServerMessage, Split,
};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Instant;

/// A model the shadow can run: its configuration, name and TOML text (what a download gives).
#[derive(Debug, Clone)]
pub struct ModelFile {
    pub rig: RigConfig,
    pub name: String,
    pub toml: String,
}

struct Inner {
    next_id: u64,
    running: Option<(u64, Arc<AtomicBool>)>,
    last: Option<DiagnosisStatus>,
    /// The model the shadow runs now: the reference of the next diagnosis.
    model: Option<ModelFile>,
    /// The corrected model of the last finished diagnosis.
    corrected: Option<ModelFile>,
    to_shadow: Option<std::sync::mpsc::Sender<ModelChange>>,
}

/// Where a diagnosis reads and writes, and who hears of it.
#[derive(Clone)]
pub struct Place {
    pub sessions_dir: PathBuf,
    /// The session being recorded now (a `live` span's).
    pub live_session: String,
    pub reports_dir: PathBuf,
    /// Names the reports (`SESSION-diagnosis-N`).
    pub session_id: String,
    /// Every client.
    pub clients: tokio::sync::broadcast::Sender<ServerMessage>,
}

/// The diagnoses of one `platform serve`.
pub struct Diagnoses {
    inner: Mutex<Inner>,
}

impl Default for Diagnoses {
    fn default() -> Self {
        Diagnoses::new(None, None)
    }
}

impl Diagnoses {
    /// `model`: the shadow's model (`None` without a shadow); `to_shadow`: its thread's channel.
    pub fn new(model: Option<ModelFile>, to_shadow: Option<std::sync::mpsc::Sender<ModelChange>>) -> Diagnoses {
        Diagnoses {
            inner: Mutex::new(Inner { next_id: 1, running: None, last: None, model, corrected: None, to_shadow }),
        }
    }

    fn lock(&self) -> MutexGuard<'_, Inner> {
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The model the shadow runs now, as TOML (`GET /api/model.toml`).
    pub fn model_toml(&self) -> Option<(String, String)> {
        self.lock().model.as_ref().map(|m| (m.name.clone(), m.toml.clone()))
    }

    /// The model the shadow runs now.
    pub fn model_file(&self) -> Option<ModelFile> {
        self.lock().model.clone()
    }

    /// The last diagnosis's status (for a client that connects later).
    pub fn last(&self) -> Option<DiagnosisStatus> {
        self.lock().last.clone()
    }

    /// Stops the running diagnosis; an error when none runs.
    pub fn cancel(&self) -> Result<u64, String> {
        match &self.lock().running {
            Some((id, flag)) => {
                flag.store(true, Ordering::Relaxed);
                Ok(*id)
            }
            None => Err("diagnose_cancel: no diagnosis is running".into()),
        }
    }

    /// Hands the last diagnosis's corrected model to the shadow.
    pub fn apply(&self) -> Result<String, String> {
        let mut g = self.lock();
        let Some(tx) = g.to_shadow.clone() else {
            return Err("apply_model: this platform runs no shadow model (started with --no-shadow)".into());
        };
        if g.running.is_some() {
            return Err("apply_model: a diagnosis is running; wait for it or send diagnose_cancel".into());
        }
        let Some(m) = g.corrected.clone() else {
            return Err("apply_model: no finished diagnosis with a corrected model yet (send diagnose first)".into());
        };
        tx.send(ModelChange { spec: ModelSpec::from_rig(m.rig.clone()), name: m.name.clone(), toml: m.toml.clone() })
            .map_err(|_| "apply_model: the shadow model's thread has stopped".to_string())?;
        g.model = Some(m.clone());
        g.corrected = None;
        Ok(m.name)
    }
}

/// Starts a diagnosis of `span` for `who`; its messages go to every client. An error (nothing
/// started) when one runs already, the span names no session, or there is no model.
pub fn start(
    diagnoses: &Arc<Diagnoses>,
    place: Place,
    who: &str,
    span: DiagnoseSpan,
    how: Split,
) -> Result<u64, String> {
    let path = match &span {
        DiagnoseSpan::Live { .. } => place.sessions_dir.join(&place.live_session),
        DiagnoseSpan::Session { session, .. } => super::sessions::resolve(&place.sessions_dir, session)
            .ok_or_else(|| format!("diagnose: no session named `{session}` (send list_sessions)"))?,
    };
    let (id, cancel, model) = {
        let mut g = diagnoses.lock();
        if let Some((id, _)) = &g.running {
            return Err(format!("diagnose: diagnosis {id} is running; wait for it or send diagnose_cancel"));
        }
        let model = g.model.clone().ok_or_else(|| {
            "diagnose: this platform runs no shadow model, so there is no reference model (started with --no-shadow)"
                .to_string()
        })?;
        let id = g.next_id;
        g.next_id += 1;
        let cancel = Arc::new(AtomicBool::new(false));
        g.running = Some((id, cancel.clone()));
        (id, cancel, model)
    };
    let job = Job {
        diagnoses: diagnoses.clone(),
        place,
        id,
        who: who.to_string(),
        span,
        split: how,
        started: Instant::now(),
    };
    job.say(DiagnosisState::Running, "reading the recording".into(), None);
    let spawned = std::thread::Builder::new().name(format!("diagnosis-{id}")).spawn(move || {
        // Below the loop, and so are the pool threads it starts (a thread's nice value is
        // inherited by the threads it creates).
        crate::priority::below_the_loop(crate::priority::Background::Lowest);
        let r = job.run(&path, &model, &cancel);
        let (state, stage, result) = match r {
            Ok((result, corrected)) => {
                job.diagnoses.lock().corrected = Some(corrected);
                (DiagnosisState::Done, "done".to_string(), Some(result))
            }
            Err(_) if cancel.load(Ordering::Relaxed) => (DiagnosisState::Cancelled, "cancelled".into(), None),
            Err(e) => (DiagnosisState::Failed, format!("{e:#}"), None),
        };
        job.diagnoses.lock().running = None;
        job.say(state, stage, result);
    });
    if let Err(e) = spawned {
        diagnoses.lock().running = None;
        return Err(format!("diagnose: cannot start its thread: {e}"));
    }
    Ok(id)
}

struct Job {
    diagnoses: Arc<Diagnoses>,
    place: Place,
    id: u64,
    who: String,
    span: DiagnoseSpan,
    split: Split,
    started: Instant,
}

impl Job {
    /// Tells every client (and keeps it for the ones that come later).
    fn say(&self, state: DiagnosisState, stage: String, result: Option<DiagnosisResult>) {
        let status = DiagnosisStatus {
            id: self.id,
            state,
            stage,
            started_by: self.who.clone(),
            span: self.span.clone(),
            split: self.split,
            elapsed_s: self.started.elapsed().as_secs_f64(),
            result,
        };
        self.diagnoses.lock().last = Some(status.clone());
        let _ = self.place.clients.send(ServerMessage::Diagnosis { status });
    }

    fn run(&self, path: &Path, model: &ModelFile, cancel: &AtomicBool) -> Result<(DiagnosisResult, ModelFile)> {
        let check = || if cancel.load(Ordering::Relaxed) { Err(anyhow!("cancelled")) } else { Ok(()) };
        let log = Log::from_session(path)?;
        check()?;
        let end = log.t_s.last().copied().unwrap_or(0.0);
        let part = match &self.span {
            DiagnoseSpan::Live { last_s } => split::span(&log, end - last_s, end + 1.0)?,
            DiagnoseSpan::Session { t0_s, t1_s, .. } => split::span(&log, *t0_s, *t1_s)?,
        };
        let (train, holdout) = split::split(&part, self.split, SPLIT_BLOCK_S);
        if train.is_empty() || holdout.is_empty() {
            bail!("the span ({:.0} s) is too short to split into training and held-out parts", part.duration_s());
        }
        let cfg = DiagnosisConfig::default_config();
        let reference = ModelSpec::from_rig(model.rig.clone());
        let progress = |m: &str| {
            check()?;
            self.say(DiagnosisState::Running, m.to_string(), None);
            Ok(())
        };
        let out = diagnosis::diagnose(&train, &holdout, &reference, &model.name, &cfg, &progress)?;
        check()?;
        let name = format!("{}-diagnosis-{}", self.place.session_id, self.id);
        let dir = self.place.reports_dir.join(&name);
        report::write_html(&out, &holdout, &cfg, &dir)?;
        report::write_json(&out, &dir.join("diagnosis.json"))?;
        let d = &out.diagnosis;
        let sources: Vec<String> = train.iter().chain(&holdout).map(|l| l.source.clone()).collect();
        let (toml, rig) =
            write_model::corrected_model(&model.toml, &out.reference, &out.applied, &d.accepted, &sources)?;
        let accepted = d
            .accepted
            .iter()
            .map(|a| AcceptedChange {
                label: a.label.clone(),
                advice: a.advice.clone(),
                parameters: a
                    .parameters
                    .iter()
                    .map(|(k, v)| {
                        let [low, high] = a.interval.get(k).copied().unwrap_or([*v, *v]);
                        FittedParameter { name: k.clone(), value: *v, low, high }
                    })
                    .collect(),
                holdout_gap_closed: a.holdout_gap_closed,
            })
            .collect();
        let labels: Vec<&str> = d.accepted.iter().map(|a| a.label.as_str()).collect();
        let corrected_name = if labels.is_empty() {
            model.name.clone()
        } else {
            format!("{} + {} (diagnosis {})", model.name, labels.join(", "), self.id)
        };
        let secs = |v: &[Log]| v.iter().map(Log::duration_s).sum::<f64>();
        let result = DiagnosisResult {
            accepted,
            holdout_cost: d.holdout_cost.clone(),
            how_far: d.how_far.note.clone(),
            warnings: d.warnings.clone(),
            report_url: format!("/reports/{name}/index.html"),
            training_s: secs(&train),
            holdout_s: secs(&holdout),
            friction_curves: d
                .friction_curves
                .iter()
                .map(|c| FrictionCurveView {
                    model: c.model.clone(),
                    wheel: c.wheel as u32,
                    bins: c
                        .bins
                        .iter()
                        .filter(|b| b.segments > 0 && b.residual_torque_nm.is_finite())
                        .map(|b| FrictionPoint {
                            speed_rpm: 0.5 * (b.lo_rpm + b.hi_rpm),
                            torque_nm: b.residual_torque_nm,
                            low_nm: b.interval_nm[0],
                            high_nm: b.interval_nm[1],
                        })
                        .collect(),
                })
                .collect(),
        };
        Ok((result, ModelFile { rig, name: corrected_name, toml }))
    }
}
