//! Refusal reasons: serde's errors in the words of the protocol, with the position and the
//! offending field, cut to a bounded length.

use super::messages::ClientMessage;
use serde::Deserialize;
use serde_json::{Value, error::Category};

/// Longest refusal reason sent back [bytes]: serde quotes the offending value, which the client
/// chose, so a reason is cut here rather than echoing a 64 KiB string.
const MAX_REASON_BYTES: usize = 512;
/// Frames up to this size [bytes] get the offending field named (`locate` decodes the frame
/// once per field it tries); larger ones only get the position.
const LOCATE_MAX_BYTES: usize = 8 * 1024;
/// Most trial decodes `locate` spends on one frame.
const LOCATE_MAX_TRIALS: usize = 64;

/// Cuts a reason to `MAX_REASON_BYTES` on a character boundary.
pub(super) fn bounded(mut s: String) -> String {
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

pub(super) fn json_kind(v: &Value) -> &'static str {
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
pub(super) fn show_path(path: &[String]) -> String {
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
pub(super) fn describe_serde_error(text: &str, e: &serde_json::Error) -> String {
    let (at, what) = position_and_message(e);
    let what = what.as_str();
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

/// serde's error split into its position (` at line L column C`, empty where it has none) and
/// its message.
fn position_and_message(e: &serde_json::Error) -> (String, String) {
    let full = e.to_string();
    let at = if e.line() == 0 { String::new() } else { format!(" at line {} column {}", e.line(), e.column()) };
    let what = full.strip_suffix(&at).unwrap_or(&full).to_owned();
    (at, what)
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
    const WORDS: [(&str, &str); 10] = [
        ("internally tagged enum ClientMessage", "a JSON object with a `type` field"),
        ("internally tagged enum Command", "a command object with a `command` field"),
        ("internally tagged enum ReplayAction", "an object with an `action` field"),
        ("internally tagged enum DiagnoseSpan", "an object with a `source` field (`live` or `session`)"),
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
const TAGS: [(&[&str], &str); 4] =
    [(&[], "type"), (&["command"], "command"), (&["control"], "action"), (&["span"], "source")];

/// Names the field a data error is about, which serde does not for tagged enums. Returns the
/// path and serde's message for the frame decoded from its parsed `Value` (where a key appears
/// twice the `Value` keeps the last, so this message can differ from the frame's own). `None`
/// where it cannot tell, or the frame is larger than `LOCATE_MAX_BYTES`.
///
/// The path `serde_path_to_error` tracks ([`tracked`]) when it has one and its message is that
/// same message: the trial decodes would name the same field (a probe comparing the two on the
/// test frames and 150 000 random edits of them found no difference; 16 000 were named this
/// way). It tracks only the top-level tag, so every other field is still found by the trial
/// decodes ([`trial_locate`]).
fn locate(text: &str) -> Option<(String, String)> {
    if text.len() > LOCATE_MAX_BYTES {
        return None;
    }
    let root: Value = serde_json::from_str(text).ok()?;
    let base = ClientMessage::deserialize(&root).err()?.to_string();
    if let Some((path, message)) = tracked(text)
        && message == base
    {
        return Some((path, base));
    }
    trial_locate(&root, base)
}

/// The field of a data error as `serde_path_to_error` tracks it while serde reads the frame,
/// with serde's message (no position). It sees only what serde reads straight from the frame:
/// the top-level keys, the `type` tag among them. A variant's fields are read from serde's
/// buffered copy of the object (`ClientMessage`, `Command` and `ReplayAction` are internally
/// tagged enums), where no path is tracked (dtolnay/path-to-error#1): an empty path, `None`
/// here, and the trial decodes name the field.
fn tracked(text: &str) -> Option<(String, String)> {
    let mut de = serde_json::Deserializer::from_str(text);
    let e = serde_path_to_error::deserialize::<_, ClientMessage>(&mut de).err()?;
    let path = e.path();
    if path.iter().next().is_none() || path.iter().any(|s| matches!(s, serde_path_to_error::Segment::Unknown)) {
        return None;
    }
    let path = path.to_string();
    let inner = e.into_inner();
    if inner.classify() != Category::Data {
        return None;
    }
    Some((path, position_and_message(&inner).1))
}

/// The trial decodes: decodes the frame again without one key at a time; the key whose removal
/// changes the error is the one (serde stops at the first bad field), then the same one level
/// down. Returns the path and serde's message for this order of keys. At most
/// `LOCATE_MAX_TRIALS` decodes.
fn trial_locate(root: &Value, base: String) -> Option<(String, String)> {
    let mut trials = LOCATE_MAX_TRIALS;
    if let Some(name) = base.strip_prefix("missing field `").and_then(|r| r.split('`').next()) {
        // At the top level serde's own message (with its position) says it all.
        let path = lacking(root, name, &base, &mut Vec::new(), &mut trials).filter(|p| !p.is_empty())?;
        return Some((show_path(&path), base));
    }
    let unknown_variant = base.strip_prefix("unknown variant `").and_then(|r| r.split('`').next());
    let mut path: Vec<String> = Vec::new();
    'descend: while let Some(Value::Object(obj)) = lookup(root, &path) {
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
