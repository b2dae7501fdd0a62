//! A rig in another process (`--rig-connect HOST:PORT`), over the rig protocol of
//! `docs/rig-protocol.md` ([`protocol`]). The platform connects; a read thread (as F Prime's
//! byte-stream drivers have) turns the socket into messages on a queue, so the control loop
//! takes a sample without touching the socket: in real time it never waits (the newest sample,
//! or the last one repeated and counted), in lockstep it waits for its own tick's sample.
//! [`server`] is the other side: our simulated rig in its own process (`platform rig`).

pub mod protocol;
pub mod server;

use super::{Hardware, HardwareError, RawInputs, RawOutputs, RigDescription, RigKind};
use crate::config::{self, ConfigError, check, invalid};
use protocol::{Hello, Message, PlatformHello, RigHello, Role, Timing};
use serde::Deserialize;
use shared::telemetry::{RigHealth, TruthFrame};
use std::io::{Read, Write};
use std::net::{Shutdown, SocketAddr, TcpStream, ToSocketAddrs};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TryRecvError};
use std::time::Duration;

/// `[remote_rig]` of `assets/hardware.toml`.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct RemoteRigConfig {
    pub connect: String,
    pub timing: Timing,
    pub connect_timeout_s: f64,
    pub handshake_timeout_s: f64,
    pub lockstep_timeout_s: f64,
    pub max_repeated_samples: u32,
    pub reconnect_interval_s: f64,
    pub max_message_bytes: usize,
}

impl RemoteRigConfig {
    pub fn validate(&self) -> Result<(), ConfigError> {
        check::all_positive(&[
            ("remote_rig.connect_timeout_s", self.connect_timeout_s),
            ("remote_rig.handshake_timeout_s", self.handshake_timeout_s),
            ("remote_rig.lockstep_timeout_s", self.lockstep_timeout_s),
            ("remote_rig.reconnect_interval_s", self.reconnect_interval_s),
        ])?;
        if !(1024..=16 << 20).contains(&self.max_message_bytes) {
            return Err(invalid!("remote_rig.max_message_bytes must be 1024–16777216, got {}", self.max_message_bytes));
        }
        if self.max_repeated_samples > 1000 {
            return Err(invalid!(
                "remote_rig.max_repeated_samples must be at most 1000, got {}",
                self.max_repeated_samples
            ));
        }
        Ok(())
    }
}

/// One connection to a rig: the write half, the read thread's queue, the rig's hello.
struct Conn {
    stream: TcpStream,
    rx: Receiver<Result<Message, String>>,
    reader: Option<std::thread::JoinHandle<()>>,
    hello: RigHello,
}

impl Drop for Conn {
    fn drop(&mut self) {
        let _ = self.stream.shutdown(Shutdown::Both);
        if let Some(h) = self.reader.take() {
            let _ = h.join();
        }
    }
}

/// The platform's side of a remote rig.
pub struct RemoteRig {
    cfg: RemoteRigConfig,
    period_s: f64,
    conn: Option<Conn>,
    /// The tick of the next sample the flight software takes.
    next_tick: u64,
    last: Option<(RawInputs, Option<TruthFrame>)>,
    repeats_in_row: u32,
    /// Real time: the sample `activate` waited for, for the first tick.
    first: Option<RawInputs>,
    health: RigHealth,
    /// The rig's name from its last hello.
    name: Option<String>,
}

impl RemoteRig {
    /// A rig at `cfg.connect` for a platform at `period_s`; nothing is connected until `open`.
    pub fn new(cfg: RemoteRigConfig, period_s: f64) -> RemoteRig {
        RemoteRig {
            cfg,
            period_s,
            conn: None,
            next_tick: 0,
            last: None,
            repeats_in_row: 0,
            first: None,
            health: RigHealth::default(),
            name: None,
        }
    }

    pub fn config(&self) -> &RemoteRigConfig {
        &self.cfg
    }

    /// The rig's hello, while connected.
    pub fn hello(&self) -> Option<&RigHello> {
        self.conn.as_ref().map(|c| &c.hello)
    }

