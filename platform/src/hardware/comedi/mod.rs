//! The rig's National Instruments boards through Linux Comedi: two PCI-6023E (`ni_pcimio`: the
//! sensors' analog inputs; their digital lines drive the thruster valves and the CMG/RW mode
//! relays) and one PCI-6703 (`ni_670x`: the wheel-torque and gimbal-rate commands).
//!
//! - [`channel_map`]: which board, subdevice, channel, range and reference carries each signal
//!   (`assets/comedi.toml`).
//! - [`device`]: the [`DaqDevice`] trait below the driver logic: a board's description and one
//!   instruction list per call.
//! - `ffi` (feature `comedi`): libcomedi by hand; [`fake`]: a board in memory for the tests.
//! - [`ComediBoards`]: the driver logic: opens and checks the boards against the map, latches
//!   the outputs safe before driving them, then per tick one `comedi_do_insnlist` per board for
//!   the reads and one for the writes, with counts ↔ volts through the range tables.
//!
//! The DMU is not here: it is on RS-232 ([`super::dmu`]). So [`ComediBoards`] fills the
//! board-level fields of [`RawInputs`] and leaves `t_s` and `dmu_frame` to the caller, which
//! composes it with the serial DMU into a [`super::Hardware`].

pub mod channel_map;
pub mod device;
pub mod fake;
#[cfg(feature = "comedi")]
pub mod ffi;
#[cfg(test)]
mod tests;

use super::{HardwareError, RawInputs, RawOutputs};
use channel_map::{AnalogIn, AnalogOut, BoardSpec, ChannelMap, DigitalIn, DigitalOut, Location, RangeSpec};
use device::{Aref, ChanSpec, DaqDevice, DaqError, Direction, Insn, Range, RangeUnit, SubdeviceKind};
use std::path::Path;

/// Where a read instruction's result goes.
#[derive(Debug, Clone)]
enum Sink {
    Analog {
        field: AnalogIn,
        range: Range,
        maxdata: u32,
    },
    /// The lines of one `INSN_BITS`: (field, line).
    Lines(Vec<(DigitalIn, u32)>),
}

/// Where a write instruction's value comes from.
#[derive(Debug, Clone)]
enum Source {
    Analog { field: AnalogOut, range: Range, maxdata: u32 },
    Lines(Vec<(DigitalOut, u32)>),
}

/// One opened board with its two instruction lists, built once at open.
struct Board<D> {
    spec: BoardSpec,
    dev: D,
    reads: Vec<Insn>,
    sinks: Vec<Sink>,
    writes: Vec<Insn>,
    sources: Vec<Source>,
}

impl<D> Board<D> {
    /// `/dev/comedi0 (ai0, pci-6023e)`, the start of every message about the board.
    fn who(&self) -> String {
        who(&self.spec)
    }
}

fn who(spec: &BoardSpec) -> String {
    format!("{} ({}, {})", spec.device, spec.name, spec.board_name)
}

/// A per-tick I/O error: `Lost` when the device went away, `Retry` otherwise.
fn tick_error(who: &str, e: &DaqError) -> HardwareError {
    if e.is_gone() { HardwareError::Lost(format!("{who}: {e}")) } else { HardwareError::Retry(format!("{who}: {e}")) }
}

/// An error while configuring at open: `Lost` when the device went away, `Retry` when it is
/// busy, `Refused` when the board rejects the configuration.
fn open_error(who: &str, what: &str, e: &DaqError) -> HardwareError {
    let msg = format!("{who}: {what}: {e}");
    if e.is_gone() {
        HardwareError::Lost(msg)
    } else if e.is_busy() {
        HardwareError::Retry(msg)
    } else {
        HardwareError::Refused(msg)
    }
}

/// The boards of the map, opened and checked.
pub struct ComediBoards<D: DaqDevice> {
    boards: Vec<Board<D>>,
}

impl<D: DaqDevice> ComediBoards<D> {
    /// Opens every board of `map` with `opener` (a device file → a device), checks each against
    /// the map (board and driver name; every subdevice, channel, range and reference the map asks
    /// for), builds the instruction lists, and puts the outputs at [`RawOutputs::safe`]: the
    /// digital outputs' levels are latched first and only then are the lines turned to outputs
    /// (so no valve opens for a moment), the analog outputs are written last.
    ///
    /// A missing device file, a wrong board and a channel the board lacks are
    /// [`HardwareError::Refused`], naming the device and what is wrong. Nothing is written until
    /// every board has opened and passed its checks.
    pub fn open(map: &ChannelMap, mut opener: impl FnMut(&Path) -> Result<D, DaqError>) -> Result<Self, HardwareError> {
        let mut boards = Vec::with_capacity(map.boards.len());
        for (index, spec) in map.boards.iter().enumerate() {
            let dev = opener(Path::new(&spec.device)).map_err(|e| {
                let msg = format!(
                    "{} (board {}, {} under {}): cannot open: {e}",
                    spec.device, spec.name, spec.board_name, spec.driver
                );
                if e.is_busy() { HardwareError::Retry(msg) } else { HardwareError::Refused(msg) }
            })?;
            boards.push(plan(map, index, dev)?);
        }
        let mut me = ComediBoards { boards };
        me.configure_outputs()?;
        Ok(me)
    }

