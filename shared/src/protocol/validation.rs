//! What the protocol allows beyond what serde checks: the range checks of each message and
//! command, and the frame's shape against the message it decodes to.

use super::errors::{json_kind, show_path};
use super::messages::*;
use crate::mode::Command;
use crate::rig::N_THRUSTERS;
use serde_json::Value;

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
        ClientMessage::ReplayControl { control: ReplayAction::Seek { t_s, window_s } } => {
            finite("control.t_s", *t_s)?;
            if *t_s < 0.0 {
                return Err(format!("control.t_s (seek time) must be >= 0 s from the session's start, got {t_s}"));
            }
            finite("control.window_s", *window_s)?;
            if !(0.0..=MAX_SEEK_WINDOW_S).contains(window_s) {
                return Err(format!(
                    "control.window_s (the plotted span before the seek) must be within 0–{MAX_SEEK_WINDOW_S} s, got {window_s}"
                ));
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
        ClientMessage::Diagnose { span: DiagnoseSpan::Live { last_s }, .. } => {
            finite("span.last_s", *last_s)?;
            if !(MIN_DIAGNOSE_S..=MAX_DIAGNOSE_S).contains(last_s) {
                return Err(format!("span.last_s must be within {MIN_DIAGNOSE_S}–{MAX_DIAGNOSE_S} s, got {last_s}"));
            }
        }
        ClientMessage::Diagnose { span: DiagnoseSpan::Session { session, t0_s, t1_s }, .. } => {
            session_name(session).map_err(|e| format!("span.{e}"))?;
            finite("span.t0_s", *t0_s)?;
            finite("span.t1_s", *t1_s)?;
            if *t0_s < 0.0 || t1_s - t0_s < MIN_DIAGNOSE_S || t1_s - t0_s > MAX_DIAGNOSE_S {
                return Err(format!(
                    "span must be t0_s >= 0 and {MIN_DIAGNOSE_S}–{MAX_DIAGNOSE_S} s long, got {t0_s}–{t1_s} s"
                ));
            }
        }
        ClientMessage::RequestAuthority { .. }
        | ClientMessage::ReleaseAuthority
        | ClientMessage::Heartbeat
        | ClientMessage::History
        | ClientMessage::ListSessions
        | ClientMessage::ListReports
        | ClientMessage::ReplayControl { control: ReplayAction::Play | ReplayAction::Pause }
        | ClientMessage::ReplayClose
        | ClientMessage::DiagnoseCancel
        | ClientMessage::ApplyModel => {}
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
            if *valve >= N_THRUSTERS {
                return Err(format!(
                    "valve must be 0..={} (one of the {N_THRUSTERS} thrusters), got {valve}",
                    N_THRUSTERS - 1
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
        | Command::SetAutoDump { .. }
        | Command::Recover => {}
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
pub(super) fn shown(s: &str) -> String {
    match s.char_indices().nth(64) {
        Some((i, _)) => format!("{}…", &s[..i]),
        None => s.to_owned(),
    }
}

/// serde's derive accepts more than the protocol: an array in place of an object (the fields
/// in order), and any field on a variant without fields (`{"type":"heartbeat","x":1}`:
/// `deny_unknown_fields` does not reach unit variants of tagged enums). So the frame must have
/// the shape the decoded message serialises to: the same objects, no key it would not write.
pub(super) fn canonical_shape(text: &str, msg: &ClientMessage) -> Result<(), String> {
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
