//! A Comedi device in memory: [`FakeDevice`] answers [`DaqDevice`] as the two boards do, with
//! their real subdevice layouts and range tables, so [`super::ComediBoards`] is tested end to end
//! without boards. It is a fake *below* the driver logic (the layer libcomedi is on the rig), not
//! a mock above it: the driver's channel checks, instruction lists and conversions all run.
//!
//! Layouts, from the Linux drivers (drivers/comedi/drivers/):
//! - PCI-6023E (`ni_pcimio`, `ni_mio_common.c` `ni_E_init`): 14 subdevices. 0 analog input:
//!   16 channels, maxdata 0xfff, `range_ni_E_ai_bipolar4` (±10, ±5, ±0.5, ±0.05 V), references
//!   ground/common/diff/other; 1 analog output: unused (the 6023E has none); 2 digital I/O:
//!   8 lines; 3 (8255) and 4 unused; 5 calibration; 6 EEPROM (512 bytes); 7 PFI: 10 lines;
//!   8 unused; 9 serial; 10 RTSI: 8 lines; 11-12 counters: 3 channels, 24-bit; 13 frequency
//!   output. Only 0-2 matter to the rig; the calibration subdevice's channel count (set by the
//!   caldac probe) is approximate.
//! - PCI-6703 (`ni_670x`): 2 subdevices. 0 analog output: 16 channels, maxdata 0xffff,
//!   `range_bipolar10`, no reference flags; 1 digital I/O: 8 lines.
//!
//! Instruction checks follow the Comedi core's (`comedi_fops.c`): a subdevice or channel out of
//! range, a range index out of the table or a sample above maxdata is `EINVAL`; an unused
//! subdevice is `EIO`; the list stops at the first failing instruction.

use super::device::{
    DaqDevice, DaqError, DeviceInfo, Direction, Insn, Range, SDF_COMMON, SDF_DIFF, SDF_GROUND, SDF_OTHER, SDF_READABLE,
    SDF_WRITABLE, SubdeviceInfo, SubdeviceKind,
};

/// `range_ni_E_ai_bipolar4` (ni_mio_common.c), the PCI-6023E's input ranges.
pub const PCI_6023E_AI_RANGES: [Range; 4] =
    [Range::bipolar(10.0), Range::bipolar(5.0), Range::bipolar(0.5), Range::bipolar(0.05)];
/// `range_bipolar10`, the PCI-6703's one output range.
pub const PCI_6703_AO_RANGES: [Range; 1] = [Range::bipolar(10.0)];
/// `range_digital` (`UNI_RANGE(1)`), every digital line's.
const DIGITAL: [Range; 1] = [Range::volts(0.0, 1.0)];

/// What one subdevice holds.
#[derive(Debug, Clone, Default)]
struct State {
    /// Per channel: the counts an input returns, or the last counts an output was given.
    samples: Vec<u32>,
    /// Digital: the output latch, which lines drive (1 = output), and the levels outside
    /// drives on the input lines.
    latch: u32,
    outputs: u32,
    pins: u32,
}

/// A fake Comedi device (see the module documentation).
#[derive(Debug, Clone)]
pub struct FakeDevice {
    info: DeviceInfo,
    state: Vec<State>,
    insnlist_calls: usize,
    insns_run: usize,
    fail: Option<DaqError>,
    /// (subdevice, line, level): each time a line turned to output, the level it started driving.
    driven: Vec<(u32, u32, bool)>,
}

impl FakeDevice {
    /// A device answering `info`, every sample 0 and every line an input at level 0.
    pub fn new(info: DeviceInfo) -> FakeDevice {
        let state =
            info.subdevices.iter().map(|s| State { samples: vec![0; s.channels.len()], ..State::default() }).collect();
        FakeDevice { info, state, insnlist_calls: 0, insns_run: 0, fail: None, driven: Vec::new() }
    }

