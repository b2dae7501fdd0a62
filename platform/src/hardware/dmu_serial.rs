//! The DMU on a real serial port: the Crossbow DMU-AHRS's RS-232 line read by a thread of its
//! own, its packets found with [`DmuFramer`], the newest one handed to the 200 Hz control loop
//! without blocking it.
//!
//! # The unit's commands (Crossbow AHRS400/DMU-AHRS User's Manual, doc 7430-0004-01, Appendix D)
//!
//! Commands are single ASCII bytes. The driver sends `a` (angle mode; the unit answers `A`) and
//! then `C` (continuous mode: packets stream with no answer until a `G`). The unit powers up in
//! voltage mode, polled (`R`, reset, answers `H` and goes back to that mode), so `a`, `C` are sent
//! on every open, on every reopen, and again when the line has been silent for `stale_after_s`
//! (the unit may have restarted). The answer `A` is not waited for: it is one byte in the stream
//! that the framer drops, and the packets themselves show the mode took. The line is the unit's
//! default, 38400 baud 8N1, set in `assets/dmu_serial.toml`.
//!
//! # Why a thread
//!
//! The unit streams packets at its own rate, not the control loop's; a read must wait for bytes.
//! The thread (`dmu-serial`) reads with a short timeout, feeds a [`DmuFramer`] (which finds a
//! packet by its header *and* its checksum: §3.6 warns that `0xFF` occurs inside the data too),
//! and publishes the newest packet and the counters under a mutex that is held only to copy them
//! (never across I/O). The control loop's [`SerialDmu::poll`] copies them out: a lock of a few
//! nanoseconds, never a wait for the line.
//!
//! # Unplugged and stale
//!
//! A read that fails for good (end of file, `EIO`, a hang-up: a USB adapter pulled out) closes the
//! port and marks the DMU unplugged; the thread then tries to open the same path every
//! `reopen_interval_s` (a missing path is normal there) and counts the reopens. No packet for
//! `stale_after_s` with the port open (the cable off the unit, the unit restarted) makes the
//! sample say not connected too. In both cases [`SerialDmu::poll`] repeats the last packet: the
//! flight software sees its timer word unchanged and counts the tick stale.

#[cfg(test)]
pub(crate) mod emulator;
#[cfg(test)]
mod tests;

use super::HardwareError;
use super::dmu::{DMU_FRAME_LEN, DmuFramer, FrameGap, dmu_timer, frame_gap};
use crate::config::{self, ConfigError, check, invalid};
use serde::{Deserialize, Serialize};
use serialport::{DataBits, FlowControl, Parity, StopBits, TTYPort};
use shared::telemetry::RigHealth;
use std::io::{ErrorKind, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Appendix D: `a`, angle mode (the unit answers `A`).
pub const CMD_ANGLE_MODE: u8 = b'a';
/// Appendix D: `C`, continuous mode (packets stream, no answer; `G` stops them).
pub const CMD_CONTINUOUS: u8 = b'C';
/// What the driver sends on every (re)open: angle mode, then continuous.
const START_COMMANDS: [u8; 2] = [CMD_ANGLE_MODE, CMD_CONTINUOUS];
/// The timer word's tick (manual Table 4: 0.79 µs; the rig file's `[sensors.dmu] timer_tick_us`
/// is the same figure for the decoder). Lost packets are counted with it.
const TIMER_TICK_S: f64 = 0.79e-6;
/// The timer word wraps after 2^16 ticks (51.8 ms): a longer silence cannot be measured with it.
const TIMER_SPAN_S: f64 = 65536.0 * TIMER_TICK_S;
/// Bits a byte takes on an 8N1 line (start, 8 data, stop).
const BITS_PER_BYTE: f64 = 10.0;
/// How long one read waits for bytes: the thread sees its stop flag, and the silence, this often.
/// chosen: 20 ms, 4 control ticks; a read returns as soon as bytes come, so it adds no latency.
const READ_TIMEOUT: Duration = Duration::from_millis(20);
/// Bytes read at once (about 8 packets).
const READ_CHUNK: usize = 256;
/// Longest `reopen_interval_s` and `stale_after_s` [s]. chosen: an hour; longer is a typo, and
/// keeps the deadlines far from `Instant`'s range.
const MAX_WAIT_S: f64 = 3600.0;

/// `[dmu_serial]` of `assets/dmu_serial.toml`: where the DMU is and how it talks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SerialDmuConfig {
    /// The serial device (e.g. `/dev/ttyUSB0`, a `/dev/serial/by-id/…` link).
    pub port: PathBuf,
    /// Line speed [bit/s] (manual: 38400 by default, 8N1).
    pub baud: u32,
    /// The unit's packet period in continuous angle mode [s], for counting lost packets.
    pub frame_period_s: f64,
    /// After the port went away, try to open it again this often [s].
    pub reopen_interval_s: f64,
    /// No packet for this long [s]: the DMU is stale (not connected), and `a`, `C` are re-sent.
    pub stale_after_s: f64,
}

