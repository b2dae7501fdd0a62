//! The channel map: which board, subdevice, channel, range and reference carries each signal of
//! [`RawInputs`] and [`RawOutputs`] (`assets/comedi.toml`).
//!
//! The paper names the boards (two PCI-6023E, one PCI-6703) and what each does, but not the
//! wiring; the map is where the wiring lives, so a rewired rig changes a file, not the code.
//! Parsing is strict like every config ([`crate::config`]): unknown keys are errors, and the
//! checks here name the key (`inputs.analog[3].channel`). What only the boards can tell (the
//! subdevice's type, the channel count, the range table) is checked when they are opened
//! ([`super::ComediBoards::open`]).

use super::device::Aref;
use crate::config::{self, ConfigError, invalid};
use crate::hardware::{RawInputs, RawOutputs};
use serde::Deserialize;
use shared::rig::{N_THRUSTERS, N_UNITS};
use std::collections::HashMap;
use std::fmt;
use std::path::Path;

/// Axes of the sun sensor, gyro and magnetometer ([`RawInputs`]' array lengths).
const SUN_AXES: usize = 2;
const XYZ: usize = 3;

/// An analog input of [`RawInputs`] (volts).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AnalogIn {
    SunV(usize),
    GyroV(usize),
    MagV(usize),
    GimbalAngleV(usize),
    GimbalRateV(usize),
    TachV(usize),
    SupplyPressureV,
    RegulatedPressureV,
}

/// A digital input of [`RawInputs`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DigitalIn {
    SunPresent,
}

/// An analog output of [`RawOutputs`] (volts).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AnalogOut {
    WheelTorqueV(usize),
    GimbalRateV(usize),
}

/// A digital output of [`RawOutputs`] (true = line high).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DigitalOut {
    GimbalLock(usize),
    Valve(usize),
}

fn indexed(name: &str, i: usize) -> String {
    format!("{name}[{i}]")
}

impl AnalogIn {
    /// Every analog field of [`RawInputs`], in its declaration order.
    pub fn all() -> Vec<AnalogIn> {
        use AnalogIn::*;
        let mut v = Vec::new();
        v.extend((0..SUN_AXES).map(SunV));
        v.extend((0..XYZ).map(GyroV));
        v.extend((0..XYZ).map(MagV));
        v.extend((0..N_UNITS).map(GimbalAngleV));
        v.extend((0..N_UNITS).map(GimbalRateV));
        v.extend((0..N_UNITS).map(TachV));
        v.extend([SupplyPressureV, RegulatedPressureV]);
        v
    }

    /// The field's name in [`RawInputs`], e.g. `gyro_v[0]`.
    pub fn name(self) -> String {
        use AnalogIn::*;
        match self {
            SunV(i) => indexed("sun_v", i),
            GyroV(i) => indexed("gyro_v", i),
            MagV(i) => indexed("mag_v", i),
            GimbalAngleV(i) => indexed("gimbal_angle_v", i),
            GimbalRateV(i) => indexed("gimbal_rate_v", i),
            TachV(i) => indexed("tach_v", i),
            SupplyPressureV => "supply_pressure_v".into(),
            RegulatedPressureV => "regulated_pressure_v".into(),
        }
    }

    fn slot(self, raw: &mut RawInputs) -> Option<&mut f64> {
        use AnalogIn::*;
        match self {
            SunV(i) => raw.sun_v.get_mut(i),
            GyroV(i) => raw.gyro_v.get_mut(i),
            MagV(i) => raw.mag_v.get_mut(i),
            GimbalAngleV(i) => raw.gimbal_angle_v.get_mut(i),
            GimbalRateV(i) => raw.gimbal_rate_v.get_mut(i),
            TachV(i) => raw.tach_v.get_mut(i),
            SupplyPressureV => Some(&mut raw.supply_pressure_v),
            RegulatedPressureV => Some(&mut raw.regulated_pressure_v),
        }
    }

    /// Puts `volts` into the field.
    pub fn store(self, raw: &mut RawInputs, volts: f64) {
        if let Some(s) = self.slot(raw) {
            *s = volts;
        }
    }
}

