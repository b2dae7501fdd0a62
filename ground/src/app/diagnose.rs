//! Diagnose and Apply from the ground station (docs/shadow.md, "Diagnose and Apply"): choose a
//! span (the live rig's last minutes, or while replaying the span the plots show) and how it is
//! split into training and held-out parts, start the diagnosis on the platform, follow it, read
//! what it found, open its report, and apply the corrected model to the shadow.

use super::reports::server_url;
use super::{GroundApp, style};
use egui::{RichText, Ui};
use shared::protocol::{ClientMessage, DiagnoseSpan, DiagnosisState, MAX_DIAGNOSE_S, MIN_DIAGNOSE_S, Role, Split};

/// Why each split, in the words the panel shows.
pub const INTERLEAVED_WHY: &str = "recommended: alternate 25-s blocks train and score, so whatever the rig did in the span \
     is in both parts and an effect fitted on one is tested where it acts, on ticks the fit never saw";
pub const TIME_WHY: &str = "the first two thirds train, the last third scores: a stricter test (later, other commands), \
     but an effect excited only in one part is missed";

impl GroundApp {
    /// The span a click on Diagnose asks for: the replay's plotted span while replaying, else the
    /// live rig's last `diagnose_last_s`.
    fn diagnose_span(&self) -> Option<DiagnoseSpan> {
        let store = self.session.store();
        if store.replaying {
            let r = store.replay.as_ref()?;
            let t1 = self.plot.paused_at_s.unwrap_or(r.t_s);
            let t0 = (t1 - self.plot.window_s).max(0.0);
            Some(DiagnoseSpan::Session { session: r.session.clone(), t0_s: t0, t1_s: t1 })
        } else {
            Some(DiagnoseSpan::Live { last_s: self.forms.diagnose_last_s })
        }
    }

    pub(super) fn diagnose_panel(&mut self, ui: &mut Ui) {
        let operator = self.session.store().role == Some(Role::Operator);
        let replaying = self.session.store().replaying;
        ui.add_enabled_ui(operator, |ui| {
            if replaying {
                ui.label(
                    RichText::new("span: what the plots show of the replayed session (set the window and pause)")
                        .small(),
                );
            } else {
                ui.horizontal(|ui| {
                    let l = ui.label("live rig, last");
                    let r = ui
                        .add(
                            egui::DragValue::new(&mut self.forms.diagnose_last_s)
                                .range(MIN_DIAGNOSE_S..=MAX_DIAGNOSE_S)
                                .speed(5.0)
                                .suffix(" s"),
                        )
                        .labelled_by(l.id);
                    self.rects.push(("diagnose_last_s".to_string(), r.rect));
                });
            }
            ui.horizontal(|ui| {
                ui.label("split");
                for (split, name, why) in
                    [(Split::Interleaved, "interleaved", INTERLEAVED_WHY), (Split::Time, "by time", TIME_WHY)]
                {
                    let r = ui.selectable_label(self.forms.diagnose_split == split, name).on_hover_text(why);
                    if self.track(&format!("diagnose_split_{name}"), r).clicked() {
                        self.forms.diagnose_split = split;
                    }
                }
            });
            let why = if self.forms.diagnose_split == Split::Interleaved { INTERLEAVED_WHY } else { TIME_WHY };
            ui.label(RichText::new(why).small().color(style::DIM));
            let running = self.session.store().diagnosis.as_ref().is_some_and(|d| d.state == DiagnosisState::Running);
            ui.horizontal(|ui| {
                let b = ui.add_enabled(!running, egui::Button::new("Diagnose"));
                if self.track("diagnose_start", b).clicked()
                    && let Some(span) = self.diagnose_span()
                {
                    self.send(ClientMessage::Diagnose { span, split: self.forms.diagnose_split });
                }
                let b = ui.add_enabled(running, egui::Button::new("Cancel"));
                if self.track("diagnose_cancel", b).clicked() {
                    self.send(ClientMessage::DiagnoseCancel);
                }
            });
        })
        .response
        .on_disabled_hover_text("operators only: authenticate with the operator token");
        self.diagnosis_result(ui, operator);
    }