impl SerialDmuConfig {
    pub const DEFAULT_TOML: &'static str = include_str!("../../../assets/dmu_serial.toml");

    pub fn load(path: &Path) -> Result<SerialDmuConfig, ConfigError> {
        config::load_toml(path, Self::parse)
    }

    pub fn parse(text: &str) -> Result<SerialDmuConfig, ConfigError> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct File {
            dmu_serial: SerialDmuConfig,
        }
        let f: File = config::parse_toml(text)?;
        f.dmu_serial.validate()?;
        Ok(f.dmu_serial)
    }

    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.port.as_os_str().is_empty() {
            return Err(invalid!("dmu_serial.port must name the DMU's serial device, got an empty path"));
        }
        if !(1..=4_000_000).contains(&self.baud) {
            return Err(invalid!("dmu_serial.baud must be 1–4000000 bit/s, got {}", self.baud));
        }
        check::all_positive(&[
            ("dmu_serial.frame_period_s", self.frame_period_s),
            ("dmu_serial.reopen_interval_s", self.reopen_interval_s),
            ("dmu_serial.stale_after_s", self.stale_after_s),
        ])?;
        for (key, x) in
            [("dmu_serial.reopen_interval_s", self.reopen_interval_s), ("dmu_serial.stale_after_s", self.stale_after_s)]
        {
            if x > MAX_WAIT_S {
                return Err(invalid!("{key} must be at most {MAX_WAIT_S} s, got {x}"));
            }
        }
        let line_s = DMU_FRAME_LEN as f64 * BITS_PER_BYTE / f64::from(self.baud);
        if self.frame_period_s < line_s {
            return Err(invalid!(
                "dmu_serial.frame_period_s ({} s) is shorter than one {DMU_FRAME_LEN}-byte packet takes on the \
                 line at dmu_serial.baud = {} ({line_s:.6} s)",
                self.frame_period_s,
                self.baud
            ));
        }
        if self.frame_period_s >= TIMER_SPAN_S {
            return Err(invalid!(
                "dmu_serial.frame_period_s must be shorter than the timer word's span, 65536 × 0.79 µs = \
                 {TIMER_SPAN_S:.4} s (lost packets are counted from it), got {}",
                self.frame_period_s
            ));
        }
        if self.stale_after_s <= 2.0 * self.frame_period_s {
            return Err(invalid!(
                "dmu_serial.stale_after_s ({} s) must be longer than two packet periods \
                 (dmu_serial.frame_period_s = {} s)",
                self.stale_after_s,
                self.frame_period_s
            ));
        }
        Ok(())
    }
}

/// What the control loop gets each tick from [`SerialDmu::poll`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DmuSample {
    /// The newest packet; the same one again when nothing new came (its timer word unchanged).
    /// All zeros before the first packet (header `0x00`: the calibration counts it bad).
    pub frame: [u8; DMU_FRAME_LEN],
    /// A packet arrived since the previous `poll`.
    pub fresh: bool,
    /// Time since `frame` arrived [s] (since `open` while none has).
    pub age_s: f64,
    /// The port is open and a packet came since it was (re)opened, within `stale_after_s`.
    pub connected: bool,
}

