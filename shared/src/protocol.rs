//! The link protocol between the platform (`platform serve`) and its clients (the ground
//! station): versioned JSON messages over one WebSocket, each an object with a `type` tag.
//! Unknown types and unknown fields are errors that are answered, never ignored.
//! Described in `docs/protocol.md`; JSON Schemas in `docs/schemas/`.

use crate::mode::{Command, Event, Mode};
use crate::telemetry::Telemetry;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Bumped on any incompatible change of the messages below.
pub const PROTOCOL_VERSION: u32 = 1;

/// Telemetry rates a client may ask for [Hz].
pub const MIN_RATE_HZ: f64 = 1.0;
pub const MAX_RATE_HZ: f64 = 200.0;

/// A client's role on the link.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// Telemetry, events, history, sessions and replay; no commands.
    Viewer,
    /// May command while holding command authority.
    Operator,
}

/// Where a command is in its life.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum AckStatus {
    /// The platform has it; it goes to the flight software at the next tick.
    Received,
    /// The flight software took it.
    Accepted,
    /// Refused; `reason` says why. Nothing changed.
    Rejected,
    /// Its effect is in place (e.g. the mode reached, the pulse fired).
    Completed,
    /// Accepted but its effect did not come about (`reason` says why).
    Failed,
}

/// Replay transport.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "action", rename_all = "snake_case", deny_unknown_fields)]
pub enum ReplayAction {
    Play,
    Pause,
    /// Playback speed, 0.1 to 100 times real time.
    Speed {
        factor: f64,
    },
    /// Jump to a time [s from the session's start].
    Seek {
        t_s: f64,
    },
}

/// Messages a client sends.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ClientMessage {
    /// Become an operator (the token from the platform's token file or environment).
    Authenticate {
        token: String,
    },
    /// Telemetry rate for this client, 1–200 Hz (default 20).
    Subscribe {
        rate_hz: f64,
    },
    /// Send a command; `id` is the client's, echoed in every ack.
    Command {
        id: u64,
        command: Command,
    },
    /// Ask who holds command authority / take it (an operator that holds none gets it when it
    /// is free; `take_over: true` takes it from another operator).
    RequestAuthority {
        #[serde(default)]
        take_over: bool,
    },
    ReleaseAuthority,
    /// Keeps the operator's link alive for the watchdog.
    Heartbeat,
    /// The command history (every client may read it).
    History,
    /// The recorded sessions.
    ListSessions,
    /// Start replaying a session to this client (commanding is off while replaying).
    ReplayOpen {
        session: String,
    },
    ReplayControl {
        control: ReplayAction,
    },
    /// Back to live telemetry.
    ReplayClose,
    /// Min/max per bucket of one telemetry field over a time span of a session, for plotting.
    RangeQuery {
        session: String,
        field: String,
        t0_s: f64,
        t1_s: f64,
        buckets: u32,
    },
}

/// A summary of the platform's configuration for the hello.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PlatformSummary {
    pub period_s: f64,
    /// `simulated` or the name of the hardware driver.
    pub hardware: String,
    pub modes: Vec<Mode>,
    pub tilt_limit_deg: f64,
    pub gimbal_lock_angle_deg: f64,
    /// Lamp direction, inertial frame (for the 3-D view).
    pub lamp_direction_inertial: [f64; 3],
}

/// One command in the history.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct HistoryEntry {
    /// The platform's number for it (unique in the session).
    pub seq: u64,
    /// The client's id for it.
    pub id: u64,
    /// Who sent it (the operator's connection name).
    pub who: String,
    /// Wall clock [ms since the Unix epoch] and rig time [s] when it arrived.
    pub received_unix_ms: u64,
    pub t_s: f64,
    pub command: Command,
    /// The latest status and its reason.
    pub status: AckStatus,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// A recorded session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SessionEntry {
    /// File name in the sessions folder (what `replay_open` takes).
    pub name: String,
    pub bytes: u64,
    /// Rig-time span [s]; `None` while it cannot be read.
    pub duration_s: Option<f64>,
    /// The session being recorded now.
    pub live: bool,
}

/// One min/max bucket.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Bucket {
    pub t0_s: f64,
    pub t1_s: f64,
    pub min: f64,
    pub max: f64,
    pub count: u64,
}

