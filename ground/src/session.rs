//! The client session: everything about talking to the platform, apart from what is drawn.
//! It owns the [`Link`] and the [`Store`], sends the handshake on every new connection
//! (subscribe, re-authenticate, history, sessions), heartbeats while operator, asks for
//! authority again after a reconnect, numbers commands with increasing ids, keeps the log of
//! what was sent (and the set of commands that could not go out), and refreshes the platform
//! history after acks and periodically.
//!
//! The session has no clock of its own: [`Session::poll`] is given the app's (egui's input
//! time), so tests drive it with any times they like.

use crate::link::{Incoming, Link};
use crate::store::Store;
use shared::mode::Command;
use shared::protocol::{ClientMessage, PROTOCOL_VERSION, ReplayAction, Role, ServerMessage};
use std::collections::BTreeSet;

#[cfg(test)]
mod tests;

/// Heartbeat period while operator [s]: the platform's link watchdog trips after 5 s of silence
/// (docs/protocol.md, "The watchdog"); 2 Hz leaves ten chances.
pub const HEARTBEAT_PERIOD_S: f64 = 0.5;
/// Most client messages kept for [`Session::sent`] (memory stays bounded in long sessions:
/// heartbeats alone are 7200 an hour).
pub const MAX_SENT_LOG: usize = 4096;
/// The platform history is asked for this long after an ack [s] (acks of one command come in a
/// burst: one request covers them) ...
pub const HISTORY_AFTER_ACK_S: f64 = 0.3;
/// ... and at least this often [s] (other operators' commands).
pub const HISTORY_PERIOD_S: f64 = 5.0;

pub struct Session {
    store: Store,
    link: Option<Link>,
    sent: Vec<ClientMessage>,
    next_id: u64,
    /// Ids of commands that could not go out (no connection), for the history.
    unsent: BTreeSet<u64>,
    /// The app's clock [s], as last given to [`Session::poll`].
    now_s: f64,
    last_heartbeat_s: f64,
    /// The token last sent, re-sent on every new connection (re-authentication).
    token: Option<String>,
    /// Whether this client held authority when its link dropped: asked for again (never taken
    /// over) once it is an operator on the new connection.
    want_authority: bool,
    /// A notice from the ground station itself (not the platform), e.g. "not connected".
    notice: Option<String>,
    /// Platform messages this build could not decode since it started.
    undecodable: u64,
    /// When the platform history is to be asked for again [s of the app's clock]: soon after
    /// every ack, and every [`HISTORY_PERIOD_S`] anyway, so it is current without a click.
    history_due_s: Option<f64>,
    last_history_s: f64,
}

impl Default for Session {
    fn default() -> Self {
        Session::offline()
    }
}

impl Session {
    /// A session with no link: everything it tries to send is recorded in [`Session::sent`].
    pub fn offline() -> Session {
        Session {
            store: Store::default(),
            link: None,
            sent: Vec::new(),
            next_id: 1,
            unsent: BTreeSet::new(),
            now_s: 0.0,
            last_heartbeat_s: f64::NEG_INFINITY,
            token: None,
            want_authority: false,
            notice: None,
            undecodable: 0,
            history_due_s: None,
            last_history_s: f64::NEG_INFINITY,
        }
    }

    /// Authenticates with `token` on every connection and asks for command authority.
    pub fn with_operator_token(mut self, token: String) -> Session {
        self.token = Some(token);
        self.want_authority = true;
        self
    }

    /// Starts (or restarts) the link to `url`.
    pub fn connect(&mut self, url: &str) {
        self.link = Some(Link::new(url));
        self.store.reset_link();
    }

    pub fn store(&self) -> &Store {
        &self.store
    }

    /// The store, for what the operator does to the local view only (acknowledging alerts,
    /// dismissing the platform's last error).
    pub fn store_mut(&mut self) -> &mut Store {
        &mut self.store
    }

    pub fn link(&self) -> Option<&Link> {
        self.link.as_ref()
    }

    /// The WebSocket address of the link, if there is one.
    pub fn link_url(&self) -> Option<String> {
        self.link.as_ref().map(|l| l.url().to_string())
    }

    pub fn is_connected(&self) -> bool {
        self.link.as_ref().is_some_and(|l| l.is_connected())
    }

    /// Every message the session sent or tried to send (the most recent [`MAX_SENT_LOG`]).
    pub fn sent(&self) -> &[ClientMessage] {
        &self.sent
    }

