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
use super::evaluate::{Base, Dataset, Linearization, Prepared, Residuals, Stats};
use super::library::ModelSpec;
use nalgebra::{DMatrix, DVector};

/// What is being fitted: a parameter vector that builds a model.
pub struct Problem<'a> {
    pub data: &'a Dataset<'a>,
    pub build: &'a (dyn Fn(&[f64]) -> ModelSpec + Sync),
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub scale: Vec<f64>,
    /// A model whose residuals are already known: a Jacobian at a point that builds it does not
    /// simulate it again (every candidate of a round starts from the current model).
    pub known: Option<(&'a ModelSpec, &'a Residuals)>,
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

    /// Output error and Jacobian at `theta` (steps away from the nearer bound), and the
    /// simulations it ran.
    fn linearize(&self, theta: &[f64], cfg: &FitConfig) -> Result<(Linearization, usize), String> {
        let model = (self.build)(theta);
        let known = self.known.filter(|(m, _)| **m == model).map(|(_, r)| r);
        let base = match known {
            Some(_) => None,
            None => Some(Prepared::new(&model)?),
        };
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
        let base = match (&base, known) {
            (Some(m), _) => Base::Model(m),
            (None, Some(r)) => Base::Known(r),
            (None, None) => return Err("linearize: no base model".into()),
        };
        let sims = perturbed.len() + usize::from(known.is_none());
        Ok((self.data.linearize(base, &perturbed, &steps), sims))
    }

    /// One damped Gauss–Newton step from `theta` with damping `lambda` (raised until the cost
    /// falls, at most 5 tries): the new point and its stats, or `None`; adds the simulations run.
    fn step(
        &self,
        theta: &[f64],
        lin: &Linearization,
        lambda: &mut f64,
        sims: &mut usize,
    ) -> Result<Option<(Vec<f64>, Stats)>, String> {
        let cost = lin.stats.cost();
        for _ in 0..5 {
            let Some(delta) = lm_step(lin, *lambda) else { break };
            let mut t: Vec<f64> = (0..theta.len()).map(|i| theta[i] + delta[i] * self.scale[i]).collect();
            self.clamp(&mut t);
            if t == theta {
                break;
            }
            let s = self.stats(&t)?;
            *sims += 1;
            if s.cost() < cost {
                *lambda = (*lambda / 3.0).max(1e-9);
                return Ok(Some((t, s)));
            }
            *lambda *= 4.0;
        }
        Ok(None)
    }

    /// The screening of a candidate: one damped Gauss–Newton step from `theta0`. Returns the
    /// point, its stats and the simulations run. The same point and stats as `fit(theta0, cfg, 1)`
    /// without the Jacobian at the end, which only the intervals need (a screen has none).
    pub fn screen(&self, theta0: &[f64], cfg: &FitConfig) -> Result<(Vec<f64>, Stats, usize), String> {
        let mut theta = theta0.to_vec();
        self.clamp(&mut theta);
        let (lin, mut sims) = self.linearize(&theta, cfg)?;
        let mut lambda = cfg.lambda0;
        Ok(match self.step(&theta, &lin, &mut lambda, &mut sims)? {
            Some((t, s)) => (t, s, sims),
            None => (theta, lin.stats, sims),
        })
    }

    /// Levenberg–Marquardt from `theta0`, at most `max_iterations` Jacobians.
    pub fn fit(&self, theta0: &[f64], cfg: &FitConfig, max_iterations: usize) -> Result<FitResult, String> {
        let mut theta = theta0.to_vec();
        self.clamp(&mut theta);
        let (mut lin, mut sims) = self.linearize(&theta, cfg)?;
        let mut lambda = cfg.lambda0;
        let mut iterations = 0;
        while iterations < max_iterations {
            iterations += 1;
            let cost = lin.stats.cost();
            let Some((t, s)) = self.step(&theta, &lin, &mut lambda, &mut sims)? else { break };
            let gain = (cost - s.cost()) / cost.max(1e-300);
            theta = t;
            let (l, n) = self.linearize(&theta, cfg)?;
            lin = l;
            sims += n;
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
