//! The link: `platform serve` runs the simulated rig and the flight software at 200 Hz in real
//! time, records the session, and serves on one port: the WebSocket at `/ws` (protocol in
//! `docs/protocol.md`), the ground station's files at `/`, the session list at `/api/sessions`
//! and session files at `/sessions/NAME` (streamed with Range and ETag: [`files`]).

pub mod auth;
pub mod client;
pub mod control_loop;
pub mod demo_session;
pub mod diagnose;
pub mod files;
pub mod hub;
pub mod replay;
pub mod reports;
pub mod sessions;

use crate::config::{self, ConfigError, check, invalid};
use crate::executive::{Executive, SessionSink};
use crate::fsw::config::FlightConfig;
use crate::fsw::flight_software::FlightSoftware;
use crate::hardware::Hardware;
use crate::hardware::remote::{RemoteRig, RemoteRigConfig};
use crate::hardware::simulated::{InitialState, SimulatedRig};
use crate::session::schema::Channels;
use crate::session::{Recorder, RecorderConfig, RecorderThread, SessionInfo};
use crate::sim::config::RigConfig;
use anyhow::{Context, Result, anyhow, bail};
use axum::Router;
use axum::extract::ws::WebSocketUpgrade;
use axum::extract::{ConnectInfo, Path as UrlPath, Request, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::serve::ListenerExt;
use serde::Deserialize;
use shared::mode::Mode;
use shared::protocol::PlatformSummary;
use std::io::Write;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// `[link]` in `assets/link.toml`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkConfig {
    pub default_rate_hz: f64,
    pub max_message_bytes: usize,
    /// Largest frame read to its end, so an over-long one is answered with close code 1009.
    pub max_answered_frame_bytes: usize,
    pub rate_limit_per_s: f64,
    pub rate_limit_burst: f64,
    pub watchdog_s: f64,
    pub client_queue: usize,
    pub completion_timeout_s: f64,
    /// Session files streamed at once; one more gets 503.
    pub max_concurrent_downloads: usize,
    /// Commands the link keeps for `history` (the session keeps every one).
    pub max_history_entries: usize,
    /// The control loop sleeps until this long before each tick's start and spins the rest [µs].
    pub loop_spin_us: f64,
}

impl LinkConfig {
    pub const DEFAULT_TOML: &'static str = include_str!("../../../assets/link.toml");

    pub fn load(path: &Path) -> Result<LinkConfig, ConfigError> {
        config::load_toml(path, Self::parse)
    }

    pub fn parse(text: &str) -> Result<LinkConfig, ConfigError> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct File {
            link: LinkConfig,
        }
        let f: File = config::parse_toml(text)?;
        f.link.validate()?;
        Ok(f.link)
    }

    pub fn validate(&self) -> Result<(), ConfigError> {
        check::positive("link.default_rate_hz", self.default_rate_hz)?;
        if !(shared::protocol::MIN_RATE_HZ..=shared::protocol::MAX_RATE_HZ).contains(&self.default_rate_hz) {
            return Err(invalid!("link.default_rate_hz must be within 1–200 Hz, got {}", self.default_rate_hz));
        }
        check::all_positive(&[
            ("link.rate_limit_per_s", self.rate_limit_per_s),
            ("link.rate_limit_burst", self.rate_limit_burst),
            ("link.watchdog_s", self.watchdog_s),
            ("link.completion_timeout_s", self.completion_timeout_s),
        ])?;
        if self.max_message_bytes < 1024 || self.client_queue < 8 {
            return Err(invalid!("link.max_message_bytes must be >= 1024 and link.client_queue >= 8"));
        }
        if !(self.loop_spin_us.is_finite() && (0.0..=1000.0).contains(&self.loop_spin_us)) {
            return Err(invalid!("link.loop_spin_us must be 0–1000 µs, got {}", self.loop_spin_us));
        }
        if !(10..=1_000_000).contains(&self.max_history_entries) {
            return Err(invalid!("link.max_history_entries must be 10–1000000, got {}", self.max_history_entries));
        }
        if !(1..=1024).contains(&self.max_concurrent_downloads) {
            return Err(invalid!(
                "link.max_concurrent_downloads must be 1–1024, got {}",
                self.max_concurrent_downloads
            ));
        }
        if self.max_answered_frame_bytes < self.max_message_bytes {
            return Err(invalid!(
                "link.max_answered_frame_bytes ({}) must be at least link.max_message_bytes ({})",
                self.max_answered_frame_bytes,
                self.max_message_bytes
            ));
        }
        Ok(())
    }
}

