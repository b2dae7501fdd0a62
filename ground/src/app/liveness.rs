//! Whether what the screen shows is the rig now (issue 25: "the live view never lies").
//!
//! Every telemetry frame carries the wall-clock time of the tick it is from
//! (`timing.wall_unix_ns`). At each draw the app asks how old the newest frame it shows is by its
//! own wall clock, and how long the screen will keep showing it: a page drawing one frame a
//! second shows each frame for a second, however fresh it was when drawn. Past
//! [`STALE_AFTER_S`] at the draw, or [`STALE_ON_SCREEN_S`] by the next one, the top bar says the
//! display is behind, in red, and commands that depend on what the operator sees ask first.
//!
//! A page that stays behind asks the platform for fewer frames ([`RateGovernor`]): half the
//! rate every few seconds it is behind, down to [`MIN_RATE_HZ`], and back up once it has kept
//! up for a while. The platform sheds the rest (every frame still goes into the session); the
//! plots keep every frame that arrives.
//!
//! It assumes the ground station's clock and the platform's agree (the same PC, or both on NTP);
//! a ground station whose clock runs ahead shows a lag that is not there, and says so in the
//! warning's tooltip. A frame without a wall time (batch runs, sessions recorded before it
//! existed) is never called stale.

use std::collections::VecDeque;

/// Past this age at the draw [s], more than a frame period, the display is "behind the rig"
/// (issue 25: ~0.5 s)...
pub const STALE_AFTER_S: f64 = 0.5;
/// ...and past this age before the next draw [s]: a page that redraws every 0.3 s (headless
/// Chromium on SwiftShader here) shows fresh frames for up to 0.3 s more, which is not a lag
/// an operator steers wrongly by; one that redraws once a second is.
pub const STALE_ON_SCREEN_S: f64 = 1.0;
/// The span of recent draw intervals that says how long a drawn frame stays on screen [s]:
/// long enough to cover one slow frame of a page drawing at 1 Hz, short enough that a page
/// that has caught up stops warning within it.
const INTERVAL_SPAN_S: f64 = 2.0;

/// What the top bar and the tests are told about the display's age.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LiveAge {
    /// Rig time of the newest live frame drawn [s].
    pub rig_t_s: Option<f64>,
    /// Age of that frame by the wall clock when it was drawn [s] (None: no wall time known).
    pub lag_s: Option<f64>,
    /// How old the screen's content may get before the next draw: `lag_s` plus the longest
    /// recent interval between draws [s].
    pub behind_s: Option<f64>,
    /// Whether the "behind the rig" warning shows.
    pub stale: bool,
}

/// Draw times and the age of what was drawn.
#[derive(Debug, Default)]
pub struct Liveness {
    /// (wall time of a draw [Unix s], interval since the draw before [s]).
    draws: VecDeque<(f64, f64)>,
    age: LiveAge,
}

impl Liveness {
    /// A draw at `now_unix_s` of the live frame from rig time `rig_t_s`, stamped `frame_unix_ns`
    /// by the platform (0: unknown), frames coming at `rate_hz`. Returns the age now shown. A
    /// frame may be one frame period old before the next one is due: that much is not a lag.
    pub fn on_draw(&mut self, now_unix_s: f64, frame: Option<(f64, u64)>, rate_hz: f64) -> LiveAge {
        let period = if rate_hz.is_finite() && rate_hz > 0.0 { 1.0 / rate_hz } else { 0.0 };
        let dt = self.draws.back().map_or(0.0, |(t, _)| (now_unix_s - t).max(0.0));
        self.draws.push_back((now_unix_s, dt));
        while self.draws.front().is_some_and(|(t, _)| now_unix_s - t > INTERVAL_SPAN_S) && self.draws.len() > 2 {
            self.draws.pop_front();
        }
        let interval = self.draws.iter().map(|d| d.1).fold(0.0, f64::max);
        self.age = match frame {
            Some((rig_t_s, wall_ns)) if wall_ns > 0 => {
                // A ground clock behind the platform's would give a negative age: not a lag.
                let lag = (now_unix_s - wall_ns as f64 * 1e-9).max(0.0);
                let behind = lag + interval;
                LiveAge {
                    rig_t_s: Some(rig_t_s),
                    lag_s: Some(lag),
                    behind_s: Some(behind),
                    stale: lag > STALE_AFTER_S + period || behind > STALE_ON_SCREEN_S + period,
                }
            }
            Some((rig_t_s, _)) => LiveAge { rig_t_s: Some(rig_t_s), ..LiveAge::default() },
            None => LiveAge::default(),
        };
        self.age
    }

    /// The age at the last draw.
    pub fn age(&self) -> LiveAge {
        self.age
    }
}

/// The lowest telemetry rate a page that cannot keep up falls back to [Hz].
pub const MIN_RATE_HZ: f64 = 5.0;
/// How long the display must stay behind before the rate halves, and stay live before it
/// doubles back [s].
const SLOWER_AFTER_S: f64 = 3.0;
const FASTER_AFTER_S: f64 = 10.0;

/// Lowers the telemetry rate while the display is behind, and raises it back to the one the
/// operator chose once it keeps up.
#[derive(Debug, Default)]
pub struct RateGovernor {
    /// The rate asked for now [Hz] (None: the operator's own).
    pub lowered_hz: Option<f64>,
    /// Since when the display has been behind / live [Unix s].
    since: Option<(bool, f64)>,
}

impl RateGovernor {
    /// The rate to ask for after a draw at `now` with the display `stale` or not, when the
    /// operator chose `chosen_hz`; Some only when it changes.
    pub fn update(&mut self, now: f64, stale: bool, chosen_hz: f64) -> Option<f64> {
        let since = match self.since {
            Some((s, t)) if s == stale => t,
            _ => {
                self.since = Some((stale, now));
                now
            }
        };
        let current = self.lowered_hz.unwrap_or(chosen_hz);
        if stale && now - since >= SLOWER_AFTER_S && current > MIN_RATE_HZ {
            let next = (current / 2.0).max(MIN_RATE_HZ);
            self.lowered_hz = Some(next);
            self.since = Some((stale, now));
            return Some(next);
        }
        if !stale && now - since >= FASTER_AFTER_S && self.lowered_hz.is_some() {
            let next = current * 2.0;
            self.since = Some((stale, now));
            if next >= chosen_hz {
                self.lowered_hz = None;
                return Some(chosen_hz);
            }
            self.lowered_hz = Some(next);
            return Some(next);
        }
        None
    }

    /// The operator chose a rate (or a new connection started): it stands as chosen.
    pub fn reset(&mut self) {
        *self = RateGovernor::default();
    }
}

/// The wall clock [Unix s] (the browser's `Date.now()` on the web).
pub fn wall_now_unix_s() -> f64 {
    web_time::SystemTime::now().duration_since(web_time::UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64())
}

/// "12 s" / "1.4 s" / "0.6 s": a lag as the top bar says it.
pub fn lag_words(s: f64) -> String {
    if s >= 10.0 { format!("{s:.0} s") } else { format!("{s:.1} s") }
}

#[cfg(test)]
mod tests;
