//! The WebSocket link to `platform serve`, on native and web alike (ewebsock), with automatic
//! reconnection and exponential back-off. Messages are the protocol types of `shared`.

use shared::protocol::{ClientMessage, ServerMessage};

/// Back-off after a failed or lost connection: doubles from the first to the last [s].
const BACKOFF_FIRST_S: f64 = 0.5;
const BACKOFF_MAX_S: f64 = 8.0;

/// Where the link is.
#[derive(Debug, Clone, PartialEq)]
pub enum Status {
    Connecting {
        attempt: u32,
    },
    Connected,
    /// Waiting `retry_in_s` before the next attempt.
    Waiting {
        reason: String,
        retry_in_s: f64,
    },
}

/// What the link hands the app: a decoded message, or news of the connection.
#[derive(Debug, Clone, PartialEq)]
pub enum Incoming {
    Message(Box<ServerMessage>),
    /// A new connection opened: the app must forget link-bound state (role, authority, replay).
    Opened,
    /// The platform sent something this build cannot decode: its `type` (if it has one) and why.
    Undecodable {
        kind: Option<String>,
        error: String,
    },
}

pub struct Link {
    url: String,
    conn: Option<(ewebsock::WsSender, ewebsock::WsReceiver)>,
    status: Status,
    attempt: u32,
    /// Seconds (of the app's clock) at which to try again.
    retry_at: Option<f64>,
    /// A wait [s] whose start the link did not know (a connect that failed at once, outside
    /// `poll`): the next `poll` starts it. Without this the retry was due at t = wait on the
    /// app's clock, i.e. at once, and a URL that fails synchronously was retried every frame.
    retry_wait_s: Option<f64>,
}

impl Link {
    /// Starts connecting to `url` (`ws://HOST:PORT/ws`). The app polls it every frame and
    /// repaints at least at the telemetry rate.
    pub fn new(url: &str) -> Link {
        let mut l = Link {
            url: url.to_string(),
            conn: None,
            status: Status::Connecting { attempt: 1 },
            attempt: 0,
            retry_at: None,
            retry_wait_s: None,
        };
        l.connect();
        l
    }

    pub fn url(&self) -> &str {
        &self.url
    }

    pub fn status(&self) -> &Status {
        &self.status
    }

    pub fn is_connected(&self) -> bool {
        self.status == Status::Connected
    }

    fn connect(&mut self) {
        self.attempt += 1;
        self.status = Status::Connecting { attempt: self.attempt };
        match ewebsock::connect(self.url.clone(), ewebsock::Options::default()) {
            Ok(c) => self.conn = Some(c),
            Err(e) => self.lost(format!("cannot connect: {e}"), None),
        }
    }

    /// The connection is gone; the next attempt is due `wait` after `now_s`, or after the next
    /// poll when the time is not known.
    fn lost(&mut self, reason: String, now_s: Option<f64>) {
        self.conn = None;
        let wait = (BACKOFF_FIRST_S * 2f64.powi(self.attempt.saturating_sub(1).min(8) as i32)).min(BACKOFF_MAX_S);
        match now_s {
            Some(t) => self.retry_at = Some(t + wait),
            None => {
                self.retry_at = None;
                self.retry_wait_s = Some(wait);
            }
        }
        self.status = Status::Waiting { reason, retry_in_s: wait };
    }

    /// Everything that arrived; reconnects when due. `now_s` is the app's clock [s].
    pub fn poll(&mut self, now_s: f64) -> Vec<Incoming> {
        let mut out = Vec::new();
        if self.conn.is_none() {
            if let Some(w) = self.retry_wait_s.take() {
                self.retry_at = Some(now_s + w);
            }
            if let Some(t) = self.retry_at {
                if now_s >= t {
                    self.retry_at = None;
                    self.connect();
                } else if let Status::Waiting { retry_in_s, .. } = &mut self.status {
                    *retry_in_s = t - now_s;
                }
            }
            return out;
        }
        let mut lost = None;
        if let Some((_, rx)) = &self.conn {
            while let Some(ev) = rx.try_recv() {
                match ev {
                    ewebsock::WsEvent::Opened => {
                        self.status = Status::Connected;
                        self.attempt = 0;
                        out.push(Incoming::Opened);
                    }
                    ewebsock::WsEvent::Message(ewebsock::WsMessage::Text(t)) => {
                        match serde_json::from_str::<ServerMessage>(&t) {
                            Ok(m) => out.push(Incoming::Message(Box::new(m))),
                            Err(e) => out.push(undecodable(&t, e)),
                        }
                    }
                    ewebsock::WsEvent::Message(_) => {}
                    ewebsock::WsEvent::Error(e) => {
                        lost = Some(e);
                        break;
                    }
                    ewebsock::WsEvent::Closed => {
                        lost = Some("closed by the platform".to_string());
                        break;
                    }
                }
            }
        }
        if let Some(reason) = lost {
            self.lost(reason, Some(now_s));
        }
        out
    }

    /// Sends `m` if connected; false if not (the caller shows it).
    pub fn send(&mut self, m: &ClientMessage) -> bool {
        if !self.is_connected() {
            return false;
        }
        match (&mut self.conn, serde_json::to_string(m)) {
            (Some((tx, _)), Ok(text)) => {
                tx.send(ewebsock::WsMessage::Text(text));
                true
            }
            _ => false,
        }
    }
}

/// What the app is told of a message it cannot decode: its `type` read loosely (a newer platform's
/// message decodes as JSON even when a field is new to this build), and serde's reason.
pub fn undecodable(text: &str, e: serde_json::Error) -> Incoming {
    let kind = serde_json::from_str::<serde_json::Value>(text)
        .ok()
        .and_then(|v| v.get("type").and_then(|t| t.as_str()).map(str::to_string));
    Incoming::Undecodable { kind, error: e.to_string() }
}

#[cfg(test)]
mod tests;
