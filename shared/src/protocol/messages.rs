//! The messages of the link protocol, both ways, the records they carry, and the limits on them
//! (the JSON Schemas quote the limits).

use crate::mode::{Command, Event, Mode};
use crate::shadow::ShadowFrame;
use crate::telemetry::Telemetry;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Bumped on any incompatible change of the messages below. 2: the shadow model and Diagnose /
/// Apply (`shadow`, `diagnosis`, `diagnose`, `diagnose_cancel`, `apply_model`; issue 14).
pub const PROTOCOL_VERSION: u32 = 2;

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
        #[schemars(range(min = MIN_REPLAY_SPEED, max = MAX_REPLAY_SPEED))]
        factor: f64,
    },
    /// Jump to a time [s from the session's start].
    Seek {
        #[schemars(range(min = 0.0))]
        t_s: f64,
        /// The span before `t_s` the client's plots show [s] (0: none). The shadow frame sent at
        /// the seek then carries the model's predictions over it, so the model lines are drawn
        /// back as far as the measured ones a range query refills (at most
        /// [`MAX_SEEK_WINDOW_S`]).
        #[serde(default)]
        #[schemars(range(min = 0.0, max = MAX_SEEK_WINDOW_S))]
        window_s: f64,
    },
}

/// Messages a client sends.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ClientMessage {
    /// Become an operator (the token from the platform's token file or environment).
    Authenticate {
        #[schemars(length(min = 1, max = MAX_TOKEN_BYTES))]
        token: String,
    },
    /// Telemetry rate for this client, 1–200 Hz (default 20).
    Subscribe {
        #[schemars(range(min = MIN_RATE_HZ, max = MAX_RATE_HZ))]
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
    /// The sim-to-real diagnosis reports the platform serves (`platform diagnose --report`).
    ListReports,
    /// Start replaying a session to this client (commanding is off while replaying).
    ReplayOpen {
        #[schemars(length(min = 1, max = MAX_SESSION_BYTES))]
        session: String,
    },
    ReplayControl {
        control: ReplayAction,
    },
    /// Back to live telemetry.
    ReplayClose,
    /// Start a sim-to-real diagnosis on the platform (docs/shadow.md, "Diagnose and Apply"):
    /// operators only, one at a time; its progress and result come as `diagnosis` messages to
    /// every client.
    Diagnose {
        span: DiagnoseSpan,
        /// How the span is cut into training and held-out recordings (default: interleaved).
        #[serde(default)]
        split: Split,
    },
    /// Stop the running diagnosis (operators).
    DiagnoseCancel,
    /// Run the shadow model with the corrected model of the last finished diagnosis from now on
    /// (operators); `shadow` frames then carry its name and the next `revision`.
    ApplyModel,
    /// Min/max per bucket of one telemetry field over a time span of a session, for plotting.
    RangeQuery {
        #[schemars(length(min = 1, max = MAX_SESSION_BYTES))]
        session: String,
        #[schemars(length(min = 1, max = MAX_FIELD_BYTES))]
        field: String,
        t0_s: f64,
        t1_s: f64,
        #[schemars(range(min = 1, max = MAX_BUCKETS))]
        buckets: u32,
        /// More fields over the same span, each answered by its own `range` message after
        /// `field`'s (one message for a whole plot panel, which the rate limit would otherwise
        /// cut short after a seek).
        #[serde(default)]
        #[schemars(length(max = MAX_EXTRA_RANGE_FIELDS))]
        fields: Vec<String>,
    },
}

/// The recording a diagnosis reads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "source", rename_all = "snake_case", deny_unknown_fields)]
pub enum DiagnoseSpan {
    /// The live rig's last `last_s` seconds (the session being recorded).
    Live {
        #[schemars(range(min = MIN_DIAGNOSE_S, max = MAX_DIAGNOSE_S))]
        last_s: f64,
    },
    /// `t0_s`..`t1_s` of a recorded session [s of its rig time].
    Session {
        #[schemars(length(min = 1, max = MAX_SESSION_BYTES))]
        session: String,
        t0_s: f64,
        t1_s: f64,
    },
}

