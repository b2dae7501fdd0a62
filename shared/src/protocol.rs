//! The link protocol between the platform (`platform serve`) and its clients (the ground
//! station): versioned JSON messages over one WebSocket, each an object with a `type` tag.
//! Unknown types and unknown fields are errors that are answered, never ignored.
//! Described in `docs/protocol.md`; JSON Schemas in `docs/schemas/`.

use crate::mode::{Command, Event, Mode};
use crate::telemetry::Telemetry;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use serde_json::{Value, error::Category};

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
        #[schemars(range(min = MIN_REPLAY_SPEED, max = MAX_REPLAY_SPEED))]
        factor: f64,
    },
    /// Jump to a time [s from the session's start].
    Seek {
        #[schemars(range(min = 0.0))]
        t_s: f64,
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
/// Most buckets a range query may ask for.
pub const MAX_BUCKETS: u32 = 10_000;
/// Most further fields (`fields`) one range query may name.
pub const MAX_EXTRA_RANGE_FIELDS: usize = 63;
/// Thruster valves a pulse may name (0..N_VALVES): as many as the telemetry frame carries.
pub const N_VALVES: usize = 8;
// Fails to compile if the telemetry frame's valve array is not N_VALVES long.
const _: fn(crate::telemetry::ActuatorCommands) -> [bool; N_VALVES] = |a| a.valves;

/// Longest refusal reason sent back [bytes]: serde quotes the offending value, which the client
/// chose, so a reason is cut here rather than echoing a 64 KiB string.
const MAX_REASON_BYTES: usize = 512;
/// Frames up to this size [bytes] get the offending field named (`locate` decodes the frame
/// once per field it tries); larger ones only get the position.
const LOCATE_MAX_BYTES: usize = 8 * 1024;
/// Most trial decodes `locate` spends on one frame.
const LOCATE_MAX_TRIALS: usize = 64;

/// Decodes one text frame from a client: the single entry point for everything a client sends.
/// Never panics. A refusal is a reason a person can act on: where (line and column where serde
/// knows them, and the field as a path like `command.gains.gp`) and what is wrong, at most
/// `MAX_REASON_BYTES` long.
pub fn decode_client(text: &str) -> Result<ClientMessage, String> {
    if text.len() > MAX_FRAME_BYTES {
        return Err(format!("invalid message: the frame is {} bytes, at most {MAX_FRAME_BYTES}", text.len()));
    }
    let msg = match serde_json::from_str::<ClientMessage>(text) {
        Ok(m) => m,
        Err(e) => return Err(bounded(describe_serde_error(text, &e))),
    };
    canonical_shape(text, &msg).map_err(bounded)?;
    validate_client(&msg).map_err(|r| bounded(format!("invalid `{}` message: {r}", msg.type_name())))?;
    Ok(msg)
}

/// Range checks serde cannot express. Errors start with the offending field.
pub fn validate_client(msg: &ClientMessage) -> Result<(), String> {
    match msg {
        ClientMessage::Authenticate { token } => {
            if token.is_empty() {
                return Err("token must not be empty".into());
            }
            if token.len() > MAX_TOKEN_BYTES {
                return Err(format!("token is {} bytes long, at most {MAX_TOKEN_BYTES}", token.len()));
            }
        }
        ClientMessage::Subscribe { rate_hz } => {
            finite("rate_hz", *rate_hz)?;
            if !(MIN_RATE_HZ..=MAX_RATE_HZ).contains(rate_hz) {
                return Err(format!("rate_hz must be within {MIN_RATE_HZ}–{MAX_RATE_HZ} Hz, got {rate_hz}"));
            }
        }
        ClientMessage::Command { command, .. } => validate_command(command).map_err(|e| format!("command.{e}"))?,
        ClientMessage::ReplayControl { control: ReplayAction::Speed { factor } } => {
            finite("control.factor", *factor)?;
            if !(MIN_REPLAY_SPEED..=MAX_REPLAY_SPEED).contains(factor) {
                return Err(format!(
                    "control.factor (replay speed) must be within {MIN_REPLAY_SPEED}–{MAX_REPLAY_SPEED} times real time, got {factor}"
                ));
            }
        }
        ClientMessage::ReplayControl { control: ReplayAction::Seek { t_s } } => {
            finite("control.t_s", *t_s)?;
            if *t_s < 0.0 {
                return Err(format!("control.t_s (seek time) must be >= 0 s from the session's start, got {t_s}"));
            }
        }
        ClientMessage::RangeQuery { t0_s, t1_s, buckets, field, session, fields } => {
            session_name(session)?;
            finite("t0_s", *t0_s)?;
            finite("t1_s", *t1_s)?;
            if t1_s <= t0_s {
                return Err(format!("t1_s ({t1_s} s) must be after t0_s ({t0_s} s)"));
            }
            if !(1..=MAX_BUCKETS).contains(buckets) {
                return Err(format!("buckets must be within 1–{MAX_BUCKETS}, got {buckets}"));
            }
            if fields.len() > MAX_EXTRA_RANGE_FIELDS {
                return Err(format!("fields names {} fields, at most {MAX_EXTRA_RANGE_FIELDS}", fields.len()));
            }
            for (name, f) in std::iter::once(("field".to_string(), field))
                .chain(fields.iter().enumerate().map(|(i, f)| (format!("fields[{i}]"), f)))
            {
                if f.is_empty() || f.len() > MAX_FIELD_BYTES || f.chars().any(char::is_control) {
                    return Err(format!(
                        "{name} must name a telemetry field (at most {MAX_FIELD_BYTES} bytes), e.g. `attitude.euler_rad.0`, got `{}`",
                        shown(f)
                    ));
                }
            }
        }
        ClientMessage::ReplayOpen { session } => session_name(session)?,
        ClientMessage::RequestAuthority { .. }
        | ClientMessage::ReleaseAuthority
        | ClientMessage::Heartbeat
        | ClientMessage::History
        | ClientMessage::ListSessions
        | ClientMessage::ListReports
        | ClientMessage::ReplayControl { control: ReplayAction::Play | ReplayAction::Pause }
        | ClientMessage::ReplayClose => {}
    }
    Ok(())
}

/// The checks of a command that need no flight software: numbers finite, durations and
/// frequencies positive, the valve one that exists. The physics (Eq. 11's condition on the
/// gains, the tilt interlock on a target, actuator limits) is the flight software's, which
/// answers with a rejected ack. Errors start with the offending field.
pub fn validate_command(c: &Command) -> Result<(), String> {
    match c {
        Command::SetGains { gains } => {
            finite_all("gains.gp", &gains.gp)?;
            finite_all("gains.gr", &gains.gr)?;
            finite("gains.gamma", gains.gamma)?;
        }
        Command::SetAttitudeTarget { euler_deg } => finite_all("euler_deg", euler_deg)?,
        Command::SetWheelBias { rpm } => finite("rpm", *rpm)?,
        Command::Excitation { amplitude_n_m, frequency_hz, duration_s } => {
            finite_all("amplitude_n_m", amplitude_n_m)?;
            positive("frequency_hz", *frequency_hz, "Hz")?;
            positive("duration_s", *duration_s, "s")?;
        }
        Command::ThrusterPulse { valve, duration_s, .. } => {
            if *valve >= N_VALVES {
                return Err(format!(
                    "valve must be 0..={} (one of the {N_VALVES} thrusters), got {valve}",
                    N_VALVES - 1
                ));
            }
            positive("duration_s", *duration_s, "s")?;
        }
        Command::SetMode { .. }
        | Command::StartMoi
        | Command::StopMoi
        | Command::OverrideInterlock { .. }
        | Command::SetAttitudeSource { .. }
        | Command::Safe
        | Command::Abort
        | Command::CancelSequence
        | Command::MomentumDump { .. }
        | Command::SetAutoDump { .. } => {}
    }
    Ok(())
}

fn finite(name: &str, v: f64) -> Result<(), String> {
    if v.is_finite() { Ok(()) } else { Err(format!("{name} must be a finite number, got {v}")) }
}

fn finite_all(name: &str, v: &[f64]) -> Result<(), String> {
    v.iter().enumerate().try_for_each(|(i, a)| finite(&format!("{name}[{i}]"), *a))
}

fn positive(name: &str, v: f64, unit: &str) -> Result<(), String> {
    finite(name, v)?;
    if v > 0.0 { Ok(()) } else { Err(format!("{name} must be > 0 {unit}, got {v}")) }
}

/// A session is named by its file name in the sessions folder, nothing else (no paths).
fn session_name(s: &str) -> Result<(), String> {
    if s.is_empty()
        || s.contains('/')
        || s.contains('\\')
        || s.starts_with('.')
        || s.len() > MAX_SESSION_BYTES
        || s.chars().any(char::is_control)
    {
        return Err(format!("session must be a file name from list_sessions, got `{}`", shown(s)));
    }
    Ok(())
}

/// A client-chosen string as quoted in a reason: its first 64 characters.
fn shown(s: &str) -> String {
    match s.char_indices().nth(64) {
        Some((i, _)) => format!("{}…", &s[..i]),
        None => s.to_owned(),
    }
}

/// Cuts a reason to `MAX_REASON_BYTES` on a character boundary.
fn bounded(mut s: String) -> String {
    if s.len() > MAX_REASON_BYTES {
        let mut end = MAX_REASON_BYTES - '…'.len_utf8();
        while !s.is_char_boundary(end) {
            end -= 1;
        }
        s.truncate(end);
        s.push('…');
    }
    s
}

/// serde's derive accepts more than the protocol: an array in place of an object (the fields
/// in order), and any field on a variant without fields (`{"type":"heartbeat","x":1}`:
/// `deny_unknown_fields` does not reach unit variants of tagged enums). So the frame must have
/// the shape the decoded message serialises to: the same objects, no key it would not write.
fn canonical_shape(text: &str, msg: &ClientMessage) -> Result<(), String> {
    // Neither can fail after a successful decode; answered, not unwrapped, all the same.
    let input: Value = serde_json::from_str(text).map_err(|e| format!("invalid message: {e}"))?;
    let canonical = serde_json::to_value(msg).map_err(|e| format!("invalid message: {e}"))?;
    if !input.is_object() {
        return Err(format!(
            "invalid message: a message must be a JSON object with a `type` field, got {}",
            json_kind(&input)
        ));
    }
    same_shape(&input, &canonical, &mut Vec::new())
}

fn same_shape(input: &Value, canonical: &Value, path: &mut Vec<String>) -> Result<(), String> {
    match (input, canonical) {
        (Value::Object(given), Value::Object(known)) => {
            for (key, v) in given {
                let Some(k) = known.get(key) else {
                    let expected: Vec<String> = known.keys().map(|k| format!("`{k}`")).collect();
                    path.push(shown(key));
                    return Err(format!(
                        "invalid message: field `{}`: unknown field `{}`, expected {}{}",
                        show_path(path),
                        shown(key),
                        if expected.len() == 1 { "only " } else { "one of " },
                        expected.join(", ")
                    ));
                };
                path.push(key.clone());
                same_shape(v, k, path)?;
                path.pop();
            }
            Ok(())
        }
        (Value::Array(given), Value::Array(known)) => {
            for (i, (v, k)) in given.iter().zip(known).enumerate() {
                path.push(format!("[{i}]"));
                same_shape(v, k, path)?;
                path.pop();
            }
            Ok(())
        }
        (given, Value::Object(_)) => Err(format!(
            "invalid message: field `{}`: expected a JSON object, got {}",
            show_path(path),
            json_kind(given)
        )),
        _ => Ok(()),
    }
}

fn json_kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

/// `["command", "gains", "gp", "[1]"]` → `command.gains.gp[1]`.
fn show_path(path: &[String]) -> String {
    let mut s = String::new();
    for p in path {
        if !s.is_empty() && !p.starts_with('[') {
            s.push('.');
        }
        s.push_str(p);
    }
    s
}

/// serde's error as a reason: position, field and plain words.
fn describe_serde_error(text: &str, e: &serde_json::Error) -> String {
    let full = e.to_string();
    let at = if e.line() == 0 { String::new() } else { format!(" at line {} column {}", e.line(), e.column()) };
    let what = full.strip_suffix(&at).unwrap_or(&full);
    match e.classify() {
        Category::Eof if text.trim().is_empty() => {
            "invalid message: the frame is empty; send one JSON object with a `type` field".into()
        }
        Category::Data if !text.trim_start().starts_with('{') => {
            let kind = match text.trim_start().bytes().next() {
                Some(b'[') => "an array",
                Some(b'"') => "a string",
                Some(b't' | b'f') => "a boolean",
                Some(b'n') => "null",
                _ => "a number",
            };
            format!("invalid message: a message must be a JSON object with a `type` field, got {kind}")
        }
        Category::Data => match locate(text) {
            // The position serde gives belongs to its own message, which may name another field.
            Some((path, base)) => {
                let at = if base == what { at.as_str() } else { "" };
                format!("invalid message{at}: field `{path}`: {}", plain(&base))
            }
            None => format!("invalid message{at}: {}", plain(what)),
        },
        Category::Syntax | Category::Eof | Category::Io => {
            format!("invalid message{at}: {what}{}", syntax_hint(text, e.line(), e.column(), what))
        }
    }
}

/// What a client author most likely did, for the syntax errors that do not say.
fn syntax_hint(text: &str, line: usize, column: usize, what: &str) -> &'static str {
    if what.starts_with("number out of range") {
        return " (numbers must be finite, at most about ±1.8e308)";
    }
    if what.starts_with("trailing characters") {
        return " (send one JSON object per frame)";
    }
    if what.starts_with("expected value") || what.starts_with("invalid number") {
        // serde's column is the byte of the offending character, counted from 1.
        let near = text.split('\n').nth(line.saturating_sub(1)).unwrap_or("").as_bytes();
        let from = column.saturating_sub(2).min(near.len());
        let to = (from + 10).min(near.len());
        let window = String::from_utf8_lossy(&near[from..to]).to_ascii_lowercase();
        if window.contains("nan") || window.contains("inf") {
            return " (NaN and Infinity are not JSON numbers: send finite numbers)";
        }
    }
    ""
}

