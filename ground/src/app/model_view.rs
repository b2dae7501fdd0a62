//! "Model vs rig" (docs/shadow.md): the platform's shadow model beside the rig. A summary of
//! where the gap is now (the channel and the regime that carry the unexplained error, against
//! the noise band), a residual strip per channel group, and the model's predictions drawn
//! dashed over the measured traces of the plots ([`super::plots`]).

use super::plot_lines::{COLOURS, nice_marks, segments, tick_label, window_points};
use super::{GroundApp, PlotStat, style};
use crate::store::{Channel, ShadowView};
use egui::{RichText, Ui};
use egui_plot::{AxisHints, HLine, Line, LineStyle, Plot};
use shared::channels::{CHANNELS, GROUPS};

/// Points drawn per model line at most (as the measured lines).
const MAX_MODEL_POINTS: usize = 1200;

/// The summary line of a shadow frame, in words.
pub fn gap_now(view: &ShadowView) -> Option<(String, bool)> {
    let f = view.latest.as_ref()?;
    let model = if f.recomputed {
        // The session had no shadow recorded: the replaying platform computed this one.
        format!("model {} (recomputed for this replay)", f.model)
    } else {
        format!("model {} (revision {})", f.model, f.revision)
    };
    Some(match f.worst_channel() {
        Some(c) => {
            let mut text = format!(
                "{model}: gap in {} — {:.0} % of the unexplained error, mean r² {:.1} (noise band ≤ {:.1})",
                CHANNELS[c].name,
                100.0 * f.share[c],
                f.mean_r2[c],
                f.noise_band_mean_r2
            );
            if let Some(r) = f.regimes.first() {
                text.push_str(&format!("; most in {} / {} ({:.0} %)", r.regime, r.channel, 100.0 * r.share));
            }
            (text, true)
        }
        None => {
            let worst = f.mean_r2.iter().copied().fold(0.0, f64::max);
            (
                format!(
                    "{model}: every channel within the noise band (largest mean r² {worst:.2} ≤ {:.1})",
                    f.noise_band_mean_r2
                ),
                false,
            )
        }
    })
}

/// The model's lines for `chans` over `t0..t1`, split at gaps.
pub fn model_lines(view: &ShadowView, chans: &[Channel], t0: f64, t1: f64, gap_s: f64) -> Vec<Vec<Vec<[f64; 2]>>> {
    chans
        .iter()
        .map(|c| {
            view.predicted
                .get(c)
                .map(|s| segments(&window_points(s, t0, t1, MAX_MODEL_POINTS), gap_s))
                .unwrap_or_default()
        })
        .collect()
}

impl GroundApp {
    /// The summary above the plots.
    pub(super) fn model_summary(&mut self, ui: &mut Ui) {
        let view = self.session.store().shown_shadow();
        match gap_now(view) {
            Some((text, gap)) => {
                let colour = if gap { style::WARN } else { style::OK };
                let r = ui.label(RichText::new(text).color(colour));
                self.rects.push(("model_summary".to_string(), r.rect));
                ui.horizontal(|ui| {
                    ui.label(RichText::new("3-D ghost: model attitude, error ×").small());
                    for g in [1.0, 10.0, 100.0] {
                        let b = ui.selectable_label(self.plot.ghost_gain == g, format!("{g:.0}"));
                        if b.clicked() {
                            self.plot.ghost_gain = g;
                        }
                    }
                });
                let view = self.session.store().shown_shadow();
                if let Some(f) = &view.latest {
                    ui.label(
                        RichText::new(format!(
                            "window from {:.1} s · shares over the last {:.0} s · shadow CPU {:.1} % · {} frames dropped",
                            f.window_t0_s,
                            f.horizon_s,
                            100.0 * f.cpu_fraction,
                            f.dropped_frames
                        ))
                        .small(),
                    );
                }
            }
            None => {
                let why = if self.session.store().replaying {
                    "model vs rig: this recording has no shadow frames yet"
                } else {
                    "model vs rig: waiting for the platform's shadow model (platform serve runs one unless --no-shadow)"
                };
                ui.label(RichText::new(why).weak());
            }
        }
    }
}