    /// Latch safe levels, turn the lines to outputs (inputs to inputs), write safe outputs.
    fn configure_outputs(&mut self) -> Result<(), HardwareError> {
        let safe = RawOutputs::safe();
        for b in &mut self.boards {
            let who = b.who();
            // The latch: the write list's INSN_BITS alone, at safe levels.
            let mut latch: Vec<Insn> = Vec::new();
            for (insn, src) in b.writes.iter().zip(&b.sources) {
                if let (Insn::Bits { subdevice, mask, .. }, Source::Lines(lines)) = (insn, src) {
                    latch.push(Insn::Bits { subdevice: *subdevice, mask: *mask, bits: line_bits(lines, &safe) });
                }
            }
            if !latch.is_empty() {
                b.dev.do_insnlist(&mut latch).map_err(|e| open_error(&who, "latching the safe outputs", &e))?;
            }
            let mut todo: Vec<(u32, u32, Direction)> = Vec::new();
            for (insn, s) in b.reads.iter().zip(&b.sinks) {
                if let (Some(sub), Sink::Lines(lines)) = (bits_subdevice(insn), s) {
                    todo.extend(lines.iter().map(|(_, l)| (sub, *l, Direction::Input)));
                }
            }
            for (insn, s) in b.writes.iter().zip(&b.sources) {
                if let (Some(sub), Source::Lines(lines)) = (bits_subdevice(insn), s) {
                    todo.extend(lines.iter().map(|(_, l)| (sub, *l, Direction::Output)));
                }
            }
            for (sub, line, dir) in todo {
                // DI and DO subdevices have fixed directions.
                let dio = b.dev.info().subdevices.get(sub as usize).is_some_and(|s| s.kind == SubdeviceKind::DigitalIo);
                if dio {
                    b.dev.dio_config(sub, line, dir).map_err(|e| {
                        open_error(&who, &format!("configuring subdevice {sub} line {line} as {dir:?}"), &e)
                    })?;
                }
            }
        }
        self.write_outputs(&safe)
    }

    /// Reads every board-level field of `raw` (all but `t_s` and `dmu_frame`): one
    /// `comedi_do_insnlist` per board that has inputs, counts to volts through each channel's
    /// range.
    pub fn read_inputs(&mut self, raw: &mut RawInputs) -> Result<(), HardwareError> {
        for b in &mut self.boards {
            if b.reads.is_empty() {
                continue;
            }
            if let Err(e) = b.dev.do_insnlist(&mut b.reads) {
                return Err(tick_error(&b.who(), &e));
            }
            for (insn, sink) in b.reads.iter().zip(&b.sinks) {
                match (insn, sink) {
                    (Insn::Read { value, .. }, Sink::Analog { field, range, maxdata }) => {
                        field.store(raw, device::counts_to_volts(*value, range, *maxdata));
                    }
                    (Insn::Bits { bits, .. }, Sink::Lines(lines)) => {
                        for (field, line) in lines {
                            field.store(raw, bits >> line & 1 == 1);
                        }
                    }
                    // `plan` pairs them as above.
                    _ => {}
                }
            }
        }
        Ok(())
    }

    /// Writes every field of `out`: volts to counts (clamped to the range, NaN as 0 V), digital
    /// levels through one `INSN_BITS` per subdevice, one `comedi_do_insnlist` per board. Every
    /// board is written even if one fails (the others still get their commands); the first
    /// error is returned, a lost board before one to retry.
    pub fn write_outputs(&mut self, out: &RawOutputs) -> Result<(), HardwareError> {
        let mut first: Option<HardwareError> = None;
        for b in &mut self.boards {
            if b.writes.is_empty() {
                continue;
            }
            for (insn, src) in b.writes.iter_mut().zip(&b.sources) {
                match (insn, src) {
                    (Insn::Write { value, .. }, Source::Analog { field, range, maxdata }) => {
                        *value = device::volts_to_counts(field.get(out), range, *maxdata);
                    }
                    (Insn::Bits { bits, .. }, Source::Lines(lines)) => *bits = line_bits(lines, out),
                    _ => {}
                }
            }
            if let Err(e) = b.dev.do_insnlist(&mut b.writes) {
                let err = tick_error(&b.who(), &e);
                let lost = matches!(err, HardwareError::Lost(_));
                if first.as_ref().is_none_or(|f| lost && !matches!(f, HardwareError::Lost(_))) {
                    first = Some(err);
                }
            }
        }
        first.map_or(Ok(()), Err)
    }

