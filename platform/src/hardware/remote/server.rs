//! `platform rig --listen HOST:PORT`: our simulated rig in its own process, the rig side of
//! `docs/rig-protocol.md`. One platform at a time (a second one is told `busy`); the plant
//! keeps its state between platforms, as a real rig does. Lockstep: a sample, then one plant
//! step per `outputs`. Real time: the rig's own 200 Hz clock, the newest outputs applied, safe
//! ones when none came for `max_repeated_samples` periods.

use super::protocol::{self, Hello, Message, RigHello, RigKindWire, Role, Timing};
use crate::hardware::simulated::SimulatedRig;
use crate::hardware::{Hardware, RawOutputs};
use anyhow::{Context, Result};
use std::io::Write;
use std::net::{TcpListener, TcpStream};
use std::sync::mpsc::{Receiver, RecvTimeoutError, TryRecvError};
use std::time::{Duration, Instant};

/// What `platform rig` was asked for.
pub struct RigServerOptions {
    pub max_message_bytes: usize,
    /// Periods without outputs after which a real-time rig applies safe outputs.
    pub max_repeated_samples: u32,
    /// Serve one platform, then exit.
    pub once: bool,
}

fn send(stream: &mut TcpStream, m: &Message) -> std::io::Result<()> {
    stream.write_all(m.to_line().as_bytes())
}

fn goodbye(stream: &mut TcpStream, reason: &str) {
    let _ = send(stream, &Message::Goodbye { reason: reason.to_string() });
    let _ = stream.shutdown(std::net::Shutdown::Both);
}

/// Serves `rig` on `listener` until the process is stopped (or after one platform, `once`).
pub fn serve(mut rig: SimulatedRig, listener: TcpListener, opts: &RigServerOptions) -> Result<()> {
    let (tx, rx) = std::sync::mpsc::channel::<TcpStream>();
    std::thread::Builder::new()
        .name("rig-accept".into())
        .spawn(move || {
            for s in listener.incoming().flatten() {
                let _ = s.set_nodelay(true);
                if tx.send(s).is_err() {
                    return;
                }
            }
        })
        .context("cannot start the accept thread")?;
    let name = format!("iacs-sim ({})", rig.describe().name);
    loop {
        let Ok(stream) = rx.recv() else { return Ok(()) };
        let peer = stream.peer_addr().map_or_else(|_| "?".to_string(), |a| a.to_string());
        println!("rig: platform {peer} connected");
        let end = fly(&mut rig, stream, &rx, &name, opts);
        println!("rig: platform {peer} gone: {end}; outputs safe, rig time {:.3} s", rig.state().t_s);
        if opts.once {
            return Ok(());
        }
    }
}

/// Answers platforms that connect while one is flying.
fn turn_away(extra: &Receiver<TcpStream>) {
    while let Ok(mut s) = extra.try_recv() {
        goodbye(&mut s, "busy: this rig is flying another platform");
    }
}

/// One platform's session; returns why it ended. The rig's outputs are safe on return.
fn fly(
    rig: &mut SimulatedRig,
    mut stream: TcpStream,
    extra: &Receiver<TcpStream>,
    name: &str,
    opts: &RigServerOptions,
) -> String {
    let Ok(read_half) = stream.try_clone() else { return "socket error".into() };
    let (tx, rx) = std::sync::mpsc::sync_channel(1024);
    let max = opts.max_message_bytes;
    let reader = std::thread::spawn(move || super::read_loop(read_half, tx, max));
    let end = session(rig, &mut stream, &rx, extra, name, opts);
    goodbye(&mut stream, &end);
    let _ = reader.join();
    end
}