    /// Whether command `id` could not go out (no connection).
    pub fn is_unsent(&self, id: u64) -> bool {
        self.unsent.contains(&id)
    }

    /// Whether this client holds command authority.
    pub fn holds_authority(&self) -> bool {
        matches!((&self.store.authority, &self.store.client), (Some(a), Some(c)) if a == c)
    }

    pub fn notice(&self) -> Option<&str> {
        self.notice.as_deref()
    }

    /// Platform messages this build could not decode since it started.
    pub fn undecodable(&self) -> u64 {
        self.undecodable
    }

    pub fn set_notice(&mut self, notice: String) {
        self.notice = Some(notice);
    }

    pub fn clear_notice(&mut self) {
        self.notice = None;
    }

    /// Sets the app's clock to `now_s` and returns what the link delivered (nothing without a
    /// link); each item goes back through [`Session::incoming`].
    pub fn poll(&mut self, now_s: f64) -> Vec<Incoming> {
        self.now_s = now_s;
        match self.link.as_mut() {
            Some(link) => link.poll(now_s),
            None => Vec::new(),
        }
    }

    /// What is due at the clock of the last [`Session::poll`]: a heartbeat, a history refresh.
    pub fn timers(&mut self) {
        self.heartbeat();
        self.refresh_history();
    }

    /// Handles what the link delivered. A new connection is subscribed at `rate_hz`.
    pub fn incoming(&mut self, inc: Incoming, rate_hz: f64) {
        match inc {
            Incoming::Opened => self.on_opened(rate_hz),
            Incoming::Message(m) => self.apply(*m),
            Incoming::Undecodable { kind, error } => {
                // A stale page (built before the platform's protocol changed) would otherwise
                // wait for ever on a message it dropped: say which, why, and what to do.
                self.undecodable += 1;
                let what = kind.map(|k| format!("a `{k}` message")).unwrap_or_else(|| "a message".into());
                self.notice = Some(format!(
                    "{what} from the platform could not be decoded by this ground station ({error}; {} so far): \
                     it is older or newer than the platform; reload the page (the platform serves its own ground station)",
                    self.undecodable
                ));
            }
        }
    }

    /// Feeds one server message, as if the link had delivered it.
    pub fn apply(&mut self, m: ServerMessage) {
        if matches!(m, ServerMessage::Ack { .. }) {
            // The history shows every command's latest status: ask again once this burst of
            // acks is over.
            self.history_due_s.get_or_insert(self.now_s + HISTORY_AFTER_ACK_S);
        }
        let hello_operator = matches!(&m, ServerMessage::Hello { role: Role::Operator, .. });
        if let ServerMessage::Hello { protocol_version, .. } = &m
            && *protocol_version != PROTOCOL_VERSION
        {
            // docs/protocol.md: a client should refuse a version it does not know; this one
            // goes on (to show what it can) and says so.
            self.notice = Some(format!(
                "the platform speaks protocol version {protocol_version}, this ground station {PROTOCOL_VERSION}: expect refusals"
            ));
        }
        self.store.apply(m);
        if hello_operator && self.want_authority {
            self.want_authority = false;
            self.send(ClientMessage::RequestAuthority { take_over: false });
        }
    }

    /// Sends `m` (recorded in [`Session::sent`] whether or not it went out); false when not
    /// connected, which the top bar shows.
    pub fn send(&mut self, m: ClientMessage) -> bool {
        let ok = self.link.as_mut().is_some_and(|l| l.send(&m));
        // Background requests (heartbeats, history refreshes) do not nag when offline.
        if !ok && !matches!(m, ClientMessage::Heartbeat | ClientMessage::History) {
            self.notice = Some(format!("not sent ({}): not connected", m.type_name()));
        }
        self.sent.push(m);
        if self.sent.len() > MAX_SENT_LOG {
            // Drop the oldest half at once: amortised O(1) per message.
            self.sent.drain(..MAX_SENT_LOG / 2);
        }
        ok
    }

    /// Sends a command with the next id and notes it for the ack lifecycle; returns the id.
    pub fn command(&mut self, command: Command) -> u64 {
        let id = self.next_id;
        self.next_id += 1;
        self.store.note_sent(id, describe(&command));
        if !self.send(ClientMessage::Command { id, command }) {
            self.unsent.insert(id);
            while self.unsent.len() > crate::store::MAX_EVENTS {
                self.unsent.pop_first();
            }
        }
        id
    }

    /// Authenticates with `token`, and again on every new connection.
    pub fn authenticate(&mut self, token: String) {
        self.token = Some(token.clone());
        self.send(ClientMessage::Authenticate { token });
    }

