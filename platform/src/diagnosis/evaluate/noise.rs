//! Each channel's white-noise σ from the readings themselves: the median absolute first
//! difference / (√2 · 0.6745), which the slowly changing signal hardly disturbs.
//!
//! The readings are ADC counts (or DMU quanta) scaled to SI, so their differences take only
//! whole multiples of one count. A plain median then snaps to a multiple: with the noise a few
//! counts wide (the gimbal potentiometers' 0.6° over 0.156° counts, the RG02's 0.027 °/s over
//! 0.029 °/s, Table 1), σ came out up to 20 % off either way, and a model equal to the rig
//! scored mean r² anywhere in 0.6–2.1 instead of 1 (a false "gap" in the shadow's first
//! seconds). Where the median's value is tied, it is read as a *grouped* median instead: each
//! value stands for the bin one grid step wide around it, and the median is interpolated in
//! the bin it falls in. Where no two values tie (unquantised readings) it is the plain median.

/// The median of non-negative `d`, interpolated within its grid step where `d` is quantised.
/// Reorders `d`. Zero for an empty slice.
pub fn grouped_median(d: &mut [f64]) -> f64 {
    let n = d.len();
    if n == 0 {
        return 0.0;
    }
    let v = *d.select_nth_unstable_by(n / 2, f64::total_cmp).1;
    // Counts scaled to SI differ in the last bits from one reading to the next: values this
    // close are the same multiple of a count (distinct multiples are a whole count apart).
    let tol = TIE_RELATIVE * v.abs();
    let (mut below, mut tied) = (0usize, 0usize);
    // The nearest distinct values either side: their distance is the grid step.
    let (mut next_up, mut next_down) = (f64::INFINITY, f64::NEG_INFINITY);
    for &x in d.iter() {
        if x < v - tol {
            below += 1;
            next_down = next_down.max(x);
        } else if x <= v + tol {
            tied += 1;
        } else if x > v + tol {
            next_up = next_up.min(x);
        }
    }
    let step = (next_up - v).min(v - next_down);
    if tied < 2 || !(step.is_finite() && step > 0.0) {
        return v;
    }
    // Where in the median's bin the n/2-th sample lies, the tied samples spread evenly over it.
    let frac = (0.5 * n as f64 - below as f64) / tied as f64;
    if v == 0.0 {
        // |differences|: the bin at zero is only the half [0, step/2].
        0.5 * step * frac
    } else {
        v - 0.5 * step + step * frac
    }
}

/// White-noise σ from the absolute first differences `d` of a channel's readings (reordered).
pub fn sigma_from_abs_differences(d: &mut [f64]) -> f64 {
    grouped_median(d) / (std::f64::consts::SQRT_2 * MAD_TO_SIGMA)
}

/// Values within this fraction of the median count as tied with it. chosen: 1e-9, far above the
/// ~1e-13 rounding of a calibrated difference and far below one count in a difference of a few.
const TIE_RELATIVE: f64 = 1e-9;