impl DigitalIn {
    pub fn all() -> Vec<DigitalIn> {
        vec![DigitalIn::SunPresent]
    }

    pub fn name(self) -> String {
        match self {
            DigitalIn::SunPresent => "sun_present".into(),
        }
    }

    pub fn store(self, raw: &mut RawInputs, level: bool) {
        match self {
            DigitalIn::SunPresent => raw.sun_present = level,
        }
    }
}

impl AnalogOut {
    /// Every analog field of [`RawOutputs`], in its declaration order.
    pub fn all() -> Vec<AnalogOut> {
        let mut v: Vec<AnalogOut> = (0..N_UNITS).map(AnalogOut::WheelTorqueV).collect();
        v.extend((0..N_UNITS).map(AnalogOut::GimbalRateV));
        v
    }

    pub fn name(self) -> String {
        match self {
            AnalogOut::WheelTorqueV(i) => indexed("wheel_torque_v", i),
            AnalogOut::GimbalRateV(i) => indexed("gimbal_rate_v", i),
        }
    }

    /// The commanded volts (NaN for an index outside the arrays, which [`Self::all`] never
    /// makes; NaN is written as 0 V).
    pub fn get(self, out: &RawOutputs) -> f64 {
        let v = match self {
            AnalogOut::WheelTorqueV(i) => out.wheel_torque_v.get(i),
            AnalogOut::GimbalRateV(i) => out.gimbal_rate_v.get(i),
        };
        v.copied().unwrap_or(f64::NAN)
    }
}

impl DigitalOut {
    pub fn all() -> Vec<DigitalOut> {
        let mut v: Vec<DigitalOut> = (0..N_UNITS).map(DigitalOut::GimbalLock).collect();
        v.extend((0..N_THRUSTERS).map(DigitalOut::Valve));
        v
    }

    pub fn name(self) -> String {
        match self {
            DigitalOut::GimbalLock(i) => indexed("gimbal_lock", i),
            DigitalOut::Valve(i) => indexed("valves", i),
        }
    }

    /// The commanded level; an index outside the arrays reads as [`RawOutputs::safe`]'s.
    pub fn get(self, out: &RawOutputs) -> bool {
        match self {
            DigitalOut::GimbalLock(i) => out.gimbal_lock.get(i).copied().unwrap_or(true),
            DigitalOut::Valve(i) => out.valves.get(i).copied().unwrap_or(false),
        }
    }
}

/// Which of the four kinds of signal a map entry is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SignalKind {
    AnalogIn,
    DigitalIn,
    AnalogOut,
    DigitalOut,
}

impl SignalKind {
    /// The map's section for it.
    pub fn section(self) -> &'static str {
        match self {
            SignalKind::AnalogIn => "inputs.analog",
            SignalKind::DigitalIn => "inputs.digital",
            SignalKind::AnalogOut => "outputs.analog",
            SignalKind::DigitalOut => "outputs.digital",
        }
    }

    /// Short name for the wiring table.
    pub fn short(self) -> &'static str {
        match self {
            SignalKind::AnalogIn => "AI",
            SignalKind::DigitalIn => "DI",
            SignalKind::AnalogOut => "AO",
            SignalKind::DigitalOut => "DO",
        }
    }

    /// `inputs.` or `outputs.`: which struct the field is in (both have a `gimbal_rate_v`).
    fn prefix(self) -> &'static str {
        match self {
            SignalKind::AnalogIn | SignalKind::DigitalIn => "inputs.",
            SignalKind::AnalogOut | SignalKind::DigitalOut => "outputs.",
        }
    }

    /// Every field name of this kind.
    fn names(self) -> Vec<String> {
        match self {
            SignalKind::AnalogIn => AnalogIn::all().into_iter().map(AnalogIn::name).collect(),
            SignalKind::DigitalIn => DigitalIn::all().into_iter().map(DigitalIn::name).collect(),
            SignalKind::AnalogOut => AnalogOut::all().into_iter().map(AnalogOut::name).collect(),
            SignalKind::DigitalOut => DigitalOut::all().into_iter().map(DigitalOut::name).collect(),
        }
    }
}

