//! What the link and soak benchmarks share: a real `platform serve` process (this executable) on
//! a free loopback port, its CPU time and resident memory read from `/proc`, and a WebSocket
//! client speaking the protocol's own types over a real socket.

use anyhow::{Context, Result, anyhow, bail};
use shared::protocol::{ClientMessage, ServerMessage};
use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

/// A `platform serve` child process.
pub struct Served {
    child: Child,
    pub port: u16,
    pub token: String,
    pub sessions: PathBuf,
}

impl Served {
    /// Starts `platform serve` with the rig `config`, sessions and token under `dir`, for
    /// `duration_s`, with `extra` arguments; returns once it prints its port.
    pub fn start(dir: &Path, config: &Path, duration_s: f64, extra: &[String]) -> Result<Served> {
        let sessions = dir.join("sessions");
        std::fs::create_dir_all(&sessions).with_context(|| format!("{}: cannot create", sessions.display()))?;
        let token_file = dir.join("token");
        let exe = std::env::current_exe().context("cannot find this executable to start `platform serve`")?;
        let mut child = Command::new(exe)
            .arg("serve")
            .arg("--config")
            .arg(config)
            .args(["--bind", "127.0.0.1:0", "--duration", &duration_s.to_string(), "--no-demo-session"])
            .arg("--sessions")
            .arg(&sessions)
            .arg("--token-file")
            .arg(&token_file)
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .context("cannot start `platform serve`")?;
        let out = child.stdout.take().ok_or_else(|| anyhow!("no stdout from `platform serve`"))?;
        let mut lines = BufReader::new(out).lines();
        let mut port = None;
        for line in lines.by_ref() {
            let line = line.context("reading `platform serve`'s output")?;
            if let Some(rest) = line.strip_prefix("serving on http://127.0.0.1:") {
                port = rest.split(' ').next().and_then(|p| p.parse().ok());
                break;
            }
        }
        // Keep draining its output so it never blocks on a full pipe.
        std::thread::spawn(move || lines.for_each(drop));
        let Some(port) = port else {
            let status = child.wait().ok();
            bail!("`platform serve` ended without printing its port (exit: {status:?})");
        };
        let token = std::fs::read_to_string(&token_file)
            .with_context(|| format!("{}: the operator token", token_file.display()))?
            .trim()
            .to_string();
        Ok(Served { child, port, token, sessions })
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// User + system CPU time of the server so far [s].
    pub fn cpu_s(&self) -> Option<f64> {
        cpu_s_of(&format!("/proc/{}/stat", self.pid()))
    }

    /// Resident memory of the server now [B].
    pub fn rss_bytes(&self) -> Option<u64> {
        rss_of(&format!("/proc/{}/status", self.pid()))
    }

    /// Asks it to stop (SIGTERM: it finishes its session) and waits up to `timeout`.
    pub fn stop(mut self, timeout: Duration) -> Result<ExitStatus> {
        // SAFETY: `kill` with a child's pid and a signal number has no memory effects.
        unsafe {
            libc::kill(self.child.id() as libc::pid_t, libc::SIGTERM);
        }
        let end = Instant::now() + timeout;
        loop {
            if let Some(status) = self.child.try_wait()? {
                return Ok(status);
            }
            if Instant::now() > end {
                let _ = self.child.kill();
                bail!("`platform serve` did not stop within {timeout:?} of SIGTERM (killed)");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Served {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// The `.mcap` files in `dir`.
pub fn mcaps(dir: &Path) -> Vec<PathBuf> {
    let Ok(rd) = std::fs::read_dir(dir) else { return Vec::new() };
    rd.flatten().map(|e| e.path()).filter(|p| p.extension().is_some_and(|x| x == "mcap")).collect()
}

/// User + system CPU time from a `/proc/PID/stat` file [s].
pub fn cpu_s_of(stat: &str) -> Option<f64> {
    let text = std::fs::read_to_string(stat).ok()?;
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = text.get(text.rfind(')')? + 2..)?;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    // SAFETY: sysconf only reads a system constant.
    let per_s = unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64;
    (per_s > 0.0).then(|| ticks / per_s)
}

/// `VmRSS` from a `/proc/PID/status` file [B].
pub fn rss_of(status: &str) -> Option<u64> {
    let text = std::fs::read_to_string(status).ok()?;
    let line = text.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// The wall clock now [Unix ns].
pub fn unix_ns() -> u64 {
    crate::link::control_loop::unix_ns()
}

/// A protocol client over a real WebSocket.
pub struct Client {
    ws: WebSocket<MaybeTlsStream<TcpStream>>,
}

impl Client {
    /// Connects to `/ws` on `port`; reads wait at most `read_timeout`.
    pub fn connect(port: u16, read_timeout: Duration) -> Result<Client> {
        let (ws, _) = tungstenite::connect(format!("ws://127.0.0.1:{port}/ws"))
            .with_context(|| format!("cannot connect to ws://127.0.0.1:{port}/ws"))?;
        if let MaybeTlsStream::Plain(s) = ws.get_ref() {
            s.set_read_timeout(Some(read_timeout))?;
            s.set_nodelay(true)?;
        }
        Ok(Client { ws })
    }

    pub fn send(&mut self, m: &ClientMessage) -> Result<()> {
        let text = serde_json::to_string(m)?;
        self.ws.send(Message::text(text)).context("send")
    }

    /// The next message, `None` when the read timed out. A message the protocol's types do not
    /// read is an error (the platform sent something undocumented).
    pub fn recv(&mut self) -> Result<Option<ServerMessage>> {
        match self.ws.read() {
            Ok(Message::Text(t)) => {
                serde_json::from_str(&t).map(Some).with_context(|| format!("unreadable server message: {t:.200}"))
            }
            Ok(Message::Close(f)) => bail!("the platform closed the connection: {f:?}"),
            Ok(_) => Ok(None),
            Err(tungstenite::Error::Io(e))
                if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) =>
            {
                Ok(None)
            }
            Err(e) => Err(e).context("read"),
        }
    }

    /// Messages until `f` returns `Some`, within `timeout`.
    pub fn until<T>(&mut self, timeout: Duration, mut f: impl FnMut(&ServerMessage) -> Option<T>) -> Result<T> {
        let end = Instant::now() + timeout;
        while Instant::now() < end {
            if let Some(m) = self.recv()?
                && let Some(v) = f(&m)
            {
                return Ok(v);
            }
        }
        bail!("no expected message within {timeout:?}")
    }

    pub fn close(mut self) {
        let _ = self.ws.close(None);
        let _ = self.ws.flush();
    }
}

/// p-quantile (0..=1) of `v`, sorted in place; NaN when empty.
pub fn quantile(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_unstable_by(f64::total_cmp);
    let i = ((v.len() - 1) as f64 * p).round() as usize;
    v[i]
}
