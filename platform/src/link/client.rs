//! One WebSocket client: its role, telemetry rate, flood control, replay, and the messages it
//! sends and receives. A slow client loses telemetry frames (and is told how many); it never
//! slows the control loop or the other clients.

use super::hub::Hub;
use super::sessions;
use axum::extract::ws::{CloseFrame, Message, Utf8Bytes, WebSocket};
use futures_util::{SinkExt, StreamExt};
use shared::mode::{Command, EventKind};
use shared::protocol::{self, ClientMessage, PROTOCOL_VERSION, Role, ServerMessage};
use std::sync::Arc;
use std::time::Instant;
use tokio::sync::{broadcast, mpsc};

/// Close code when the platform stops (RFC 6455: going away).
pub const CLOSE_GOING_AWAY: u16 = 1001;

/// Close code for an over-long frame (RFC 6455: message too big).
const CLOSE_TOO_BIG: u16 = 1009;
/// Most time between two replay state messages while playing [s]: the client's timeline shows
/// the position from them (and from the frames), so it is never more than this stale.
const REPLAY_STATE_PERIOD_S: f64 = 0.1;
/// How often a playing replay hands out its frames [ms].
const REPLAY_TICK_MS: u64 = 20;
/// Most frame credit a replay saves up [s of the client's rate] (after a stall, a burst no
/// longer than this).
const REPLAY_MAX_STEP_S: f64 = 0.2;

/// Token bucket: `rate` per second, `burst` deep.
struct Bucket {
    tokens: f64,
    last: Instant,
    rate: f64,
    burst: f64,
}

impl Bucket {
    fn take(&mut self) -> bool {
        let now = Instant::now();
        self.tokens = (self.tokens + now.duration_since(self.last).as_secs_f64() * self.rate).min(self.burst);
        self.last = now;
        if self.tokens >= 1.0 {
            self.tokens -= 1.0;
            true
        } else {
            false
        }
    }
}

struct Client {
    hub: Arc<Hub>,
    id: u64,
    name: String,
    role: Role,
    rate_hz: f64,
    last_sent_t: f64,
    dropped: u64,
    tx: mpsc::Sender<ServerMessage>,
    replay: Option<super::replay::ClientReplay>,
    /// When the replay state was last sent (it goes out at least every
    /// [`REPLAY_STATE_PERIOD_S`] while playing).
    replay_state_sent: Instant,
}

impl Client {
    fn hello(&self) -> ServerMessage {
        ServerMessage::Hello {
            protocol_version: PROTOCOL_VERSION,
            session_id: self.hub.session_id.clone(),
            role: self.role,
            client: self.name.clone(),
            platform: self.hub.summary_now(),
            authority: self.hub.authority(),
            latest: self.hub.latest().map(|t| Box::new(*t)),
        }
    }

    async fn send(&self, m: ServerMessage) {
        let _ = self.tx.send(m).await;
    }

    async fn error(&self, reason: impl Into<String>) {
        self.send(ServerMessage::Error { reason: reason.into() }).await;
    }

    /// A live telemetry frame: sent if this client's rate is due, else skipped; a full queue
    /// drops it and counts. Also while this client replays: replay never hides the live rig
    /// (DESIGN.md, "Operating the rig"), so its mode and interlocks stay in view.
    fn telemetry(&mut self, t: &Arc<shared::telemetry::Telemetry>) {
        if t.t_s + 1e-9 < self.last_sent_t + 1.0 / self.rate_hz {
            return;
        }
        if self.dropped > 0 {
            match self.tx.try_send(ServerMessage::Dropped { frames: self.dropped }) {
                Ok(()) => self.dropped = 0,
                Err(_) => {
                    self.dropped += 1;
                    return;
                }
            }
        }
        match self.tx.try_send(ServerMessage::Telemetry { replay: false, frame: Box::new(**t) }) {
            Ok(()) => self.last_sent_t = t.t_s,
            Err(_) => self.dropped += 1,
        }
    }

