//! The plots (right side), from `Store::shown_series` (live, or the replay): attitude, rates,
//! wheel speeds, gimbal angles, the wheel and gimbal commands, Ω̇_c (Fig. 21), the mass-property
//! estimates and the regressor's condition number (Figs 16-17), the tilt. One time window and
//! pause for all; the time cursor is linked, so hovering one plot marks the same t on all.

use super::{GroundApp, style};
use crate::store::Channel;
use egui::{RichText, Ui};
use egui_plot::{Line, Plot};
use std::collections::VecDeque;

/// The time-window slider's range [s].
const WINDOW_MIN_S: f64 = 10.0;
const WINDOW_MAX_S: f64 = 600.0;
/// Most points drawn per line; a longer window is decimated keeping each bucket's min and max,
/// so spikes stay visible.
const MAX_LINE_POINTS: usize = 1200;
/// Smallest plot height [points].
const MIN_PLOT_H: f32 = 60.0;
/// Line colours, one per axis or unit.
const COLOURS: [egui::Color32; 6] = [
    egui::Color32::from_rgb(235, 90, 80),
    egui::Color32::from_rgb(90, 200, 110),
    egui::Color32::from_rgb(90, 150, 240),
    egui::Color32::from_rgb(230, 190, 60),
    egui::Color32::from_rgb(190, 110, 220),
    egui::Color32::from_rgb(80, 200, 200),
];

/// The plots: a title, its channels, and whether it is shown at first (the paper's figures:
/// attitude and rates, wheel speeds, gimbal angles, Ω̇_c of Fig. 21, the estimates of Fig. 16 and
/// the condition number of Fig. 17).
fn groups() -> Vec<(&'static str, &'static str, Vec<Channel>, bool)> {
    let four = |f: fn(usize) -> Channel| (0..4).map(f).collect::<Vec<_>>();
    vec![
        ("attitude", "attitude [deg]", (0..3).map(Channel::Euler).collect(), true),
        ("rates", "rates [deg/s]", (0..3).map(Channel::Rate).collect(), true),
        ("wheel_speed", "wheel speed [rpm]", four(Channel::WheelSpeed), true),
        ("gimbal_angle", "gimbal angle [deg]", four(Channel::Gimbal), true),
        ("wheel_torque_cmd", "wheel torque cmd [mN m]", four(Channel::WheelTorque), false),
        ("gimbal_rate_cmd", "gimbal rate cmd [deg/s]", four(Channel::GimbalRateCmd), false),
        ("wheel_accel_cmd", "wheel accel cmd [rad/s²] (Fig. 21)", four(Channel::WheelAccelCmd), true),
        ("moi_x", "MOI X [kg m²] (Fig. 16)", (0..6).map(Channel::Moi).collect(), true),
        ("moi_mgr", "MOI mg r [N m]", (6..9).map(Channel::Moi).collect(), false),
        ("condition", "condition number (Fig. 17)", vec![Channel::Condition], true),
        ("tilt", "tilt [deg]", vec![Channel::Tilt], false),
    ]
}

/// Number of plots in [`groups`].
pub const N_GROUPS: usize = 11;

/// Which plots are shown at first.
pub fn default_shown() -> [bool; N_GROUPS] {
    let mut s = [false; N_GROUPS];
    for (k, g) in groups().iter().enumerate().take(N_GROUPS) {
        s[k] = g.3;
    }
    s
}

