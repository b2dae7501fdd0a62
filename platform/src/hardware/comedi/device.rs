//! The layer below the driver logic: one Comedi device file as [`DaqDevice`], what it says about
//! itself ([`DeviceInfo`]) and the instructions of one tick ([`Insn`]).
//!
//! Two implementations: `ffi::ComediDevice` (libcomedi, behind the `comedi` feature) and
//! [`super::fake::FakeDevice`] (in memory, with the two boards' real layouts). The driver logic
//! in [`super::ComediBoards`] sees only this trait, so the tests run it end to end without boards.
//!
//! The types follow `comedi.h` / `comedilib.h` (Comedi 0.11): subdevice types
//! (`COMEDI_SUBD_*`), subdevice flags (`SDF_*`), analog references (`AREF_*`), ranges
//! (`comedi_range`: min, max, unit) and the chanspec packing of `CR_PACK`.

use std::fmt;

/// `COMEDI_SUBD_*` (comedi.h, `enum comedi_subdevice_type`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SubdeviceKind {
    Unused,
    AnalogIn,
    AnalogOut,
    DigitalIn,
    DigitalOut,
    DigitalIo,
    Counter,
    Timer,
    Memory,
    Calibration,
    Processor,
    Serial,
    Pwm,
    /// A type number this code does not know (a newer Comedi).
    Unknown(i32),
}

impl SubdeviceKind {
    /// From `comedi_get_subdevice_type`'s number.
    pub fn from_comedi(t: i32) -> SubdeviceKind {
        use SubdeviceKind::*;
        match t {
            0 => Unused,
            1 => AnalogIn,
            2 => AnalogOut,
            3 => DigitalIn,
            4 => DigitalOut,
            5 => DigitalIo,
            6 => Counter,
            7 => Timer,
            8 => Memory,
            9 => Calibration,
            10 => Processor,
            11 => Serial,
            12 => Pwm,
            n => Unknown(n),
        }
    }

    /// Can carry a digital input line (DI or DIO).
    pub fn has_digital_inputs(self) -> bool {
        matches!(self, SubdeviceKind::DigitalIn | SubdeviceKind::DigitalIo)
    }

    /// Can carry a digital output line (DO or DIO).
    pub fn has_digital_outputs(self) -> bool {
        matches!(self, SubdeviceKind::DigitalOut | SubdeviceKind::DigitalIo)
    }
}

impl fmt::Display for SubdeviceKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use SubdeviceKind::*;
        let s = match self {
            Unused => "unused",
            AnalogIn => "analog input",
            AnalogOut => "analog output",
            DigitalIn => "digital input",
            DigitalOut => "digital output",
            DigitalIo => "digital I/O",
            Counter => "counter",
            Timer => "timer",
            Memory => "memory",
            Calibration => "calibration",
            Processor => "processor",
            Serial => "serial",
            Pwm => "PWM",
            Unknown(n) => return write!(f, "type {n}"),
        };
        f.write_str(s)
    }
}

/// Subdevice flags (comedi.h `SDF_*`) this code reads.
pub const SDF_READABLE: u32 = 0x0001_0000;
pub const SDF_WRITABLE: u32 = 0x0002_0000;
pub const SDF_GROUND: u32 = 0x0010_0000;
pub const SDF_COMMON: u32 = 0x0020_0000;
pub const SDF_DIFF: u32 = 0x0040_0000;
pub const SDF_OTHER: u32 = 0x0080_0000;
/// The flags that declare which analog references a subdevice takes.
pub const SDF_AREFS: u32 = SDF_GROUND | SDF_COMMON | SDF_DIFF | SDF_OTHER;

/// An analog reference (comedi.h `AREF_*`): what an analog channel's voltage is measured
/// against. On the PCI-6023E: `ground` is RSE (referenced single-ended, to AI GND), `common` is
/// NRSE (to AI SENSE), `diff` pairs channel n with n + 8.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Aref {
    Ground,
    Common,
    Diff,
    Other,
}

impl Aref {
    /// `AREF_GROUND` … `AREF_OTHER`.
    pub fn comedi(self) -> u32 {
        match self {
            Aref::Ground => 0,
            Aref::Common => 1,
            Aref::Diff => 2,
            Aref::Other => 3,
        }
    }