/// One board of the rig: the map's name for it, its device file and what Comedi must say it is.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoardSpec {
    /// The map's name for the board (`ai0`), used by the channels.
    pub name: String,
    /// Its Comedi device file (`/dev/comedi0`).
    pub device: String,
    /// What `comedi_get_board_name` must answer (`pci-6023e`, `PCI-6703`).
    pub board_name: String,
    /// What `comedi_get_driver_name` must answer (`ni_pcimio`, `ni_670x`).
    pub driver: String,
}

/// Where a signal is: a board (index into [`ChannelMap::boards`]), subdevice and channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Location {
    pub board: usize,
    pub subdevice: u32,
    pub channel: u32,
}

/// How an analog channel's range is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RangeSpec {
    /// An index into the channel's range table.
    Index(u32),
    /// The bipolar range ±v volts, looked up in the table when the board is opened.
    BipolarVolts(f64),
}

impl fmt::Display for RangeSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RangeSpec::Index(i) => write!(f, "index {i}"),
            RangeSpec::BipolarVolts(v) => write!(f, "±{v} V"),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnalogEntry<F> {
    pub field: F,
    pub at: Location,
    pub range: RangeSpec,
    pub aref: Aref,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DigitalEntry<F> {
    pub field: F,
    pub at: Location,
}

/// The validated map: every board-level field of [`RawInputs`] and every field of
/// [`RawOutputs`] exactly once, no two on the same channel.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelMap {
    pub boards: Vec<BoardSpec>,
    pub analog_in: Vec<AnalogEntry<AnalogIn>>,
    pub digital_in: Vec<DigitalEntry<DigitalIn>>,
    pub analog_out: Vec<AnalogEntry<AnalogOut>>,
    pub digital_out: Vec<DigitalEntry<DigitalOut>>,
}