/// Median absolute value of a unit normal, Φ⁻¹(3/4): median |x| = 0.6745 σ.
const MAD_TO_SIGMA: f64 = 0.6745;

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand::rngs::StdRng;
    use rand_distr::{Distribution, Normal};

    /// σ of white noise `noise_counts` counts wide, read through a 1-count quantiser at an
    /// offset, against the residual's true σ (noise and quantisation): the r² a perfect model
    /// would score with it.
    fn r2_of_perfect_model(noise_counts: f64, offset: f64, seed: u64) -> (f64, f64) {
        let mut rng = StdRng::seed_from_u64(seed);
        let normal: Normal<f64> = Normal::new(0.0, noise_counts).expect("positive sigma");
        let q: Vec<f64> = (0..6000).map(|_| (offset + normal.sample(&mut rng)).round()).collect();
        let resid_var = q.iter().map(|x| (x - offset).powi(2)).sum::<f64>() / q.len() as f64;
        let mut d: Vec<f64> = q.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
        let mut plain = d.clone();
        let m = plain.len() / 2;
        let plain_sigma =
            *plain.select_nth_unstable_by(m, f64::total_cmp).1 / (std::f64::consts::SQRT_2 * MAD_TO_SIGMA);
        let grouped_sigma = sigma_from_abs_differences(&mut d);
        (resid_var / plain_sigma.powi(2), resid_var / grouped_sigma.powi(2))
    }

    #[test]
    fn quantised_noise_gives_a_perfect_model_r2_near_one() {
        // From 0.75 counts (the noise barely crosses a count) to 10.
        for (k, noise) in [0.75, 1.0, 1.5, 2.0, 3.84, 5.0, 10.0].into_iter().enumerate() {
            let (plain, grouped) = r2_of_perfect_model(noise, 0.37, 11 + k as u64);
            println!(
                "noise {noise:5.2} counts: perfect-model r² {plain:.2} with the plain median, {grouped:.2} grouped"
            );
            assert!((0.8..=1.2).contains(&grouped), "noise {noise} counts: r² {grouped:.3}");
        }
        // The plain median's error the grouped one removes: 1.5 counts gave r² ~2.1.
        let (plain, _) = r2_of_perfect_model(1.5, 0.37, 5);
        assert!(plain > 1.8, "plain median at 1.5 counts: r² {plain:.2}");
    }

    #[test]
    fn unquantised_readings_keep_the_plain_median() {
        let mut rng = StdRng::seed_from_u64(3);
        let normal: Normal<f64> = Normal::new(0.0, 1.0).expect("positive sigma");
        let mut d: Vec<f64> = (0..4001).map(|_| normal.sample(&mut rng).abs()).collect();
        let mut sorted = d.clone();
        sorted.sort_by(f64::total_cmp);
        assert_eq!(grouped_median(&mut d), sorted[2000]);
    }

    #[test]
    fn counts_scaled_to_si_still_tie() {
        // Differences of readings 1.5 counts of noise wide, each count 2.727e-3 rad and the
        // reading ~1.57 rad, as the calibration computes them (last bits differ).
        let lsb = 0.15625f64.to_radians();
        let mut rng = StdRng::seed_from_u64(9);
        let normal: Normal<f64> = Normal::new(0.0, 1.5).expect("positive sigma");
        let reading = |c: f64| 1.0 + (c * 0.03125 * 0.15625) / 0.03125 * std::f64::consts::PI / 180.0;
        let counts: Vec<f64> = (0..6000).map(|_| (576.37 + normal.sample(&mut rng)).round()).collect();
        let mut scaled: Vec<f64> = counts.windows(2).map(|w| (reading(w[1]) - reading(w[0])).abs()).collect();
        let mut exact: Vec<f64> = counts.windows(2).map(|w| (w[1] - w[0]).abs() * lsb).collect();
        let (a, b) = (grouped_median(&mut scaled), grouped_median(&mut exact));
        println!("grouped median of scaled differences {a:.6e}, of exact multiples {b:.6e} rad");
        assert!((a - b).abs() <= 1e-9 * b, "{a} vs {b}");
    }

    #[test]
    fn edge_cases() {
        assert_eq!(grouped_median(&mut []), 0.0);
        // All equal: no grid step to interpolate in.
        assert_eq!(grouped_median(&mut [2.0; 5]), 2.0);
        // Mostly zero differences (noise well under a count): within the half bin [0, step/2].
        let mut d = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0];
        let m = grouped_median(&mut d);
        assert!(m > 0.0 && m <= 0.5, "{m}");
        // Counts 1, 2, 2, 2, 3: the median 2 interpolated at the middle of its bin.
        assert!((grouped_median(&mut [1.0, 2.0, 2.0, 2.0, 3.0]) - 2.0).abs() < 1e-12);
    }
}
