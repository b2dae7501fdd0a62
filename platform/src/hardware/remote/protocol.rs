//! The rig protocol's messages (`docs/rig-protocol.md`): JSON objects, one per line, tagged by
//! `type`. Decoding is strict (unknown types and fields are errors) and bounded (a line longer
//! than the limit is an error before it is parsed), so a rig that sends garbage is lost with
//! the reason, never a panic.

use crate::hardware::dmu::DMU_FRAME_LEN;
use crate::hardware::{RawInputs, RawOutputs};
use serde::{Deserialize, Serialize};
use shared::telemetry::TruthFrame;

/// This document's version.
pub const PROTOCOL_VERSION: u32 = 1;

/// The `RawInputs` fields a rig must fill (the board inventory of its `hello`).
pub const INPUTS: [&str; 11] = [
    "t_s",
    "sun_v",
    "sun_present",
    "gyro_v",
    "mag_v",
    "gimbal_angle_v",
    "gimbal_rate_v",
    "tach_v",
    "supply_pressure_v",
    "regulated_pressure_v",
    "dmu_frame",
];
/// The `RawOutputs` fields a rig must apply.
pub const OUTPUTS: [&str; 4] = ["wheel_torque_v", "gimbal_rate_v", "gimbal_lock", "valves"];

/// How the two sides keep time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Timing {
    /// Each side waits for the other's message: deterministic, any speed.
    Lockstep,
    /// The rig keeps its own clock; the platform uses the newest sample.
    RealTime,
}

impl std::str::FromStr for Timing {
    type Err = String;
    fn from_str(s: &str) -> Result<Timing, String> {
        match s {
            "lockstep" => Ok(Timing::Lockstep),
            "real_time" | "realtime" | "real-time" => Ok(Timing::RealTime),
            _ => Err(format!("timing must be lockstep or real_time, got `{s}`")),
        }
    }
}

/// Who sent a `hello`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    Platform,
    Rig,
}

/// What a rig is, in its `hello`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RigKindWire {
    Sim,
    Hardware,
}

/// The platform's `hello`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlatformHello {
    pub protocol: u32,
    pub role: Role,
    pub software: String,
    pub period_s: f64,
    pub timing: Timing,
}

/// The rig's `hello`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigHello {
    pub protocol: u32,
    pub role: Role,
    pub name: String,
    pub kind: RigKindWire,
    pub period_s: f64,
    pub timing: Vec<Timing>,
    pub inputs: Vec<String>,
    pub outputs: Vec<String>,
    pub dmu_frame_bytes: usize,
    pub truth: bool,
}

/// One message either way. (A sample is the largest; each is built once a tick and moved once,
/// so boxing it would only add an allocation a tick.)
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Message {
    /// Platform first, then the rig's answer; told apart by `role`.
    Hello(Hello),
    Start {
        timing: Timing,
    },
    Sample {
        tick: u64,
        inputs: RawInputs,
        truth: Option<TruthFrame>,
    },
    Outputs {
        tick: u64,
        outputs: RawOutputs,
    },
    /// A struct variant (with no fields) so that unknown fields are refused as elsewhere.
    Safe {},
    Goodbye {
        reason: String,
    },
}

/// Either side's `hello` (the fields differ by role).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Hello {
    Rig(RigHello),
    Platform(PlatformHello),
}

impl Message {
    pub fn name(&self) -> &'static str {
        match self {
            Message::Hello(_) => "hello",
            Message::Start { .. } => "start",
            Message::Sample { .. } => "sample",
            Message::Outputs { .. } => "outputs",
            Message::Safe {} => "safe",
            Message::Goodbye { .. } => "goodbye",
        }
    }

    /// The message as one line, `\n` included.
    pub fn to_line(&self) -> String {
        // Serialising these types cannot fail (no maps with non-string keys, no non-finite
        // floats that serde_json refuses: it writes them as null).
        let mut s =
            serde_json::to_string(self).unwrap_or_else(|e| format!("{{\"type\":\"goodbye\",\"reason\":\"{e}\"}}"));
        s.push('\n');
        s
    }
}

/// Parses one line (without its `\n`); the error says what is wrong.
pub fn decode(line: &[u8], max_bytes: usize) -> Result<Message, String> {
    if line.len() > max_bytes {
        return Err(format!("a message of {} bytes is over the {max_bytes}-byte limit", line.len()));
    }
    let text = std::str::from_utf8(line).map_err(|e| format!("a message is not UTF-8: {e}"))?;
    serde_json::from_str(text.trim_end_matches('\r')).map_err(|e| {
        // Short whatever the input: serde's own text can quote much of a long message.
        let why: String = e.to_string().chars().take(200).collect();
        let shown: String = text.chars().take(120).collect();
        format!("malformed message ({why}): {shown}")
    })
}