    /// The last diagnosis: its progress, or what it found, its report and Apply.
    fn diagnosis_result(&mut self, ui: &mut Ui, operator: bool) {
        let Some(d) = self.session.store().diagnosis.clone() else {
            ui.label(RichText::new("no diagnosis yet").color(style::DIM));
            return;
        };
        let (word, colour) = match d.state {
            DiagnosisState::Running => ("running", style::WARN),
            DiagnosisState::Done => ("done", style::OK),
            DiagnosisState::Failed => ("failed", style::DANGER),
            DiagnosisState::Cancelled => ("cancelled", style::DIM),
        };
        let r = ui.label(
            RichText::new(format!("diagnosis {}: {word} after {:.1} s — {}", d.id, d.elapsed_s, d.stage)).color(colour),
        );
        self.rects.push(("diagnosis_status".to_string(), r.rect));
        let Some(res) = d.result.clone() else { return };
        // The actions first, next to the status: the details below may run off the panel.
        let url = server_url(self.link_url().as_deref(), &res.report_url);
        ui.horizontal(|ui| {
            let applicable = operator && d.state == DiagnosisState::Done && !res.accepted.is_empty();
            let b = ui
                .add_enabled(applicable, egui::Button::new("Apply to the shadow"))
                .on_hover_text("run the shadow with the corrected model from now on: the residual then shows how far the gap shrank, on data the fit never saw");
            if self.track("diagnosis_apply", b).clicked() {
                self.send(ClientMessage::ApplyModel);
            }
            let r = ui.hyperlink_to("Open the report", &url).on_hover_text(&url);
            self.track("diagnosis_report", r);
        });
        ui.label(
            RichText::new(format!(
                "trained on {:.0} s, scored on {:.0} s held out; held-out mean r² {}",
                res.training_s,
                res.holdout_s,
                res.holdout_cost.iter().map(|c| format!("{c:.2}")).collect::<Vec<_>>().join(" -> ")
            ))
            .small(),
        );
        if res.accepted.is_empty() {
            ui.label("no change accepted: the model explains the span as well as the data allow");
        }
        for a in &res.accepted {
            let closed =
                a.holdout_gap_closed.map(|g| format!(", {:.0} % of the gap closed", 100.0 * g)).unwrap_or_default();
            ui.label(RichText::new(format!("{}{closed}", a.label)).strong()).on_hover_text(&a.advice);
            for p in &a.parameters {
                ui.label(
                    RichText::new(format!("  {} = {:.3e} [{:.3e}, {:.3e}]", p.name, p.value, p.low, p.high))
                        .small()
                        .monospace(),
                );
            }
        }
        ui.label(RichText::new(format!("how far: {}", res.how_far)).small());
        if res.friction_curves.iter().any(|c| !c.bins.is_empty()) {
            egui::CollapsingHeader::new("friction as a curve").id_salt("friction_curves").show(ui, |ui| {
                friction_plot(ui, &res.friction_curves);
            });
        }
        if !res.warnings.is_empty() {
            egui::CollapsingHeader::new(format!("{} warnings", res.warnings.len())).show(ui, |ui| {
                for w in &res.warnings {
                    ui.label(RichText::new(w).small().color(style::WARN));
                }
            });
        }
        let model = server_url(self.link_url().as_deref(), "/api/model.toml");
        let r = ui.hyperlink_to("the shadow's model now (TOML)", &model);
        self.track("model_download", r);
    }
}

/// Per wheel, the torque each model leaves unexplained against wheel speed: the reference solid,
/// the corrected model dashed (docs/diagnosis.md, "Friction as a curve").
fn friction_plot(ui: &mut Ui, curves: &[shared::protocol::FrictionCurveView]) {
    use egui_plot::{Line, LineStyle, Plot, Points};
    Plot::new("friction_curves")
        .height(160.0)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .x_axis_label("wheel speed [rpm]")
        .y_axis_label("unexplained torque [mN m]")
        .show(ui, |p| {
            for c in curves {
                let colour = super::plot_lines::COLOURS[c.wheel as usize % super::plot_lines::COLOURS.len()];
                let pts: Vec<[f64; 2]> = c.bins.iter().map(|b| [b.speed_rpm, b.torque_nm * 1e3]).collect();
                let name = format!("wheel {} ({})", c.wheel + 1, c.model);
                let line = Line::new(name.clone(), pts.clone()).color(colour);
                let line = if c.model == "reference" { line } else { line.style(LineStyle::dashed_dense()) };
                p.line(line);
                p.points(Points::new(name, pts).color(colour).radius(2.0));
            }
        });
}