    /// Writes [`RawOutputs::safe`]: 0 V on every analog output, valves closed, gimbals locked.
    pub fn safe(&mut self) -> Result<(), HardwareError> {
        self.write_outputs(&RawOutputs::safe())
    }

    /// The device of the map's board `name` (`ai0`), e.g. to look at a fake's state.
    pub fn device(&self, name: &str) -> Option<&D> {
        self.boards.iter().find(|b| b.spec.name == name).map(|b| &b.dev)
    }

    pub fn device_mut(&mut self, name: &str) -> Option<&mut D> {
        self.boards.iter_mut().find(|b| b.spec.name == name).map(|b| &mut b.dev)
    }

    /// `ai0 pci-6023e at /dev/comedi0, …`, for the rig's description.
    pub fn describe(&self) -> String {
        let v: Vec<String> =
            self.boards.iter().map(|b| format!("{} {} at {}", b.spec.name, b.spec.board_name, b.spec.device)).collect();
        v.join(", ")
    }

    /// Instructions per tick on each board: (name, reads, writes).
    pub fn list_sizes(&self) -> Vec<(String, usize, usize)> {
        self.boards.iter().map(|b| (b.spec.name.clone(), b.reads.len(), b.writes.len())).collect()
    }
}

#[cfg(feature = "comedi")]
impl ComediBoards<ffi::ComediDevice> {
    /// The real boards, through libcomedi.
    pub fn open_real(map: &ChannelMap) -> Result<Self, HardwareError> {
        Self::open(map, ffi::ComediDevice::open)
    }
}

impl<D: DaqDevice> Drop for ComediBoards<D> {
    /// Leaves the rig safe (best effort: a board that is gone cannot be told).
    fn drop(&mut self) {
        let _ = self.safe();
    }
}

fn bits_subdevice(insn: &Insn) -> Option<u32> {
    match insn {
        Insn::Bits { subdevice, .. } => Some(*subdevice),
        _ => None,
    }
}

fn line_bits(lines: &[(DigitalOut, u32)], out: &RawOutputs) -> u32 {
    lines.iter().filter(|(f, _)| f.get(out)).fold(0, |acc, (_, line)| acc | 1 << line)
}

/// The range `spec` picks in a channel's table, or why none fits.
fn resolve_range(spec: RangeSpec, ranges: &[Range]) -> Result<(u32, Range), String> {
    let list = || ranges.iter().map(|r| r.to_string()).collect::<Vec<_>>().join(", ");
    let (ix, r) = match spec {
        RangeSpec::Index(i) => match ranges.get(i as usize) {
            Some(r) => (i, *r),
            None => {
                return Err(format!("range index {i} does not exist (the channel has {}: {})", ranges.len(), list()));
            }
        },
        RangeSpec::BipolarVolts(v) => {
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs().max(1.0);
            match ranges.iter().position(|r| r.unit == RangeUnit::Volt && close(r.min, -v) && close(r.max, v)) {
                Some(i) => (i as u32, ranges[i]),
                None => return Err(format!("no ±{v} V range (the channel has: {})", list())),
            }
        }
    };
    if r.unit != RangeUnit::Volt {
        return Err(format!("range {ix} ({r}) is not in volts"));
    }
    Ok((ix, r))
}

