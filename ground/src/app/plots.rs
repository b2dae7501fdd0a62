//! The plots (right side), from `Store::shown_series` (live, or the replay): attitude, rates,
//! wheel speeds, gimbal angles, the wheel and gimbal commands, Ω̇_c (Fig. 21), the mass-property
//! estimates and the regressor's condition number (Figs 16-17), the tilt. One time window and
//! pause for all; the time cursor is linked, so hovering one plot marks the same t on all.
//! Each plot has y ticks with its unit; "Fewer, larger" shows only the essentials, taller. A
//! time step over the gap threshold breaks a line (a seek or a lost link shows as a gap).

use super::model_view::{model_colour, model_lines, residual_plot};
use super::plot_lines::{COLOURS, nice_marks, segments, tick_label, window_points};
use super::{GroundApp, PlotStat, style};
use crate::store::Channel;
use egui::{RichText, Ui};
use egui_plot::{AxisHints, Line, LineStyle, Plot};

/// The time-window slider's range [s].
const WINDOW_MIN_S: f64 = 10.0;
const WINDOW_MAX_S: f64 = 600.0;
/// Most points drawn per line; a longer window is decimated keeping each bucket's min and max,
/// so spikes stay visible.
const MAX_LINE_POINTS: usize = 1200;
/// Smallest plot height [points]: tall enough for four or five labelled y ticks.
const MIN_PLOT_H: f32 = 130.0;
/// Smallest plot height with "fewer, larger plots" [points].
const LARGE_PLOT_H: f32 = 230.0;
/// The plots "fewer, larger plots" shows (slugs of [`groups`]).
const ESSENTIAL: [&str; 4] = ["attitude", "wheel_speed", "gimbal_angle", "tilt"];
/// A time step between two points larger than this breaks the line [s] (with decimation, at
/// least three buckets): a gap (a seek, back to live after a lost link) shows as a gap, never a
/// straight line across it.
const MIN_GAP_S: f64 = 1.0;
/// The plots: a title, its channels, and whether it is shown at first (the paper's figures:
/// attitude and rates, wheel speeds, gimbal angles, Ω̇_c of Fig. 21, the estimates of Fig. 16 and
/// the condition number of Fig. 17).
/// Each: slug, title, y-axis unit, channels, shown at first.
type Group = (&'static str, &'static str, &'static str, Vec<Channel>, bool);

fn groups() -> Vec<Group> {
    let four = |f: fn(usize) -> Channel| (0..4).map(f).collect::<Vec<_>>();
    vec![
        ("attitude", "attitude", "deg", (0..3).map(Channel::Euler).collect(), true),
        ("rates", "rates", "deg/s", (0..3).map(Channel::Rate).collect(), true),
        ("wheel_speed", "wheel speed", "rpm", four(Channel::WheelSpeed), true),
        ("gimbal_angle", "gimbal angle", "deg", four(Channel::Gimbal), true),
        ("wheel_torque_cmd", "wheel torque cmd", "mN m", four(Channel::WheelTorque), false),
        ("gimbal_rate_cmd", "gimbal rate cmd", "deg/s", four(Channel::GimbalRateCmd), false),
        ("wheel_accel_cmd", "wheel accel cmd (Fig. 21)", "rad/s²", four(Channel::WheelAccelCmd), false),
        ("moi_x", "MOI X (Fig. 16)", "kg m²", (0..6).map(Channel::Moi).collect(), false),
        ("moi_mgr", "MOI mg r", "N m", (6..9).map(Channel::Moi).collect(), false),
        ("condition", "condition number (Fig. 17)", "", vec![Channel::Condition], false),
        ("tilt", "tilt", "deg", vec![Channel::Tilt], true),
    ]
}

/// Number of plots in [`groups`].
pub const N_GROUPS: usize = 11;

/// Which plots are shown at first.
pub fn default_shown() -> [bool; N_GROUPS] {
    let mut s = [false; N_GROUPS];
    for (k, g) in groups().iter().enumerate().take(N_GROUPS) {
        s[k] = g.4;
    }
    s
}

/// A channel's short name for a plot's header (its label without the unit).
fn short(c: &Channel) -> String {
    let l = c.label();
    l.split(" [").next().unwrap_or(&l).to_string()
}

impl GroundApp {
    /// Indexes into [`groups`] of the plots drawn now.
    fn shown_groups(&self) -> Vec<usize> {
        let g = groups();
        (0..N_GROUPS)
            .filter(|&k| if self.plot.large { ESSENTIAL.contains(&g[k].0) } else { self.plot.shown[k] })
            .collect()
    }

    /// The channels of the plots drawn now (what a seek refills).
    pub(super) fn plotted_channels(&self) -> Vec<Channel> {
        let g = groups();
        self.shown_groups().into_iter().flat_map(|k| g[k].3.clone()).collect()
    }

    pub(super) fn plots_panel(&mut self, ui: &mut Ui) {
        let t_now = self.session.store().shown().map(|t| t.t_s);
        let groups = groups();
        ui.horizontal_wrapped(|ui| {
            let l = ui.label("window");
            let r = ui
                .add(
                    egui::Slider::new(&mut self.plot.window_s, WINDOW_MIN_S..=WINDOW_MAX_S)
                        .logarithmic(true)
                        .suffix(" s")
                        .fixed_decimals(0),
                )
                .labelled_by(l.id);
            self.rects.push(("plots_window".to_string(), r.rect));
            let paused = self.plot.paused_at_s.is_some();
            let b = ui.add(egui::Button::new(if paused { "Resume" } else { "Pause" }).selected(paused));
            if self.track("plots_pause", b).clicked() {
                self.plot.paused_at_s = if paused { None } else { t_now.or(Some(0.0)) };
            }
            let b = ui
                .add(egui::Button::new("Fewer, larger").selected(self.plot.large))
                .on_hover_text("only attitude, wheel speeds, gimbal angles and tilt, each taller");
            if self.track("plots_large", b).clicked() {
                self.plot.large = !self.plot.large;
            }
            let m = ui.menu_button("plots…", |ui| {
                for (k, g) in groups.iter().enumerate().take(N_GROUPS) {
                    ui.checkbox(&mut self.plot.shown[k], format!("{} [{}]", g.1, g.2));
                }
            });
            self.rects.push(("plots_menu".to_string(), m.response.rect));
            let b = ui
                .add(egui::Button::new("Model vs rig").selected(self.plot.model))
                .on_hover_text("the shadow model: where the gap is now, residual strips, predictions dashed");
            if self.track("plots_model", b).clicked() {
                self.plot.model = !self.plot.model;
            }
        });
        if self.session.store().replaying {
            let what = match self.session.store().replay.as_ref() {
                Some(r) => format!("REPLAY of {}: recorded data", r.session),
                None => "REPLAY: opening…".to_string(),
            };
            ui.label(RichText::new(what).color(egui::Color32::BLACK).background_color(style::WARN).strong());
        } else {
            // The same word as the top bar: live only while the rig is there and the display
            // keeps up with it.
            let lost =
                self.session.store().latest.as_ref().is_some_and(|t| t.rig.state == shared::telemetry::RigState::Lost);
            let age = self.live_age();
            if lost {
                ui.label(RichText::new("RIG LOST: last values, not live").color(style::DANGER).strong());
            } else if age.stale {
                let behind = super::liveness::lag_words(age.behind_s.unwrap_or(0.0));
                ui.label(RichText::new(format!("{behind} BEHIND THE RIG")).color(style::DANGER).strong());
            } else {
                ui.label(RichText::new("LIVE").color(style::OK).strong());
            }
        }
        if self.plot.model {
            self.model_summary(ui);
        }
        self.plot_stats.clear();
        let Some(t_end) = self.plot.paused_at_s.or(t_now) else {
            let why = if self.session.store().replaying {
                "plots: waiting for the replay's first frame"
            } else {
                "plots: waiting for telemetry"
            };
            style::placeholder(ui, why);
            return;
        };
        let series = self.session.store().shown_series();
        // The window ends now (or where paused); it starts at the first sample until it is full.
        let first = series.values().filter_map(|s| s.front().map(|p| p[0])).fold(f64::INFINITY, f64::min);
        let t0 = (t_end - self.plot.window_s).max(first.min(t_end - 1.0));
        let shown: Vec<&Group> = self.shown_groups().into_iter().map(|k| &groups[k]).collect();
        if shown.is_empty() {
            style::placeholder(ui, "no plots chosen (plots…)");
            return;
        }
        // The residual strips while there is a shadow to show (else the summary says why not).
        let model = self.plot.model && self.session.store().shown_shadow().latest.is_some();
        let n = shown.len() as f32 + if model { 1.0 } else { 0.0 };
        let min_h = if self.plot.large { LARGE_PLOT_H } else { MIN_PLOT_H };
        let header_h = ui.spacing().interact_size.y + ui.spacing().item_spacing.y;
        let h = ((ui.available_height() - n * (header_h + 2.0 * ui.spacing().item_spacing.y)) / n).max(min_h);
        // Decimation keeps a min and a max per bucket: points can be this far apart and still
        // be one line.
        let bucket_s = (t_end - t0) / (MAX_LINE_POINTS as f64 / 2.0);
        let gap_s = MIN_GAP_S.max(3.0 * bucket_s);
        let link = egui::Id::unique("iacs_time_cursor");
        let mut stats = Vec::new();
        egui::ScrollArea::vertical().id_salt("plots_scroll").show(ui, |ui| {
            if model {
                let (st, rect) = residual_plot(ui, self.session.store().shown_shadow(), [t0, t_end], h, gap_s);
                stats.push(st);
                self.rects.push(("plot_model_residual".to_string(), rect));
            }
            for (slug, title, unit, chans, _) in shown {
                ui.horizontal(|ui| {
                    let header = if unit.is_empty() { title.to_string() } else { format!("{title} [{unit}]") };
                    ui.label(RichText::new(header).strong());
                    for (k, c) in chans.iter().enumerate() {
                        ui.label(RichText::new(short(c)).color(COLOURS[k % COLOURS.len()]));
                    }
                });
                let lines: Vec<(String, Vec<Vec<[f64; 2]>>)> = chans
                    .iter()
                    .filter_map(|c| {
                        series
                            .get(c)
                            .map(|s| (c.label(), segments(&window_points(s, t0, t_end, MAX_LINE_POINTS), gap_s)))
                    })
                    .collect();
                let mut st = PlotStat::empty(slug, [t0, t_end]);
                for seg in lines.iter().flat_map(|(_, segs)| segs) {
                    st.add_segment(seg);
                }
                let model_segs = if model {
                    model_lines(self.session.store().shown_shadow(), chans, t0, t_end, gap_s)
                } else {
                    Vec::new()
                };
                st.model_points = model_segs.iter().flatten().map(Vec::len).sum();
                st.model_t_min = model_segs.iter().flatten().filter_map(|s| s.first().map(|p| p[0])).reduce(f64::min);
                stats.push(st);
                let unit_owned = unit.to_string();
                let r = Plot::new(*slug)
                    .height(h)
                    .link_cursor(link, [true, false])
                    .allow_drag(false)
                    .allow_zoom(false)
                    .allow_scroll(false)
                    .allow_boxed_zoom(false)
                    .auto_bounds([false, true])
                    .custom_y_axes(vec![
                        AxisHints::new_y()
                            .label(unit_owned)
                            .min_thickness(52.0)
                            .label_spacing(14.0..=22.0)
                            .formatter(tick_label),
                    ])
                    .y_grid_spacer(nice_marks)
                    .x_axis_label("t [s]")
                    .show(ui, |p| {
                        p.set_plot_bounds_x(t0..=t_end);
                        for (k, (name, segs)) in lines.into_iter().enumerate() {
                            for seg in segs {
                                p.line(Line::new(name.clone(), seg).color(COLOURS[k % COLOURS.len()]));
                            }
                        }
                        for (k, segs) in model_segs.into_iter().enumerate() {
                            for seg in segs {
                                p.line(
                                    Line::new(format!("model {}", chans[k].label()), seg)
                                        .color(model_colour(k))
                                        .style(LineStyle::dashed_dense()),
                                );
                            }
                        }
                    });
                self.rects.push((format!("plot_{slug}"), r.response.rect));
            }
        });
        self.plot_stats = stats;
    }
}

#[cfg(test)]
mod tests;
