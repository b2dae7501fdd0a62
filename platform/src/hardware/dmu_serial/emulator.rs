//! A Crossbow DMU-AHRS on a pseudo-terminal, for the driver's tests: it runs *below* the driver.
//! Its thread owns the pty master, answers the unit's commands (Appendix D: `a` → `A`, `C`
//! starts the stream, `G` stops it (and sends one packet), `P` polled, `R` → `H` and the
//! power-up mode) and, once in continuous angle mode, writes real packets at the configured
//! period, encoded with [`DmuCodec::encode`] from a known motion, with the timer word of
//! [`DmuCodec::timer_at`] at the emulated time `t = k · period`.
//!
//! Faults: a plan of [`Fault`]s at packet numbers (garbage, torn packets, a skipped packet), and
//! live [`DmuEmulator::pause`] (a stall), [`DmuEmulator::unplug`] (closes the master, so the
//! driver's side reads a hang-up, and removes the port's link) and [`DmuEmulator::replug`] (a new
//! pty, the link re-pointed to its `/dev/pts/N`; the unit starts as after power-up and streams only
//! after `a`, `C` again). The port the driver opens is a symlink in a temp folder.

use crate::hardware::dmu::{DMU_FRAME_LEN, DmuCodec, DmuFrame, DmuWire};
use nalgebra::Vector3;
use std::collections::BTreeMap;
use std::ffi::CStr;
use std::io;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd, RawFd};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The rig file's `[sensors.dmu]` wire figures (assets/iacs.toml, as the flight software reads
/// them).
pub fn wire() -> DmuWire {
    crate::fsw::nominal::NominalRig::default_nominal().dmu
}

/// Roll amplitude of the emulated motion [rad].
pub const ROLL_AMPLITUDE_RAD: f64 = 0.1;

/// The known motion at emulated time `t_s`: roll = 0.1 rad · sin(t), pitch = 0.05 rad · sin(t/2),
/// heading one count below zero (`0xFF 0xFF` on the wire: §3.6's "FF inside the data" in every
/// packet), level accelerometers, a constant field.
pub fn motion(codec: &DmuCodec, t_s: f64) -> DmuFrame {
    DmuFrame {
        roll_rad: ROLL_AMPLITUDE_RAD * t_s.sin(),
        pitch_rad: 0.05 * (0.5 * t_s).sin(),
        heading_rad: -codec.lsb(0).unwrap_or(0.0),
        rate_rad_s: Vector3::new(ROLL_AMPLITUDE_RAD * t_s.cos(), 0.025 * (0.5 * t_s).cos(), 0.0),
        accel_m_s2: Vector3::new(0.0, 0.0, -9.81),
        mag_t: Vector3::new(2e-5, 0.0, 4e-5),
        temperature_c: 25.0,
        timer: codec.timer_at(t_s),
    }
}

/// Something wrong on the line at packet number `k` (counted from the first packet of the first
/// plug).
#[derive(Debug, Clone, PartialEq)]
pub enum Fault {
    /// These bytes before packet `k`.
    Garbage(Vec<u8>),
    /// Only the first `n` bytes of packet `k` (a torn packet: the rest never comes).
    Tear(usize),
    /// Packet `k + 1` is never sent: packet `k` and `k + 2` go in one write (so that the driver
    /// reads them together and its timer-word count of lost packets applies).
    SkipNext,
}

/// One packet written whole (logged just before its write).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sent {
    /// Which plug (0 the first, +1 each re-plug).
    pub generation: u32,
    pub k: u64,
    pub t_s: f64,
    pub bytes: [u8; DMU_FRAME_LEN],
}

/// What the emulator did and saw.
#[derive(Debug, Default)]
pub struct EmuLog {
    pub generation: u32,
    /// Command bytes read from the master, with the plug they came on.
    pub commands: Vec<(u32, u8)>,
    pub sent: Vec<Sent>,
    pub torn: u64,
    pub skipped: u64,
    pub garbage_bytes: u64,
    pub plugged: bool,
    /// The unit streams (angle mode and continuous).
    pub streaming: bool,
    /// Packet slots passed while streaming (sent or, stalled, not).
    pub slots: u64,
}