    /// The `SDF_*` flag of a subdevice that accepts this reference.
    pub fn flag(self) -> u32 {
        match self {
            Aref::Ground => SDF_GROUND,
            Aref::Common => SDF_COMMON,
            Aref::Diff => SDF_DIFF,
            Aref::Other => SDF_OTHER,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Aref::Ground => "ground",
            Aref::Common => "common",
            Aref::Diff => "diff",
            Aref::Other => "other",
        }
    }

    pub const ALL: [Aref; 4] = [Aref::Ground, Aref::Common, Aref::Diff, Aref::Other];
}

/// A range's unit (comedi.h `UNIT_*`; `RF_EXTERNAL` marks a range scaled by an external
/// reference, whose volts are not known).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RangeUnit {
    Volt,
    MilliAmp,
    None,
    External,
    Other(u32),
}

impl RangeUnit {
    /// From `comedi_range.unit`.
    pub fn from_comedi(unit: u32) -> RangeUnit {
        const RF_EXTERNAL: u32 = 0x100;
        if unit & RF_EXTERNAL != 0 {
            return RangeUnit::External;
        }
        match unit & 0xff {
            0 => RangeUnit::Volt,
            1 => RangeUnit::MilliAmp,
            2 => RangeUnit::None,
            n => RangeUnit::Other(n),
        }
    }
}

/// One entry of a channel's range table: counts 0 … maxdata span `min` … `max`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    pub min: f64,
    pub max: f64,
    pub unit: RangeUnit,
}

impl Range {
    pub const fn volts(min: f64, max: f64) -> Range {
        Range { min, max, unit: RangeUnit::Volt }
    }

    /// `BIP_RANGE(v)` of the Comedi drivers: −v … +v volts.
    pub const fn bipolar(v: f64) -> Range {
        Range::volts(-v, v)
    }
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let unit = match self.unit {
            RangeUnit::Volt => " V",
            RangeUnit::MilliAmp => " mA",
            RangeUnit::External => " × ext",
            RangeUnit::None | RangeUnit::Other(_) => "",
        };
        if self.min == -self.max {
            write!(f, "±{}{unit}", self.max)
        } else {
            write!(f, "{} … {}{unit}", self.min, self.max)
        }
    }
}

/// What one channel converts: its full-scale count and its ranges (Comedi allows both to differ
/// per channel, so they are kept per channel).
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelInfo {
    pub maxdata: u32,
    pub ranges: Vec<Range>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct SubdeviceInfo {
    pub kind: SubdeviceKind,
    /// `SDF_*` bits (`comedi_get_subdevice_flags`).
    pub flags: u32,
    pub channels: Vec<ChannelInfo>,
}

impl SubdeviceInfo {
    /// `n` channels alike.
    pub fn uniform(kind: SubdeviceKind, flags: u32, n: usize, maxdata: u32, ranges: &[Range]) -> SubdeviceInfo {
        SubdeviceInfo { kind, flags, channels: vec![ChannelInfo { maxdata, ranges: ranges.to_vec() }; n] }
    }

    pub fn unused() -> SubdeviceInfo {
        SubdeviceInfo { kind: SubdeviceKind::Unused, flags: 0, channels: Vec::new() }
    }

    /// Whether the subdevice takes `aref`. A subdevice that declares no reference at all (the
    /// PCI-6703's outputs under `ni_670x`) takes any: Comedi does not check it.
    pub fn accepts(&self, aref: Aref) -> bool {
        self.flags & SDF_AREFS == 0 || self.flags & aref.flag() != 0
    }

    /// The references it declares, for messages.
    pub fn arefs(&self) -> Vec<&'static str> {
        Aref::ALL.iter().filter(|a| self.flags & a.flag() != 0).map(|a| a.name()).collect()
    }
}

/// What a device file says about its board when opened: the answers of
/// `comedi_get_board_name`, `comedi_get_driver_name`, and per subdevice
/// `comedi_get_subdevice_type`, `_flags`, `_n_channels`, `comedi_get_maxdata`,
/// `comedi_get_n_ranges` / `comedi_get_range`.
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceInfo {
    pub board_name: String,
    pub driver_name: String,
    pub subdevices: Vec<SubdeviceInfo>,
}

/// A channel, its range index and its reference, as `CR_PACK` packs them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChanSpec {
    pub channel: u32,
    pub range: u32,
    pub aref: Aref,
}

