//! Re-simulation of a model on recorded commands, window by window, and its output error.
//!
//! A window of `n` ticks starts at tick `k0` from an *estimated* state: each reading's local
//! straight-line fit at `k0` (a smoother over ±`initial_fit_half_width_s`), the rig estimator's
//! attitude where it was recorded, and the body rate the model's own gyro model implies
//! (`ω = M⁻¹(g − b)`, so a model with a gyro bias starts from the unbiased rate). The plant then
//! runs open loop on the recorded commands; at every tick the predicted readings are compared
//! with the recorded ones, each residual divided by its channel's white-noise σ.

use super::config::{NoiseFloorConfig, WindowConfig};
use super::library::ModelSpec;
use super::log::{ATT, GAMMA, GAMMA_DOT, GYRO, Log, N_CH, WHEEL};
use crate::sim::model::actuator_delay::MAX_DELAY_S;
use crate::sim::model::gimbal_servo::GimbalServoState;
use crate::sim::model::plant::{Plant, PlantState};
use crate::sim::sensors::errors::TriadErrors;
use nalgebra::{DMatrix, DVector, Matrix3, Quaternion, Vector3};
use rayon::prelude::*;
use shared::attitude::{Euler321, euler_from_quat, quat_from_euler};
use shared::channels::is_angle;
use shared::rig::N_UNITS;
use std::f64::consts::PI;

mod floor;
pub mod noise;

/// A model ready to simulate.
pub struct Prepared {
    pub plant: Plant,
    gyro: TriadErrors,
    gyro_inv: Matrix3<f64>,
    gyro_bias: Vector3<f64>,
}

impl Prepared {
    pub fn new(m: &ModelSpec) -> Result<Prepared, String> {
        let g = &m.gyro;
        let gyro = TriadErrors::new(g.bias_rad_s, g.scale_error, g.misalignment_rad, true);
        let gyro_inv = gyro.matrix().try_inverse().ok_or("gyro error model is singular")?;
        Ok(Prepared {
            plant: Plant::new(&m.rig).map_err(|e| e.to_string())?,
            gyro,
            gyro_inv,
            gyro_bias: Vector3::from(g.bias_rad_s),
        })
    }
}

/// A stretch of one recording simulated from one estimated state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    pub log: usize,
    pub start: usize,
    pub len: usize,
}

/// Recordings cut into windows, with each window's estimated initial readings and the noise σ.
pub struct Dataset<'a> {
    pub logs: &'a [Log],
    pub windows: Vec<Window>,
    pub y0: Vec<[f64; N_CH]>,
    pub sigma: [f64; N_CH],
    /// Ticks the initial state is refined over.
    settle: usize,
    /// Half-width of the initial straight-line fit [ticks].
    half: usize,
}

/// The angle difference `a − b` wrapped into (−π, π].
#[inline]
pub fn wrap(a: f64) -> f64 {
    let mut d = a % (2.0 * PI);
    if d > PI {
        d -= 2.0 * PI
    } else if d <= -PI {
        d += 2.0 * PI
    }
    d
}

/// Each channel's white-noise σ over `logs`: the median absolute first difference / (√2 · 0.6745)
/// (robust to the signal, which changes little from one 5 ms tick to the next), the median read
/// between counts where the readings are quantised ([`noise::grouped_median`]), floored.
pub fn noise_sigma(logs: &[Log], floor: &NoiseFloorConfig) -> [f64; N_CH] {
    noise_sigma_of(&logs.iter().map(|l| l.y.as_slice()).collect::<Vec<_>>(), floor)
}

/// [`noise_sigma`] of runs of readings (each run contiguous in time).
pub fn noise_sigma_of(runs: &[&[[f64; N_CH]]], floor: &NoiseFloorConfig) -> [f64; N_CH] {
    std::array::from_fn(|c| {
        let mut d: Vec<f64> = runs
            .iter()
            .flat_map(|y| {
                y.windows(2).map(move |w| {
                    let x = w[1][c] - w[0][c];
                    if is_angle(c) { wrap(x).abs() } else { x.abs() }
                })
            })
            .collect();
        let sigma = noise::sigma_from_abs_differences(&mut d);
        let f = match c {
            _ if c < ATT => floor.gyro_rad_s,
            _ if c < WHEEL => floor.attitude_rad,
            _ if c < GAMMA => floor.wheel_rad_s,
            _ if c < GAMMA_DOT => floor.gimbal_rad,
            _ => floor.gimbal_rate_rad_s,
        };
        sigma.max(f)
    })
}