/// Checks the map's entries of board `index` against `dev` and builds its instruction lists.
fn plan<D: DaqDevice>(map: &ChannelMap, index: usize, dev: D) -> Result<Board<D>, HardwareError> {
    let spec = &map.boards[index];
    let who = who(spec);
    let info = dev.info();
    if info.board_name != spec.board_name || info.driver_name != spec.driver {
        return Err(HardwareError::Refused(format!(
            "{}: the board is `{}` under driver `{}`, the map expects `{}` under `{}` (board {})",
            spec.device, info.board_name, info.driver_name, spec.board_name, spec.driver, spec.name
        )));
    }
    let refuse = |field: String, msg: String| HardwareError::Refused(format!("{who}: {field}: {msg}"));
    // The subdevice at `at`, if it is of a kind `ok` accepts, and the channel's info.
    let channel = |field: &str, at: Location, want: &str, ok: &dyn Fn(SubdeviceKind) -> bool| {
        let n = info.subdevices.len();
        let s = info.subdevices.get(at.subdevice as usize).ok_or_else(|| {
            refuse(
                field.into(),
                format!("subdevice {} does not exist (the board has {n}: 0-{})", at.subdevice, n.saturating_sub(1)),
            )
        })?;
        if !ok(s.kind) {
            return Err(refuse(field.into(), format!("subdevice {} is {}, not {want}", at.subdevice, s.kind)));
        }
        let c = s.channels.get(at.channel as usize).ok_or_else(|| {
            refuse(
                field.into(),
                format!(
                    "channel {} of subdevice {} ({}) does not exist (it has {} channels: 0-{})",
                    at.channel,
                    at.subdevice,
                    s.kind,
                    s.channels.len(),
                    s.channels.len().saturating_sub(1)
                ),
            )
        })?;
        Ok((s, c))
    };
    let analog = |field: String, at: Location, range: RangeSpec, aref: Aref, want: &str, kind: SubdeviceKind| {
        let (s, c) = channel(&field, at, want, &|k| k == kind)?;
        let (ix, r) = resolve_range(range, &c.ranges)
            .map_err(|m| refuse(field.clone(), format!("subdevice {} channel {}: {m}", at.subdevice, at.channel)))?;
        if !s.accepts(aref) {
            return Err(refuse(
                field,
                format!(
                    "subdevice {} does not take aref {} (it takes {})",
                    at.subdevice,
                    aref.name(),
                    s.arefs().join(", ")
                ),
            ));
        }
        if c.maxdata == 0 {
            return Err(refuse(field, format!("subdevice {} channel {} has maxdata 0", at.subdevice, at.channel)));
        }
        Ok((ChanSpec { channel: at.channel, range: ix, aref }, r, c.maxdata))
    };
    let mine = |at: &Location| at.board == index;

    let (mut reads, mut sinks) = (Vec::new(), Vec::new());
    for e in map.analog_in.iter().filter(|e| mine(&e.at)) {
        let f = format!("inputs.{}", e.field.name());
        let (chan, range, maxdata) = analog(f, e.at, e.range, e.aref, "analog input", SubdeviceKind::AnalogIn)?;
        reads.push(Insn::Read { subdevice: e.at.subdevice, chan, value: 0 });
        sinks.push(Sink::Analog { field: e.field, range, maxdata });
    }
    // One INSN_BITS per digital subdevice, in the order the map first names them.
    let mut by_sub: Vec<(u32, Vec<(DigitalIn, u32)>)> = Vec::new();
    for e in map.digital_in.iter().filter(|e| mine(&e.at)) {
        channel(&format!("inputs.{}", e.field.name()), e.at, "digital input or I/O", &|k| k.has_digital_inputs())?;
        match by_sub.iter_mut().find(|(s, _)| *s == e.at.subdevice) {
            Some((_, v)) => v.push((e.field, e.at.channel)),
            None => by_sub.push((e.at.subdevice, vec![(e.field, e.at.channel)])),
        }
    }
    for (sub, lines) in by_sub {
        reads.push(Insn::Bits { subdevice: sub, mask: 0, bits: 0 });
        sinks.push(Sink::Lines(lines));
    }

    let (mut writes, mut sources) = (Vec::new(), Vec::new());
    for e in map.analog_out.iter().filter(|e| mine(&e.at)) {
        let f = format!("outputs.{}", e.field.name());
        let (chan, range, maxdata) = analog(f, e.at, e.range, e.aref, "analog output", SubdeviceKind::AnalogOut)?;
        writes.push(Insn::Write { subdevice: e.at.subdevice, chan, value: 0 });
        sources.push(Source::Analog { field: e.field, range, maxdata });
    }
    let mut by_sub: Vec<(u32, Vec<(DigitalOut, u32)>)> = Vec::new();
    for e in map.digital_out.iter().filter(|e| mine(&e.at)) {
        channel(&format!("outputs.{}", e.field.name()), e.at, "digital output or I/O", &|k| k.has_digital_outputs())?;
        match by_sub.iter_mut().find(|(s, _)| *s == e.at.subdevice) {
            Some((_, v)) => v.push((e.field, e.at.channel)),
            None => by_sub.push((e.at.subdevice, vec![(e.field, e.at.channel)])),
        }
    }
    for (sub, lines) in by_sub {
        let mask = lines.iter().fold(0u32, |m, (_, l)| m | 1 << l);
        writes.push(Insn::Bits { subdevice: sub, mask, bits: 0 });
        sources.push(Source::Lines(lines));
    }
    Ok(Board { spec: spec.clone(), dev, reads, sinks, writes, sources })
}
