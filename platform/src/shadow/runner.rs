//! The shadow's re-simulation, one telemetry frame at a time. It does what the diagnosis does to a
//! recording ([`crate::diagnosis::evaluate`]), on the rig's last seconds instead of a file:
//! consecutive windows of `[windows] length_s`, each started from the state estimated from the
//! readings around its start and refined with the model over its first ticks, then run open loop
//! on the rig's commands; each tick's readings are compared with the model's, the difference
//! divided by the channel's noise σ. Every tick is in exactly one window; a window's start waits
//! for the few ticks its start state needs, then catches up.

use super::config::ShadowConfig;
use super::horizon::{Horizon, WindowSums};
use crate::diagnosis::config::DiagnosisConfig;
use crate::diagnosis::evaluate::{Dataset, Prepared, Window, noise_sigma_of, predict, wrap};
use crate::diagnosis::library::ModelSpec;
use crate::diagnosis::log::{Log, commands_of, readings_of};
use crate::diagnosis::where_table::regime_flags;
use crate::sim::model::commands::Commands;
use crate::sim::model::plant::PlantState;
use shared::channels::{GROUPS, N_CH, is_angle};
use shared::shadow::{N_GROUPS, ShadowFrame, ShadowSample};
use shared::telemetry::Telemetry;
use std::collections::VecDeque;

/// One tick of the rig as the shadow keeps it.
#[derive(Debug, Clone)]
struct Row {
    t_s: f64,
    cmd: Commands,
    y: [f64; N_CH],
    est_q: [f64; 4],
}

/// The window being simulated.
struct Active {
    /// Tick (telemetry `seq`) the window starts at.
    start: u64,
    /// The next tick whose commands are applied.
    next: u64,
    state: PlantState,
    sigma: [f64; N_CH],
    /// Normalised squared residuals, one row per compared tick (`start + 1 ..`).
    r2: Vec<[f64; N_CH]>,
    sums: WindowSums,
}

/// A finished window waiting for the ticks after it that its regime flags need.
struct Finished {
    start: u64,
    len: usize,
    /// Normalised squared residuals, one row per compared tick (`start + 1 ..= start + len`).
    r2: Vec<[f64; N_CH]>,
    sums: WindowSums,
}

/// Accumulates one series sample.
#[derive(Default)]
struct SeriesAcc {
    sum: [f64; N_GROUPS],
    n: usize,
}

/// The reference model beside the rig.
pub struct ShadowRunner {
    cfg: ShadowConfig,
    diag: DiagnosisConfig,
    model: Prepared,
    model_name: String,
    revision: u32,
    dt_s: f64,
    /// Ticks before / after a window's start its start state needs.
    pre: usize,
    post: usize,
    window_len: usize,
    rows: VecDeque<Row>,
    /// `seq` of `rows[0]`.
    base: u64,
    /// `seq` of the first frame since the last (re)start.
    first: Option<u64>,
    /// The first window has started: a restart after a gap skips no start-up time.
    started: bool,
    next_start: Option<u64>,
    active: Option<Active>,
    finished: VecDeque<Finished>,
    horizon: Horizon,
    series: Vec<ShadowSample>,
    series_acc: SeriesAcc,
    next_sample_t: f64,
    next_publish_t: f64,
    latest: Option<Latest>,
    dropped: u64,
}

#[derive(Clone)]
struct Latest {
    t_s: f64,
    window_t0_s: f64,
    measured: [f64; N_CH],
    predicted: [f64; N_CH],
    q: [f64; 4],
    sigma: [f64; N_CH],
}