/// The residual strips: each channel group's RMS normalised residual with the noise band.
pub(super) fn residual_plot(
    ui: &mut Ui,
    view: &ShadowView,
    window: [f64; 2],
    h: f32,
    gap_s: f64,
) -> (PlotStat, egui::Rect) {
    let [t0, t1] = window;
    let band = view.latest.as_ref().map(|f| f.noise_band_mean_r2.sqrt());
    ui.horizontal(|ui| {
        ui.label(RichText::new("model residual [σ]").strong());
        for (k, (name, _, _)) in GROUPS.iter().enumerate() {
            ui.label(RichText::new(*name).color(COLOURS[k % COLOURS.len()]));
        }
    });
    let lines: Vec<Vec<Vec<[f64; 2]>>> =
        view.residual.iter().map(|s| segments(&window_points(s, t0, t1, MAX_MODEL_POINTS), gap_s)).collect();
    let mut st = PlotStat::empty("model_residual", window);
    for seg in lines.iter().flatten() {
        st.add_segment(seg);
    }
    let r = Plot::new("model_residual")
        .height(h)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_boxed_zoom(false)
        .auto_bounds([false, true])
        .include_y(0.0)
        .include_y(band.unwrap_or(1.0) * 1.5)
        .custom_y_axes(vec![
            AxisHints::new_y().label("σ").min_thickness(52.0).label_spacing(14.0..=22.0).formatter(tick_label),
        ])
        .y_grid_spacer(nice_marks)
        .x_axis_label("t [s]")
        .show(ui, |p| {
            p.set_plot_bounds_x(t0..=t1);
            if let Some(b) = band {
                p.hline(HLine::new("noise band", b).color(style::OK).style(LineStyle::dashed_dense()));
            }
            for (k, segs) in lines.into_iter().enumerate() {
                for seg in segs {
                    p.line(Line::new(GROUPS[k].0, seg).color(COLOURS[k % COLOURS.len()]));
                }
            }
        });
    (st, r.response.rect)
}

/// The ghost's attitude (scalar first, body from inertial): the shown attitude `shown_q` turned by
/// the rotation from the measured attitude (the DMU's 3-2-1 angles the shadow compares) to the
/// model's, magnified `gain` times so a fraction of a degree can be seen.
pub fn ghost_attitude(
    shown_q: [f64; 4],
    measured_euler: [f64; 3],
    predicted_q: [f64; 4],
    gain: f64,
) -> Option<[f64; 4]> {
    use nalgebra::{Quaternion, UnitQuaternion};
    use shared::attitude::{Euler321, quat_from_euler};
    let unit = |q: [f64; 4]| {
        let q = Quaternion::new(q[0], q[1], q[2], q[3]);
        (q.norm().is_finite() && q.norm() > 1e-9).then(|| UnitQuaternion::from_quaternion(q))
    };
    let [phi, theta, psi] = measured_euler;
    let meas = UnitQuaternion::from_quaternion(quat_from_euler(&Euler321 { phi, theta, psi }));
    let (shown, pred) = (unit(shown_q)?, unit(predicted_q)?);
    // `dcm_bi(q)` is the transpose of nalgebra's rotation of `q`: composing as nalgebra rotations,
    // C_ghost = (C_pred C_measᵀ)^gain C_shown is U_shown (U_meas⁻¹ U_pred)^gain.
    let d = meas.inverse() * pred;
    // The short way round (q and −q are one rotation).
    let d = if d.w < 0.0 { UnitQuaternion::new_unchecked(-d.into_inner()) } else { d };
    let delta = d.powf(gain);
    let g = (shown * delta).into_inner();
    let out = [g.w, g.i, g.j, g.k];
    out.iter().all(|x| x.is_finite()).then_some(out)
}

/// A model line's colour: the measured line's, lighter.
pub fn model_colour(k: usize) -> egui::Color32 {
    let c = COLOURS[k % COLOURS.len()];
    egui::Color32::from_rgb(
        c.r().saturating_add((255 - c.r()) / 2),
        c.g().saturating_add((255 - c.g()) / 2),
        c.b().saturating_add((255 - c.b()) / 2),
    )
}

#[cfg(test)]
mod tests;