    /// Where a diagnosis this client starts reads and writes.
    fn diagnosis_place(&self) -> super::diagnose::Place {
        super::diagnose::Place {
            sessions_dir: self.hub.sessions_dir.clone(),
            live_session: self.hub.live_session.clone(),
            reports_dir: self.hub.reports_dir.clone(),
            session_id: self.hub.session_id.clone(),
            clients: self.hub.broadcast.clone(),
        }
    }

    async fn handle(&mut self, msg: ClientMessage) {
        self.hub.contact(self.id);
        match msg {
            ClientMessage::Authenticate { token } => {
                if super::auth::constant_time_eq(&token, &self.hub.token) {
                    self.role = Role::Operator;
                    self.send(self.hello()).await;
                } else {
                    self.error(
                        "authenticate: wrong operator token (see the platform's token file or IACS_OPERATOR_TOKEN)",
                    )
                    .await;
                }
            }
            ClientMessage::Subscribe { rate_hz } => {
                self.rate_hz = rate_hz;
                self.last_sent_t = f64::NEG_INFINITY;
            }
            ClientMessage::Command { id, command } => {
                let refuse = if self.role != Role::Operator {
                    Some("viewers cannot command: authenticate with the operator token first".to_string())
                } else if self.replay.is_some() && !matches!(command, Command::Safe | Command::Abort) {
                    // Safe and abort act on the live rig during a replay: an operator watching
                    // a recording must still be able to stop the real platform at once.
                    Some(format!(
                        "`{}` is refused while this connection replays a session (only safe and abort act on the live rig): send replay_close first",
                        command.name()
                    ))
                } else if !self.hub.holds_authority(self.id) {
                    Some(match self.hub.authority() {
                        Some(h) => format!(
                            "command authority is held by {h}: send request_authority (take_over: true to take it)"
                        ),
                        None => "you do not hold command authority: send request_authority first".to_string(),
                    })
                } else {
                    self.hub.submit(self.id, &self.name, id, command).err()
                };
                if let Some(reason) = refuse {
                    self.send(ServerMessage::Ack { id, status: protocol::AckStatus::Rejected, reason: Some(reason) })
                        .await;
                }
            }
            ClientMessage::RequestAuthority { take_over } => {
                if self.role != Role::Operator {
                    self.error("request_authority: viewers cannot hold command authority; authenticate first").await;
                } else if let Err(e) = self.hub.request_authority(self.id, &self.name, take_over) {
                    self.error(format!("request_authority: {e}")).await;
                } else {
                    self.send(ServerMessage::Authority { holder: self.hub.authority() }).await;
                }
            }
            ClientMessage::ReleaseAuthority => {
                if let Err(e) = self.hub.release_authority(self.id) {
                    self.error(format!("release_authority: {e}")).await;
                }
            }
            ClientMessage::Heartbeat => {}
            ClientMessage::History => self.send(ServerMessage::History { entries: self.hub.history() }).await,
            ClientMessage::ListSessions => {
                let hub = self.hub.clone();
                match tokio::task::spawn_blocking(move || sessions::list(&hub.sessions_dir, &hub.live_session)).await {
                    Ok(Ok(list)) => self.send(ServerMessage::Sessions { sessions: list }).await,
                    Ok(Err(e)) => self.error(format!("list_sessions: {e}")).await,
                    Err(e) => self.error(format!("list_sessions: {e}")).await,
                }
            }
            ClientMessage::ListReports => {
                let dir = self.hub.reports_dir.clone();
                match tokio::task::spawn_blocking(move || super::reports::list(&dir)).await {
                    Ok(Ok(list)) => self.send(ServerMessage::Reports { reports: list }).await,
                    Ok(Err(e)) => self.error(format!("list_reports: {e}")).await,
                    Err(e) => self.error(format!("list_reports: {e}")).await,
                }
            }
            ClientMessage::ReplayOpen { session } => {
                let Some(path) = sessions::resolve(&self.hub.sessions_dir, &session) else {
                    self.error(format!("replay_open: no session named `{session}` (send list_sessions)")).await;
                    return;
                };
                let hub = self.hub.clone();
                // The session being recorded now gets the live shadow's frames recorded, not a
                // recomputation (in its first seconds it has none yet).
                let recompute = if session == hub.live_session { None } else { hub.recompute_setup() };
                match tokio::task::spawn_blocking(move || {
                    super::replay::ClientReplay::open(&hub.indexes, &path, recompute)
                })
                .await
                {
                    Ok(Ok(r)) => {
                        let state = r.state(&session);
                        // The frame at the start comes with the state, so the replay views
                        // never show anything but the recording once it is open.
                        let first = r.current();
                        let mut r = r.named(session);
                        let shadow = r.shadow_frames();
                        self.replay = Some(r);
                        self.replay_state_sent = Instant::now();
                        self.send(state).await;
                        if let Some(f) = first {
                            self.send(ServerMessage::Telemetry { replay: true, frame: Box::new(f) }).await;
                        }
                        for f in shadow {
                            self.send(ServerMessage::Shadow { replay: true, frame: Box::new(f) }).await;
                        }
                    }
                    Ok(Err(e)) => self.error(format!("replay_open: {e}")).await,
                    Err(e) => self.error(format!("replay_open: {e}")).await,
                }
            }
            ClientMessage::ReplayControl { control } => match &mut self.replay {
                None => self.error("replay_control: no replay open (send replay_open first)").await,
                Some(r) => match r.control(&control) {
                    Ok(state) => {
                        self.replay_state_sent = Instant::now();
                        let seek = matches!(control, protocol::ReplayAction::Seek { .. });
                        let shown = seek.then(|| r.current()).flatten();
                        let shadow = if seek { r.shadow_frames() } else { Vec::new() };
                        self.send(state).await;
                        if let Some(f) = shown {
                            self.send(ServerMessage::Telemetry { replay: true, frame: Box::new(f) }).await;
                        }
                        for f in shadow {
                            self.send(ServerMessage::Shadow { replay: true, frame: Box::new(f) }).await;
                        }
                    }
                    Err(e) => self.error(format!("replay_control: {e}")).await,
                },
            },
            ClientMessage::ReplayClose => {
                if self.replay.take().is_none() {
                    self.error("replay_close: no replay open").await;
                } else {
                    self.last_sent_t = f64::NEG_INFINITY;
                    self.send(self.hello()).await;
                }
            }
            ClientMessage::Diagnose { span, split } => {
                if self.role != Role::Operator {
                    self.error(
                        "diagnose: viewers cannot start a diagnosis; authenticate with the operator token first",
                    )
                    .await;
                } else if let Err(e) =
                    super::diagnose::start(&self.hub.diagnoses, self.diagnosis_place(), &self.name, span, split)
                {
                    self.error(e).await;
                }
            }
            ClientMessage::DiagnoseCancel => {
                if self.role != Role::Operator {
                    self.error("diagnose_cancel: viewers cannot cancel a diagnosis; authenticate first").await;
                } else if let Err(e) = self.hub.diagnoses.cancel() {
                    self.error(e).await;
                }
            }
            ClientMessage::ApplyModel => {
                if self.role != Role::Operator {
                    self.error("apply_model: viewers cannot change the shadow's model; authenticate first").await;
                } else {
                    match self.hub.diagnoses.apply() {
                        Ok(name) => {
                            self.hub.event(EventKind::Info, format!("shadow model applied by {}: {name}", self.name))
                        }
                        Err(e) => self.error(e).await,
                    }
                }
            }
            ClientMessage::RangeQuery { session, field, t0_s, t1_s, buckets, fields } => {
                let Some(path) = sessions::resolve(&self.hub.sessions_dir, &session) else {
                    self.error(format!("range_query: no session named `{session}` (send list_sessions)")).await;
                    return;
                };
                let all: Vec<String> = std::iter::once(field).chain(fields).collect();
                let hub = self.hub.clone();
                let names = all.clone();
                // One blocking task for the whole list: the fields share the index's caches.
                let r = tokio::task::spawn_blocking(move || {
                    names
                        .iter()
                        .map(|f| super::replay::range(&hub.indexes, &path, f, t0_s, t1_s, buckets))
                        .collect::<Vec<_>>()
                })
                .await;
                match r {
                    Ok(results) => {
                        for (field, r) in all.into_iter().zip(results) {
                            match r {
                                Ok(b) => {
                                    self.send(ServerMessage::Range { session: session.clone(), field, buckets: b })
                                        .await
                                }
                                Err(e) => self.error(format!("range_query: {e}")).await,
                            }
                        }
                    }
                    Err(e) => self.error(format!("range_query: {e}")).await,
                }
            }
        }
    }
}