impl ShadowRunner {
    /// A shadow of `model` (named `name`) for a rig ticking every `dt_s`.
    pub fn new(
        model: &ModelSpec,
        name: &str,
        dt_s: f64,
        cfg: &ShadowConfig,
        diag: &DiagnosisConfig,
    ) -> Result<ShadowRunner, String> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(format!("shadow: the rig's period must be positive, got {dt_s} s"));
        }
        let prepared = Prepared::new(model).map_err(|e| format!("shadow model {name}: {e}"))?;
        let (pre, post) = Dataset::start_margins(&diag.windows, dt_s);
        let window_len = (diag.windows.length_s / dt_s).round().max(1.0) as usize;
        let kept = ((cfg.sigma_span_s / dt_s).ceil() as usize).max(2 * window_len) + pre + post;
        Ok(ShadowRunner {
            cfg: cfg.clone(),
            diag: diag.clone(),
            model: prepared,
            model_name: name.to_string(),
            revision: 0,
            dt_s,
            pre,
            post,
            window_len,
            rows: VecDeque::with_capacity(kept + 1),
            base: 0,
            first: None,
            started: false,
            next_start: None,
            active: None,
            finished: VecDeque::new(),
            horizon: Horizon::new(cfg.horizon_s),
            series: Vec::new(),
            series_acc: SeriesAcc::default(),
            next_sample_t: f64::NEG_INFINITY,
            next_publish_t: f64::NEG_INFINITY,
            latest: None,
            dropped: 0,
        })
    }

    /// Runs `model` (named `name`) from the next frame: a new revision, the shares start afresh
    /// and a window starts at once. Returns the revision.
    pub fn set_model(&mut self, model: &ModelSpec, name: &str) -> Result<u32, String> {
        self.model = Prepared::new(model).map_err(|e| format!("shadow model {name}: {e}"))?;
        self.model_name = name.to_string();
        self.revision += 1;
        self.horizon.clear();
        self.active = None;
        self.finished.clear();
        // The readings before now are kept: the next window can start at the next tick.
        self.next_start = self.rows.back().map(|_| self.newest() + 1);
        Ok(self.revision)
    }

    /// Telemetry frames missed so far (gaps in `seq`).
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Counts `n` frames that never reached the shadow (the caller fell behind) and starts over
    /// from the next frame.
    pub fn missed(&mut self, n: u64) {
        self.dropped += n;
        self.restart();
    }

    fn restart(&mut self) {
        self.rows.clear();
        self.first = None;
        self.next_start = None;
        self.active = None;
        self.finished.clear();
    }

    /// Takes the rig's next frame; returns a shadow frame when one is due.
    pub fn push(&mut self, f: &Telemetry) -> Option<ShadowFrame> {
        if let Some(last) = self.rows.back().map(|_| self.newest())
            && f.seq != last + 1
        {
            self.dropped += f.seq.saturating_sub(last + 1);
            self.restart();
        }
        if self.rows.is_empty() {
            self.base = f.seq;
        }
        self.first.get_or_insert(f.seq);
        self.rows.push_back(Row { t_s: f.t_s, cmd: commands_of(f), y: readings_of(f), est_q: f.attitude_mekf.q });
        self.advance();
        self.flag_finished();
        self.trim();
        self.frame_if_due()
    }

    fn newest(&self) -> u64 {
        self.base + self.rows.len() as u64 - 1
    }

    fn row(&self, seq: u64) -> &Row {
        &self.rows[(seq - self.base) as usize]
    }

    /// Starts windows and steps the active one as far as the frames go.
    fn advance(&mut self) {
        loop {
            if self.active.is_none() && !self.start_window() {
                return;
            }
            let Some(mut a) = self.active.take() else { return };
            while a.next < self.newest() {
                self.step(&mut a);
                if a.next - a.start == self.window_len as u64 {
                    break;
                }
            }
            if a.next - a.start == self.window_len as u64 {
                self.next_start = Some(a.next);
                self.finished.push_back(Finished { start: a.start, len: self.window_len, r2: a.r2, sums: a.sums });
            } else {
                self.active = Some(a);
                return;
            }
        }
    }

    /// Starts the next window if the frames around its start are here.
    fn start_window(&mut self) -> bool {
        let Some(first) = self.first else { return false };
        let skip = if self.started { 0 } else { (self.diag.windows.skip_start_s / self.dt_s).ceil() as u64 };
        let start = *self.next_start.get_or_insert(first + skip.max(self.pre as u64));
        if start < self.base + self.pre as u64 || self.newest() < start + self.post as u64 {
            return false;
        }
        let a = (start - self.pre as u64 - self.base) as usize;
        let b = (start + self.post as u64 - self.base) as usize;
        let log = self.log_of(a, b);
        let sigma = self.sigma();
        let data_logs = [log];
        let ds = Dataset::single(
            &data_logs,
            Window { log: 0, start: self.pre, len: self.window_len },
            &self.diag.windows,
            sigma,
        );
        let state = ds.start_state(&self.model, 0);
        self.started = true;
        let r2 = Vec::with_capacity(self.window_len);
        self.active = Some(Active { start, next: start, state, sigma, r2, sums: WindowSums::default() });
        true
    }

    /// Rows `a..=b` (positions in the ring) as a recording.
    fn log_of(&self, a: usize, b: usize) -> Log {
        let rows = self.rows.range(a..=b);
        let mut log = Log { name: "live".into(), source: "live".into(), dt_s: self.dt_s, ..Log::default() };
        let mut est = Vec::with_capacity(b - a + 1);
        for r in rows {
            log.t_s.push(r.t_s);
            log.cmd.push(r.cmd);
            log.y.push(r.y);
            est.push(r.est_q);
        }
        log.est_q = Some(est);
        log
    }

    /// Each channel's noise σ over the last `sigma_span_s` of readings.
    fn sigma(&self) -> [f64; N_CH] {
        let n = ((self.cfg.sigma_span_s / self.dt_s).ceil() as usize).min(self.rows.len());
        let y: Vec<[f64; N_CH]> = self.rows.iter().skip(self.rows.len() - n).map(|r| r.y).collect();
        noise_sigma_of(&[&y], &self.diag.noise_floor)
    }

    /// One tick of the active window: the commands of tick `next`, compared at `next + 1`.
    fn step(&mut self, a: &mut Active) {
        let cmd = self.row(a.next).cmd;
        self.model.plant.step(&mut a.state, &cmd);
        a.next += 1;
        let pred = predict(&self.model, &a.state);
        let row = self.row(a.next);
        let (t_s, y) = (row.t_s, row.y);
        let r2: [f64; N_CH] = std::array::from_fn(|c| {
            let d = y[c] - pred[c];
            let r = (if is_angle(c) { wrap(d) } else { d }) / a.sigma[c];
            r * r
        });
        a.sums.add(&r2);
        a.r2.push(r2);
        for (g, (_, c0, n)) in GROUPS.iter().enumerate() {
            self.series_acc.sum[g] += r2[*c0..c0 + n].iter().sum::<f64>() / *n as f64;
        }
        self.series_acc.n += 1;
        let q = a.state.body.q;
        let window_t0_s = self.row(a.start).t_s;
        self.latest =
            Some(Latest { t_s, window_t0_s, measured: y, predicted: pred, q: [q.w, q.i, q.j, q.k], sigma: a.sigma });
        if t_s >= self.next_sample_t {
            let n = self.series_acc.n.max(1) as f64;
            let group_rms = std::array::from_fn(|g| (self.series_acc.sum[g] / n).sqrt());
            self.series.push(ShadowSample { t_s, predicted: pred, group_rms });
            self.series_acc = SeriesAcc::default();
            self.next_sample_t = next_due(self.next_sample_t, t_s, 1.0 / self.cfg.series_hz);
        }
    }

    /// Finished windows whose regime flags can be computed go into the horizon.
    fn flag_finished(&mut self) {
        let r = &self.diag.regimes;
        let ticks = |s: f64| (s / self.dt_s).ceil() as u64;
        let (back, ahead) = (ticks(r.gimbal_transient_window_s), ticks(r.wheel_speed_smoothing_s));
        while let Some(w) = self.finished.front() {
            let end = w.start + w.len as u64;
            if self.newest() < end + ahead {
                return;
            }
            let Some(w) = self.finished.pop_front() else { return };
            let from = w.start.saturating_sub(back).max(self.base);
            let log = self.log_of((from - self.base) as usize, (end + ahead - self.base) as usize);
            let flags = regime_flags(&log, &self.diag.regimes);
            let mut sums = w.sums;
            // Compared tick `start + 1 + i` is row `start + 1 + i − from` of the flags' recording.
            let off = (w.start + 1 - from) as usize;
            sums.cells = Some(std::array::from_fn(|g| {
                std::array::from_fn(|c| {
                    let mut cell = (0.0, 0usize);
                    for (i, r2) in w.r2.iter().enumerate() {
                        if flags[off + i][c] & (1 << g) != 0 {
                            cell.0 += r2[c];
                            cell.1 += 1;
                        }
                    }
                    cell
                })
            }));
            self.horizon.push(self.row(w.start).t_s, self.row(end).t_s, sums);
        }
    }

    /// Drops the rows nothing needs any more: the σ span, the finished windows' regime flags,
    /// the next window's start state.
    fn trim(&mut self) {
        let ticks = |s: f64| (s / self.dt_s).ceil() as u64;
        let back = ticks(self.diag.regimes.gimbal_transient_window_s);
        let mut need = self.newest().saturating_sub(ticks(self.cfg.sigma_span_s));
        if let Some(w) = self.finished.front() {
            need = need.min(w.start.saturating_sub(back));
        }
        match (&self.active, self.next_start) {
            (Some(a), _) => need = need.min(a.start.saturating_sub(self.pre as u64)),
            (None, Some(s)) => need = need.min(s.saturating_sub(self.pre as u64)),
            (None, None) => {}
        }
        while self.base < need && self.rows.len() > 1 {
            self.rows.pop_front();
            self.base += 1;
        }
    }

    fn frame_if_due(&mut self) -> Option<ShadowFrame> {
        let l = self.latest.clone()?;
        if l.t_s < self.next_publish_t {
            return None;
        }
        self.next_publish_t = next_due(self.next_publish_t, l.t_s, 1.0 / self.cfg.publish_hz);
        let partial = self.active.as_ref().map(|a| &a.sums);
        let live = self.horizon.summary(l.t_s, partial, self.cfg.regime_cells);
        Some(ShadowFrame {
            t_s: l.t_s,
            model: self.model_name.clone(),
            revision: self.revision,
            window_t0_s: l.window_t0_s,
            measured: l.measured,
            predicted: l.predicted,
            predicted_q: l.q,
            sigma: l.sigma,
            mean_r2: live.mean_r2,
            share: live.share,
            regimes: live.regimes,
            noise_band_mean_r2: self.cfg.noise_band_mean_r2,
            horizon_s: live.span_s,
            series: std::mem::take(&mut self.series),
            dropped_frames: self.dropped,
            cpu_fraction: 0.0,
            recomputed: false,
        })
    }
}

/// The next time something due every `period` is due, after it came due at `due` and was done at
/// `t_s`: one period on (a steady rate), or one period after `t_s` when it fell a period behind
/// (a restart, the first time).
fn next_due(due: f64, t_s: f64, period: f64) -> f64 {
    if due.is_finite() && t_s - due < period { due + period } else { t_s + period }
}
