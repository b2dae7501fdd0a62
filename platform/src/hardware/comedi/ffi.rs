//! libcomedi (Comedi 0.11, `comedilib.h` / `comedi.h`) by hand: no Rust crate binds it. Only
//! what the rig needs: open and close, the board's description, `comedi_dio_config` and
//! `comedi_do_insnlist`. Built with the `comedi` feature (needs `libcomedi-dev`); without it the
//! rest of the driver, with [`super::fake::FakeDevice`], builds and tests anywhere.
//!
//! Counts and volts are converted in [`super::device`] from the range tables read here, not by
//! `comedi_to_phys` / `comedi_from_phys` (see [`super::device::counts_to_volts`] for why); the
//! tests check that the two agree.
//!
//! The `#[repr(C)]` structs match comedi.h on the platforms Linux Comedi runs on; a test compiles
//! a small C program against the installed headers and compares sizes and offsets.

use super::device::{
    ChannelInfo, DaqDevice, DaqError, DeviceInfo, Direction, Insn, Range, RangeUnit, SubdeviceInfo, SubdeviceKind,
};
use std::ffi::{CStr, CString, c_char, c_double, c_int, c_uint};
use std::path::Path;

/// `lsampl_t` (comedi.h: `typedef unsigned int lsampl_t`).
pub type LsamplT = c_uint;

/// `comedi_t`, opaque.
#[repr(C)]
pub struct ComediT {
    _private: [u8; 0],
}

/// `comedi_range` (comedilib.h).
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct ComediRange {
    pub min: c_double,
    pub max: c_double,
    pub unit: c_uint,
}

/// `struct comedi_insn_struct` (comedi.h).
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct ComediInsn {
    pub insn: c_uint,
    pub n: c_uint,
    pub data: *mut LsamplT,
    pub subdev: c_uint,
    pub chanspec: c_uint,
    pub unused: [c_uint; 3],
}

/// `struct comedi_insnlist_struct` (comedi.h).
#[repr(C)]
#[derive(Debug)]
pub struct ComediInsnlist {
    pub n_insns: c_uint,
    pub insns: *mut ComediInsn,
}

/// comedi.h instruction codes.
pub const INSN_MASK_WRITE: c_uint = 0x0800_0000;
pub const INSN_MASK_READ: c_uint = 0x0400_0000;
pub const INSN_READ: c_uint = INSN_MASK_READ;
pub const INSN_WRITE: c_uint = 1 | INSN_MASK_WRITE;
pub const INSN_BITS: c_uint = 2 | INSN_MASK_READ | INSN_MASK_WRITE;
/// `COMEDI_INPUT` / `COMEDI_OUTPUT` (comedi.h `enum comedi_io_direction`).
pub const COMEDI_INPUT: c_uint = 0;
pub const COMEDI_OUTPUT: c_uint = 1;
/// `COMEDI_OOR_NUMBER` (comedilib.h `enum comedi_oor_behavior`).
pub const COMEDI_OOR_NUMBER: c_int = 0;

#[link(name = "comedi")]
unsafe extern "C" {
    pub fn comedi_open(filename: *const c_char) -> *mut ComediT;
    pub fn comedi_close(it: *mut ComediT) -> c_int;
    pub fn comedi_errno() -> c_int;
    pub fn comedi_strerror(errnum: c_int) -> *const c_char;
    pub fn comedi_get_board_name(it: *mut ComediT) -> *const c_char;
    pub fn comedi_get_driver_name(it: *mut ComediT) -> *const c_char;
    pub fn comedi_get_n_subdevices(it: *mut ComediT) -> c_int;
    pub fn comedi_get_subdevice_type(it: *mut ComediT, subdevice: c_uint) -> c_int;
    pub fn comedi_get_subdevice_flags(it: *mut ComediT, subdevice: c_uint) -> c_int;
    pub fn comedi_get_n_channels(it: *mut ComediT, subdevice: c_uint) -> c_int;
    pub fn comedi_get_maxdata(it: *mut ComediT, subdevice: c_uint, chan: c_uint) -> LsamplT;
    pub fn comedi_get_n_ranges(it: *mut ComediT, subdevice: c_uint, chan: c_uint) -> c_int;
    pub fn comedi_get_range(it: *mut ComediT, subdevice: c_uint, chan: c_uint, range: c_uint) -> *mut ComediRange;
    pub fn comedi_dio_config(it: *mut ComediT, subdevice: c_uint, chan: c_uint, dir: c_uint) -> c_int;
    pub fn comedi_do_insnlist(it: *mut ComediT, il: *mut ComediInsnlist) -> c_int;
    pub fn comedi_to_phys(data: LsamplT, rng: *mut ComediRange, maxdata: LsamplT) -> c_double;
    pub fn comedi_from_phys(data: c_double, rng: *mut ComediRange, maxdata: LsamplT) -> LsamplT;
    pub fn comedi_set_global_oor_behavior(behavior: c_int) -> c_int;
}