    /// A PCI-6023E under `ni_pcimio`.
    pub fn pci_6023e() -> FakeDevice {
        use SubdeviceKind::*;
        let internal = 0x8000; // SDF_INTERNAL
        let subdevices = vec![
            SubdeviceInfo::uniform(
                AnalogIn,
                SDF_READABLE | SDF_DIFF | SDF_GROUND | SDF_COMMON | SDF_OTHER,
                16,
                0xfff,
                &PCI_6023E_AI_RANGES,
            ),
            SubdeviceInfo::unused(),
            SubdeviceInfo::uniform(DigitalIo, SDF_READABLE | SDF_WRITABLE, 8, 1, &DIGITAL),
            SubdeviceInfo::unused(),
            SubdeviceInfo::unused(),
            SubdeviceInfo::uniform(Calibration, internal | SDF_WRITABLE, 16, 0xff, &[]),
            SubdeviceInfo::uniform(Memory, SDF_READABLE | internal, 512, 0xff, &[]),
            SubdeviceInfo::uniform(DigitalIo, internal, 10, 1, &DIGITAL),
            SubdeviceInfo::unused(),
            SubdeviceInfo::uniform(Serial, SDF_READABLE | SDF_WRITABLE | internal, 1, 0xff, &[]),
            SubdeviceInfo::uniform(DigitalIo, SDF_READABLE | SDF_WRITABLE | internal, 8, 1, &DIGITAL),
            SubdeviceInfo::uniform(Counter, SDF_READABLE | SDF_WRITABLE, 3, 0x00ff_ffff, &[]),
            SubdeviceInfo::uniform(Counter, SDF_READABLE | SDF_WRITABLE, 3, 0x00ff_ffff, &[]),
            SubdeviceInfo::uniform(Counter, SDF_READABLE | SDF_WRITABLE, 1, 0xf, &[]),
        ];
        FakeDevice::new(DeviceInfo { board_name: "pci-6023e".into(), driver_name: "ni_pcimio".into(), subdevices })
    }

    /// A PCI-6703 under `ni_670x`.
    pub fn pci_6703() -> FakeDevice {
        let subdevices = vec![
            SubdeviceInfo::uniform(SubdeviceKind::AnalogOut, SDF_WRITABLE, 16, 0xffff, &PCI_6703_AO_RANGES),
            SubdeviceInfo::uniform(SubdeviceKind::DigitalIo, SDF_READABLE | SDF_WRITABLE, 8, 1, &DIGITAL),
        ];
        FakeDevice::new(DeviceInfo { board_name: "PCI-6703".into(), driver_name: "ni_670x".into(), subdevices })
    }

    /// The same device answering another board name (a card in the wrong slot).
    pub fn renamed(mut self, board_name: &str) -> FakeDevice {
        self.info.board_name = board_name.into();
        self
    }

    /// The counts an analog input channel returns from now on; false if there is no such
    /// channel.
    pub fn set_counts(&mut self, subdevice: u32, channel: u32, counts: u32) -> bool {
        match self.sample_mut(subdevice, channel) {
            Some(s) => {
                *s = counts;
                true
            }
            None => false,
        }
    }

    /// The counts last written to (or set on) a channel.
    pub fn counts(&self, subdevice: u32, channel: u32) -> Option<u32> {
        self.state.get(subdevice as usize)?.samples.get(channel as usize).copied()
    }

    /// The levels outside drives on a digital subdevice's input lines.
    pub fn set_pins(&mut self, subdevice: u32, pins: u32) {
        if let Some(s) = self.state.get_mut(subdevice as usize) {
            s.pins = pins;
        }
    }

    /// Every line's level on a digital subdevice: the latch on output lines, the pins on inputs.
    pub fn lines(&self, subdevice: u32) -> Option<u32> {
        self.state.get(subdevice as usize).map(|s| (s.latch & s.outputs) | (s.pins & !s.outputs))
    }

    /// Which lines of a digital subdevice are outputs.
    pub fn output_lines(&self, subdevice: u32) -> Option<u32> {
        self.state.get(subdevice as usize).map(|s| s.outputs)
    }

    /// Calls of [`DaqDevice::do_insnlist`] so far (one per tick per list is the point).
    pub fn insnlist_calls(&self) -> usize {
        self.insnlist_calls
    }

    /// Instructions run so far.
    pub fn insns_run(&self) -> usize {
        self.insns_run
    }

    /// Every call fails with `errno` from now on (None: works again).
    pub fn fail_with(&mut self, errno: Option<i32>) {
        self.fail = errno.map(|e| {
            // The system's text for it, as comedi_strerror gives, without Rust's " (os error N)".
            let text = std::io::Error::from_raw_os_error(e).to_string();
            let text = text.split(" (os error").next().unwrap_or_default().to_string();
            DaqError::new(e, text)
        });
    }

    /// Each time a line turned to output: (subdevice, line, the level it started driving).
    pub fn driven(&self) -> &[(u32, u32, bool)] {
        &self.driven
    }

    fn sample_mut(&mut self, subdevice: u32, channel: u32) -> Option<&mut u32> {
        self.state.get_mut(subdevice as usize)?.samples.get_mut(channel as usize)
    }