/// A channel's short name for a plot's header (its label without the unit).
fn short(c: &Channel) -> String {
    let l = c.label();
    l.split(" [").next().unwrap_or(&l).to_string()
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

impl GroundApp {
    pub(super) fn plots_panel(&mut self, ui: &mut Ui) {
        let t_now = self.store.shown().map(|t| t.t_s);
        let groups = groups();
        ui.horizontal(|ui| {
            let l = ui.label("window");
            ui.add(
                egui::Slider::new(&mut self.plot.window_s, WINDOW_MIN_S..=WINDOW_MAX_S)
                    .logarithmic(true)
                    .suffix(" s")
                    .fixed_decimals(0),
            )
            .labelled_by(l.id);
            let paused = self.plot.paused_at_s.is_some();
            let b = ui.add(egui::Button::new(if paused { "Resume" } else { "Pause" }).selected(paused));
            if self.track("plots_pause", b).clicked() {
                self.plot.paused_at_s = if paused { None } else { t_now.or(Some(0.0)) };
            }
            if self.store.replaying {
                ui.label(RichText::new("replay").color(style::WARN));
            }
            ui.menu_button("plots…", |ui| {
                for (k, g) in groups.iter().enumerate().take(N_GROUPS) {
                    ui.checkbox(&mut self.plot.shown[k], g.1);
                }
            });
        });
        let Some(t_end) = self.plot.paused_at_s.or(t_now) else {
            style::placeholder(ui, "plots: waiting for telemetry");
            return;
        };
        let series = self.store.shown_series();
        // The window ends now (or where paused); it starts at the first sample until it is full.
        let first = series.values().filter_map(|s| s.front().map(|p| p[0])).fold(f64::INFINITY, f64::min);
        let t0 = (t_end - self.plot.window_s).max(first.min(t_end - 1.0));
        let shown: Vec<_> =
            groups.iter().enumerate().filter(|(k, _)| self.plot.shown.get(*k) == Some(&true)).map(|(_, g)| g).collect();
        if shown.is_empty() {
            style::placeholder(ui, "no plots chosen (plots…)");
            return;
        }
        let n = shown.len() as f32;
        let header_h = ui.spacing().interact_size.y + ui.spacing().item_spacing.y;
        let h = ((ui.available_height() - n * (header_h + ui.spacing().item_spacing.y)) / n).max(MIN_PLOT_H);
        let link = egui::Id::unique("iacs_time_cursor");
        egui::ScrollArea::vertical().id_salt("plots_scroll").show(ui, |ui| {
            for (slug, title, chans, _) in shown {
                ui.horizontal(|ui| {
                    ui.label(RichText::new(*title).small().strong());
                    for (k, c) in chans.iter().enumerate() {
                        ui.label(RichText::new(short(c)).small().color(COLOURS[k % COLOURS.len()]));
                    }
                });
                let lines: Vec<(String, Vec<[f64; 2]>)> = chans
                    .iter()
                    .filter_map(|c| series.get(c).map(|s| (c.label(), window_points(s, t0, t_end, MAX_LINE_POINTS))))
                    .collect();
                let r = Plot::new(*slug)
                    .height(h)
                    .link_cursor(link, [true, false])
                    .allow_drag(false)
                    .allow_zoom(false)
                    .allow_scroll(false)
                    .allow_boxed_zoom(false)
                    .auto_bounds([false, true])
                    .y_axis_min_width(40.0)
                    .show(ui, |p| {
                        p.set_plot_bounds_x(t0..=t_end);
                        for (k, (name, pts)) in lines.into_iter().enumerate() {
                            p.line(Line::new(name, pts).color(COLOURS[k % COLOURS.len()]));
                        }
                    });
                self.rects.push((format!("plot_{slug}"), r.response.rect));
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_and_decimation_keep_extremes() {
        // 10 000 points over 100 s with one spike at t = 50 s; a 60 s window ending at 90 s.
        let s: VecDeque<[f64; 2]> = (0..10_000)
            .map(|i| {
                let t = i as f64 / 100.0;
                [t, if i == 5000 { 100.0 } else { (t).sin() }]
            })
            .collect();
        let w = window_points(&s, 30.0, 90.0, 1200);
        println!("window 30-90 s: {} points, first t {}, last t {}", w.len(), w[0][0], w[w.len() - 1][0]);
        assert!(w.len() <= 1202 && w.len() >= 1000);
        assert!(w[0][0] >= 30.0 && w[w.len() - 1][0] <= 90.0);
        assert!(w.windows(2).all(|p| p[0][0] <= p[1][0]), "time order kept");
        assert!(w.iter().any(|p| p[1] == 100.0), "the spike survives decimation");
        let small = window_points(&s, 89.5, 90.0, 1200);
        assert_eq!(small.len(), 51);
        assert!(window_points(&s, 200.0, 300.0, 1200).is_empty());
    }

    #[test]
    fn every_plotted_channel_is_a_stored_one() {
        let g = groups();
        assert_eq!(g.len(), N_GROUPS);
        let all = Channel::all();
        let plotted: usize = g.iter().map(|(_, _, c, _)| c.len()).sum();
        println!("{} plots, {plotted} lines, {} stored channels", g.len(), all.len());
        assert!(g.iter().flat_map(|(_, _, c, _)| c).all(|c| all.contains(c)));
        assert_eq!(plotted, all.len(), "every stored channel has a plot");
    }
}
