//! The live where-table: each channel's and each (regime, channel) cell's share of the
//! unexplained error (Σ r² − n, the normalised squared residual above the white-noise floor of 1,
//! counted where it is positive) over the last `horizon_s` of rig time, as
//! [`crate::diagnosis::where_table`] splits a recording.

use crate::diagnosis::where_table::REGIMES;
use shared::channels::{CHANNELS, N_CH};
use shared::shadow::RegimeShare;
use std::collections::VecDeque;

pub const N_REGIMES: usize = REGIMES.len();

/// Σ r² and the sample count.
pub type Sum = (f64, usize);

/// One window's sums: per channel, and (once its regime flags are known) per (regime, channel).
#[derive(Debug, Clone, Default)]
pub struct WindowSums {
    pub chan: [Sum; N_CH],
    pub cells: Option<[[Sum; N_CH]; N_REGIMES]>,
}

impl WindowSums {
    pub fn add(&mut self, r2: &[f64; N_CH]) {
        for (c, s) in self.chan.iter_mut().enumerate() {
            s.0 += r2[c];
            s.1 += 1;
        }
    }
}

/// The windows of the last `span_s`.
pub struct Horizon {
    span_s: f64,
    /// (start, end) rig time and the sums of each window, oldest first.
    windows: VecDeque<(f64, f64, WindowSums)>,
}

/// What a shadow frame shows of the horizon.
pub struct Live {
    pub mean_r2: [f64; N_CH],
    pub share: [f64; N_CH],
    pub regimes: Vec<RegimeShare>,
    pub span_s: f64,
}

impl Horizon {
    pub fn new(span_s: f64) -> Horizon {
        Horizon { span_s, windows: VecDeque::new() }
    }

    /// Adds a finished window (`t0_s`..`t1_s`) and forgets those that ended a horizon before it.
    pub fn push(&mut self, t0_s: f64, t1_s: f64, sums: WindowSums) {
        self.windows.push_back((t0_s, t1_s, sums));
        while self.windows.front().is_some_and(|w| w.0 < t1_s - self.span_s) {
            self.windows.pop_front();
        }
    }

    /// Forgets every window (a new model: its shares start afresh).
    pub fn clear(&mut self) {
        self.windows.clear();
    }

    /// The shares at rig time `now_s`, counting the window under way (`partial`) for the
    /// channels; the `cells` largest (regime, channel) cells.
    pub fn summary(&self, now_s: f64, partial: Option<&WindowSums>, cells: usize) -> Live {
        let mut chan = [(0.0, 0usize); N_CH];
        let mut cell = [[(0.0, 0usize); N_CH]; N_REGIMES];
        for (_, _, w) in &self.windows {
            add(&mut chan, &w.chan);
            if let Some(cs) = &w.cells {
                for (g, row) in cs.iter().enumerate() {
                    add(&mut cell[g], row);
                }
            }
        }
        if let Some(p) = partial {
            add(&mut chan, &p.chan);
        }
        // Shares of the error above the noise: channels (and cells) below it count as none, so
        // the shares lie in [0, 1] and sum to 1. (Signed, a small total over channels just
        // under the noise gave shares of 1000 %.)
        let above = |(s, n): (f64, usize)| (s - n as f64).max(0.0);
        let denom = chan.iter().map(|&x| above(x)).sum::<f64>().max(1e-12);
        let mean_r2 = std::array::from_fn(|c| chan[c].0 / chan[c].1.max(1) as f64);
        let share = std::array::from_fn(|c| above(chan[c]) / denom);
        let cdenom = cell.iter().flatten().map(|&x| above(x)).sum::<f64>().max(1e-12);
        let mut regimes: Vec<RegimeShare> = (0..N_REGIMES)
            .flat_map(|g| (0..N_CH).map(move |c| (g, c)))
            .filter(|&(g, c)| cell[g][c].1 > 0)
            .map(|(g, c)| RegimeShare {
                regime: REGIMES[g].to_string(),
                channel: CHANNELS[c].name.to_string(),
                share: above(cell[g][c]) / cdenom,
                mean_r2: cell[g][c].0 / cell[g][c].1 as f64,
            })
            .collect();
        regimes.sort_by(|a, b| b.share.total_cmp(&a.share));
        regimes.truncate(cells);
        let span_s = self.windows.front().map_or(0.0, |w| (now_s - w.0).max(0.0));
        Live { mean_r2, share, regimes, span_s }
    }
}

fn add(to: &mut [Sum; N_CH], from: &[Sum; N_CH]) {
    for (a, b) in to.iter_mut().zip(from) {
        a.0 += b.0;
        a.1 += b.1;
    }
}