/// Messages the platform sends.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ServerMessage {
    /// First message on every connection, and again after authentication or a role change.
    Hello {
        protocol_version: u32,
        session_id: String,
        role: Role,
        /// This connection's name (in the history and authority messages).
        client: String,
        platform: PlatformSummary,
        /// Who holds command authority.
        authority: Option<String>,
        /// The latest telemetry frame, so a (re)connecting client is never stale.
        latest: Option<Box<Telemetry>>,
    },
    /// `replay` is true for frames of a replayed session.
    Telemetry {
        replay: bool,
        frame: Box<Telemetry>,
    },
    Ack {
        id: u64,
        status: AckStatus,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        reason: Option<String>,
    },
    /// A client message was refused: `reason` says what was wrong; nothing changed.
    Error {
        reason: String,
    },
    Event {
        event: Event,
    },
    /// Frames this client did not get (it was slower than its rate); `seq` jumps by as many.
    Dropped {
        frames: u64,
    },
    Authority {
        holder: Option<String>,
    },
    History {
        entries: Vec<HistoryEntry>,
    },
    Sessions {
        sessions: Vec<SessionEntry>,
    },
    /// State of this client's replay.
    Replay {
        session: String,
        playing: bool,
        speed: f64,
        t_s: f64,
        duration_s: f64,
    },
    Range {
        session: String,
        field: String,
        buckets: Vec<Bucket>,
    },
}

/// Why a client frame could not be decoded: a reason a person can act on.
pub fn decode_client(text: &str) -> Result<ClientMessage, String> {
    let msg: ClientMessage = serde_json::from_str(text).map_err(|e| format!("invalid message: {e}"))?;
    validate_client(&msg)?;
    Ok(msg)
}

/// Range checks serde cannot express.
pub fn validate_client(msg: &ClientMessage) -> Result<(), String> {
    let finite =
        |name: &str, v: f64| if v.is_finite() { Ok(()) } else { Err(format!("{name} must be a finite number")) };
    match msg {
        ClientMessage::Subscribe { rate_hz } => {
            finite("rate_hz", *rate_hz)?;
            if !(MIN_RATE_HZ..=MAX_RATE_HZ).contains(rate_hz) {
                return Err(format!("rate_hz must be within {MIN_RATE_HZ}–{MAX_RATE_HZ} Hz, got {rate_hz}"));
            }
        }
        ClientMessage::Authenticate { token } if token.len() > 256 => {
            return Err("token too long (at most 256 characters)".into());
        }
        ClientMessage::ReplayControl { control: ReplayAction::Speed { factor } } => {
            finite("factor", *factor)?;
            if !(0.1..=100.0).contains(factor) {
                return Err(format!("replay speed must be within 0.1–100, got {factor}"));
            }
        }
        ClientMessage::ReplayControl { control: ReplayAction::Seek { t_s } } => {
            finite("t_s", *t_s)?;
            if *t_s < 0.0 {
                return Err(format!("seek time must be >= 0, got {t_s}"));
            }
        }
        ClientMessage::RangeQuery { t0_s, t1_s, buckets, field, session } => {
            session_name(session)?;
            finite("t0_s", *t0_s)?;
            finite("t1_s", *t1_s)?;
            if t1_s <= t0_s {
                return Err(format!("t1_s ({t1_s}) must be after t0_s ({t0_s})"));
            }
            if !(1..=10_000).contains(buckets) {
                return Err(format!("buckets must be within 1–10000, got {buckets}"));
            }
            if field.is_empty() || field.len() > 200 {
                return Err("field must name a telemetry field, e.g. `attitude.euler_rad.0`".into());
            }
        }
        ClientMessage::ReplayOpen { session } => session_name(session)?,
        _ => {}
    }
    Ok(())
}

/// A session is named by its file name in the sessions folder, nothing else (no paths).
fn session_name(s: &str) -> Result<(), String> {
    if s.is_empty() || s.contains('/') || s.contains('\\') || s.starts_with('.') || s.len() > 255 {
        return Err(format!("session must be a file name from list_sessions, got `{s}`"));
    }
    Ok(())
}
