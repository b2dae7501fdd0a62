//! What the end-to-end tests share: a real `platform serve` process on a free port, and a
//! real WebSocket client with the waits the tests need.
#![allow(dead_code)]

use serde_json::{Value, json};
use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

pub struct Platform {
    pub child: Child,
    pub port: u16,
    pub dir: PathBuf,
    pub token: String,
}

impl Drop for Platform {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

pub fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("iacs-e2e-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join("sessions")).expect("tmp dir");
    d
}

/// Starts `platform serve` on a free port with a link config whose watchdog is `watchdog_s`.
pub fn start(name: &str, watchdog_s: f64) -> Platform {
    let dir = tmp(name);
    let link =
        include_str!("../../../assets/link.toml").replace("watchdog_s = 5.0", &format!("watchdog_s = {watchdog_s}"));
    std::fs::write(dir.join("link.toml"), link).expect("link.toml");
    start_in(dir)
}

pub fn start_in(dir: PathBuf) -> Platform {
    start_with(dir, &[])
}

/// `start_in` with more arguments for `platform serve`.
pub fn start_with(dir: PathBuf, extra: &[&str]) -> Platform {
    let mut child = Command::new(env!("CARGO_BIN_EXE_platform"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .arg("serve")
        .args(if extra.iter().any(|a| *a == "--rig" || *a == "--rig-connect") {
            &[][..]
        } else {
            &["--rig", "../assets/iacs.toml"][..]
        })
        .args(["--bind", "127.0.0.1:0"])
        .args(if extra.contains(&"--duration") { &[][..] } else { &["--duration", "120"][..] })
        // The demo session a fresh folder gets would be one more session in every list; the
        // test of it asks for it with the test-only marker `--demo-session`.
        .args(if extra.contains(&"--demo-session") { &[][..] } else { &["--no-demo-session"][..] })
        .arg("--sessions")
        .arg(dir.join("sessions"))
        .arg("--token-file")
        .arg(dir.join("token"))
        .arg("--link")
        .arg(dir.join("link.toml"))
        .args(extra.iter().filter(|a| **a != "--demo-session"))
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("start platform serve");
    let out = child.stdout.take().expect("stdout");
    let mut lines = BufReader::new(out).lines();
    let mut port = None;
    for line in lines.by_ref() {
        let line = line.expect("stdout line");
        println!("platform: {line}");
        if let Some(rest) = line.strip_prefix("serving on http://127.0.0.1:") {
            port = rest.split(' ').next().and_then(|p| p.parse().ok());
            break;
        }
    }
    std::thread::spawn(move || for _ in lines {});
    let port = port.expect("platform printed its port");
    let token = std::fs::read_to_string(dir.join("token")).expect("token file").trim().to_string();
    Platform { child, port, dir, token }
}

pub struct Client {
    pub ws: WebSocket<MaybeTlsStream<TcpStream>>,
}

impl Client {
    pub fn connect(p: &Platform) -> Client {
        let (ws, _) = tungstenite::connect(format!("ws://127.0.0.1:{}/ws", p.port)).expect("connect");
        if let MaybeTlsStream::Plain(s) = ws.get_ref() {
            s.set_read_timeout(Some(Duration::from_millis(200))).expect("timeout");
        }
        Client { ws }
    }

    pub fn send(&mut self, v: Value) {
        self.ws.send(Message::text(v.to_string())).expect("send");
    }

    pub fn send_raw(&mut self, m: Message) {
        self.ws.send(m).expect("send");
    }

    /// The close frame the platform sends within `secs` (code and reason), or `None`; an error
    /// other than a read timeout fails the test (a reset instead of a Close).
    pub fn close_frame(&mut self, secs: f64) -> Option<(u16, String)> {
        let end = Instant::now() + Duration::from_secs_f64(secs);
        while Instant::now() < end {
            match self.ws.read() {
                Ok(Message::Close(Some(f))) => return Some((u16::from(f.code), f.reason.to_string())),
                Ok(_) => {}
                Err(tungstenite::Error::Io(e))
                    if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {}
                Err(e) => panic!("expected a close frame, got {e}"),
            }
        }
        None
    }

    /// Next message for which `f` holds, within `secs`.
    pub fn until(&mut self, secs: f64, what: &str, f: impl FnMut(&Value) -> bool) -> Value {
        self.try_until_named(secs, what, f).unwrap_or_else(|| panic!("no {what} within {secs} s"))
    }

    /// Like `until`, but `None` on time-out.
    pub fn try_until(&mut self, secs: f64, f: impl FnMut(&Value) -> bool) -> Option<Value> {
        self.try_until_named(secs, "a message", f)
    }

    pub fn try_until_named(&mut self, secs: f64, what: &str, mut f: impl FnMut(&Value) -> bool) -> Option<Value> {
        let end = Instant::now() + Duration::from_secs_f64(secs);
        while Instant::now() < end {
            match self.ws.read() {
                Ok(Message::Text(t)) => {
                    let v: Value = serde_json::from_str(&t).expect("server sends JSON");
                    if f(&v) {
                        return Some(v);
                    }
                }
                Ok(Message::Close(c)) => panic!("closed while waiting for {what}: {c:?}"),
                Ok(_) => {}
                Err(tungstenite::Error::Io(e))
                    if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {}
                Err(e) => panic!("socket error while waiting for {what}: {e}"),
            }
        }
        None
    }

    pub fn of_type(&mut self, secs: f64, ty: &str) -> Value {
        self.until(secs, ty, |v| v["type"] == ty)
    }

    pub fn error(&mut self) -> String {
        let v = self.of_type(5.0, "error");
        v["reason"].as_str().unwrap_or_default().to_string()
    }

    pub fn ack(&mut self, id: u64, status: &str) -> Value {
        self.until(90.0, &format!("ack {id} {status}"), |v| {
            v["type"] == "ack" && v["id"] == id && v["status"] == status
        })
    }

    pub fn operator(&mut self, p: &Platform) {
        self.send(json!({"type": "authenticate", "token": p.token}));
        let h = self.until(5.0, "operator hello", |v| v["type"] == "hello" && v["role"] == "operator");
        assert_eq!(h["protocol_version"], shared::protocol::PROTOCOL_VERSION);
        self.send(json!({"type": "request_authority"}));
        self.of_type(5.0, "authority");
    }

    pub fn mode(&mut self) -> String {
        let t = self.of_type(5.0, "telemetry");
        t["frame"]["mode"].as_str().unwrap_or_default().to_string()
    }

    /// Proves the connection is still open and answered.
    pub fn alive(&mut self) {
        self.send(json!({"type": "history"}));
        self.of_type(5.0, "history");
    }
}
