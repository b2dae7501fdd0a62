//! Whether what the screen shows is the rig now (issue 25: "the live view never lies").
//!
//! Every telemetry frame carries the wall-clock time of the tick it is from
//! (`timing.wall_unix_ns`). At each draw the app asks how old the newest frame it shows is by its
//! own wall clock, and how long the screen will keep showing it: a page drawing one frame a
//! second shows each frame for a second, however fresh it was when drawn. Past
//! [`STALE_AFTER_S`] the top bar says the display is behind, in red, and commands that depend on
//! what the operator sees ask first.
//!
//! It assumes the ground station's clock and the platform's agree (the same PC, or both on NTP);
//! a ground station whose clock runs ahead shows a lag that is not there, and says so in the
//! warning's tooltip. A frame without a wall time (batch runs, sessions recorded before it
//! existed) is never called stale.

use std::collections::VecDeque;

/// Past this age [s] the display is "behind the rig" (issue 25: ~0.5 s).
pub const STALE_AFTER_S: f64 = 0.5;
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
    /// by the platform (0: unknown). Returns the age now shown.
    pub fn on_draw(&mut self, now_unix_s: f64, frame: Option<(f64, u64)>) -> LiveAge {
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
                    stale: behind > STALE_AFTER_S,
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