/// Local straight-line fit of channel `c` of `log` over `[k−h, k+h]`, evaluated at `k`.
fn local_fit(log: &Log, c: usize, k: usize, h: usize) -> f64 {
    line_at(|i| log.y[i][c], log.len(), c, k, h)
}

/// Local straight-line fit of `v(i)` (`n` samples, channel `c` for the angle wrap) over
/// `[k−h, k+h]`, evaluated at `k`.
fn line_at(v: impl Fn(usize) -> f64, n: usize, c: usize, k: usize, h: usize) -> f64 {
    let (a, b) = (k.saturating_sub(h), (k + h).min(n - 1));
    let base = v(k);
    let (mut sx, mut sy, mut sxx, mut sxy, mut m) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for i in a..=b {
        let x = i as f64 - k as f64;
        let d = v(i) - base;
        let y = if is_angle(c) { wrap(d) } else { d };
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
        m += 1.0;
    }
    let det = m * sxx - sx * sx;
    let intercept = if det.abs() > 0.0 { (sy * sxx - sx * sxy) / det } else { sy / m };
    base + intercept
}

impl<'a> Dataset<'a> {
    /// Every window of `cfg.length_s` in `logs` (after the skipped start), at most `max` of them
    /// spread evenly.
    pub fn new(logs: &'a [Log], cfg: &WindowConfig, sigma: [f64; N_CH], max: usize) -> Dataset<'a> {
        let mut all = Vec::new();
        for (li, l) in logs.iter().enumerate() {
            let n = (cfg.length_s / l.dt_s).round().max(1.0) as usize;
            let h = (cfg.initial_fit_half_width_s / l.dt_s).round() as usize;
            let mut k = ((cfg.skip_start_s / l.dt_s).ceil() as usize).max(h);
            while k + n < l.len() {
                all.push(Window { log: li, start: k, len: n });
                k += n;
            }
        }
        let windows: Vec<Window> =
            if all.len() > max { (0..max).map(|i| all[i * all.len() / max]).collect() } else { all };
        let y0 = windows
            .iter()
            .map(|w| {
                let l = &logs[w.log];
                let h = (cfg.initial_fit_half_width_s / l.dt_s).round() as usize;
                std::array::from_fn(|c| local_fit(l, c, w.start, h))
            })
            .collect();
        let settle = logs.first().map(|l| (cfg.initial_refine_s / l.dt_s).round() as usize).unwrap_or(0);
        let half = logs.first().map(|l| (cfg.initial_fit_half_width_s / l.dt_s).round() as usize).unwrap_or(0);
        Dataset { logs, windows, y0, sigma, settle, half }
    }

    /// One window `w` of `logs` (the live shadow's: its recording is the rig's last seconds).
    pub fn single(logs: &'a [Log], w: Window, cfg: &WindowConfig, sigma: [f64; N_CH]) -> Dataset<'a> {
        let l = &logs[w.log];
        let half = (cfg.initial_fit_half_width_s / l.dt_s).round() as usize;
        let settle = (cfg.initial_refine_s / l.dt_s).round() as usize;
        let y0 = vec![std::array::from_fn(|c| local_fit(l, c, w.start, half))];
        Dataset { logs, windows: vec![w], y0, sigma, settle, half }
    }

    /// Ticks of recording a window's start state needs before and after its start: the
    /// straight-line fit, the delay line and the model-refined start ([`Self::start_state`]).
    pub fn start_margins(cfg: &WindowConfig, dt_s: f64) -> (usize, usize) {
        let half = (cfg.initial_fit_half_width_s / dt_s).round() as usize;
        let settle = (cfg.initial_refine_s / dt_s).round() as usize;
        let back = (MAX_DELAY_S / dt_s).ceil() as usize + 2;
        (half.max(back), half.max(settle) + 1)
    }

    /// The state window `wi` starts from for model `p`: estimated from the readings, then
    /// refined with `p` over the first ticks.
    pub fn start_state(&self, p: &Prepared, wi: usize) -> PlantState {
        self.refined_state(p, wi)
    }

    pub fn samples(&self) -> usize {
        self.windows.iter().map(|w| w.len).sum()
    }

    /// The state a window starts from, for model `p`.
    fn initial_state(&self, p: &Prepared, wi: usize) -> PlantState {
        let w = self.windows[wi];
        let log = &self.logs[w.log];
        let y0 = &self.y0[wi];
        let cmd = &log.cmd[w.start];
        let mut st =
            p.plant.initial_state(std::array::from_fn(|k| y0[GAMMA + k]), std::array::from_fn(|k| y0[WHEEL + k]));
        st.t_s = log.t_s[w.start];
        st.body.q = match &log.est_q {
            Some(e) => {
                let q = e[w.start];
                Quaternion::new(q[0], q[1], q[2], q[3]).normalize()
            }
            None => quat_from_euler(&Euler321 { phi: y0[ATT], theta: y0[ATT + 1], psi: y0[ATT + 2] }),
        };
        let g = Vector3::new(y0[GYRO], y0[GYRO + 1], y0[GYRO + 2]);
        st.body.omega = p.gyro_inv * (g - p.gyro_bias);
        for k in 0..N_UNITS {
            let rate = if cmd.gimbal_lock[k] { 0.0 } else { y0[GAMMA_DOT + k] };
            st.body.gamma_dot[k] = rate;
            st.servo[k] = GimbalServoState::settled(rate);
        }
        let back = (MAX_DELAY_S / log.dt_s).ceil() as usize + 2;
        p.plant.prime_delay(&mut st, &log.cmd[w.start.saturating_sub(back)..w.start]);
        settle_servo(p, &mut st, cmd);
        st
    }

    /// The initial state refined with the model itself: a straight-line fit is biased where the
    /// rates kink (a set-point step, a thruster pulse at the window's start), so the model is run
    /// over the first `settle` ticks and the mean offset of each rate, wheel speed and gimbal
    /// reading from its prediction is taken out of the starting state.
    fn refined_state(&self, p: &Prepared, wi: usize) -> PlantState {
        let w = self.windows[wi];
        let log = &self.logs[w.log];
        let mut st = self.initial_state(p, wi);
        let settle = self.settle.min(w.len);
        if settle == 0 {
            return st;
        }
        let mut trial = st.clone();
        let mut mean = [0.0; N_CH];
        for i in 0..settle {
            p.plant.step(&mut trial, &log.cmd[w.start + i]);
            let pred = predict(p, &trial);
            for c in 0..N_CH {
                let d = log.y[w.start + i + 1][c] - pred[c];
                mean[c] += if is_angle(c) { wrap(d) } else { d } / settle as f64;
            }
        }
        let dg = Vector3::new(mean[GYRO], mean[GYRO + 1], mean[GYRO + 2]);
        st.body.omega += p.gyro_inv * dg;
        // The estimator's attitude is only a first guess (a bad gyro misleads it): take out its
        // mean offset from the absolute attitude sensor too.
        let e = euler_from_quat(&st.body.q);
        st.body.q = quat_from_euler(&Euler321 {
            phi: e.phi + mean[ATT],
            theta: e.theta + mean[ATT + 1],
            psi: e.psi + mean[ATT + 2],
        });
        let cmd = &log.cmd[w.start];
        for k in 0..N_UNITS {
            st.body.wheel_speed[k] += mean[WHEEL + k];
            st.body.gamma[k] += mean[GAMMA + k];
            if !cmd.gimbal_lock[k] {
                st.body.gamma_dot[k] += mean[GAMMA_DOT + k];
                st.servo[k] = GimbalServoState::settled(st.body.gamma_dot[k]);
            }
        }
        st
    }

    /// Simulates window `wi` with `p`; calls `f(tick, normalised residuals, predicted readings)`
    /// for each of its ticks after the start.
    pub fn simulate(&self, p: &Prepared, wi: usize, mut f: impl FnMut(usize, &[f64; N_CH], &[f64; N_CH])) {
        let w = self.windows[wi];
        let log = &self.logs[w.log];
        let mut st = self.refined_state(p, wi);
        for i in 0..w.len {
            let k = w.start + i;
            p.plant.step(&mut st, &log.cmd[k]);
            let pred = predict(p, &st);
            let y = &log.y[k + 1];
            let r: [f64; N_CH] = std::array::from_fn(|c| {
                let d = y[c] - pred[c];
                (if is_angle(c) { wrap(d) } else { d }) / self.sigma[c]
            });
            f(k + 1, &r, &pred);
        }
    }

    /// Residual vectors of window `wi` (ticks × channels, row-major).
    fn residual_vector(&self, p: &Prepared, wi: usize, out: &mut Vec<f64>) {
        out.clear();
        self.simulate(p, wi, |_, r, _| out.extend_from_slice(r));
    }

    /// The output-error statistics of `p` over every window.
    pub fn stats(&self, p: &Prepared) -> Stats {
        self.stats_per_log(p).into_iter().fold(Stats::default(), Stats::merge)
    }

    /// The statistics of each recording separately (`n_logs` of them).
    pub fn stats_per_log(&self, p: &Prepared) -> Vec<Stats> {
        let per: Vec<(usize, Stats)> = (0..self.windows.len())
            .into_par_iter()
            .map(|wi| {
                let mut s = Stats::default();
                self.simulate(p, wi, |_, r, _| s.add(r));
                (self.windows[wi].log, s)
            })
            .collect();
        let mut out = vec![Stats::default(); self.logs.len()];
        for (l, s) in per {
            out[l] = out[l].clone().merge(s);
        }
        out
    }

    /// Every window's residual vector for model `p`: the base of the linearisations of every
    /// candidate that starts from the same model (a round's screening).
    pub fn residuals(&self, p: &Prepared) -> Residuals {
        Residuals(
            (0..self.windows.len())
                .into_par_iter()
                .map(|wi| {
                    let mut r = Vec::new();
                    self.residual_vector(p, wi, &mut r);
                    r
                })
                .collect(),
        )
    }

    /// Output error and its forward-difference Jacobian: `perturbed[j]` is the model with
    /// parameter `j` moved by `steps[j]` (in the fit's normalised units).
    pub fn linearize(&self, base: Base<'_>, perturbed: &[Prepared], steps: &[f64]) -> Linearization {
        let p = perturbed.len();
        (0..self.windows.len())
            .into_par_iter()
            .map(|wi| {
                let mut own = Vec::new();
                let r0: &[f64] = match base {
                    Base::Model(m) => {
                        self.residual_vector(m, wi, &mut own);
                        &own
                    }
                    Base::Known(r) => &r.0[wi],
                };
                let mut lin = Linearization::zero(p);
                // Tick t and t + 1 of the same channel are N_CH apart in the row-major vector.
                lin.lag1 = r0.iter().zip(r0.iter().skip(N_CH)).map(|(a, b)| a * b).sum();
                for row in r0.chunks(N_CH) {
                    lin.stats.add(row.try_into().unwrap_or(&[0.0; N_CH]));
                }
                let mut cols: Vec<Vec<f64>> = Vec::with_capacity(p);
                let mut rj = Vec::new();
                for (j, pj) in perturbed.iter().enumerate() {
                    self.residual_vector(pj, wi, &mut rj);
                    cols.push(rj.iter().zip(r0).map(|(a, b)| (a - b) / steps[j]).collect());
                }
                for a in 0..p {
                    lin.jtr[a] += cols[a].iter().zip(r0).map(|(x, y)| x * y).sum::<f64>();
                    for b in a..p {
                        let v: f64 = cols[a].iter().zip(&cols[b]).map(|(x, y)| x * y).sum();
                        lin.jtj[(a, b)] += v;
                        if a != b {
                            lin.jtj[(b, a)] += v;
                        }
                    }
                }
                lin
            })
            .reduce(|| Linearization::zero(p), Linearization::merge)
    }
}

/// Each window's residual vector (ticks × channels, row-major) for one model.
pub struct Residuals(Vec<Vec<f64>>);

/// The point a Jacobian is taken at: a model to simulate, or one whose residuals are known.
#[derive(Clone, Copy)]
pub enum Base<'a> {
    Model(&'a Prepared),
    Known(&'a Residuals),
}

/// Sets each free gimbal's servo integral so the servo starts in its steady state. The rate loop's
/// integral holds the gyroscopic reaction torques on the gimbal (up to ~0.2 N m, gimbal_servo.rs);
/// started at zero, every window would begin with a rate dip the rig never had, and the fit would
/// re-tune the servo lag to hide it (a null run on the nominal model then "found" the gimbal lag
/// mis-set by 1.4 %). Solved by the secant method on the rate error one tick later.
fn settle_servo(p: &Prepared, st: &mut PlantState, cmd: &crate::sim::model::commands::Commands) {
    let free: Vec<usize> = (0..N_UNITS).filter(|k| !cmd.gimbal_lock[*k]).collect();
    if free.is_empty() || !p.plant.effects().gimbal_lag {
        return;
    }
    let error = |s: &PlantState| -> [f64; N_UNITS] {
        let mut t = s.clone();
        p.plant.step(&mut t, cmd);
        std::array::from_fn(|k| t.servo[k].reference - t.body.gamma_dot[k])
    };
    // A probe of 1e-3 rad in the integral (k_i = ω_b² = 2500 /s²: ~0.1 N m on a 0.04 kg m² frame).
    let probe = 1e-3;
    for _ in 0..2 {
        let e0 = error(st);
        let mut s1 = st.clone();
        for &k in &free {
            s1.servo[k].integral += probe;
        }
        let e1 = error(&s1);
        for &k in &free {
            let slope = (e1[k] - e0[k]) / probe;
            if slope.abs() > 1e-12 && slope.is_finite() {
                st.servo[k].integral -= e0[k] / slope;
            }
        }
    }
}

/// The readings model `p` predicts at state `st` (gyro through its error model; the DMU attitude
/// as the true 3-2-1 angles, Eq. 5).
pub fn predict(p: &Prepared, st: &PlantState) -> [f64; N_CH] {
    let g = p.gyro.apply(&st.body.omega);
    let e = euler_from_quat(&st.body.q);
    let b = &st.body;
    let mut y = [0.0; N_CH];
    y[GYRO..GYRO + 3].copy_from_slice(g.as_slice());
    y[ATT..ATT + 3].copy_from_slice(&[e.phi, e.theta, e.psi]);
    y[WHEEL..WHEEL + 4].copy_from_slice(&b.wheel_speed);
    y[GAMMA..GAMMA + 4].copy_from_slice(&b.gamma);
    y[GAMMA_DOT..GAMMA_DOT + 4].copy_from_slice(&b.gamma_dot);
    y
}

/// Sums of squared normalised residuals per channel.
#[derive(Debug, Clone, PartialEq)]
pub struct Stats {
    pub sum_sq: [f64; N_CH],
    pub samples: usize,
}

impl Default for Stats {
    fn default() -> Self {
        Stats { sum_sq: [0.0; N_CH], samples: 0 }
    }
}

impl Stats {
    #[inline]
    pub fn add(&mut self, r: &[f64; N_CH]) {
        for c in 0..N_CH {
            self.sum_sq[c] += r[c] * r[c];
        }
        self.samples += 1;
    }
    pub fn merge(mut self, o: Stats) -> Stats {
        for c in 0..N_CH {
            self.sum_sq[c] += o.sum_sq[c];
        }
        self.samples += o.samples;
        self
    }
    /// Σ r² over every channel.
    pub fn cost(&self) -> f64 {
        self.sum_sq.iter().sum()
    }
    /// Mean r² per sample and channel: 1 when only white noise is left.
    pub fn normalised(&self) -> f64 {
        self.cost() / (self.samples.max(1) * N_CH) as f64
    }
    /// RMS of channel `c` in SI units, given the σ used.
    pub fn rms_si(&self, c: usize, sigma: &[f64; N_CH]) -> f64 {
        (self.sum_sq[c] / self.samples.max(1) as f64).sqrt() * sigma[c]
    }
}

/// What one linearisation gives the fit.
#[derive(Debug, Clone)]
pub struct Linearization {
    pub stats: Stats,
    pub jtj: DMatrix<f64>,
    pub jtr: DVector<f64>,
    /// Σ r_t r_{t+1} (lag-1 products within windows), for the effective sample count.
    pub lag1: f64,
}

impl Linearization {
    fn zero(p: usize) -> Self {
        Linearization { stats: Stats::default(), jtj: DMatrix::zeros(p, p), jtr: DVector::zeros(p), lag1: 0.0 }
    }
    fn merge(mut self, o: Linearization) -> Self {
        self.stats = self.stats.merge(o.stats);
        self.jtj += o.jtj;
        self.jtr += o.jtr;
        self.lag1 += o.lag1;
        self
    }
    /// Lag-1 autocorrelation of the residuals.
    pub fn rho(&self) -> f64 {
        (self.lag1 / self.stats.cost().max(1e-300)).clamp(0.0, 0.999)
    }
}