impl ChanSpec {
    /// `CR_PACK(chan, rng, aref)` (comedi.h).
    pub fn pack(self) -> u32 {
        ((self.aref.comedi() & 0x3) << 24) | ((self.range & 0xff) << 16) | (self.channel & 0xffff)
    }
}

/// One instruction of a tick's list (`comedi_insn`). The device fills in what it reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Insn {
    /// `INSN_READ`, one sample: `value` becomes the channel's raw counts.
    Read { subdevice: u32, chan: ChanSpec, value: u32 },
    /// `INSN_WRITE`, one sample of raw counts.
    Write { subdevice: u32, chan: ChanSpec, value: u32 },
    /// `INSN_BITS` on a digital subdevice of at most 32 lines: the lines set in `mask` take their
    /// level from `bits`, then `bits` becomes the level of every line (`mask` 0 only reads).
    Bits { subdevice: u32, mask: u32, bits: u32 },
}

/// A digital line's direction (`COMEDI_INPUT` / `COMEDI_OUTPUT`, for `comedi_dio_config`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    Input,
    Output,
}

/// A failed call on a device: Comedi's error number (`comedi_errno`, mostly a system errno)
/// and its text.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DaqError {
    pub errno: i32,
    pub message: String,
}

impl DaqError {
    pub fn new(errno: i32, message: impl Into<String>) -> DaqError {
        DaqError { errno, message: message.into() }
    }

    /// The device went away (the board was detached, its driver unloaded, the file closed): the
    /// same file will not work again without reopening.
    pub fn is_gone(&self) -> bool {
        matches!(self.errno, libc::ENODEV | libc::ENXIO | libc::EBADF | libc::ESHUTDOWN)
    }

    /// Another process holds the subdevice (`comedi_lock`) or the call would block.
    pub fn is_busy(&self) -> bool {
        matches!(self.errno, libc::EBUSY | libc::EAGAIN)
    }
}

impl fmt::Display for DaqError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} (errno {})", self.message, self.errno)
    }
}

impl std::error::Error for DaqError {}

/// One opened Comedi device file.
pub trait DaqDevice {
    /// What the board said about itself when it was opened.
    fn info(&self) -> &DeviceInfo;
    /// Sets a digital line's direction (`comedi_dio_config`).
    fn dio_config(&mut self, subdevice: u32, channel: u32, dir: Direction) -> Result<(), DaqError>;
    /// Runs `insns` in order in one call (`comedi_do_insnlist`, one system call per tick), filling
    /// in what they read. An error means not every instruction ran.
    fn do_insnlist(&mut self, insns: &mut [Insn]) -> Result<(), DaqError>;
}

/// Counts to volts through a range: `min + (max − min)·counts/maxdata`, the linear mapping of
/// `comedi_to_phys` (comedilib `range.c`). Done here rather than through libcomedi so that the
/// fake and the real boards convert alike, and without `comedi_to_phys`'s NaN at 0 and maxdata
/// (its default out-of-range behaviour): a railed sensor reads its rail, which the flight
/// software's limit checks can see, rather than a NaN.
pub fn counts_to_volts(counts: u32, range: &Range, maxdata: u32) -> f64 {
    if maxdata == 0 {
        return range.min;
    }
    range.min + (range.max - range.min) * f64::from(counts) / f64::from(maxdata)
}

/// Volts to counts, the inverse of [`counts_to_volts`] rounded to the nearest count (as
/// `comedi_from_phys`'s `floor(s + 0.5)`), clamped to the range; NaN is taken as 0 V (then
/// clamped, for a range that excludes 0). On a bipolar range 0 V lands on the mid code
/// (maxdata + 1)/2, which NI's offset-binary DACs output as 0 V.
pub fn volts_to_counts(volts: f64, range: &Range, maxdata: u32) -> u32 {
    let v = if volts.is_nan() { 0.0 } else { volts };
    let v = v.clamp(range.min.min(range.max), range.max.max(range.min));
    let span = range.max - range.min;
    if span == 0.0 || !span.is_finite() {
        return 0;
    }
    let s = ((v - range.min) / span * f64::from(maxdata)).round();
    // In 0 ..= maxdata after the clamp; the casts saturate anyway.
    s.clamp(0.0, f64::from(maxdata)) as u32
}