/// serde's type names in the words of the protocol.
fn plain(what: &str) -> String {
    const WORDS: [(&str, &str); 9] = [
        ("internally tagged enum ClientMessage", "a JSON object with a `type` field"),
        ("internally tagged enum Command", "a command object with a `command` field"),
        ("internally tagged enum ReplayAction", "an object with an `action` field"),
        ("struct GainSet", "a gains object with `gp`, `gr` and `gamma`"),
        ("expected variant identifier", "expected a string naming the variant"),
        ("expected f64", "expected a number"),
        ("expected u64", "expected an integer within 0–18446744073709551615"),
        ("expected u32", "expected an integer within 0–4294967295"),
        ("expected usize", "expected a non-negative integer"),
    ];
    let mut s = what.to_owned();
    for (from, to) in WORDS {
        if s.contains(from) {
            s = s.replace(from, to);
        }
    }
    s
}

/// The tag keys of the tagged enums a client message nests, by the path of their object.
const TAGS: [(&[&str], &str); 3] = [(&[], "type"), (&["command"], "command"), (&["control"], "action")];

/// Names the field a data error is about, which serde does not for tagged enums: decodes the
/// frame again without one key at a time; the key whose removal changes the error is the one
/// (serde stops at the first bad field), then the same one level down. Returns the path and
/// serde's message for this order of keys. `None` where it cannot tell (or the frame is large).
fn locate(text: &str) -> Option<(String, String)> {
    if text.len() > LOCATE_MAX_BYTES {
        return None;
    }
    let root: Value = serde_json::from_str(text).ok()?;
    let base = ClientMessage::deserialize(&root).err()?.to_string();
    let mut trials = LOCATE_MAX_TRIALS;
    if let Some(name) = base.strip_prefix("missing field `").and_then(|r| r.split('`').next()) {
        // At the top level serde's own message (with its position) says it all.
        let path = lacking(&root, name, &base, &mut Vec::new(), &mut trials).filter(|p| !p.is_empty())?;
        return Some((show_path(&path), base));
    }
    let unknown_variant = base.strip_prefix("unknown variant `").and_then(|r| r.split('`').next());
    let mut path: Vec<String> = Vec::new();
    'descend: while let Some(Value::Object(obj)) = lookup(&root, &path) {
        for (key, v) in obj {
            // Removing a tag changes any error; it is the culprit only when its variant is unknown.
            let is_tag = TAGS.iter().any(|(p, k)| k == key && p.len() == path.len() && p.iter().eq(path.iter()));
            if is_tag && v.is_string() && v.as_str() != unknown_variant {
                continue;
            }
            if trials == 0 {
                break 'descend;
            }
            trials -= 1;
            let mut trial = root.clone();
            if let Some(Value::Object(o)) = lookup_mut(&mut trial, &path) {
                o.remove(key);
            }
            let changed = ClientMessage::deserialize(&trial).map_or_else(|e| e.to_string() != base, |_| true);
            if changed {
                path.push(key.clone());
                continue 'descend;
            }
        }
        break;
    }
    if path.is_empty() { None } else { Some((show_path(&path), base)) }
}

