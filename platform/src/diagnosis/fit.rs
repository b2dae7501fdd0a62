//! Fitting an effect's parameters: Levenberg–Marquardt on the output error of the windowed
//! re-simulation, with forward-difference Jacobians, box bounds (the plausible ranges), and a
//! confidence interval from the final linearisation.
//!
//! Parameters are fitted in normalised units `u = θ / scale`. The covariance `σ̂² (JᵀJ)⁻¹` is
//! inflated by `N / N_eff` with `N_eff = N (1 − ρ)/(1 + ρ)` (ρ the residuals' lag-1
//! autocorrelation): a simulation's output error is correlated in time, and without it the
//! interval would be far too narrow. Even so the estimate errors of the gap-bench were up to 4×
//! the half-widths (window start states are estimates, the noise is not white), so the intervals
//! are widened by `fit.interval_inflation`, calibrated there.

use super::config::FitConfig;
use super::evaluate::{Dataset, Linearization, Prepared, Stats};
use super::library::ModelSpec;
use nalgebra::{DMatrix, DVector};

/// What is being fitted: a parameter vector that builds a model.
pub struct Problem<'a> {
    pub data: &'a Dataset<'a>,
    pub build: &'a (dyn Fn(&[f64]) -> ModelSpec + Sync),
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub scale: Vec<f64>,
}

/// A fit's outcome.
#[derive(Debug, Clone)]
pub struct FitResult {
    pub params: Vec<f64>,
    /// 95 % interval per parameter.
    pub interval: Vec<[f64; 2]>,
    pub stats: Stats,
    pub iterations: usize,
    pub simulations: usize,
}

impl Problem<'_> {
    fn prepare(&self, theta: &[f64]) -> Result<Prepared, String> {
        Prepared::new(&(self.build)(theta))
    }

    fn clamp(&self, theta: &mut [f64]) {
        for i in 0..theta.len() {
            theta[i] = theta[i].clamp(self.lower[i], self.upper[i]);
        }
    }

    /// Output error at `theta`.
    pub fn stats(&self, theta: &[f64]) -> Result<Stats, String> {
        Ok(self.data.stats(&self.prepare(theta)?))
    }

    /// Output error and Jacobian at `theta` (steps away from the nearer bound).
    fn linearize(&self, theta: &[f64], cfg: &FitConfig) -> Result<Linearization, String> {
        let base = self.prepare(theta)?;
        let mut steps = Vec::with_capacity(theta.len());
        let mut perturbed = Vec::with_capacity(theta.len());
        for j in 0..theta.len() {
            let h = cfg.fd_step_fraction * self.scale[j];
            let up = theta[j] + h <= self.upper[j];
            let mut t = theta.to_vec();
            t[j] += if up { h } else { -h };
            steps.push(if up { cfg.fd_step_fraction } else { -cfg.fd_step_fraction });
            perturbed.push(self.prepare(&t)?);
        }
        Ok(self.data.linearize(&base, &perturbed, &steps))
    }

    /// Levenberg–Marquardt from `theta0`, at most `max_iterations` Jacobians.
    pub fn fit(&self, theta0: &[f64], cfg: &FitConfig, max_iterations: usize) -> Result<FitResult, String> {
        let p = theta0.len();
        let mut theta = theta0.to_vec();
        self.clamp(&mut theta);
        let mut lin = self.linearize(&theta, cfg)?;
        let mut sims = p + 1;
        let mut lambda = cfg.lambda0;
        let mut iterations = 0;
        while iterations < max_iterations {
            iterations += 1;
            let cost = lin.stats.cost();
            let mut accepted = None;
            for _ in 0..5 {
                let Some(delta) = lm_step(&lin, lambda) else { break };
                let mut t: Vec<f64> = (0..p).map(|i| theta[i] + delta[i] * self.scale[i]).collect();
                self.clamp(&mut t);
                if t == theta {
                    break;
                }
                let s = self.stats(&t)?;
                sims += 1;
                if s.cost() < cost {
                    accepted = Some((t, s));
                    lambda = (lambda / 3.0).max(1e-9);
                    break;
                }
                lambda *= 4.0;
            }
            let Some((t, s)) = accepted else { break };
            let gain = (cost - s.cost()) / cost.max(1e-300);
            theta = t;
            lin = self.linearize(&theta, cfg)?;
            sims += p + 1;
            if gain < cfg.tolerance {
                break;
            }
        }
        let mut interval = intervals(&lin, &theta, &self.scale, cfg.interval_inflation);
        // An interval never reaches beyond the plausible range the fit was bounded to.
        for (i, iv) in interval.iter_mut().enumerate() {
            *iv = [iv[0].max(self.lower[i]), iv[1].min(self.upper[i])];
        }
        Ok(FitResult { params: theta, interval, stats: lin.stats, iterations, simulations: sims })
    }
}

/// `(JᵀJ + λ diag(JᵀJ)) δ = −Jᵀr` (a tiny absolute term keeps directions the data do not see at 0).
fn lm_step(lin: &Linearization, lambda: f64) -> Option<DVector<f64>> {
    let p = lin.jtr.len();
    let mut a = lin.jtj.clone();
    let tr = (0..p).map(|i| a[(i, i)]).sum::<f64>() / p as f64;
    for i in 0..p {
        a[(i, i)] += lambda * a[(i, i)] + 1e-9 * tr.max(1e-12);
    }
    let d = a.cholesky()?.solve(&(-&lin.jtr));
    d.iter().all(|v| v.is_finite()).then_some(d)
}

/// 95 % intervals from the linearisation at the optimum, widened by `widen` (calibrated on the
/// gap-bench, where the truth is known).
fn intervals(lin: &Linearization, theta: &[f64], scale: &[f64], widen: f64) -> Vec<[f64; 2]> {
    let p = theta.len();
    let n = (lin.stats.samples * super::log::N_CH) as f64;
    let rho = lin.rho();
    let inflation = (1.0 + rho) / (1.0 - rho);
    let s2 = lin.stats.cost() / (n - p as f64).max(1.0);
    let cov = lin.jtj.clone().try_inverse().unwrap_or_else(|| DMatrix::from_element(p, p, f64::INFINITY));
    (0..p)
        .map(|i| {
            let sd = (cov[(i, i)].abs() * s2 * inflation).sqrt() * scale[i];
            let h = 1.96 * widen * if sd.is_finite() { sd } else { f64::INFINITY };
            [theta[i] - h, theta[i] + h]
        })
        .collect()
}