fn session(
    rig: &mut SimulatedRig,
    stream: &mut TcpStream,
    rx: &Receiver<Result<Message, String>>,
    extra: &Receiver<TcpStream>,
    name: &str,
    opts: &RigServerOptions,
) -> String {
    let wait = |d: Duration| match rx.recv_timeout(d) {
        Ok(Ok(m)) => Ok(Some(m)),
        Ok(Err(e)) => Err(e),
        Err(RecvTimeoutError::Timeout) => Ok(None),
        Err(RecvTimeoutError::Disconnected) => Err("the platform's connection closed".to_string()),
    };
    let hello_wait = Duration::from_secs(10);
    let platform = match wait(hello_wait) {
        Ok(Some(Message::Hello(Hello::Platform(h)))) => h,
        Ok(Some(m)) => return format!("expected the platform's hello, got {}", m.name()),
        Ok(None) => return "no hello within 10 s".into(),
        Err(e) => return e,
    };
    if platform.protocol != protocol::PROTOCOL_VERSION {
        return format!(
            "protocol mismatch: this rig speaks version {}, the platform {}",
            protocol::PROTOCOL_VERSION,
            platform.protocol
        );
    }
    let hello = RigHello {
        protocol: protocol::PROTOCOL_VERSION,
        role: Role::Rig,
        name: name.to_string(),
        kind: RigKindWire::Sim,
        period_s: rig.period_s(),
        timing: vec![Timing::Lockstep, Timing::RealTime],
        inputs: protocol::INPUTS.iter().map(|s| s.to_string()).collect(),
        outputs: protocol::OUTPUTS.iter().map(|s| s.to_string()).collect(),
        dmu_frame_bytes: crate::hardware::dmu::DMU_FRAME_LEN,
        truth: true,
    };
    if let Err(e) = send(stream, &Message::Hello(Hello::Rig(hello))) {
        return format!("cannot send hello: {e}");
    }
    let mut outputs = RawOutputs::safe();
    let timing = loop {
        match wait(hello_wait) {
            Ok(Some(Message::Start { timing })) => break timing,
            Ok(Some(Message::Safe {})) => outputs = RawOutputs::safe(),
            Ok(Some(Message::Goodbye { reason })) => return format!("the platform said goodbye: {reason}"),
            Ok(Some(m)) => return format!("expected start, got {}", m.name()),
            Ok(None) => return "no start within 10 s".into(),
            Err(e) => return e,
        }
    };
    let mut tick = 0u64;
    let period = Duration::from_secs_f64(rig.period_s());
    let mut next = Instant::now();
    let mut without_outputs = 0u32;
    loop {
        turn_away(extra);
        let inputs = match rig.read() {
            Ok(i) => i,
            Err(e) => return format!("the simulated rig failed: {e}"),
        };
        if let Err(e) = send(stream, &Message::Sample { tick, inputs, truth: rig.truth() }) {
            return format!("cannot send sample {tick}: {e}");
        }
        match timing {
            Timing::Lockstep => loop {
                match wait(Duration::from_secs(3600)) {
                    Ok(Some(Message::Outputs { tick: t, outputs: o })) if t == tick => {
                        outputs = o;
                        break;
                    }
                    Ok(Some(Message::Outputs { tick: t, .. })) => {
                        return format!("outputs for tick {t} where tick {tick} was due (lockstep)");
                    }
                    // In lockstep the plant moves only on outputs: safe ones until then are no motion.
                    Ok(Some(Message::Safe {})) => {}
                    Ok(Some(Message::Goodbye { reason })) => return format!("the platform said goodbye: {reason}"),
                    Ok(Some(m)) => return format!("unexpected {} while flying", m.name()),
                    Ok(None) => return "no outputs for an hour".into(),
                    Err(e) => return e,
                }
            },
            Timing::RealTime => {
                next += period;
                let mut got = false;
                loop {
                    match rx.try_recv() {
                        Ok(Ok(Message::Outputs { outputs: o, .. })) => {
                            outputs = o;
                            got = true;
                        }
                        Ok(Ok(Message::Safe {})) => outputs = RawOutputs::safe(),
                        Ok(Ok(Message::Goodbye { reason })) => return format!("the platform said goodbye: {reason}"),
                        Ok(Ok(m)) => return format!("unexpected {} while flying", m.name()),
                        Ok(Err(e)) => return e,
                        Err(TryRecvError::Empty) => break,
                        Err(TryRecvError::Disconnected) => return "the platform's connection closed".into(),
                    }
                }
                without_outputs = if got { 0 } else { without_outputs + 1 };
                if without_outputs > opts.max_repeated_samples {
                    // The platform went quiet: hold safe outputs until it speaks again.
                    outputs = RawOutputs::safe();
                }
                let now = Instant::now();
                if next > now {
                    std::thread::sleep(next - now);
                } else {
                    next = now;
                }
            }
        }
        if let Err(e) = rig.write(&outputs) {
            return format!("the simulated rig failed: {e}");
        }
        tick += 1;
    }
}