/// What the driver counted since `open`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct SerialDmuCounts {
    /// Packets found (header and checksum right).
    pub frames: u64,
    /// Times the framer lost the packet boundary and found it again.
    pub resyncs: u64,
    /// Headers whose checksum failed (often a `0xFF` inside data, §3.6).
    pub bad_checksums: u64,
    /// Bytes that started no packet.
    pub bytes_dropped: u64,
    /// Packets the timer word says were sent and never arrived (counted only across gaps shorter
    /// than the timer's 51.8 ms span; a longer silence shows as `age_s` instead).
    pub lost_frames: u64,
    /// Times the port was opened again after it went away.
    pub reopens: u64,
    /// Times `a`, `C` were re-sent because the line was silent for `stale_after_s`.
    pub rearms: u64,
    /// As [`DmuSample::connected`].
    pub connected: bool,
}

/// The DMU on a serial port; see the module doc. Dropping it stops the read thread and closes
/// the port.
pub struct SerialDmu {
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
    port: PathBuf,
    stale_after: Duration,
    opened_at: Instant,
    /// The packet sequence number the last `poll` saw.
    polled_seq: u64,
}

/// What the read thread publishes.
#[derive(Debug)]
struct Published {
    frame: [u8; DMU_FRAME_LEN],
    /// Packets published; `poll` compares it with the last one it saw.
    seq: u64,
    /// When the newest packet arrived.
    at: Option<Instant>,
    port_open: bool,
    /// A packet came since the port was last (re)opened.
    packet_since_open: bool,
    counts: SerialDmuCounts,
    /// Why the port is not open (names the path), or the last reopen's failure.
    last_error: Option<String>,
}

#[derive(Debug)]
struct Shared {
    state: Mutex<Published>,
    stop: AtomicBool,
}

impl Shared {
    /// The published state; a panic elsewhere cannot leave it half-written (only copies are
    /// made under the lock), so a poisoned lock is taken as it is.
    fn lock(&self) -> MutexGuard<'_, Published> {
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// Why a port could not be opened: `missing` when the path does not exist (or the device went
/// away), which the driver treats as "not plugged in".
struct PortError {
    missing: bool,
    message: String,
}

impl From<PortError> for HardwareError {
    fn from(e: PortError) -> HardwareError {
        if e.missing { HardwareError::Lost(e.message) } else { HardwareError::Refused(e.message) }
    }
}

/// Opens the port 8N1 with the read timeout and sends `a`, `C`.
fn open_and_start(cfg: &SerialDmuConfig) -> Result<TTYPort, PortError> {
    let shown = cfg.port.display();
    let path = cfg.port.to_str().ok_or_else(|| PortError {
        missing: false,
        message: format!("DMU serial port {shown}: the path is not UTF-8"),
    })?;
    let mut port = serialport::new(path, cfg.baud)
        .data_bits(DataBits::Eight)
        .parity(Parity::None)
        .stop_bits(StopBits::One)
        .flow_control(FlowControl::None)
        .timeout(READ_TIMEOUT)
        .open_native()
        .map_err(|e| {
            let missing = matches!(e.kind, serialport::ErrorKind::Io(ErrorKind::NotFound));
            let hint = match e.kind {
                serialport::ErrorKind::Io(ErrorKind::NotFound) => " (not plugged in?)",
                serialport::ErrorKind::Io(ErrorKind::PermissionDenied) => " (is the user in group dialout?)",
                serialport::ErrorKind::NoDevice => " (in use by another process?)",
                _ => "",
            };
            PortError {
                missing,
                message: format!("DMU serial port {shown}: cannot open at {} baud: {e}{hint}", cfg.baud),
            }
        })?;
    port.write_all(&START_COMMANDS).map_err(|e| PortError {
        missing: true,
        message: format!("DMU serial port {shown}: cannot send the start commands `a`, `C`: {e}"),
    })?;
    Ok(port)
}

impl SerialDmu {
    /// Opens the port, starts continuous angle mode (`a`, `C`) and the `dmu-serial` thread. A
    /// missing port is [`HardwareError::Lost`] (it may be plugged in later), one that cannot be
    /// used (permissions, in use, not a tty) [`HardwareError::Refused`]; both name the path.
    pub fn open(cfg: &SerialDmuConfig) -> Result<SerialDmu, HardwareError> {
        cfg.validate().map_err(|e| HardwareError::Refused(format!("DMU serial port {}: {e}", cfg.port.display())))?;
        let port = open_and_start(cfg)?;
        let now = Instant::now();
        let shared = Arc::new(Shared {
            state: Mutex::new(Published {
                frame: [0; DMU_FRAME_LEN],
                seq: 0,
                at: None,
                port_open: true,
                packet_since_open: false,
                counts: SerialDmuCounts::default(),
                last_error: None,
            }),
            stop: AtomicBool::new(false),
        });
        let reader = Reader {
            cfg: cfg.clone(),
            shared: Arc::clone(&shared),
            port: Some(port),
            framer: DmuFramer::new(),
            counts: SerialDmuCounts::default(),
            prev: None,
            period_ticks: cfg.frame_period_s / TIMER_TICK_S,
            quiet_since: now,
            next_reopen: now,
        };
        let thread =
            std::thread::Builder::new().name("dmu-serial".into()).spawn(move || reader.run()).map_err(|e| {
                HardwareError::Refused(format!(
                    "DMU serial port {}: cannot start the dmu-serial thread: {e}",
                    cfg.port.display()
                ))
            })?;
        Ok(SerialDmu {
            shared,
            thread: Some(thread),
            port: cfg.port.clone(),
            stale_after: Duration::from_secs_f64(cfg.stale_after_s),
            opened_at: now,
            polled_seq: 0,
        })
    }