/// How a span is cut into training (fitted) and held-out (scored) recordings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    /// Alternate blocks of [`SPLIT_BLOCK_S`] (training, held-out, training, …). Recommended:
    /// whatever the rig did in the span (modes, set-points, wheel speeds) is in both parts, so an
    /// effect fitted on one is tested where it acts, on ticks the fit never saw.
    #[default]
    Interleaved,
    /// The first two thirds train, the last third is held out: a stricter test (the held-out
    /// part is later, with other commands), but an effect only excited in one part is missed.
    Time,
}

/// Where a diagnosis is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum DiagnosisState {
    Running,
    Done,
    Failed,
    Cancelled,
}

/// One accepted change of a diagnosis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct AcceptedChange {
    /// `effect`, `effect:mis_set` or `effect:over_modelled` (library names).
    pub label: String,
    /// What to change in the model, in words.
    pub advice: String,
    /// Fitted parameters with their intervals (SI).
    pub parameters: Vec<FittedParameter>,
    /// Share of the held-out gap above the achievable floor this change closed.
    pub holdout_gap_closed: Option<f64>,
}

/// A fitted parameter and its interval (the diagnosis's, docs/diagnosis.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FittedParameter {
    pub name: String,
    pub value: f64,
    pub low: f64,
    pub high: f64,
}

/// What a finished diagnosis found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DiagnosisResult {
    pub accepted: Vec<AcceptedChange>,
    /// Held-out mean normalised cost: the reference model, then after each accepted change.
    pub holdout_cost: Vec<f64>,
    /// "How far" in words (against the achievable floor).
    pub how_far: String,
    pub warnings: Vec<String>,
    /// The HTML report (`/reports/NAME/index.html`).
    pub report_url: String,
    /// Rig time in the training and held-out parts [s].
    pub training_s: f64,
    pub holdout_s: f64,
    /// Per wheel, the torque the reference and the corrected model leave unexplained, against
    /// wheel speed (docs/diagnosis.md, "Friction as a curve").
    #[serde(default)]
    pub friction_curves: Vec<FrictionCurveView>,
}

/// One wheel's unexplained torque against its speed, for one model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FrictionCurveView {
    /// `reference` or `corrected`.
    pub model: String,
    /// Wheel index, 0–3.
    pub wheel: u32,
    /// Speed bins with data: mid speed [rpm], mean unexplained torque and its 95 % interval
    /// [N m] (negative: more drag than modelled).
    pub bins: Vec<FrictionPoint>,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FrictionPoint {
    pub speed_rpm: f64,
    pub torque_nm: f64,
    pub low_nm: f64,
    pub high_nm: f64,
}

/// A diagnosis the platform runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DiagnosisStatus {
    /// The platform's number for it (one more per diagnosis).
    pub id: u64,
    pub state: DiagnosisState,
    /// What it is doing now; why it failed; or `done`.
    pub stage: String,
    /// The operator's connection that started it.
    pub started_by: String,
    pub span: DiagnoseSpan,
    pub split: Split,
    /// Wall time since it started [s].
    pub elapsed_s: f64,
    pub result: Option<DiagnosisResult>,
}

/// A summary of the platform's configuration for the hello.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PlatformSummary {
    pub period_s: f64,
    /// `simulated` or the name of the hardware driver.
    pub hardware: String,
    pub modes: Vec<Mode>,
    /// The air bearing's stops: how far the platform can tilt [deg] (the 3-D view draws them).
    pub tilt_limit_deg: f64,
    /// The tilt interlock's trip level [deg]: the one tilt limit the ground station shows, with
    /// its margin (0 from platforms older than it: then `tilt_limit_deg` stands in).
    #[serde(default)]
    pub tilt_trip_deg: f64,
    /// `recover` re-arms the tilt interlock below this tilt [deg] (0: not known).
    #[serde(default)]
    pub recover_rearm_deg: f64,
    pub gimbal_lock_angle_deg: f64,
    /// Lamp direction, inertial frame (for the 3-D view).
    pub lamp_direction_inertial: [f64; 3],
}