/// The rig `platform serve` flies (built once at start: its size does not matter).
#[allow(clippy::large_enum_variant)]
pub enum RigSource {
    /// The simulation in this process, with its truth `config` (from the file `name`).
    Sim { config: RigConfig, name: String },
    /// A rig in another process (docs/rig-protocol.md).
    Remote(RemoteRigConfig),
    /// Real boards (docs/hardware.md), over the simulated or a remote rig or over nothing.
    Boards {
        base: Option<Box<RigSource>>,
        /// The NI boards' channel map and its file.
        comedi: Option<(crate::hardware::comedi::channel_map::ChannelMap, String)>,
        dmu: Option<crate::hardware::dmu_serial::SerialDmuConfig>,
    },
}

impl RigSource {
    /// The simulated rig's truth configuration, where one flies (the session records it).
    pub fn simulated(&self) -> Option<&RigConfig> {
        match self {
            RigSource::Sim { config, .. } => Some(config),
            RigSource::Remote(_) => None,
            RigSource::Boards { base, .. } => base.as_ref().and_then(|b| b.simulated()),
        }
    }

    /// How often a lost rig is reopened [s].
    pub fn reopen_interval_s(&self) -> f64 {
        match self {
            RigSource::Remote(c) => c.reconnect_interval_s,
            RigSource::Boards { base: Some(b), .. } => b.reopen_interval_s(),
            RigSource::Sim { .. } | RigSource::Boards { .. } => 1.0,
        }
    }

    /// The rig behind the boundary, not yet opened; `initial` and `seed` are the simulated
    /// rig's.
    pub fn hardware(&self, initial: &InitialState, seed: u64, period_s: f64) -> Result<Box<dyn Hardware + Send>> {
        Ok(match self {
            RigSource::Sim { config, name } => Box::new(
                SimulatedRig::new(config, initial, seed).map_err(|e| anyhow!("rig {name}: {e}"))?.named(name.clone()),
            ),
            RigSource::Remote(cfg) => Box::new(RemoteRig::new(cfg.clone(), period_s)),
            RigSource::Boards { base, comedi, dmu } => {
                let base = match base {
                    Some(b) => Some(b.hardware(initial, seed, period_s)?),
                    None => None,
                };
                Box::new(
                    crate::hardware::boards::BoardRig::new(
                        base,
                        comedi.clone(),
                        crate::hardware::boards::open_real_daq,
                        dmu.clone(),
                        period_s,
                    )
                    .map_err(|e| anyhow!("{e}"))?,
                )
            }
        })
    }
}

/// `platform serve`'s options.
pub struct ServeOptions {
    pub rig: RigSource,
    pub flight: FlightConfig,
    pub link: LinkConfig,
    pub bind: SocketAddr,
    pub sessions_dir: PathBuf,
    /// Folder of diagnosis reports (`platform diagnose --report DIR/NAME`), served at `/reports`.
    pub reports_dir: PathBuf,
    pub token_file: Option<PathBuf>,
    pub web_dir: Option<PathBuf>,
    pub initial: InitialState,
    pub seed: u64,
    /// Stop after this long (tests); `None` runs until interrupted.
    pub duration_s: Option<f64>,
    /// Scheduling of the control loop's thread.
    pub realtime: control_loop::Realtime,
    /// Where `flight` came from, for the session's metadata (`batch::flight_source`).
    pub flight_source: String,
    /// The reference model run beside the rig (`--model`); `None` runs no shadow.
    pub shadow: Option<ShadowSetup>,
}

/// The shadow model of `platform serve` (docs/shadow.md).
pub struct ShadowSetup {
    /// What the operator believes the rig is.
    pub model: RigConfig,
    /// Its name in shadow frames (the file, or `nominal (assets/iacs.toml)`).
    pub name: String,
    /// Its TOML text (the reference a diagnosis corrects, and what `/api/model.toml` gives).
    pub toml: String,
    pub config: crate::shadow::ShadowConfig,
}

#[derive(Clone)]
struct AppState {
    hub: Arc<hub::Hub>,
    /// Permits for session downloads streaming now.
    downloads: Arc<tokio::sync::Semaphore>,
}