/// The decoder's property, for the fuzz target (`fuzz/fuzz_targets/decode_rig.rs`) and its
/// corpus replay: it never panics; a refusal is a short reason; a message it takes re-encodes to
/// one line that decodes to the same message.
pub fn check_decode_property(line: &[u8]) -> Result<(), String> {
    const MAX: usize = 65536;
    match decode(line, MAX) {
        Ok(m) => {
            let again = m.to_line();
            let back = decode(again.trim_end().as_bytes(), MAX)
                .map_err(|e| format!("a decoded {} does not decode again: {e}", m.name()))?;
            if back != m {
                return Err(format!("a decoded {} changed on re-encoding", m.name()));
            }
            if again.trim_end().contains('\n') {
                return Err(format!("a {} re-encodes to more than one line", m.name()));
            }
            Ok(())
        }
        Err(why) if why.is_empty() || why.len() > 400 => Err(format!("a refusal of {} chars", why.len())),
        Err(_) => Ok(()),
    }
}

/// Why a rig's `hello` does not fit this platform; `None` when it does.
pub fn mismatch(hello: &RigHello, period_s: f64, timing: Timing) -> Option<String> {
    if hello.protocol != PROTOCOL_VERSION {
        return Some(format!(
            "protocol mismatch: the platform speaks version {PROTOCOL_VERSION}, the rig {}",
            hello.protocol
        ));
    }
    if hello.role != Role::Rig {
        return Some("the peer's hello says it is not a rig (role must be \"rig\")".into());
    }
    if hello.period_s.is_nan() || (hello.period_s - period_s).abs() > 1e-9 {
        return Some(format!("period mismatch: the platform runs at {period_s} s, the rig at {} s", hello.period_s));
    }
    if !hello.timing.contains(&timing) {
        return Some(format!("timing mismatch: the platform flies {timing:?}, the rig offers {:?}", hello.timing));
    }
    let missing: Vec<&str> = INPUTS.iter().filter(|f| !hello.inputs.iter().any(|h| h == *f)).copied().collect();
    if !missing.is_empty() {
        return Some(format!("the rig lacks inputs the flight software needs: {}", missing.join(", ")));
    }
    let missing: Vec<&str> = OUTPUTS.iter().filter(|f| !hello.outputs.iter().any(|h| h == *f)).copied().collect();
    if !missing.is_empty() {
        return Some(format!("the rig lacks outputs the flight software drives: {}", missing.join(", ")));
    }
    if hello.dmu_frame_bytes != DMU_FRAME_LEN {
        return Some(format!(
            "DMU packet length mismatch: the platform decodes {DMU_FRAME_LEN}-byte packets, the rig sends {}",
            hello.dmu_frame_bytes
        ));
    }
    None
}

/// Splits a byte stream into lines, bounded: bytes are pushed as they are read, complete lines
/// taken out; a line that grows past the limit is an error (the stream cannot be trusted after).
#[derive(Debug, Default)]
pub struct LineBuffer {
    buf: Vec<u8>,
}

impl LineBuffer {
    pub fn push(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
    }

