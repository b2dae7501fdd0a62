//! The filtered differentiator of the MOI regression.
//!
//! `ω̇` is not measured: it is differentiated from the gyro rates, which are noisy (Table 1). As
//! the paper does for `Ω̇` (Fig. 13: a pseudo-differentiator `s/(τs+1)` followed by a low-pass),
//! the derivative is low-passed — but here the same low-pass `G` filters every column of `𝒜` and
//! `𝒯`, not only `ω̇`. `𝒳` is constant, so `𝒜𝒳 = 𝒯` implies `G[𝒜]𝒳 = G[𝒯]` exactly: the filter
//! delays nothing relative to anything else and biases nothing, while `G[L(ω̇)] = L(G[ω̇])` is
//! the filtered derivative `s/(τs+1)ⁿ` of the rates.
//!
//! Each raw row is formed at the midpoint of two samples (first difference for `ω̇`, means for
//! the rest), which is second-order accurate; `G` is `n` first-order sections, each the backward-
//! Euler discretisation `y ← y + β (u − y)`, `β = h/(τ + h)`, of `1/(τs+1)`. τ = 0 is no filter.
//!
//! Start-up: the first row sets every section (a consistent initial condition: noise-free rows
//! then satisfy the regression from the first tick). But that row's `ω̇` is an unfiltered
//! difference of two noisy samples, ~`τ/h` times noisier than a filtered one, and it lingers
//! in the sections for several τ: the filter reports itself settled only after that initial
//! state has decayed below [`SETTLED`], and the estimator uses no row before that.

use super::regression::Regressor;
use nalgebra::Vector3;

/// Largest number of sections.
pub const MAX_ORDER: usize = 4;

/// Fraction of the initial state left in the output when the filter counts as settled.
pub const SETTLED: f64 = 1e-6;

/// One row block of the regression: `𝒜` (3×9) and `𝒯` (3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    pub a: Regressor,
    pub t: Vector3<f64>,
}

impl Row {
    pub fn is_finite(&self) -> bool {
        self.a.iter().chain(self.t.iter()).all(|v| v.is_finite())
    }
}

/// The low-pass `G = 1/(τs+1)ⁿ` applied to rows.
#[derive(Debug, Clone, PartialEq)]
pub struct RowFilter {
    beta: f64,
    order: usize,
    stages: [Row; MAX_ORDER],
    primed: bool,
    /// Rows after the first one until the filter is settled, and those still to go.
    settle_rows: u32,
    to_settle: u32,
}

impl RowFilter {
    /// `order` is clamped to `1..=MAX_ORDER` (the config checks it).
    pub fn new(time_constant_s: f64, period_s: f64, order: usize) -> RowFilter {
        let zero = Row { a: Regressor::zeros(), t: Vector3::zeros() };
        let beta = period_s / (time_constant_s + period_s);
        let order = order.clamp(1, MAX_ORDER);
        let settle_rows = Self::rows_to_settle(beta, order);
        RowFilter { beta, order, stages: [zero; MAX_ORDER], primed: false, settle_rows, to_settle: settle_rows }
    }

    /// Steps until the free response from every section at 1 falls below [`SETTLED`].
    fn rows_to_settle(beta: f64, order: usize) -> u32 {
        let mut y = [1.0; MAX_ORDER];
        let mut k = 0u32;
        // (1 − β)^k k^(n−1) decays for any β > 0; the cap only guards absurd configs.
        while k < 100_000_000 {
            let mut u = 0.0;
            for s in y.iter_mut().take(order) {
                *s += (u - *s) * beta;
                u = *s;
            }
            if u.abs() < SETTLED {
                return k + 1;
            }
            k += 1;
        }
        k
    }

    /// Rows the filter needs after its first before it is settled.
    pub fn settle_rows(&self) -> u32 {
        self.settle_rows
    }

    /// Forgets the history: the next row starts every section at its own value (a consistent
    /// initial condition, so no start-up transient enters the regression).
    pub fn restart(&mut self) {
        self.primed = false;
        self.to_settle = self.settle_rows;
    }

    /// Filters one row; `None` until the filter has settled (see the module doc).
    #[inline]
    pub fn push(&mut self, row: &Row) -> Option<Row> {
        if !self.primed {
            self.stages = [*row; MAX_ORDER];
            self.primed = true;
            return (self.to_settle == 0).then_some(*row);
        }
        let b = self.beta;
        let mut u = *row;
        for s in self.stages.iter_mut().take(self.order) {
            s.a += (u.a - s.a) * b;
            s.t += (u.t - s.t) * b;
            u = *s;
        }
        self.to_settle = self.to_settle.saturating_sub(1);
        (self.to_settle == 0).then_some(u)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(x: f64) -> Row {
        Row { a: Regressor::repeat(x), t: Vector3::repeat(-x) }
    }

    #[test]
    fn unit_dc_gain_and_settling() {
        let (tau, h) = (0.2, 0.005);
        let mut f = RowFilter::new(tau, h, 2);
        let n = f.settle_rows();
        // Two sections: the free response is (1 + kβ)(1 − β)^k.
        let beta = h / (tau + h);
        let free = |k: u32| (1.0 + f64::from(k) * beta) * (1.0 - beta).powi(k as i32);
        println!(
            "tau {tau} s x2: settled after {n} rows ({:.2} s); free response there {:e}",
            f64::from(n) * h,
            free(n)
        );
        assert!(free(n) < SETTLED && free(n - 1) >= SETTLED);
        assert!(f.push(&row(3.0)).is_none(), "the first row only starts the sections");
        for _ in 1..n {
            assert!(f.push(&row(3.0)).is_none());
        }
        // A constant input stays constant: the start is consistent.
        assert_eq!(f.push(&row(3.0)), Some(row(3.0)));
        let mut y = row(0.0);
        for _ in 0..4000 {
            y = f.push(&row(1.0)).unwrap_or(y);
        }
        println!("step response after 20 s: {}", y.t[0]);
        assert!((y.a[0] - 1.0).abs() < 1e-12 && (y.t[0] + 1.0).abs() < 1e-12);
        f.restart();
        assert!(f.push(&row(1.0)).is_none(), "a restart settles again");
        let mut g = RowFilter::new(0.0, h, 1);
        assert_eq!(g.settle_rows(), 1);
        assert!(g.push(&row(2.0)).is_none());
        assert_eq!(g.push(&row(2.0)), Some(row(2.0)), "tau = 0: no filter after one row");
    }
}