/// The object that lacks field `name`: the one where adding `name: null` changes the error to
/// anything but "unknown field" (removal cannot tell, as any removed field is missing too).
fn lacking(root: &Value, name: &str, base: &str, path: &mut Vec<String>, trials: &mut usize) -> Option<Vec<String>> {
    let Some(Value::Object(obj)) = lookup(root, path) else { return None };
    if *trials == 0 {
        return None;
    }
    *trials -= 1;
    let mut trial = root.clone();
    if let Some(Value::Object(o)) = lookup_mut(&mut trial, path) {
        o.insert(name.to_owned(), Value::Null);
    }
    let unknown = format!("unknown field `{name}`");
    if ClientMessage::deserialize(&trial)
        .map_or_else(|e| e.to_string() != base && !e.to_string().starts_with(&unknown), |_| true)
    {
        return Some(path.clone());
    }
    for (key, v) in obj {
        if v.is_object() {
            path.push(key.clone());
            if let Some(p) = lacking(root, name, base, path, trials) {
                return Some(p);
            }
            path.pop();
        }
    }
    None
}

fn lookup<'a>(v: &'a Value, path: &[String]) -> Option<&'a Value> {
    path.iter().try_fold(v, |v, k| v.get(k))
}

fn lookup_mut<'a>(v: &'a mut Value, path: &[String]) -> Option<&'a mut Value> {
    path.iter().try_fold(v, |v, k| v.get_mut(k))
}