/// Runs the platform until Ctrl-C / SIGTERM (or `duration_s`).
pub fn serve(opts: ServeOptions) -> Result<()> {
    if !opts.bind.ip().is_loopback() && opts.token_file.is_none() && std::env::var(auth::TOKEN_ENV).is_err() {
        bail!(
            "binding {} (not loopback) requires an operator token: give --token-file FILE or set {}",
            opts.bind,
            auth::TOKEN_ENV
        );
    }
    let (token, source) = auth::load(opts.token_file.as_deref())?;
    match (source, &opts.token_file) {
        (auth::TokenSource::Generated, Some(p)) => {
            println!("operator token (new, saved to {}): {token}", p.display())
        }
        (auth::TokenSource::Generated, None) => println!("operator token (new, for this run only): {token}"),
        (auth::TokenSource::File, Some(p)) => println!("operator token: from {}", p.display()),
        _ => println!("operator token: from {}", auth::TOKEN_ENV),
    }
    std::fs::create_dir_all(&opts.sessions_dir)
        .with_context(|| format!("{}: cannot create the sessions folder", opts.sessions_dir.display()))?;

    let rig = opts.rig.hardware(&opts.initial, opts.seed, opts.flight.executive.period_s)?;
    let described = rig.describe();
    println!("rig: {described}");
    let fsw = FlightSoftware::new(&opts.flight).map_err(|e| anyhow!("flight software: {e}"))?;
    let id = SessionInfo::unique_id("serve");
    let live = format!("{id}.mcap");
    let path = opts.sessions_dir.join(&live);
    let info = SessionInfo::new(id.clone())
        .with_config("rig", &opts.rig.simulated())?
        .with_config("rig_connected", &described)?
        .with_config("flight", &opts.flight_source)?
        .with_config("kind", &"served")?
        .with_config("shadow_model", &opts.shadow.as_ref().map(|s| (&s.name, &s.model)))?;
    let rc = RecorderConfig::from_toml(RecorderConfig::DEFAULT_TOML).map_err(|e| anyhow!("recorder config: {e}"))?;
    let mut rec = Recorder::create_with(&path, info, &rc)?;
    let channels = Channels::add(&mut rec)?;
    let recorder = RecorderThread::spawn(rec, rc.queue_capacity_records)?;
    let sender = recorder.sender().ok_or_else(|| anyhow!("recorder thread has no sender"))?;
    let shadow_recorder = (sender.clone(), channels.shadow, channels.shadow_models);
    let sink = SessionSink { sender, channels, blocking: false, derived_every: rc.derived_every_ticks };
    let reopen_s = opts.rig.reopen_interval_s();
    let ex = Executive::new(rig, fsw, Some(sink)).with_reopen_interval(reopen_s);

    let (tel_tx, _) = tokio::sync::broadcast::channel(256);
    let (cmd_tx, cmd_rx) = std::sync::mpsc::sync_channel(64);
    let (rep_tx, mut rep_rx) = tokio::sync::mpsc::unbounded_channel();
    let summary = PlatformSummary {
        period_s: opts.flight.executive.period_s,
        hardware: described.to_string(),
        modes: Mode::ALL.to_vec(),
        tilt_limit_deg: opts.flight.nominal_rig.tilt_limit_deg,
        tilt_trip_deg: opts.flight.interlocks.tilt_trip_deg,
        recover_rearm_deg: opts.flight.interlocks.recover_rearm_deg,
        gimbal_lock_angle_deg: opts.flight.modes.rw_lock_angle_deg,
        lamp_direction_inertial: opts.flight.nominal_rig.lamp_direction_inertial,
    };
    let mut hub = hub::Hub::new(
        opts.link.clone(),
        token,
        id,
        summary,
        opts.sessions_dir.clone(),
        live.clone(),
        tel_tx.clone(),
        cmd_tx,
    );
    hub.reports_dir = opts.reports_dir.clone();
    let (model_tx, model_rx) = std::sync::mpsc::channel();
    if let Some(setup) = &opts.shadow {
        let file = diagnose::ModelFile { rig: setup.model.clone(), name: setup.name.clone(), toml: setup.toml.clone() };
        hub.diagnoses = Arc::new(diagnose::Diagnoses::new(Some(file), Some(model_tx)));
        hub.shadow_config = Some(setup.config.clone());
    }
    let hub = Arc::new(hub);
    // The shadow's thread starts once the loop has its priority: how far below the loop it runs
    // depends on whether the loop got real-time priority (`priority::below_the_loop`).
    let (shadow_tx, shadow_pending) = match opts.shadow {
        Some(setup) => {
            let diag = crate::diagnosis::config::DiagnosisConfig::default_config();
            let spec = crate::diagnosis::library::ModelSpec::from_rig(setup.model);
            let runner = crate::shadow::ShadowRunner::new(
                &spec,
                &setup.name,
                opts.flight.executive.period_s,
                &setup.config,
                &diag,
            )
            .map_err(|e| anyhow!(e))?;
            let (tx, rx) = std::sync::mpsc::sync_channel(setup.config.queue_frames);
            let out = crate::shadow::thread::ShadowOutputs {
                clients: hub.broadcast.clone(),
                recorder: Some(shadow_recorder),
                models: model_rx,
            };
            println!("shadow model: {}", setup.name);
            (Some(tx), Some((runner, rx, out)))
        }
        None => {
            drop(shadow_recorder);
            (None, None)
        }
    };
    let stop = Arc::new(AtomicBool::new(false));
    let loop_stop = stop.clone();
    let loop_tel = tel_tx.clone();
    let realtime = opts.realtime;
    let spin = std::time::Duration::from_secs_f64(opts.link.loop_spin_us * 1e-6);
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let control = std::thread::Builder::new()
        .name("control-200hz".into())
        .spawn(move || {
            let applied = realtime.apply();
            let ok = applied.is_ok();
            let _ = ready_tx.send(applied);
            if !ok {
                return Ok(0);
            }
            control_loop::run(ex, cmd_rx, loop_tel, rep_tx, shadow_tx, loop_stop, spin)
        })
        .context("cannot start the control loop thread")?;
    match ready_rx.recv() {
        Ok(Ok(said)) => println!("control loop: {said}"),
        Ok(Err(e)) => bail!("control loop scheduling: {e}"),
        Err(_) => bail!("the control loop thread ended before it started"),
    }
    let shadow_thread = match shadow_pending {
        Some((runner, rx, out)) => {
            Some(crate::shadow::thread::spawn(runner, rx, out).context("cannot start the shadow thread")?)
        }
        None => None,
    };

    // This thread serves the link from here on: below the loop (the loop's thread was made
    // before, at the priority it had). The link's threads below the loop; the diagnosis's pool threads at the lowest (rayon's
    // global pool, built here so its threads are made at that priority whoever uses it first).
    let _ = rayon::ThreadPoolBuilder::new()
        .thread_name(|i| format!("background-{i}"))
        .start_handler(|_| crate::priority::below_the_loop(crate::priority::Background::Lowest))
        .build_global();
    crate::priority::below_the_loop(crate::priority::Background::Link);
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .on_thread_start(|| crate::priority::below_the_loop(crate::priority::Background::Link))
        .enable_all()
        .build()?;
    let state = AppState {
        hub: hub.clone(),
        downloads: Arc::new(tokio::sync::Semaphore::new(opts.link.max_concurrent_downloads)),
    };
    let web_dir = opts.web_dir.clone();
    let bind = opts.bind;
    let duration = opts.duration_s;
    let served: Result<()> = rt.block_on(async move {
        let h = hub.clone();
        let mut tel_rx = tel_tx.subscribe();
        tokio::spawn(async move {
            loop {
                tokio::select! {
                    r = rep_rx.recv() => match r { Some(r) => h.on_report(r), None => break },
                    t = tel_rx.recv() => match t {
                        Ok(t) => h.on_telemetry(t),
                        Err(tokio::sync::broadcast::error::RecvError::Lagged(_)) => {}
                        Err(_) => break,
                    },
                }
            }
        });
        let app = Router::new()
            .route("/ws", get(ws_handler))
            .route("/api/sessions", get(api_sessions))
            .route("/sessions/{name}", get(session_file).options(|| async { files::preflight() }))
            .route("/api/reports", get(api_reports))
            .route("/api/model.toml", get(api_model))
            .route("/reports/{name}/{file}", get(report_file))
            .route("/favicon.ico", get(favicon));
        // The ground station's files from `--web DIR` (no path outside it: ServeDir refuses `..`),
        // the brotli or gzip copies (scripts/build-web.sh) to browsers that take them.
        let app = match web_dir {
            Some(dir) => {
                app.fallback_service(tower_http::services::ServeDir::new(dir).precompressed_br().precompressed_gzip())
            }
            None => app.route("/", get(no_web_bundle)).route("/{*path}", get(no_web_bundle)),
        }
        .with_state(state);
        let listener = tokio::net::TcpListener::bind(bind).await.with_context(|| format!("cannot bind {bind}"))?;
        println!("serving on http://{} (WebSocket at /ws); session {}", listener.local_addr()?, path.display());
        // Ctrl-C or SIGTERM end the run cleanly (the session is finished), with or without a
        // duration.
        let shutdown = async move {
            let duration = async move {
                match duration {
                    Some(d) => tokio::time::sleep(std::time::Duration::from_secs_f64(d)).await,
                    None => std::future::pending().await,
                }
            };
            let ctrl_c = tokio::signal::ctrl_c();
            let (signal, timed) = ("platform stopped (Ctrl-C or SIGTERM)", "platform stopped (its --duration ran out)");
            #[cfg(unix)]
            {
                match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
                    Ok(mut term) => {
                        tokio::select! { _ = ctrl_c => signal, _ = term.recv() => signal, _ = duration => timed }
                    }
                    Err(_) => tokio::select! { _ = ctrl_c => signal, _ = duration => timed },
                }
            }
            #[cfg(not(unix))]
            {
                tokio::select! { _ = ctrl_c => signal, _ = duration => timed }
            }
        };
        // Telemetry frames are small writes that must go out at once: without TCP_NODELAY,
        // Nagle's algorithm and the peer's delayed ACK held some for ~20-40 ms (the link
        // benchmark's p99 latency was 22 ms with it, ~1 ms without).
        let listener = listener.tap_io(|tcp| {
            let _ = tcp.set_nodelay(true);
        });
        // On stop every connection is told so with a Close frame, and given a moment to answer.
        let closing = hub.clone();
        let shutdown = async move {
            let why = shutdown.await;
            let _ = closing.stopping.send(Some(why.to_string()));
        };
        axum::serve(listener, app.into_make_service_with_connect_info::<SocketAddr>())
            .with_graceful_shutdown(shutdown)
            .await
            .context("server failed")?;
        let deadline = tokio::time::Instant::now() + std::time::Duration::from_secs(2);
        while hub.client_count() > 0 && tokio::time::Instant::now() < deadline {
            tokio::time::sleep(std::time::Duration::from_millis(20)).await;
        }
        Ok(())
    });
    stop.store(true, Ordering::Relaxed);
    let ticks =
        control.join().map_err(|_| anyhow!("the control loop panicked"))?.map_err(|e| anyhow!("control loop: {e}"))?;
    // The loop's end closed the shadow's queue; its thread ends and lets go of the recorder.
    if let Some(h) = shadow_thread {
        h.join().map_err(|_| anyhow!("the shadow thread panicked"))?;
    }
    let stats = recorder.close()?;
    // stdout may be a closed pipe by now (a test harness that went away): not worth a panic.
    let _ = writeln!(std::io::stdout(), "stopped after {ticks} ticks; session {} ({} messages)", live, stats.messages);
    rt.shutdown_timeout(std::time::Duration::from_secs(1));
    served
}