// ---- the file's form ----

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MapFile {
    board: Vec<BoardSpec>,
    inputs: Section,
    outputs: Section,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Section {
    analog: Vec<AnalogRow>,
    digital: Vec<DigitalRow>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct AnalogRow {
    field: String,
    board: String,
    subdevice: u32,
    channel: u32,
    #[serde(default)]
    range_index: Option<u32>,
    #[serde(default)]
    range_v: Option<f64>,
    aref: Aref,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DigitalRow {
    field: String,
    board: String,
    subdevice: u32,
    channel: u32,
}

/// What validation tracks across sections: fields seen and channels taken.
struct Checker<'a> {
    boards: &'a [BoardSpec],
    taken: HashMap<(usize, u32, u32), String>,
}

impl Checker<'_> {
    fn board(&self, key: &str, name: &str) -> Result<usize, ConfigError> {
        self.boards.iter().position(|b| b.name == name).ok_or_else(|| {
            let names: Vec<&str> = self.boards.iter().map(|b| b.name.as_str()).collect();
            invalid!("{key}.board: no board named `{name}` (the boards are: {})", names.join(", "))
        })
    }

    /// Resolves `field` among the kind's names; `names` is what the kind has.
    fn field<F: Copy>(
        &self,
        key: &str,
        kind: SignalKind,
        text: &str,
        all: &[F],
        name: impl Fn(F) -> String,
    ) -> Result<F, ConfigError> {
        if let Some(f) = all.iter().copied().find(|f| name(*f) == text) {
            return Ok(f);
        }
        let elsewhere = [SignalKind::AnalogIn, SignalKind::DigitalIn, SignalKind::AnalogOut, SignalKind::DigitalOut]
            .into_iter()
            .find(|k| *k != kind && k.names().iter().any(|n| n == text));
        Err(match elsewhere {
            Some(k) => invalid!("{key}.field: `{text}` is not in {}; it belongs in {}", kind.section(), k.section()),
            None => invalid!("{key}.field: `{text}` is not a field of {} (they are: {})", kind.section(), {
                kind.names().join(", ")
            }),
        })
    }

    fn take(&mut self, key: &str, at: Location, who: String) -> Result<(), ConfigError> {
        if let Some(first) = self.taken.get(&(at.board, at.subdevice, at.channel)) {
            let b = &self.boards[at.board].name;
            return Err(invalid!(
                "{key}: {who} is on board {b} subdevice {} channel {}, which {first} already uses",
                at.subdevice,
                at.channel
            ));
        }
        self.taken.insert((at.board, at.subdevice, at.channel), who);
        Ok(())
    }
}

/// Every field of the kind exactly once: `seen` in map order.
fn complete<F: Copy + PartialEq>(
    kind: SignalKind,
    seen: &[(String, F)],
    all: &[F],
    name: impl Fn(F) -> String,
) -> Result<(), ConfigError> {
    for (i, (key, f)) in seen.iter().enumerate() {
        if let Some((first, _)) = seen[..i].iter().find(|(_, g)| g == f) {
            return Err(invalid!("{key}.field: `{}` is mapped twice (first at {first})", name(*f)));
        }
    }
    let missing: Vec<String> = all.iter().filter(|f| !seen.iter().any(|(_, g)| g == *f)).map(|f| name(*f)).collect();
    if !missing.is_empty() {
        return Err(invalid!("{}: no channel for {}", kind.section(), missing.join(", ")));
    }
    Ok(())
}

fn analog<F: Copy + PartialEq>(
    ck: &mut Checker<'_>,
    kind: SignalKind,
    rows: &[AnalogRow],
    all: &[F],
    name: impl Fn(F) -> String + Copy,
) -> Result<Vec<AnalogEntry<F>>, ConfigError> {
    let mut out = Vec::new();
    let mut seen = Vec::new();
    for (i, r) in rows.iter().enumerate() {
        let key = format!("{}[{i}]", kind.section());
        let field = ck.field(&key, kind, &r.field, all, name)?;
        let board = ck.board(&key, &r.board)?;
        let range = match (r.range_index, r.range_v) {
            (Some(ix), None) => RangeSpec::Index(ix),
            (None, Some(v)) => {
                config::check::positive(&format!("{key}.range_v"), v)?;
                RangeSpec::BipolarVolts(v)
            }
            (Some(_), Some(_)) => return Err(invalid!("{key}: give range_index or range_v, not both")),
            (None, None) => return Err(invalid!("{key}: missing range_index or range_v")),
        };
        let at = Location { board, subdevice: r.subdevice, channel: r.channel };
        ck.take(&key, at, format!("{}{}", kind.prefix(), name(field)))?;
        seen.push((key, field));
        out.push(AnalogEntry { field, at, range, aref: r.aref });
    }
    complete(kind, &seen, all, name)?;
    Ok(out)
}

fn digital<F: Copy + PartialEq>(
    ck: &mut Checker<'_>,
    kind: SignalKind,
    rows: &[DigitalRow],
    all: &[F],
    name: impl Fn(F) -> String + Copy,
) -> Result<Vec<DigitalEntry<F>>, ConfigError> {
    let mut out = Vec::new();
    let mut seen = Vec::new();
    for (i, r) in rows.iter().enumerate() {
        let key = format!("{}[{i}]", kind.section());
        let field = ck.field(&key, kind, &r.field, all, name)?;
        let board = ck.board(&key, &r.board)?;
        // INSN_BITS carries one 32-bit mask per subdevice.
        if r.channel >= 32 {
            return Err(invalid!(
                "{key}.channel: digital lines 0-31 only (one 32-bit INSN_BITS mask), got {}",
                r.channel
            ));
        }
        let at = Location { board, subdevice: r.subdevice, channel: r.channel };
        ck.take(&key, at, format!("{}{}", kind.prefix(), name(field)))?;
        seen.push((key, field));
        out.push(DigitalEntry { field, at });
    }
    complete(kind, &seen, all, name)?;
    Ok(out)
}

impl ChannelMap {
    /// The shipped map, `assets/comedi.toml`, compiled in.
    pub const DEFAULT_TOML: &'static str = include_str!("../../../../assets/comedi.toml");

    /// The shipped map (a test checks it parses).
    pub fn default_map() -> Result<ChannelMap, ConfigError> {
        Self::parse(Self::DEFAULT_TOML)
    }

    pub fn load(path: &Path) -> Result<ChannelMap, ConfigError> {
        config::load_toml(path, Self::parse)
    }

    pub fn parse(text: &str) -> Result<ChannelMap, ConfigError> {
        let file: MapFile = config::parse_toml(text)?;
        Self::validate(file)
    }

    fn validate(file: MapFile) -> Result<ChannelMap, ConfigError> {
        if file.board.is_empty() {
            return Err(invalid!("board: no boards"));
        }
        for (i, b) in file.board.iter().enumerate() {
            for (k, v) in
                [("name", &b.name), ("device", &b.device), ("board_name", &b.board_name), ("driver", &b.driver)]
            {
                if v.trim().is_empty() {
                    return Err(invalid!("board[{i}].{k} is empty"));
                }
            }
            if let Some(j) = file.board[..i].iter().position(|o| o.name == b.name) {
                return Err(invalid!("board[{i}].name: `{}` is also board[{j}]'s name", b.name));
            }
            if let Some(j) = file.board[..i].iter().position(|o| o.device == b.device) {
                return Err(invalid!("board[{i}].device: `{}` is also board[{j}]'s device", b.device));
            }
        }
        let mut ck = Checker { boards: &file.board, taken: HashMap::new() };
        let analog_in = analog(&mut ck, SignalKind::AnalogIn, &file.inputs.analog, &AnalogIn::all(), AnalogIn::name)?;
        let digital_in =
            digital(&mut ck, SignalKind::DigitalIn, &file.inputs.digital, &DigitalIn::all(), DigitalIn::name)?;
        let analog_out =
            analog(&mut ck, SignalKind::AnalogOut, &file.outputs.analog, &AnalogOut::all(), AnalogOut::name)?;
        let digital_out =
            digital(&mut ck, SignalKind::DigitalOut, &file.outputs.digital, &DigitalOut::all(), DigitalOut::name)?;
        Ok(ChannelMap { boards: file.board, analog_in, digital_in, analog_out, digital_out })
    }

    /// Every entry as a row of the wiring table, in map order.
    pub fn rows(&self) -> Vec<WiringRow> {
        let row = |kind: SignalKind, name: String, at: Location, range: Option<RangeSpec>, aref: Option<Aref>| {
            WiringRow { kind, field: format!("{}{name}", kind.prefix()), at, range, aref }
        };
        let mut v = Vec::new();
        v.extend(
            self.analog_in.iter().map(|e| row(SignalKind::AnalogIn, e.field.name(), e.at, Some(e.range), Some(e.aref))),
        );
        v.extend(self.digital_in.iter().map(|e| row(SignalKind::DigitalIn, e.field.name(), e.at, None, None)));
        v.extend(
            self.analog_out
                .iter()
                .map(|e| row(SignalKind::AnalogOut, e.field.name(), e.at, Some(e.range), Some(e.aref))),
        );
        v.extend(self.digital_out.iter().map(|e| row(SignalKind::DigitalOut, e.field.name(), e.at, None, None)));
        v
    }

    /// The wiring as a markdown table (docs/hardware.md, "Wiring (channel map)").
    pub fn wiring_table(&self) -> String {
        let mut s = String::from(
            "| Field | Kind | Board | Device | Subdevice | Channel | Range | Reference |\n\
             |---|---|---|---|---|---|---|---|\n",
        );
        for r in self.rows() {
            let b = &self.boards[r.at.board];
            let range = r.range.map_or("—".to_string(), |x| x.to_string());
            let aref = r.aref.map_or("—", Aref::name);
            s += &format!(
                "| `{}` | {} | {} ({}) | `{}` | {} | {} | {} | {} |\n",
                r.field,
                r.kind.short(),
                b.name,
                b.board_name,
                b.device,
                r.at.subdevice,
                r.at.channel,
                range,
                aref
            );
        }
        s
    }
}

/// One line of the wiring table.
#[derive(Debug, Clone, PartialEq)]
pub struct WiringRow {
    pub kind: SignalKind,
    /// `inputs.gyro_v[0]`, `outputs.valves[3]`.
    pub field: String,
    pub at: Location,
    pub range: Option<RangeSpec>,
    pub aref: Option<Aref>,
}