impl EmuLog {
    /// The command bytes of plug `generation`.
    pub fn commands_of(&self, generation: u32) -> Vec<u8> {
        self.commands.iter().filter(|(g, _)| *g == generation).map(|(_, b)| *b).collect()
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Request {
    Unplug,
    Replug,
}

struct EmuShared {
    log: Mutex<EmuLog>,
    requests: Mutex<Vec<Request>>,
    paused: AtomicBool,
    stop: AtomicBool,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// A pty pair: the master (the unit's end) and the emulator's own slave fd (kept open so that
/// the line exists before and between the driver's opens).
struct Pty {
    master: OwnedFd,
    _slave: OwnedFd,
    path: PathBuf,
}

fn os_err<T>(what: &str) -> io::Result<T> {
    let e = io::Error::last_os_error();
    Err(io::Error::new(e.kind(), format!("{what}: {e}")))
}

fn open_pty() -> io::Result<Pty> {
    let (mut m, mut s): (libc::c_int, libc::c_int) = (-1, -1);
    // SAFETY: openpty writes two fds; the name, termios and winsize arguments may be null.
    let r = unsafe { libc::openpty(&mut m, &mut s, std::ptr::null_mut(), std::ptr::null(), std::ptr::null()) };
    if r != 0 {
        return os_err("openpty");
    }
    // SAFETY: both fds were just opened and are owned by nobody else.
    let (master, slave) = unsafe { (OwnedFd::from_raw_fd(m), OwnedFd::from_raw_fd(s)) };
    // SAFETY: termios is plain data filled by tcgetattr; the fds are valid.
    unsafe {
        let mut t: libc::termios = std::mem::zeroed();
        if libc::tcgetattr(s, &mut t) != 0 {
            return os_err("tcgetattr");
        }
        libc::cfmakeraw(&mut t);
        if libc::tcsetattr(s, libc::TCSANOW, &t) != 0 {
            return os_err("tcsetattr");
        }
        for fd in [m, s] {
            libc::fcntl(fd, libc::F_SETFD, libc::FD_CLOEXEC);
        }
        let flags = libc::fcntl(m, libc::F_GETFL);
        if flags < 0 || libc::fcntl(m, libc::F_SETFL, flags | libc::O_NONBLOCK) != 0 {
            return os_err("fcntl O_NONBLOCK");
        }
    }
    let mut name = [0 as libc::c_char; 128];
    // SAFETY: the buffer is writable for its length.
    if unsafe { libc::ttyname_r(s, name.as_mut_ptr(), name.len()) } != 0 {
        return os_err("ttyname_r");
    }
    // SAFETY: ttyname_r wrote a NUL-terminated string into the buffer.
    let path = PathBuf::from(unsafe { CStr::from_ptr(name.as_ptr()) }.to_string_lossy().into_owned());
    Ok(Pty { master, _slave: slave, path })
}

/// Waits up to `timeout` for `events` on `fd`; true when they came.
fn wait_fd(fd: RawFd, events: libc::c_short, timeout: Duration) -> bool {
    let mut p = libc::pollfd { fd, events, revents: 0 };
    let ms = timeout.as_millis().min(1000) as libc::c_int;
    // SAFETY: one valid pollfd.
    let n = unsafe { libc::poll(&mut p, 1, ms) };
    n > 0 && (p.revents & events) != 0
}

/// Writes all of `bytes` to the non-blocking master, waiting while the pty's buffer is full (the
/// driver not reading); gives up when the emulator stops.
fn write_all(fd: RawFd, mut bytes: &[u8], stop: &AtomicBool) -> io::Result<()> {
    while !bytes.is_empty() {
        // SAFETY: the buffer is valid for its length.
        let n = unsafe { libc::write(fd, bytes.as_ptr().cast(), bytes.len()) };
        if n > 0 {
            bytes = bytes.get(n as usize..).unwrap_or(&[]);
            continue;
        }
        let e = io::Error::last_os_error();
        match e.kind() {
            io::ErrorKind::WouldBlock | io::ErrorKind::Interrupted => {
                if stop.load(Ordering::Acquire) {
                    return Err(io::Error::other("emulator stopped"));
                }
                wait_fd(fd, libc::POLLOUT, Duration::from_millis(20));
            }
            _ => return Err(e),
        }
    }
    Ok(())
}

/// Points `link` at `target`, replacing what was there in one rename.
fn point_link(link: &Path, target: &Path) -> io::Result<()> {
    let tmp = link.with_extension("new");
    let _ = std::fs::remove_file(&tmp);
    std::os::unix::fs::symlink(target, &tmp)?;
    std::fs::rename(&tmp, link)
}

static NEXT_DIR: AtomicU64 = AtomicU64::new(0);

/// The emulated DMU; see the module doc. Dropping it stops its thread and removes its folder.
pub struct DmuEmulator {
    shared: Arc<EmuShared>,
    thread: Option<JoinHandle<()>>,
    dir: PathBuf,
    link: PathBuf,
    codec: DmuCodec,
}

impl DmuEmulator {
    /// A unit sending a packet every `period_s` once commanded, with the `plan`'s faults;
    /// `paused` starts it stalled.
    pub fn start(period_s: f64, plan: Vec<(u64, Fault)>, paused: bool) -> io::Result<DmuEmulator> {
        let n = NEXT_DIR.fetch_add(1, Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!("iacs-dmu-serial-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir)?;
        let link = dir.join("dmu");
        let pty = open_pty()?;
        point_link(&link, &pty.path)?;
        let codec = DmuCodec::new(&wire());
        let shared = Arc::new(EmuShared {
            log: Mutex::new(EmuLog { plugged: true, ..EmuLog::default() }),
            requests: Mutex::new(Vec::new()),
            paused: AtomicBool::new(paused),
            stop: AtomicBool::new(false),
        });
        let mut plan_map: BTreeMap<u64, Vec<Fault>> = BTreeMap::new();
        for (k, f) in plan {
            plan_map.entry(k).or_default().push(f);
        }
        let unit = Unit {
            shared: Arc::clone(&shared),
            codec,
            period: Duration::from_secs_f64(period_s),
            period_s,
            plan: plan_map,
            link: link.clone(),
            pty: Some(pty),
            angle: false,
            continuous: false,
            k: 0,
            next_due: Instant::now(),
        };
        let thread = std::thread::Builder::new().name("dmu-emulator".into()).spawn(move || unit.run())?;
        Ok(DmuEmulator { shared, thread: Some(thread), dir, link, codec })
    }

    /// The path the driver opens (a symlink to the current `/dev/pts/N`).
    pub fn port(&self) -> &Path {
        &self.link
    }

    pub fn codec(&self) -> &DmuCodec {
        &self.codec
    }

    /// What it did and saw so far.
    pub fn log(&self) -> MutexGuard<'_, EmuLog> {
        lock(&self.shared.log)
    }

    /// Stalls (`true`: no bytes at all; its clock goes on) or resumes the stream.
    pub fn pause(&self, paused: bool) {
        self.shared.paused.store(paused, Ordering::Release);
    }

    /// Stalls the stream and returns once no packet can follow (two slots passed stalled: a
    /// packet being written when the flag was set is in the log by then).
    pub fn stall(&self, timeout: Duration) -> bool {
        self.pause(true);
        let slots = self.log().slots;
        wait_until(timeout, || self.log().slots >= slots + 2)
    }

    /// Closes the master (the driver's side reads a hang-up) and removes the port's link; returns
    /// once done.
    pub fn unplug(&self, timeout: Duration) -> bool {
        lock(&self.shared.requests).push(Request::Unplug);
        wait_until(timeout, || !self.log().plugged)
    }

    /// A new pty, the link pointed to it; returns once done.
    pub fn replug(&self, timeout: Duration) -> bool {
        let generation = self.log().generation;
        lock(&self.shared.requests).push(Request::Replug);
        wait_until(timeout, || {
            let l = self.log();
            l.plugged && l.generation > generation
        })
    }
}

impl Drop for DmuEmulator {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// Polls `cond` every few ms until it holds or `timeout` passes; whether it held.
pub fn wait_until(timeout: Duration, mut cond: impl FnMut() -> bool) -> bool {
    let end = Instant::now() + timeout;
    loop {
        if cond() {
            return true;
        }
        if Instant::now() >= end {
            return false;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// The emulator thread: the unit.
struct Unit {
    shared: Arc<EmuShared>,
    codec: DmuCodec,
    period: Duration,
    period_s: f64,
    plan: BTreeMap<u64, Vec<Fault>>,
    link: PathBuf,
    pty: Option<Pty>,
    angle: bool,
    continuous: bool,
    /// The next packet's number (emulated time `k · period`).
    k: u64,
    next_due: Instant,
}

impl Unit {
    fn run(mut self) {
        while !self.shared.stop.load(Ordering::Acquire) {
            let requests: Vec<Request> = std::mem::take(&mut *lock(&self.shared.requests));
            for r in requests {
                self.handle(r);
            }
            let Some(fd) = self.pty.as_ref().map(|p| p.master.as_raw_fd()) else {
                std::thread::sleep(Duration::from_millis(5));
                continue;
            };
            let wait = self.next_due.saturating_duration_since(Instant::now()).min(Duration::from_millis(5));
            if wait_fd(fd, libc::POLLIN, wait) {
                self.read_commands(fd);
            }
            if self.angle && self.continuous && Instant::now() >= self.next_due {
                if !self.shared.paused.load(Ordering::Acquire) {
                    self.send_next(fd);
                } else {
                    self.k += 1; // the clock goes on: the stall shows in the timer word
                }
                lock(&self.shared.log).slots += 1;
                self.next_due += self.period;
                // Far behind (the machine busy): no burst of catch-up packets.
                if self.next_due + Duration::from_millis(500) < Instant::now() {
                    self.next_due = Instant::now();
                }
            }
        }
    }

    fn handle(&mut self, r: Request) {
        match r {
            Request::Unplug => {
                let _ = std::fs::remove_file(&self.link);
                self.pty = None; // closes the master and our slave fd: the driver reads a hang-up
                self.angle = false;
                self.continuous = false;
                let mut l = lock(&self.shared.log);
                l.plugged = false;
                l.streaming = false;
            }
            Request::Replug => {
                self.pty = None;
                match open_pty() {
                    Ok(p) => {
                        if point_link(&self.link, &p.path).is_ok() {
                            self.pty = Some(p);
                        }
                    }
                    Err(e) => eprintln!("dmu emulator: cannot open a new pty: {e}"),
                }
                // As after power-up: voltage mode, polled; its timer starts again.
                self.angle = false;
                self.continuous = false;
                self.k = 0;
                let mut l = lock(&self.shared.log);
                l.plugged = self.pty.is_some();
                l.generation += 1;
                l.streaming = false;
            }
        }
    }

    fn read_commands(&mut self, fd: RawFd) {
        let mut buf = [0u8; 64];
        // SAFETY: the buffer is valid for its length.
        let n = unsafe { libc::read(fd, buf.as_mut_ptr().cast(), buf.len()) };
        if n <= 0 {
            return;
        }
        let shared = Arc::clone(&self.shared);
        let stop = &shared.stop;
        for &b in buf.get(..n as usize).unwrap_or(&[]) {
            {
                let mut l = lock(&self.shared.log);
                let g = l.generation;
                l.commands.push((g, b));
            }
            let was_streaming = self.angle && self.continuous;
            match b {
                b'a' => {
                    self.angle = true;
                    let _ = write_all(fd, b"A", stop);
                }
                b'C' => self.continuous = true,
                b'P' => self.continuous = false,
                b'G' => {
                    self.continuous = false;
                    if self.angle {
                        self.send_next(fd);
                    }
                }
                b'R' => {
                    self.angle = false;
                    self.continuous = false;
                    let _ = write_all(fd, b"H", stop);
                }
                _ => {}
            }
            let streaming = self.angle && self.continuous;
            if streaming && !was_streaming {
                self.next_due = Instant::now();
            }
            lock(&self.shared.log).streaming = streaming;
        }
    }

    fn packet(&self, k: u64) -> (f64, [u8; DMU_FRAME_LEN]) {
        let t = k as f64 * self.period_s;
        (t, self.codec.encode(&motion(&self.codec, t)))
    }

    /// Writes packet `k` (with the plan's faults at `k`) and moves on.
    fn send_next(&mut self, fd: RawFd) {
        let k = self.k;
        let generation = lock(&self.shared.log).generation;
        // The plan applies to the first plug only (its packet numbers are the first unit's).
        let faults = if generation == 0 { self.plan.get(&k).cloned().unwrap_or_default() } else { Vec::new() };
        let mut out = Vec::new();
        let mut tear = None;
        let mut skip = false;
        let mut garbage = 0;
        for f in faults {
            match f {
                Fault::Garbage(g) => {
                    garbage += g.len() as u64;
                    out.extend_from_slice(&g);
                }
                Fault::Tear(n) => tear = Some(n.min(DMU_FRAME_LEN)),
                Fault::SkipNext => skip = true,
            }
        }
        let (t, bytes) = self.packet(k);
        let mut whole = vec![Sent { generation, k, t_s: t, bytes }];
        match tear {
            Some(n) => {
                out.extend_from_slice(bytes.get(..n).unwrap_or(&[]));
                whole.clear();
            }
            None => out.extend_from_slice(&bytes),
        }
        self.k += 1;
        if skip {
            self.k += 1; // k + 1 is never sent
            let (t2, b2) = self.packet(self.k);
            out.extend_from_slice(&b2);
            whole.push(Sent { generation, k: self.k, t_s: t2, bytes: b2 });
            self.k += 1;
        }
        // Logged before the write, so that a packet the driver has is always in the log.
        {
            let mut l = lock(&self.shared.log);
            l.garbage_bytes += garbage;
            l.torn += u64::from(tear.is_some());
            l.skipped += u64::from(skip);
            l.sent.extend(whole);
        }
        // Fails only when the emulator stops or the pty is gone.
        let _ = write_all(fd, &out, &self.shared.stop);
    }
}