/// Sends our Close (`code`, `reason`) and completes the closing handshake (the client's Close)
/// before the socket is dropped, so the client reads our Close frame rather than a reset; a
/// client that stays silent is let go after `secs`.
async fn close_and_wait(
    close_tx: &mpsc::Sender<CloseFrame>,
    stream: &mut futures_util::stream::SplitStream<WebSocket>,
    code: u16,
    reason: String,
    secs: f64,
) {
    let _ = close_tx.send(CloseFrame { code, reason: Utf8Bytes::from(reason) }).await;
    let _ = tokio::time::timeout(std::time::Duration::from_secs_f64(secs), async {
        while let Some(Ok(m)) = stream.next().await {
            if matches!(m, Message::Close(_)) {
                break;
            }
        }
    })
    .await;
}

/// Serves one connection until it closes.
pub async fn serve(socket: WebSocket, hub: Arc<Hub>, peer: String) {
    let (tx, mut rx) = mpsc::channel::<ServerMessage>(hub.cfg.client_queue);
    let id = hub.register(tx.clone());
    let (mut sink, mut stream) = socket.split();
    let (close_tx, mut close_rx) = mpsc::channel::<CloseFrame>(1);
    let writer = tokio::spawn(async move {
        loop {
            tokio::select! {
                m = rx.recv() => {
                    let Some(m) = m else { break };
                    let text = match serde_json::to_string(&m) {
                        Ok(t) => t,
                        Err(e) => format!("{{\"type\":\"error\",\"reason\":\"internal: cannot encode a reply: {e}\"}}"),
                    };
                    if sink.send(Message::Text(Utf8Bytes::from(text))).await.is_err() {
                        break;
                    }
                }
                c = close_rx.recv() => {
                    let _ = sink.send(Message::Close(c)).await;
                    break;
                }
            }
        }
    });
    let mut c = Client {
        hub: hub.clone(),
        id,
        name: format!("client-{id}@{peer}"),
        role: Role::Viewer,
        rate_hz: hub.cfg.default_rate_hz,
        last_sent_t: f64::NEG_INFINITY,
        dropped: 0,
        tx,
        replay: None,
        replay_state_sent: Instant::now(),
    };
    c.send(c.hello()).await;
    // A diagnosis started or finished before this client came.
    if let Some(status) = hub.diagnoses.last() {
        c.send(ServerMessage::Diagnosis { status }).await;
    }
    let mut tel = hub.telemetry.subscribe();
    let mut events = hub.broadcast.subscribe();
    let mut bucket = Bucket {
        tokens: hub.cfg.rate_limit_burst,
        last: Instant::now(),
        rate: hub.cfg.rate_limit_per_s,
        burst: hub.cfg.rate_limit_burst,
    };
    let mut stopping = hub.stopping.subscribe();
    // Connected after the stop was signalled: told at once (changed() only sees later sends).
    if stopping.borrow().is_some() {
        stopping.mark_changed();
    }
    let mut limited_since: Option<Instant> = None;
    let mut replay_tick = tokio::time::interval(std::time::Duration::from_millis(REPLAY_TICK_MS));
    let mut last_replay = Instant::now();
    // Replay frame credit [frames] and the wall time not yet handed to the replay clock [s].
    let (mut credit, mut pending_dt) = (0.0f64, 0.0f64);
    loop {
        tokio::select! {
            m = stream.next() => {
                let Some(Ok(m)) = m else { break };
                let text = match m {
                    Message::Text(t) => t,
                    Message::Binary(_) => {
                        c.error("binary frames are not accepted: send JSON text frames (docs/protocol.md)").await;
                        continue;
                    }
                    Message::Close(_) => break,
                    Message::Ping(_) | Message::Pong(_) => continue,
                };
                if text.len() > hub.cfg.max_message_bytes {
                    let reason = format!("message of {} bytes is over the {} byte limit", text.len(), hub.cfg.max_message_bytes);
                    close_and_wait(&close_tx, &mut stream, CLOSE_TOO_BIG, reason, 2.0).await;
                    break;
                }
                if !bucket.take() {
                    // Answer a flood, but at most once a second.
                    if limited_since.is_none_or(|t| t.elapsed().as_secs_f64() >= 1.0) {
                        limited_since = Some(Instant::now());
                        c.error(format!(
                            "rate limit: at most {} messages/s (burst {}); messages over it are dropped unanswered for the next second",
                            hub.cfg.rate_limit_per_s, hub.cfg.rate_limit_burst
                        )).await;
                    }
                    continue;
                }
                match protocol::decode_client(&text) {
                    Ok(msg) => c.handle(msg).await,
                    Err(e) => c.error(e).await,
                }
            }
            _ = stopping.changed() => {
                let reason = stopping.borrow().clone().unwrap_or_else(|| "platform stopped".into());
                close_and_wait(&close_tx, &mut stream, CLOSE_GOING_AWAY, reason, 1.0).await;
                break;
            }
            t = tel.recv() => match t {
                Ok(t) => c.telemetry(&t),
                Err(broadcast::error::RecvError::Lagged(n)) => c.dropped += n,
                Err(broadcast::error::RecvError::Closed) => break,
            },
            e = events.recv() => match e {
                Ok(m) => { let _ = c.tx.try_send(m); }
                Err(broadcast::error::RecvError::Lagged(_)) => {}
                Err(broadcast::error::RecvError::Closed) => break,
            },
            _ = replay_tick.tick(), if c.replay.is_some() => {
                let dt = last_replay.elapsed().as_secs_f64();
                last_replay = Instant::now();
                if let Some(r) = &mut c.replay {
                    let was_playing = r.is_playing();
                    if !was_playing {
                        (credit, pending_dt) = (0.0, 0.0);
                        continue;
                    }
                    // Frames go out at the client's rate on average: a credit of rate × wall
                    // time, spent a whole frame at a time (the clock moves on when it is).
                    credit = (credit + c.rate_hz * dt).min(c.rate_hz * REPLAY_MAX_STEP_S);
                    pending_dt += dt;
                    let mut sent_frames = false;
                    if credit >= 1.0 {
                        sent_frames = true;
                        let max = credit.floor();
                        credit -= max;
                        // Frames the rate cap leaves out are decimation, not loss: they are not
                        // reported as `dropped` (which means live frames this client missed).
                        let frames = r.advance(std::mem::take(&mut pending_dt), max as usize);
                        for f in frames {
                            // A full queue loses a replay frame; the next one shows the position.
                            let _ = c.tx.try_send(ServerMessage::Telemetry { replay: true, frame: Box::new(f) });
                        }
                        for f in r.shadow_frames() {
                            let _ = c.tx.try_send(ServerMessage::Shadow { replay: true, frame: Box::new(f) });
                        }
                        if let Some(reason) = r.shadow_problem() {
                            let _ = c.tx.try_send(ServerMessage::Error { reason });
                        }
                    }
                    // Due one tick early, so that no two states are more than the period apart.
                    let due = c.replay_state_sent.elapsed().as_secs_f64()
                        >= REPLAY_STATE_PERIOD_S - REPLAY_TICK_MS as f64 / 1000.0;
                    // The state follows every batch of frames, so the position a client shows
                    // is that of the frame it shows; and at least every period besides.
                    if (sent_frames || due || was_playing != r.is_playing())
                        && c.tx.try_send(r.current_state()).is_ok()
                    {
                        c.replay_state_sent = Instant::now();
                    }
                }
            }
        }
    }
    hub.unregister(id);
    drop(c);
    drop(close_tx);
    let _ = writer.await;
}