async fn ws_handler(
    ws: WebSocketUpgrade,
    ConnectInfo(peer): ConnectInfo<SocketAddr>,
    State(s): State<AppState>,
) -> Response {
    // The protocol's own size check answers with close code 1009. The library reads a frame up
    // to this size to its end (so the framing stays intact for the closing handshake); beyond
    // it, it fails the read and the connection drops unanswered.
    let limit = s.hub.cfg.max_answered_frame_bytes;
    ws.max_message_size(limit)
        .max_frame_size(limit)
        .on_upgrade(move |socket| client::serve(socket, s.hub, peer.to_string()))
}

async fn api_sessions(State(s): State<AppState>) -> Response {
    let hub = s.hub.clone();
    match tokio::task::spawn_blocking(move || sessions::list(&hub.sessions_dir, &hub.live_session)).await {
        Ok(Ok(list)) => axum::Json(list).into_response(),
        Ok(Err(e)) => (StatusCode::INTERNAL_SERVER_ERROR, e).into_response(),
        Err(e) => (StatusCode::INTERNAL_SERVER_ERROR, e.to_string()).into_response(),
    }
}

async fn session_file(UrlPath(name): UrlPath<String>, State(s): State<AppState>, req: Request) -> Response {
    match sessions::resolve(&s.hub.sessions_dir, &name) {
        Some(p) => files::serve_session(&p, req, &s.downloads).await,
        None => (StatusCode::NOT_FOUND, format!("no session named `{name}` (see /api/sessions)")).into_response(),
    }
}

