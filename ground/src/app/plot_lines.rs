//! What the plots share with the model view and the diagnosis panel: line colours, y ticks at
//! 1-2-5 steps with their labels, lines broken at gaps, windowed and decimated points.

use egui_plot::{GridInput, GridMark};
use std::collections::VecDeque;

/// Line colours, one per axis or unit.
pub const COLOURS: [egui::Color32; 6] = [
    egui::Color32::from_rgb(235, 90, 80),
    egui::Color32::from_rgb(90, 200, 110),
    egui::Color32::from_rgb(90, 150, 240),
    egui::Color32::from_rgb(230, 190, 60),
    egui::Color32::from_rgb(190, 110, 220),
    egui::Color32::from_rgb(80, 200, 200),
];

/// Y grid marks at 1-2-5 steps, about five over the shown range (egui_plot's own spacer steps
/// by powers of ten, which on a plot this tall labels little more than 0).
pub fn nice_marks(input: GridInput) -> Vec<GridMark> {
    let (lo, hi) = input.bounds;
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0) {
        return Vec::new();
    }
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * mag).find(|s| *s >= raw).unwrap_or(10.0 * mag);
    let (first, last) = ((lo / step).ceil() as i64, (hi / step).floor() as i64);
    (first..=last).map(|k| GridMark { value: k as f64 * step, step_size: step }).collect()
}

/// A y tick's label with as many decimals as its step needs: egui_plot's default rounds the
/// decimals of a 0.5 step down to none, which labels ±0.5 as "0" and "-0".
pub fn tick_label(mark: GridMark, _range: &std::ops::RangeInclusive<f64>) -> String {
    let decimals = (-mark.step_size.log10()).ceil().max(0.0) as usize;
    let v = if mark.value.abs() < 0.5 * mark.step_size { 0.0 } else { mark.value };
    format!("{v:.decimals$}")
}

/// Splits time-ordered points into runs with no step over `gap_s`.
pub fn segments(points: &[[f64; 2]], gap_s: f64) -> Vec<Vec<[f64; 2]>> {
    let mut out: Vec<Vec<[f64; 2]>> = Vec::new();
    for p in points {
        match out.last_mut() {
            Some(seg) if seg.last().is_some_and(|q| p[0] - q[0] <= gap_s) => seg.push(*p),
            _ => out.push(vec![*p]),
        }
    }
    out
}

/// The points of `s` within [t0, t1], at most `max` (min/max per bucket beyond that).
pub fn window_points(s: &VecDeque<[f64; 2]>, t0: f64, t1: f64, max: usize) -> Vec<[f64; 2]> {
    let a = s.partition_point(|p| p[0] < t0);
    let b = s.partition_point(|p| p[0] <= t1);
    let n = b.saturating_sub(a);
    if n <= max || max < 2 {
        return s.range(a..b).copied().collect();
    }
    let per = n.div_ceil(max / 2);
    let mut out = Vec::with_capacity(max + 2);
    let mut i = a;
    while i < b {
        let end = (i + per).min(b);
        let (mut lo, mut hi) = (s[i], s[i]);
        for k in i..end {
            if s[k][1] < lo[1] {
                lo = s[k];
            }
            if s[k][1] > hi[1] {
                hi = s[k];
            }
        }
        // In time order, so the line does not double back.
        if lo[0] <= hi[0] {
            out.extend([lo, hi]);
        } else {
            out.extend([hi, lo]);
        }
        i = end;
    }
    out
}

#[cfg(test)]
mod tests;