/// libcomedi's last error (`comedi_errno` and `comedi_strerror`).
pub fn last_error(call: &str) -> DaqError {
    // SAFETY: comedi_errno takes nothing and returns an int.
    let errno = unsafe { comedi_errno() };
    // SAFETY: comedi_strerror returns a pointer to a static string (or NULL), for any errno.
    let text = unsafe { cstr(comedi_strerror(errno)) };
    DaqError::new(errno, format!("{call}: {}", text.unwrap_or_else(|| "unknown error".into())))
}

/// The C string at `p`, or None for NULL.
///
/// # Safety
/// `p` is NULL or points to a NUL-terminated string that lives through the call.
unsafe fn cstr(p: *const c_char) -> Option<String> {
    if p.is_null() {
        None
    } else {
        // SAFETY: non-NULL and NUL-terminated by the caller's contract.
        Some(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
    }
}

/// A Comedi device file opened through libcomedi.
pub struct ComediDevice {
    it: *mut ComediT,
    info: DeviceInfo,
    /// Reused each tick so that the loop does not allocate: the C instructions and their data.
    insns: Vec<ComediInsn>,
    data: Vec<[LsamplT; 2]>,
}

// SAFETY: the handle is owned by this value alone and used through `&mut self`; libcomedi keeps
// no per-thread state for a handle, so it may move to the control loop's thread.
unsafe impl Send for ComediDevice {}

impl ComediDevice {
    /// Opens `path` (`comedi_open`) and reads the board's description.
    pub fn open(path: &Path) -> Result<ComediDevice, DaqError> {
        let c = CString::new(path.as_os_str().as_encoded_bytes())
            .map_err(|_| DaqError::new(libc::EINVAL, format!("{}: the path holds a NUL byte", path.display())))?;
        // SAFETY: `c` is a NUL-terminated path that outlives the call.
        let it = unsafe { comedi_open(c.as_ptr()) };
        if it.is_null() {
            return Err(last_error("comedi_open"));
        }
        let mut dev = ComediDevice {
            it,
            info: DeviceInfo { board_name: String::new(), driver_name: String::new(), subdevices: Vec::new() },
            insns: Vec::new(),
            data: Vec::new(),
        };
        // On an error `dev` is dropped, which closes the handle.
        dev.info = dev.describe()?;
        Ok(dev)
    }

    fn describe(&self) -> Result<DeviceInfo, DaqError> {
        let it = self.it;
        // SAFETY: `it` is an open handle; the names are the handle's own strings, copied here.
        let board_name =
            unsafe { cstr(comedi_get_board_name(it)) }.ok_or_else(|| last_error("comedi_get_board_name"))?;
        // SAFETY: as above.
        let driver_name =
            unsafe { cstr(comedi_get_driver_name(it)) }.ok_or_else(|| last_error("comedi_get_driver_name"))?;
        // SAFETY: `it` is an open handle.
        let n = unsafe { comedi_get_n_subdevices(it) };
        if n < 0 {
            return Err(last_error("comedi_get_n_subdevices"));
        }
        let mut subdevices = Vec::new();
        for sub in 0..n as c_uint {
            // SAFETY: `it` is open and `sub` < the subdevice count.
            let kind = SubdeviceKind::from_comedi(unsafe { comedi_get_subdevice_type(it, sub) });
            if kind == SubdeviceKind::Unused {
                subdevices.push(SubdeviceInfo::unused());
                continue;
            }
            // SAFETY: as above.
            let flags = unsafe { comedi_get_subdevice_flags(it, sub) };
            // SAFETY: as above.
            let n_chan = unsafe { comedi_get_n_channels(it, sub) };
            if flags < 0 || n_chan < 0 {
                return Err(last_error("comedi_get_subdevice_flags / comedi_get_n_channels"));
            }
            let mut channels = Vec::with_capacity(n_chan as usize);
            for chan in 0..n_chan as c_uint {
                // SAFETY: `it` is open, `sub` and `chan` are in range.
                let maxdata = unsafe { comedi_get_maxdata(it, sub, chan) };
                // SAFETY: as above.
                let n_ranges = unsafe { comedi_get_n_ranges(it, sub, chan) }.max(0);
                let mut ranges = Vec::with_capacity(n_ranges as usize);
                for r in 0..n_ranges as c_uint {
                    // SAFETY: as above, `r` < the range count; the result is NULL or points into
                    // the handle's range table, read here and not kept.
                    let p = unsafe { comedi_get_range(it, sub, chan, r) };
                    if !p.is_null() {
                        // SAFETY: non-NULL, a valid comedi_range owned by the handle.
                        let cr = unsafe { *p };
                        ranges.push(Range { min: cr.min, max: cr.max, unit: RangeUnit::from_comedi(cr.unit) });
                    }
                }
                channels.push(ChannelInfo { maxdata, ranges });
            }
            subdevices.push(SubdeviceInfo { kind, flags: flags as u32, channels });
        }
        Ok(DeviceInfo { board_name, driver_name, subdevices })
    }
}

impl Drop for ComediDevice {
    fn drop(&mut self) {
        // SAFETY: `it` is open (set once in `open`, never closed elsewhere) and not used after.
        unsafe {
            comedi_close(self.it);
        }
    }
}

impl DaqDevice for ComediDevice {
    fn info(&self) -> &DeviceInfo {
        &self.info
    }

    fn dio_config(&mut self, subdevice: u32, channel: u32, dir: Direction) -> Result<(), DaqError> {
        let d = match dir {
            Direction::Input => COMEDI_INPUT,
            Direction::Output => COMEDI_OUTPUT,
        };
        // SAFETY: `it` is open; Comedi checks the subdevice and channel itself.
        if unsafe { comedi_dio_config(self.it, subdevice, channel, d) } < 0 {
            return Err(last_error("comedi_dio_config"));
        }
        Ok(())
    }

    fn do_insnlist(&mut self, insns: &mut [Insn]) -> Result<(), DaqError> {
        // The data first, then the instructions pointing into it: `data` is not touched again
        // until the call returns, so the pointers stay valid.
        self.data.clear();
        for insn in insns.iter() {
            self.data.push(match *insn {
                Insn::Read { .. } => [0, 0],
                Insn::Write { value, .. } => [value, 0],
                Insn::Bits { mask, bits, .. } => [mask, bits],
            });
        }
        self.insns.clear();
        for (insn, d) in insns.iter().zip(self.data.iter_mut()) {
            let (code, n, subdev, chanspec) = match *insn {
                Insn::Read { subdevice, chan, .. } => (INSN_READ, 1, subdevice, chan.pack()),
                Insn::Write { subdevice, chan, .. } => (INSN_WRITE, 1, subdevice, chan.pack()),
                // Channel 0 of the chanspec: the mask's bit k is line k (subdevices of ≤ 32 lines).
                Insn::Bits { subdevice, .. } => (INSN_BITS, 2, subdevice, 0),
            };
            self.insns.push(ComediInsn { insn: code, n, data: d.as_mut_ptr(), subdev, chanspec, unused: [0; 3] });
        }
        let mut list = ComediInsnlist { n_insns: self.insns.len() as c_uint, insns: self.insns.as_mut_ptr() };
        // SAFETY: `it` is open; `list` points at `self.insns`, whose every `data` points at an
        // element of `self.data` with room for its `n` samples; neither vector changes until the
        // call returns.
        let ran = unsafe { comedi_do_insnlist(self.it, &mut list) };
        if ran < 0 {
            return Err(last_error("comedi_do_insnlist"));
        }
        if (ran as usize) < insns.len() {
            let e = last_error("comedi_do_insnlist");
            return Err(DaqError::new(e.errno, format!("{} ({ran} of {} instructions ran)", e.message, insns.len())));
        }
        for (insn, d) in insns.iter_mut().zip(self.data.iter()) {
            match insn {
                Insn::Read { value, .. } => *value = d[0],
                Insn::Bits { bits, .. } => *bits = d[1],
                Insn::Write { .. } => {}
            }
        }
        Ok(())
    }
}