async fn api_reports(State(s): State<AppState>) -> Response {
    let dir = s.hub.reports_dir.clone();
    match tokio::task::spawn_blocking(move || reports::list(&dir)).await {
        Ok(Ok(list)) => axum::Json(list).into_response(),
        Ok(Err(e)) => (StatusCode::INTERNAL_SERVER_ERROR, e).into_response(),
        Err(e) => (StatusCode::INTERNAL_SERVER_ERROR, e.to_string()).into_response(),
    }
}

/// The model the shadow runs now, as TOML (after `apply_model`, the corrected one).
async fn api_model(State(s): State<AppState>) -> Response {
    match s.hub.diagnoses.model_toml() {
        Some((name, text)) => {
            let file = format!("attachment; filename=\"{}\"", model_file_name(&name));
            ([(header::CONTENT_TYPE, "application/toml".to_string()), (header::CONTENT_DISPOSITION, file)], text)
                .into_response()
        }
        None => (StatusCode::NOT_FOUND, "no shadow model: the platform was started with --no-shadow").into_response(),
    }
}

/// A download's file name for a model called `name`: its letters and digits, `.toml`.
fn model_file_name(name: &str) -> String {
    let mut stem = String::new();
    for c in name.chars() {
        if c.is_ascii_alphanumeric() || c == '-' {
            stem.push(c);
        } else if !stem.is_empty() && !stem.ends_with('_') {
            stem.push('_');
        }
    }
    let stem: String = stem.trim_end_matches('_').chars().take(80).collect();
    format!("{}.toml", if stem.is_empty() { "model" } else { &stem })
}