    /// This tick's DMU sample; never waits for the line (see [`DmuSample`]).
    pub fn poll(&mut self) -> DmuSample {
        let (frame, seq, at, live) = {
            let s = self.shared.lock();
            (s.frame, s.seq, s.at, s.port_open && s.packet_since_open)
        };
        let now = Instant::now();
        let fresh = seq != self.polled_seq;
        self.polled_seq = seq;
        let age = now.saturating_duration_since(at.unwrap_or(self.opened_at));
        DmuSample { frame, fresh, age_s: age.as_secs_f64(), connected: live && age < self.stale_after }
    }

    /// What the driver counted since `open`.
    pub fn counts(&self) -> SerialDmuCounts {
        let (mut c, at, live) = {
            let s = self.shared.lock();
            (s.counts, s.at, s.port_open && s.packet_since_open)
        };
        c.connected = live && at.is_some_and(|a| a.elapsed() < self.stale_after);
        c
    }

    /// Sets the rig health's serial-DMU counters.
    pub fn fill_health(&self, h: &mut RigHealth) {
        let c = self.counts();
        h.dmu_resyncs = c.resyncs;
        h.dmu_bad_checksums = c.bad_checksums;
        h.dmu_reopens = c.reopens;
    }

    /// The configured port.
    pub fn port(&self) -> &Path {
        &self.port
    }

    /// Why the port is closed now, or why the last reopen failed (names the path); `None` while
    /// it has been open since `open`.
    pub fn last_error(&self) -> Option<String> {
        self.shared.lock().last_error.clone()
    }
}

impl Drop for SerialDmu {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            // The thread sees the flag within one read timeout (or one reopen wait step).
            let _ = t.join();
        }
    }
}

/// A read error that is not the device going away.
fn transient(kind: ErrorKind) -> bool {
    matches!(kind, ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted)
}

/// The `dmu-serial` thread's state.
struct Reader {
    cfg: SerialDmuConfig,
    shared: Arc<Shared>,
    port: Option<TTYPort>,
    framer: DmuFramer,
    counts: SerialDmuCounts,
    /// The previous packet's timer word and arrival.
    prev: Option<(u16, Instant)>,
    period_ticks: f64,
    /// The later of the last packet and the last `a`, `C`.
    quiet_since: Instant,
    next_reopen: Instant,
}

impl Reader {
    fn run(mut self) {
        let mut buf = [0u8; READ_CHUNK];
        while !self.shared.stop.load(Ordering::Acquire) {
            if self.port.is_some() {
                self.read_once(&mut buf);
            } else {
                self.try_reopen();
            }
        }
    }

    fn read_once(&mut self, buf: &mut [u8]) {
        let result = match self.port.as_mut() {
            Some(p) => p.read(buf),
            None => return,
        };
        match result {
            Ok(0) => self.lose("end of file"),
            Ok(n) => self.take(buf.get(..n).unwrap_or(&[])),
            Err(e) if transient(e.kind()) => self.check_silence(),
            Err(e) => self.lose(&format!("read failed: {e}")),
        }
    }