impl PlatformSummary {
    /// The tilt the interlock trips at [deg] (the stops' tilt from a platform that does not say).
    pub fn tilt_trip(&self) -> f64 {
        if self.tilt_trip_deg > 0.0 { self.tilt_trip_deg } else { self.tilt_limit_deg }
    }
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

/// A diagnosis report the platform serves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ReportEntry {
    /// Folder name in the reports folder.
    pub name: String,
    /// Where the page is, relative to the server (`/reports/NAME/index.html`).
    pub url: String,
    /// The changes the diagnosis accepted, in order (library names; `effect:mis_set`,
    /// `effect:over_modelled` for a re-fitted or removed one).
    pub accepted: Vec<String>,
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
    Reports {
        reports: Vec<ReportEntry>,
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
    /// A diagnosis started with `diagnose`: when it starts, as it goes, and when it ends.
    Diagnosis {
        status: DiagnosisStatus,
    },
    /// The reference model beside the rig (docs/shadow.md), a few times a second; `replay` is
    /// true for frames recorded in a replayed session.
    Shadow {
        replay: bool,
        frame: Box<ShadowFrame>,
    },
}

impl ClientMessage {
    /// The message's `type` tag.
    pub fn type_name(&self) -> &'static str {
        match self {
            ClientMessage::Authenticate { .. } => "authenticate",
            ClientMessage::Subscribe { .. } => "subscribe",
            ClientMessage::Command { .. } => "command",
            ClientMessage::RequestAuthority { .. } => "request_authority",
            ClientMessage::ReleaseAuthority => "release_authority",
            ClientMessage::Heartbeat => "heartbeat",
            ClientMessage::History => "history",
            ClientMessage::ListSessions => "list_sessions",
            ClientMessage::ListReports => "list_reports",
            ClientMessage::ReplayOpen { .. } => "replay_open",
            ClientMessage::ReplayControl { .. } => "replay_control",
            ClientMessage::ReplayClose => "replay_close",
            ClientMessage::RangeQuery { .. } => "range_query",
            ClientMessage::Diagnose { .. } => "diagnose",
            ClientMessage::DiagnoseCancel => "diagnose_cancel",
            ClientMessage::ApplyModel => "apply_model",
        }
    }
}

/// The largest text frame the link takes [bytes]; the server closes a connection that sends a
/// larger one (WebSocket close code 1009), and `decode_client` refuses one.
pub const MAX_FRAME_BYTES: usize = 64 * 1024;
/// Longest operator token [bytes].
pub const MAX_TOKEN_BYTES: usize = 256;
/// Longest session (file) name [bytes].
pub const MAX_SESSION_BYTES: usize = 255;
/// Longest telemetry field name in a range query [bytes].
pub const MAX_FIELD_BYTES: usize = 200;
/// Replay speed limits [times real time].
pub const MIN_REPLAY_SPEED: f64 = 0.1;
pub const MAX_REPLAY_SPEED: f64 = 100.0;
/// The longest span before a seek whose shadow predictions come with it [s] (an hour: the
/// longest plot window).
pub const MAX_SEEK_WINDOW_S: f64 = 3600.0;
/// Most buckets a range query may ask for.
pub const MAX_BUCKETS: u32 = 10_000;
/// Foxglove's web app, opening the MCAP file whose URL (percent-encoded) follows: it reads the
/// file with HTTP Range requests from `GET /sessions/NAME` (docs/sessions.md).
pub const FOXGLOVE_OPEN_URL: &str = "https://app.foxglove.dev/~/view?ds=remote-file&ds.url=";
/// The span a diagnosis may ask for [s]: at least one block of each part (training, held out),
/// at most an hour.
pub const MIN_DIAGNOSE_S: f64 = 2.0 * SPLIT_BLOCK_S;
pub const MAX_DIAGNOSE_S: f64 = 3600.0;
/// Block length of the interleaved split [s]: 10 windows of 2 s and the 5 s each recording's
/// start skips (assets/diagnosis.toml [windows]).
pub const SPLIT_BLOCK_S: f64 = 25.0;
/// Most further fields (`fields`) one range query may name.
pub const MAX_EXTRA_RANGE_FIELDS: usize = 63;