async fn report_file(
    UrlPath((name, file)): UrlPath<(String, String)>,
    State(s): State<AppState>,
    req: Request,
) -> Response {
    match reports::resolve(&s.hub.reports_dir, &name, &file) {
        Some(p) => files::serve(&p, req, None).await,
        None => (StatusCode::NOT_FOUND, format!("no report file `{name}/{file}` (see /api/reports)")).into_response(),
    }
}

/// The ground station's icon (`assets/web/favicon.ico`), built in: browsers ask for it whether
/// or not the server has the web bundle.
const FAVICON: &[u8] = include_bytes!("../../../assets/web/favicon.ico");

async fn favicon() -> Response {
    ([(header::CONTENT_TYPE, "image/x-icon"), (header::CACHE_CONTROL, "max-age=86400")], FAVICON).into_response()
}

/// Every path but the API's when the server has no web bundle.
async fn no_web_bundle() -> Response {
    (
        StatusCode::NOT_FOUND,
        [(header::CONTENT_TYPE, "text/html; charset=utf-8")],
        "<!doctype html><title>IACS platform</title><p>The ground station is not built into this server \
         (start it with --web DIR). The WebSocket is at <code>/ws</code>, sessions at \
         <a href=\"/api/sessions\">/api/sessions</a>.</p>",
    )
        .into_response()
}

#[cfg(test)]
mod tests {
    use super::LinkConfig;

    #[test]
    fn link_toml_loads_and_bad_values_are_named() {
        let cfg = LinkConfig::parse(LinkConfig::DEFAULT_TOML).expect("assets/link.toml");
        println!("loop_spin_us = {}", cfg.loop_spin_us);
        assert_eq!(cfg.loop_spin_us, 150.0);
        for (from, to, key) in [
            ("loop_spin_us = 150.0", "loop_spin_us = -1.0", "loop_spin_us"),
            ("loop_spin_us = 150.0", "loop_spin_us = 5000.0", "loop_spin_us"),
            ("max_history_entries = 1000", "max_history_entries = 1", "max_history_entries"),
            ("max_concurrent_downloads = 8", "max_concurrent_downloads = 0", "max_concurrent_downloads"),
        ] {
            let text = LinkConfig::DEFAULT_TOML.replace(from, to);
            assert_ne!(text, LinkConfig::DEFAULT_TOML, "{from}");
            let e = LinkConfig::parse(&text).expect_err(to).to_string();
            println!("{to}: {e}");
            assert!(e.contains(key), "{e}");
        }
        // Without the key the file is refused, naming it.
        let e = LinkConfig::parse(&LinkConfig::DEFAULT_TOML.replace("loop_spin_us = 150.0", "")).expect_err("missing");
        println!("missing: {e}");
        assert!(e.to_string().contains("loop_spin_us"), "{e}");
    }
}