    /// The next complete line (without `\n`), `Ok(None)` when none is complete yet.
    pub fn next_line(&mut self, max_bytes: usize) -> Result<Option<Vec<u8>>, String> {
        match self.buf.iter().position(|b| *b == b'\n') {
            Some(i) => {
                let line: Vec<u8> = self.buf.drain(..=i).take(i).collect();
                Ok(Some(line))
            }
            None if self.buf.len() > max_bytes => {
                Err(format!("a message grew past the {max_bytes}-byte limit without ending"))
            }
            None => Ok(None),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every JSON example in docs/rig-protocol.md is a message this decoder takes (so a rig
    /// written from the document speaks what the platform reads), and what it says of the DMU
    /// packet holds (the example packet's checksum).
    #[test]
    fn the_documents_examples_decode() {
        let doc = include_str!("../../../../docs/rig-protocol.md");
        let mut n = 0;
        for block in doc.split("```json").skip(1) {
            let json = block.split("```").next().unwrap_or("").trim();
            let m = decode(json.as_bytes(), 65536).unwrap_or_else(|e| panic!("{e}\n{json}"));
            if let Message::Sample { inputs, .. } = &m {
                let f = &inputs.dmu_frame;
                println!("example DMU packet checksum {} (computed {})", f[29], crate::hardware::dmu::dmu_checksum(f));
                assert_eq!(f[29], crate::hardware::dmu::dmu_checksum(f));
            }
            if let Message::Hello(Hello::Rig(h)) = &m {
                assert_eq!(mismatch(h, 0.005, Timing::Lockstep), None);
            }
            println!("{}: ok", m.name());
            n += 1;
        }
        assert!(n >= 7, "{n} examples");
    }

    /// Read once: the mutation property picks from them for every case.
    fn fuzz_inputs() -> &'static [(std::path::PathBuf, Vec<u8>)] {
        static INPUTS: std::sync::OnceLock<Vec<(std::path::PathBuf, Vec<u8>)>> = std::sync::OnceLock::new();
        INPUTS.get_or_init(read_fuzz_inputs)
    }

    fn read_fuzz_inputs() -> Vec<(std::path::PathBuf, Vec<u8>)> {
        let fuzz = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz");
        let mut out = vec![];
        for dir in ["seeds/decode_rig", "corpus/decode_rig"] {
            let Ok(entries) = std::fs::read_dir(fuzz.join(dir)) else { continue };
            for e in entries.flatten() {
                let bytes = std::fs::read(e.path()).unwrap_or_else(|err| panic!("{}: {err}", e.path().display()));
                out.push((e.path(), bytes));
            }
        }
        out
    }

    /// The fuzz seeds and corpus (`fuzz/seeds/decode_rig`, `fuzz/corpus/decode_rig`): every
    /// input refused with a short reason or round-tripped.
    #[test]
    fn the_fuzz_corpus_replays_clean() {
        let inputs = fuzz_inputs();
        let mut taken = 0;
        for (path, bytes) in inputs {
            if let Err(why) = check_decode_property(bytes) {
                panic!("{}: {why}", path.display());
            }
            taken += usize::from(decode(bytes, 65536).is_ok());
        }
        println!("rig protocol fuzz inputs: {} ({taken} taken, the rest refused with a reason)", inputs.len());
        assert!(inputs.len() >= 1000, "the corpus is in the repository (fuzz/corpus/decode_rig), not only the seeds");
        assert!(taken >= 7, "the document's examples are taken");
    }

    proptest::proptest! {
        /// Mutations of the seeds (a byte changed, inserted or cut) never panic the decoder.
        #[test]
        fn mutated_messages_are_refused_or_round_trip(pick in 0usize..1000, at in 0usize..4096, byte in proptest::prelude::any::<u8>(), how in 0u8..3) {
            let inputs = fuzz_inputs();
            let mut b = inputs[pick % inputs.len()].1.clone();
            let i = if b.is_empty() { 0 } else { at % b.len() };
            match how {
                0 if !b.is_empty() => b[i] = byte,
                1 => b.insert(i, byte),
                _ => b.truncate(i),
            }
            proptest::prop_assert!(check_decode_property(&b).is_ok(), "{:?}", String::from_utf8_lossy(&b));
        }
    }

    #[test]
    fn bad_lines_are_errors_that_say_why() {
        for (line, says) in [
            (&b"{\"type\":\"sample\"}"[..], "missing field"),
            (b"{\"type\":\"warp\"}", "unknown variant"),
            (b"{\"type\":\"safe\",\"extra\":1}", "unknown field"),
            (b"not json", "malformed"),
            (b"\xff\xfe", "UTF-8"),
        ] {
            let e = decode(line, 65536).expect_err("refused");
            println!("{:?} -> {e}", String::from_utf8_lossy(line));
            assert!(e.contains(says), "{e}");
        }
        let e = decode(&[b' '; 100], 64).expect_err("too long");
        assert!(e.contains("limit"), "{e}");
        let mut lb = LineBuffer::default();
        lb.push(&[b'x'; 100]);
        assert!(lb.next_line(64).is_err());
    }

    #[test]
    fn a_mismatched_hello_is_refused_with_the_reason() {
        let ok = RigHello {
            protocol: 1,
            role: Role::Rig,
            name: "r".into(),
            kind: RigKindWire::Sim,
            period_s: 0.005,
            timing: vec![Timing::Lockstep],
            inputs: INPUTS.iter().map(|s| s.to_string()).collect(),
            outputs: OUTPUTS.iter().map(|s| s.to_string()).collect(),
            dmu_frame_bytes: DMU_FRAME_LEN,
            truth: false,
        };
        assert_eq!(mismatch(&ok, 0.005, Timing::Lockstep), None);
        let cases = [
            (RigHello { protocol: 2, ..ok.clone() }, "protocol"),
            (RigHello { period_s: 0.01, ..ok.clone() }, "period"),
            (RigHello { timing: vec![Timing::RealTime], ..ok.clone() }, "timing"),
            (RigHello { inputs: vec!["t_s".into()], ..ok.clone() }, "gyro_v"),
            (RigHello { outputs: vec![], ..ok.clone() }, "valves"),
            (RigHello { dmu_frame_bytes: 28, ..ok.clone() }, "DMU"),
        ];
        for (h, says) in cases {
            let why = mismatch(&h, 0.005, Timing::Lockstep).expect("refused");
            println!("{why}");
            assert!(why.contains(says), "{why}");
        }
    }
}