    fn send(&mut self, m: &Message) -> Result<(), HardwareError> {
        let Some(c) = self.conn.as_mut() else {
            return Err(HardwareError::Lost(format!("{}: not connected", self.cfg.connect)));
        };
        c.stream.write_all(m.to_line().as_bytes()).map_err(|e| {
            let what = format!("{}: cannot send {}: {e}", self.cfg.connect, m.name());
            self.conn = None;
            HardwareError::Lost(what)
        })
    }

    /// Ends the connection after a protocol error, telling the rig why.
    fn fail(&mut self, reason: String) -> HardwareError {
        let _ = self.send(&Message::Goodbye { reason: reason.clone() });
        self.conn = None;
        HardwareError::Lost(format!("{}: {reason}", self.cfg.connect))
    }

    fn resolve(&self) -> Result<SocketAddr, HardwareError> {
        self.cfg
            .connect
            .to_socket_addrs()
            .map_err(|e| HardwareError::Lost(format!("{}: cannot resolve: {e}", self.cfg.connect)))?
            .next()
            .ok_or_else(|| HardwareError::Lost(format!("{}: resolves to no address", self.cfg.connect)))
    }

    /// One message from the read thread, waiting at most `wait`.
    fn recv(&mut self, wait: Duration) -> Result<Option<Message>, HardwareError> {
        let Some(c) = self.conn.as_ref() else {
            return Err(HardwareError::Lost(format!("{}: not connected", self.cfg.connect)));
        };
        let got = if wait.is_zero() {
            match c.rx.try_recv() {
                Ok(m) => Some(m),
                Err(TryRecvError::Empty) => None,
                Err(TryRecvError::Disconnected) => Some(Err("the connection closed".into())),
            }
        } else {
            match c.rx.recv_timeout(wait) {
                Ok(m) => Some(m),
                Err(RecvTimeoutError::Timeout) => None,
                Err(RecvTimeoutError::Disconnected) => Some(Err("the connection closed".into())),
            }
        };
        match got {
            None => Ok(None),
            Some(Ok(Message::Goodbye { reason })) => {
                self.conn = None;
                Err(HardwareError::Lost(format!("{}: the rig said goodbye: {reason}", self.cfg.connect)))
            }
            Some(Ok(m)) => Ok(Some(m)),
            Some(Err(e)) => Err(self.fail(e)),
        }
    }

    fn take_sample(&mut self, m: Message) -> Result<Option<(u64, RawInputs, Option<TruthFrame>)>, HardwareError> {
        match m {
            Message::Sample { tick, inputs, truth } => Ok(Some((tick, inputs, truth))),
            other => Err(self.fail(format!("expected a sample, got {}", other.name()))),
        }
    }

    fn read_lockstep(&mut self) -> Result<RawInputs, HardwareError> {
        let wait = Duration::from_secs_f64(self.cfg.lockstep_timeout_s);
        let Some(m) = self.recv(wait)? else {
            return Err(
                self.fail(format!("no sample {} within {} s (lockstep)", self.next_tick, self.cfg.lockstep_timeout_s))
            );
        };
        let Some((tick, inputs, truth)) = self.take_sample(m)? else { unreachable!() };
        if tick != self.next_tick {
            return Err(self.fail(format!("sample tick {tick} where tick {} was due (lockstep)", self.next_tick)));
        }
        self.next_tick += 1;
        self.last = Some((inputs, truth));
        Ok(inputs)
    }

    fn read_real_time(&mut self) -> Result<RawInputs, HardwareError> {
        // The newest sample that has arrived; never wait.
        let mut newest = None;
        while let Some(m) = self.recv(Duration::ZERO)? {
            if let Some(s) = self.take_sample(m)? {
                newest = Some(s);
            }
        }
        match newest {
            Some((tick, inputs, truth)) => {
                self.first = None;
                if self.repeats_in_row > 0 {
                    self.health.late_samples += 1;
                }
                self.repeats_in_row = 0;
                self.next_tick = tick + 1;
                self.last = Some((inputs, truth));
                Ok(inputs)
            }
            None => {
                if let Some(first) = self.first.take() {
                    return Ok(first);
                }
                self.repeats_in_row += 1;
                self.health.repeated_samples += 1;
                if self.repeats_in_row > self.cfg.max_repeated_samples {
                    return Err(self.fail(format!(
                        "no sample for {} periods (more than remote_rig.max_repeated_samples = {})",
                        self.repeats_in_row, self.cfg.max_repeated_samples
                    )));
                }
                match self.last.as_mut() {
                    Some((inputs, _)) => {
                        // The last sample again, a period later: the clock stays monotonic,
                        // and the unchanged DMU timer marks the repeat to the calibration.
                        inputs.t_s += self.period_s;
                        Ok(*inputs)
                    }
                    None => Err(self.fail("no sample yet".into())),
                }
            }
        }
    }
}