    /// Frames the bytes and publishes the newest packet.
    fn take(&mut self, bytes: &[u8]) {
        let now = Instant::now();
        let mut newest = None;
        // A packet at a time: after each, the framer holds less than one packet, so its bounded
        // buffer never cuts bytes of a large read.
        for chunk in bytes.chunks(DMU_FRAME_LEN) {
            self.framer.push(chunk);
            while let Some(f) = self.framer.next_frame() {
                self.count_gap(dmu_timer(&f), now);
                newest = Some(f);
            }
        }
        if newest.is_some() {
            self.quiet_since = now;
        }
        let counts = self.counts_now();
        let mut s = self.shared.lock();
        if let Some(f) = newest {
            s.frame = f;
            s.seq += 1;
            s.at = Some(now);
            s.packet_since_open = true;
        }
        s.counts = counts;
    }

    /// Lost packets from the timer word, when the gap since the previous packet is short enough
    /// for the 16-bit timer to tell (two packets of one read always are).
    fn count_gap(&mut self, timer: u16, now: Instant) {
        if let Some((prev, at)) = self.prev {
            let short = now.saturating_duration_since(at).as_secs_f64() < TIMER_SPAN_S;
            if let (true, FrameGap::Next { lost }) = (short, frame_gap(prev, timer, self.period_ticks)) {
                self.counts.lost_frames += u64::from(lost);
            }
        }
        self.prev = Some((timer, now));
    }

    fn counts_now(&self) -> SerialDmuCounts {
        SerialDmuCounts {
            frames: self.framer.frames,
            resyncs: self.framer.resyncs,
            bad_checksums: self.framer.bad_checksums,
            bytes_dropped: self.framer.bytes_dropped,
            ..self.counts
        }
    }

    /// No packet for `stale_after_s`: the unit may have restarted in its power-up mode; ask for
    /// continuous angle mode again.
    fn check_silence(&mut self) {
        let now = Instant::now();
        if now.saturating_duration_since(self.quiet_since).as_secs_f64() < self.cfg.stale_after_s {
            return;
        }
        self.quiet_since = now;
        let sent = match self.port.as_mut() {
            Some(p) => p.write_all(&START_COMMANDS),
            None => return,
        };
        match sent {
            Ok(()) => {
                self.counts.rearms += 1;
                let counts = self.counts_now();
                self.shared.lock().counts = counts;
            }
            // The line is busy (its output buffer full): try again after the next silence.
            Err(e) if transient(e.kind()) => {}
            Err(e) => self.lose(&format!("cannot send `a`, `C`: {e}")),
        }
    }

    /// The device went away: close the port and reopen it later.
    fn lose(&mut self, why: &str) {
        self.port = None;
        self.framer.clear();
        self.prev = None;
        self.next_reopen = Instant::now() + Duration::from_secs_f64(self.cfg.reopen_interval_s);
        let message = format!(
            "DMU serial port {}: {why}; unplugged? reopening every {} s",
            self.cfg.port.display(),
            self.cfg.reopen_interval_s
        );
        let old = {
            let mut s = self.shared.lock();
            s.port_open = false;
            s.last_error.replace(message)
        };
        drop(old); // freed outside the lock
    }

    fn try_reopen(&mut self) {
        let now = Instant::now();
        if now < self.next_reopen {
            std::thread::sleep((self.next_reopen - now).min(READ_TIMEOUT));
            return;
        }
        match open_and_start(&self.cfg) {
            Ok(port) => {
                self.port = Some(port);
                self.counts.reopens += 1;
                self.quiet_since = Instant::now();
                let counts = self.counts_now();
                let old = {
                    let mut s = self.shared.lock();
                    s.port_open = true;
                    s.packet_since_open = false;
                    s.counts = counts;
                    s.last_error.take()
                };
                drop(old); // freed outside the lock
            }
            Err(e) => {
                self.next_reopen = now + Duration::from_secs_f64(self.cfg.reopen_interval_s);
                let old = self.shared.lock().last_error.replace(e.message);
                drop(old); // freed outside the lock
            }
        }
    }
}
