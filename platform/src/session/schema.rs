//! What a session records: its topics (the MCAP channels) and the message of each. The
//! executive writes them ([`crate::executive`]); replay, export, the link's replay and the
//! diagnosis read them back by these names.

use crate::hardware::{RawInputs, RawOutputs};
use crate::session::{ChannelId, Recorder, SessionError};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use shared::mode::{Command, CommandOutcome, Event};
use shared::shadow::ShadowFrame;
use shared::telemetry::{Telemetry, TruthFrame};

/// A command with its outcome, as recorded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CommandRecord {
    pub t_s: f64,
    /// Who sent it (`experiment`, an operator's name, …).
    pub source: String,
    pub command: Command,
    pub outcome: CommandOutcome,
}

/// Everything a session records, one variant per channel; serialised as its inner value.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum SessionMessage {
    RawInputs(RawInputs),
    RawOutputs(RawOutputs),
    Telemetry(Box<Telemetry>),
    Truth(TruthFrame),
    Command(Box<CommandRecord>),
    Event(Event),
    Shadow(Box<ShadowFrame>),
    ShadowModel(Box<ShadowModelRecord>),
}

/// The session's channels (topics in the MCAP file).
#[derive(Debug, Clone, Copy)]
pub struct Channels {
    pub raw_inputs: ChannelId,
    pub raw_outputs: ChannelId,
    pub telemetry: ChannelId,
    pub truth: ChannelId,
    pub commands: ChannelId,
    pub events: ChannelId,
    /// The live shadow model's frames (`platform serve --model`, docs/shadow.md).
    pub shadow: ChannelId,
    /// Each model the shadow was given after the first (`apply_model`), as TOML.
    pub shadow_models: ChannelId,
}

/// A model the shadow was given while serving (`apply_model`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ShadowModelRecord {
    pub t_s: f64,
    pub revision: u32,
    pub name: String,
    /// The model's rig configuration, as TOML.
    pub toml: String,
}

/// The session's topic names.
pub mod topics {
    pub const RAW_INPUTS: &str = "/raw/inputs";
    pub const RAW_OUTPUTS: &str = "/raw/outputs";
    pub const TELEMETRY: &str = "/telemetry";
    pub const TRUTH: &str = "/truth";
    pub const COMMANDS: &str = "/commands";
    pub const EVENTS: &str = "/events";
    pub const SHADOW: &str = "/shadow";
    pub const SHADOW_MODELS: &str = "/shadow/models";
}

impl Channels {
    pub fn add(rec: &mut Recorder) -> Result<Channels, SessionError> {
        Ok(Channels {
            raw_inputs: rec.add_channel_for::<RawInputs>(topics::RAW_INPUTS)?,
            raw_outputs: rec.add_channel_for::<RawOutputs>(topics::RAW_OUTPUTS)?,
            // The derived frames, floats to `recorder.derived_float_digits` digits.
            telemetry: rec.add_derived_channel_for::<Telemetry>(topics::TELEMETRY)?,
            truth: rec.add_derived_channel_for::<TruthFrame>(topics::TRUTH)?,
            commands: rec.add_channel_for::<CommandRecord>(topics::COMMANDS)?,
            events: rec.add_channel_for::<Event>(topics::EVENTS)?,
            shadow: rec.add_channel_for::<ShadowFrame>(topics::SHADOW)?,
            shadow_models: rec.add_channel_for::<ShadowModelRecord>(topics::SHADOW_MODELS)?,
        })
    }
}