    fn einval(what: String) -> DaqError {
        DaqError::new(libc::EINVAL, format!("Invalid argument ({what})"))
    }

    /// The subdevice, if usable for `kind`s of access.
    fn subdevice(&self, subdevice: u32, ok: impl Fn(SubdeviceKind) -> bool) -> Result<&SubdeviceInfo, DaqError> {
        let s = self
            .info
            .subdevices
            .get(subdevice as usize)
            .ok_or_else(|| Self::einval(format!("no subdevice {subdevice}")))?;
        if s.kind == SubdeviceKind::Unused {
            return Err(DaqError::new(libc::EIO, format!("Input/output error (subdevice {subdevice} is unused)")));
        }
        if !ok(s.kind) {
            return Err(Self::einval(format!("subdevice {subdevice} is {}", s.kind)));
        }
        Ok(s)
    }

    fn check_chan(s: &SubdeviceInfo, subdevice: u32, channel: u32, range: u32) -> Result<u32, DaqError> {
        let c = s
            .channels
            .get(channel as usize)
            .ok_or_else(|| Self::einval(format!("subdevice {subdevice} has no channel {channel}")))?;
        if !c.ranges.is_empty() && range as usize >= c.ranges.len() {
            return Err(Self::einval(format!("channel {channel} has no range {range}")));
        }
        Ok(c.maxdata)
    }

    fn run(&mut self, insn: &mut Insn) -> Result<(), DaqError> {
        match insn {
            Insn::Read { subdevice, chan, value } => {
                let s = self.subdevice(*subdevice, |_| true)?;
                Self::check_chan(s, *subdevice, chan.channel, chan.range)?;
                if s.kind.has_digital_inputs() || s.kind.has_digital_outputs() {
                    let lines = self.lines(*subdevice).unwrap_or(0);
                    *value = (lines >> chan.channel) & 1;
                } else {
                    *value = self.counts(*subdevice, chan.channel).unwrap_or(0);
                }
            }
            Insn::Write { subdevice, chan, value } => {
                let s = self.subdevice(*subdevice, |_| true)?;
                let maxdata = Self::check_chan(s, *subdevice, chan.channel, chan.range)?;
                if *value > maxdata {
                    return Err(Self::einval(format!("{value} above maxdata {maxdata}")));
                }
                if s.kind.has_digital_outputs() {
                    let st = &mut self.state[*subdevice as usize];
                    st.latch = (st.latch & !(1 << chan.channel)) | ((*value & 1) << chan.channel);
                } else if let Some(x) = self.sample_mut(*subdevice, chan.channel) {
                    *x = *value;
                }
            }
            Insn::Bits { subdevice, mask, bits } => {
                let s = self.subdevice(*subdevice, |k| k.has_digital_inputs() || k.has_digital_outputs())?;
                let n = s.channels.len().min(32) as u32;
                let valid = if n == 32 { u32::MAX } else { (1 << n) - 1 };
                let st = &mut self.state[*subdevice as usize];
                st.latch = (st.latch & !(*mask & valid)) | (*bits & *mask & valid);
                *bits = ((st.latch & st.outputs) | (st.pins & !st.outputs)) & valid;
            }
        }
        Ok(())
    }
}

impl DaqDevice for FakeDevice {
    fn info(&self) -> &DeviceInfo {
        &self.info
    }

    fn dio_config(&mut self, subdevice: u32, channel: u32, dir: Direction) -> Result<(), DaqError> {
        if let Some(e) = &self.fail {
            return Err(e.clone());
        }
        let s = self.subdevice(subdevice, |k| k == SubdeviceKind::DigitalIo)?;
        if channel as usize >= s.channels.len() || channel >= 32 {
            return Err(Self::einval(format!("subdevice {subdevice} has no line {channel}")));
        }
        let st = &mut self.state[subdevice as usize];
        let bit = 1 << channel;
        match dir {
            Direction::Output => {
                if st.outputs & bit == 0 {
                    self.driven.push((subdevice, channel, st.latch & bit != 0));
                }
                st.outputs |= bit;
            }
            Direction::Input => st.outputs &= !bit,
        }
        Ok(())
    }

    fn do_insnlist(&mut self, insns: &mut [Insn]) -> Result<(), DaqError> {
        self.insnlist_calls += 1;
        if let Some(e) = &self.fail {
            return Err(e.clone());
        }
        for insn in insns.iter_mut() {
            self.run(insn)?;
            self.insns_run += 1;
        }
        Ok(())
    }
}