    /// Opens a recorded session for replay. The replay views wait for its first frame (the
    /// platform sends the one at the start with the state).
    pub fn open_replay(&mut self, session: String) {
        self.store.begin_open();
        self.send(ClientMessage::ReplayOpen { session });
    }

    /// Back to live.
    pub fn close_replay(&mut self) {
        self.store.end_replay();
        self.send(ClientMessage::ReplayClose);
    }

    /// One seek to `t_s` (exactly where asked), then one range query that refills `channels`
    /// over the `window_s` before it.
    pub fn seek(&mut self, t_s: f64, window_s: f64, channels: &[crate::store::Channel]) {
        let window_s = window_s.clamp(0.0, shared::protocol::MAX_SEEK_WINDOW_S);
        self.send(ClientMessage::ReplayControl { control: ReplayAction::Seek { t_s, window_s } });
        if let Some(req) = self.store.begin_seek(t_s, window_s, channels) {
            let fields: Vec<String> = req.channels.iter().map(|c| c.field().0).collect();
            let (first, rest) = fields.split_first().map(|(f, r)| (f.clone(), r.to_vec())).unwrap_or_default();
            self.send(ClientMessage::RangeQuery {
                session: req.session,
                field: first,
                t0_s: req.t0_s,
                t1_s: req.t1_s,
                buckets: req.buckets,
                fields: rest,
            });
        }
    }

    /// A new connection: forget what belonged to the old one, then subscribe, re-authenticate
    /// and ask for what the panels show.
    fn on_opened(&mut self, rate_hz: f64) {
        self.want_authority |= self.holds_authority();
        self.store.reset_link();
        self.notice = None;
        self.send(ClientMessage::Subscribe { rate_hz });
        if let Some(t) = self.token.clone() {
            self.send(ClientMessage::Authenticate { token: t });
        }
        self.send(ClientMessage::History);
        self.send(ClientMessage::ListSessions);
    }

    /// A heartbeat every [`HEARTBEAT_PERIOD_S`] while this client is an operator (tried while
    /// the link is down too: it costs nothing, and the role is only forgotten on a new one).
    fn heartbeat(&mut self) {
        if self.store.role == Some(Role::Operator) && self.now_s - self.last_heartbeat_s >= HEARTBEAT_PERIOD_S {
            self.last_heartbeat_s = self.now_s;
            self.send(ClientMessage::Heartbeat);
        }
    }

    /// Asks for the platform history when due (after acks, and periodically while connected).
    fn refresh_history(&mut self) {
        let after_ack = self.history_due_s.is_some_and(|t| self.now_s >= t);
        let periodic = self.is_connected() && self.now_s - self.last_history_s >= HISTORY_PERIOD_S;
        if after_ack || periodic {
            self.history_due_s = None;
            self.last_history_s = self.now_s;
            self.send(ClientMessage::History);
        }
    }
}

/// A command in a few words, for the history.
pub fn describe(c: &Command) -> String {
    match c {
        Command::SetMode { mode, confirm } => {
            format!("mode {}{}", mode.name(), if *confirm { " (confirmed)" } else { "" })
        }
        Command::SetGains { gains } => format!("gains Gp {:?} Gr {:?} γ {}", gains.gp, gains.gr, gains.gamma),
        Command::SetAttitudeTarget { euler_deg } => {
            format!("target φ {:.1}° θ {:.1}° ψ {:.1}°", euler_deg[0], euler_deg[1], euler_deg[2])
        }
        Command::SetWheelBias { rpm } => format!("wheel bias {rpm} rpm"),
        Command::Excitation { amplitude_n_m, frequency_hz, duration_s } => {
            format!("excitation {amplitude_n_m:?} N m, {frequency_hz} Hz, {duration_s} s")
        }
        Command::ThrusterPulse { valve, duration_s, .. } => format!("pulse valve {valve}, {duration_s} s"),
        Command::OverrideInterlock { interlock, overridden, .. } => {
            format!("{} {interlock:?}", if *overridden { "override" } else { "restore" })
        }
        Command::SetAttitudeSource { source } => format!("attitude source {source:?}"),
        Command::MomentumDump { confirm } => format!("momentum dump{}", if *confirm { " (confirmed)" } else { "" }),
        Command::SetAutoDump { enabled } => format!("auto dump {}", if *enabled { "on" } else { "off" }),
        other => other.name().replace('_', " "),
    }
}
