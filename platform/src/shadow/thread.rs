//! The shadow on its own thread in `platform serve`. The control loop hands it every telemetry
//! frame with a `try_send` into a bounded queue, so the loop never waits: when the shadow falls
//! behind, frames are dropped there, the shadow sees the gap in `seq`, counts it and starts its
//! windows afresh (it drops work rather than lag). Each shadow frame goes to every client and
//! into the session's `/shadow` channel.

use super::ModelChange;
use super::runner::ShadowRunner;
use crate::session::schema::{SessionMessage, ShadowModelRecord};
use crate::session::{ChannelId, Payload, Record, RecordSender};
use shared::protocol::ServerMessage;
use shared::telemetry::Telemetry;
use std::sync::Arc;
use std::sync::mpsc::Receiver;
use std::thread::JoinHandle;

/// Where shadow frames go.
pub struct ShadowOutputs {
    pub clients: tokio::sync::broadcast::Sender<ServerMessage>,
    /// The recorder, the `/shadow` channel and the `/shadow/models` channel.
    pub recorder: Option<(RecordSender<SessionMessage>, ChannelId, ChannelId)>,
    /// Models applied while serving (`apply_model`), taken before the next frame.
    pub models: Receiver<ModelChange>,
}

/// Runs `runner` on the frames of `frames` until the sender (the control loop) is gone.
pub fn spawn(
    mut runner: ShadowRunner,
    frames: Receiver<Arc<Telemetry>>,
    out: ShadowOutputs,
) -> std::io::Result<JoinHandle<()>> {
    std::thread::Builder::new().name("shadow-model".into()).spawn(move || {
        crate::priority::below_the_loop(crate::priority::Background::Lowest);
        let cpu0 = thread_cpu_s();
        let mut t0: Option<f64> = None;
        while let Ok(f) = frames.recv() {
            while let Ok(m) = out.models.try_recv() {
                match runner.set_model(&m.spec, &m.name) {
                    Ok(revision) => {
                        if let Some((rec, _, ch)) = &out.recorder {
                            let r = ShadowModelRecord { t_s: f.t_s, revision, name: m.name, toml: m.toml };
                            rec.record(Record {
                                channel: *ch,
                                log_time_ns: (f.t_s.max(0.0) * 1e9).round() as u64,
                                payload: Payload::Message(SessionMessage::ShadowModel(Box::new(r))),
                            });
                        }
                    }
                    // Checked when the diagnosis wrote it; said if it fails all the same.
                    Err(e) => eprintln!("shadow: the applied model was not taken: {e}"),
                }
            }
            let start_t = *t0.get_or_insert(f.t_s);
            let Some(mut s) = runner.push(&f) else { continue };
            let rig_s = (f.t_s - start_t).max(1e-9);
            s.cpu_fraction = (thread_cpu_s() - cpu0) / rig_s;
            if let Some((rec, ch, _)) = &out.recorder {
                rec.record(Record {
                    channel: *ch,
                    log_time_ns: (s.t_s.max(0.0) * 1e9).round() as u64,
                    payload: Payload::Message(SessionMessage::Shadow(Box::new(s.clone()))),
                });
            }
            let _ = out.clients.send(ServerMessage::Shadow { replay: false, frame: Box::new(s) });
        }
    })
}

/// CPU time of the calling thread [s] (0 where the clock is not available).
pub(super) fn thread_cpu_s() -> f64 {
    #[cfg(target_os = "linux")]
    {
        let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
        // SAFETY: `ts` is a valid timespec the call writes into.
        let r = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
        if r == 0 { ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9 } else { 0.0 }
    }
    #[cfg(not(target_os = "linux"))]
    {
        0.0
    }
}