/// The read thread: bytes to lines to messages, until EOF, an error, or a bad message (its
/// reason is the last thing on the queue).
pub(crate) fn read_loop(mut stream: TcpStream, tx: SyncSender<Result<Message, String>>, max_bytes: usize) {
    let mut lines = protocol::LineBuffer::default();
    let mut chunk = [0u8; 8192];
    loop {
        let n = match stream.read(&mut chunk) {
            Ok(0) => {
                let _ = tx.send(Err("the rig closed the connection".into()));
                return;
            }
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => {
                let _ = tx.send(Err(format!("read failed: {e}")));
                return;
            }
        };
        lines.push(&chunk[..n]);
        loop {
            match lines.next_line(max_bytes) {
                Ok(Some(line)) if line.iter().all(|b| b.is_ascii_whitespace()) => {}
                Ok(Some(line)) => {
                    let m = protocol::decode(&line, max_bytes);
                    let bad = m.is_err();
                    if tx.send(m).is_err() || bad {
                        return;
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    let _ = tx.send(Err(e));
                    return;
                }
            }
        }
    }
}

impl Hardware for RemoteRig {
    /// Connects, says hello, checks the rig's hello, and starts it (docs/rig-protocol.md,
    /// "Session"). A mismatch is `Refused` with the reason, after telling the rig.
    fn open(&mut self) -> Result<(), HardwareError> {
        self.conn = None;
        let addr = self.resolve()?;
        let stream = TcpStream::connect_timeout(&addr, Duration::from_secs_f64(self.cfg.connect_timeout_s))
            .map_err(|e| HardwareError::Lost(format!("{}: cannot connect: {e}", self.cfg.connect)))?;
        let _ = stream.set_nodelay(true);
        // A write that cannot go out within a lockstep wait means the rig stopped reading.
        let _ = stream.set_write_timeout(Some(Duration::from_secs_f64(self.cfg.lockstep_timeout_s)));
        let read_half =
            stream.try_clone().map_err(|e| HardwareError::Lost(format!("{}: socket: {e}", self.cfg.connect)))?;
        let (tx, rx) = std::sync::mpsc::sync_channel(1024);
        let max = self.cfg.max_message_bytes;
        let reader = std::thread::Builder::new()
            .name("rig-link-read".into())
            .spawn(move || read_loop(read_half, tx, max))
            .map_err(|e| HardwareError::Lost(format!("cannot start the rig link's read thread: {e}")))?;
        let placeholder = RigHello {
            protocol: 0,
            role: Role::Rig,
            name: String::new(),
            kind: protocol::RigKindWire::Sim,
            period_s: 0.0,
            timing: vec![],
            inputs: vec![],
            outputs: vec![],
            dmu_frame_bytes: 0,
            truth: false,
        };
        self.conn = Some(Conn { stream, rx, reader: Some(reader), hello: placeholder });
        self.send(&Message::Hello(Hello::Platform(PlatformHello {
            protocol: protocol::PROTOCOL_VERSION,
            role: Role::Platform,
            software: format!("iacs-platform {}", env!("CARGO_PKG_VERSION")),
            period_s: self.period_s,
            timing: self.cfg.timing,
        })))?;
        let hello = match self.recv(Duration::from_secs_f64(self.cfg.handshake_timeout_s)) {
            Ok(Some(Message::Hello(Hello::Rig(h)))) => h,
            Ok(Some(other)) => return Err(self.fail(format!("expected the rig's hello, got {}", other.name()))),
            Ok(None) => {
                return Err(self.fail(format!("no hello from the rig within {} s", self.cfg.handshake_timeout_s)));
            }
            Err(HardwareError::Lost(why)) => return Err(HardwareError::Refused(why)),
            Err(e) => return Err(e),
        };
        if let Some(why) = protocol::mismatch(&hello, self.period_s, self.cfg.timing) {
            let _ = self.send(&Message::Goodbye { reason: why.clone() });
            self.conn = None;
            return Err(HardwareError::Refused(format!("{} ({}): {why}", self.cfg.connect, hello.name)));
        }
        self.name = Some(hello.name.clone());
        if let Some(c) = self.conn.as_mut() {
            c.hello = hello;
        }
        self.next_tick = 0;
        self.last = None;
        self.repeats_in_row = 0;
        Ok(())
    }

    /// Safe outputs first, then `start`: the rig's sample 0 follows (in real time it is waited
    /// for here, so the first tick has a sample to use).
    fn activate(&mut self) -> Result<(), HardwareError> {
        self.send(&Message::Safe {})?;
        self.send(&Message::Start { timing: self.cfg.timing })?;
        if self.cfg.timing == Timing::RealTime {
            let wait = Duration::from_secs_f64(self.cfg.handshake_timeout_s);
            let Some(m) = self.recv(wait)? else {
                return Err(self.fail(format!("no first sample within {} s", self.cfg.handshake_timeout_s)));
            };
            if let Some((tick, inputs, truth)) = self.take_sample(m)? {
                self.next_tick = tick;
                // Kept as the last sample and handed to the first tick below if nothing newer.
                self.last = Some((inputs, truth));
                self.first = Some(inputs);
            }
        }
        Ok(())
    }

    fn read(&mut self) -> Result<RawInputs, HardwareError> {
        match self.cfg.timing {
            Timing::Lockstep => self.read_lockstep(),
            Timing::RealTime => self.read_real_time(),
        }
    }

    fn write(&mut self, out: &RawOutputs) -> Result<(), HardwareError> {
        let tick = self.next_tick.saturating_sub(1);
        self.send(&Message::Outputs { tick, outputs: *out })
    }

    fn safe(&mut self) -> Result<(), HardwareError> {
        if self.conn.is_none() {
            return Ok(());
        }
        self.send(&Message::Safe {})
    }

    fn close(&mut self) {
        if self.conn.is_some() {
            let _ = self.send(&Message::Safe {});
            let _ = self.send(&Message::Goodbye { reason: "the platform is stopping".into() });
        }
        self.conn = None;
    }

    fn truth(&self) -> Option<TruthFrame> {
        self.last.as_ref().and_then(|(_, t)| *t)
    }

    fn period_s(&self) -> f64 {
        self.period_s
    }

    fn health(&self) -> RigHealth {
        self.health
    }

    fn describe(&self) -> RigDescription {
        let name = match &self.name {
            Some(n) => format!("{n} at {} ({:?})", self.cfg.connect, self.cfg.timing),
            None => format!("{} ({:?})", self.cfg.connect, self.cfg.timing),
        };
        RigDescription { kind: RigKind::Remote, name }
    }
}

/// `assets/hardware.toml`: which rig, and the remote rig's settings.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HardwareFile {
    pub rig: RigChoiceConfig,
    pub remote_rig: RemoteRigConfig,
}

/// `[rig]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigChoiceConfig {
    pub kind: RigChoiceKind,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RigChoiceKind {
    Sim,
    Remote,
}

impl HardwareFile {
    pub const DEFAULT_TOML: &'static str = include_str!("../../../../assets/hardware.toml");

    pub fn parse(text: &str) -> Result<HardwareFile, ConfigError> {
        let f: HardwareFile = config::parse_toml(text)?;
        f.remote_rig.validate()?;
        Ok(f)
    }

    pub fn load(path: &std::path::Path) -> Result<HardwareFile, ConfigError> {
        config::load_toml(path, Self::parse)
    }

    pub fn default_file() -> HardwareFile {
        Self::parse(Self::DEFAULT_TOML).unwrap_or_else(|e| panic!("assets/hardware.toml: {e}"))
    }
}
