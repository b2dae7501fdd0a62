//! The command panels (left side): the live rig's readouts (wheels, gimbals, tilt, mode
//! sequence, momentum), connection and role, modes, gains (with the set in force), set-point,
//! mass properties, excitation, wheel bias and attitude source, thruster pulse, interlocks,
//! replay. While replaying everything but SAFE NOW / ABORT is greyed out, with the reason.

use super::checks::{self, TILT_MARGIN_DEG};
use super::status::{interlock_name, tripped};
use super::{GroundApp, style};
use egui::{RichText, TextEdit, Ui};
use shared::mode::{Command, Mode};
use shared::protocol::{ClientMessage, MAX_RATE_HZ, MAX_TOKEN_BYTES, MIN_RATE_HZ, Role};
use shared::rig::{AttitudeSource, GainSet, Interlock, N_THRUSTERS};
use shared::telemetry::SequencePhase;

/// Width of a number field [points].
const FIELD_W: f32 = 48.0;

/// The mode buttons, in the order of the panel, with their labels.
pub const MODE_BUTTONS: [(Mode, &str); 7] = [
    (Mode::Cmg, "CMG"),
    (Mode::Vscmg, "VSCMG"),
    (Mode::Rw, "RW"),
    (Mode::Thrusters, "Thrusters"),
    (Mode::Safe, "Safe"),
    (Mode::Idle, "Idle"),
    (Mode::MoiId, "MOI-ID"),
];

/// Red below `warn`, amber below twice it, else plain.
fn margin_colour(v: f64, warn: f64) -> egui::Color32 {
    if v < warn {
        style::DANGER
    } else if v < 2.0 * warn {
        style::WARN
    } else {
        egui::Color32::PLACEHOLDER
    }
}

/// A number field tied to its label (the label is its accessible name).
fn num_field(ui: &mut Ui, label: &str, text: &mut String) -> egui::Response {
    let l = ui.label(label);
    ui.add(TextEdit::singleline(text).desired_width(FIELD_W)).labelled_by(l.id)
}

/// A collapsible section; returns its header's rectangle (for `widget_rects`).
fn section(ui: &mut Ui, title: &str, open: bool, body: impl FnOnce(&mut Ui)) -> egui::Rect {
    egui::CollapsingHeader::new(RichText::new(title).strong()).default_open(open).show(ui, body).header_response.rect
}

/// A value in rpm from rad/s.
fn rpm(rad_s: f64) -> f64 {
    rad_s * 30.0 / std::f64::consts::PI
}

/// With auto dump on, a trip this close [s] means the dump has not come in time: red.
const AUTO_DUMP_OVERDUE_S: f64 = 5.0;

/// While replaying, only SAFE NOW and ABORT act (on the live rig); the rest is greyed out with
/// this reason, as the platform would refuse it.
const REPLAY_LOCK: &str = "replaying: only SAFE NOW and ABORT act on the live rig (back to live to command)";

impl GroundApp {
    pub(super) fn command_panels(&mut self, ui: &mut Ui) {
        let commanding = !self.session.store().replaying;
        let mut sections: Vec<(&str, egui::Rect)> = Vec::new();
        sections.push(("live", section(ui, "Live rig", true, |ui| self.live_panel(ui))));
        sections.push(("connection", section(ui, "Connection and role", true, |ui| self.connection_panel(ui))));
        sections.push(("mode", section(ui, "Mode", true, |ui| self.mode_panel(ui))));
        let mut locked = |ui: &mut Ui, title: &str, slug: &'static str, open: bool, f: &mut dyn FnMut(&mut Ui)| {
            let r = section(ui, title, open, |ui| {
                ui.add_enabled_ui(commanding, |ui| f(ui)).response.on_disabled_hover_text(REPLAY_LOCK);
            });
            sections.push((slug, r));
        };
        locked(ui, "Gains (Eq. 11)", "gains", true, &mut |ui| self.gains_panel(ui));
        locked(ui, "Attitude set-point", "target", true, &mut |ui| self.target_panel(ui));
        locked(ui, "Mass properties (Eq. 7-9)", "moi", false, &mut |ui| self.moi_panel(ui));
        locked(ui, "Excitation", "excitation", false, &mut |ui| self.excitation_panel(ui));
        locked(ui, "Wheels, estimator, thrusters", "misc", false, &mut |ui| self.misc_panel(ui));
        locked(ui, "Interlocks", "interlocks", false, &mut |ui| self.interlock_panel(ui));
        sections.push(("replay", section(ui, "Replay", true, |ui| self.replay_panel(ui))));
        sections.push(("diagnose", section(ui, "Diagnose and apply", false, |ui| self.diagnose_panel(ui))));
        sections.push(("reports", section(ui, "Diagnosis reports", false, |ui| self.reports_panel(ui))));
        for (slug, r) in sections {
            self.rects.push((format!("section_{slug}"), r));
        }
    }

    /// The live rig's numbers an operator watches: wheels against their targets and trip,
    /// gimbals, tilt, the mode sequence, momentum management, with its buttons.
    fn live_panel(&mut self, ui: &mut Ui) {
        let Some(t) = self.session.store().latest else {
            ui.label(RichText::new("no live telemetry").color(style::DIM));
            return;
        };
        let seq = t.sequence;
        let m = t.momentum;
        let sequencing = seq.phase != SequencePhase::None;
        egui::Grid::new("live_grid").num_columns(7).spacing([8.0, 2.0]).striped(true).show(ui, |ui| {
            for h in ["", "Ω [rpm]", "target", "margin", "γ [deg]", "target", "margin"] {
                ui.label(RichText::new(h).color(style::DIM).small());
            }
            ui.end_row();
            for k in 0..4 {
                ui.label(format!("{}", k + 1));
                ui.label(RichText::new(format!("{:+.0}", rpm(t.wheel_speed_rad_s[k]))).monospace());
                let target = if sequencing { format!("{:+.0}", rpm(seq.wheel_target_rad_s[k])) } else { "—".into() };
                ui.label(RichText::new(target).monospace().color(style::DIM));
                let margin = rpm(m.wheel_margin_rad_s[k]);
                ui.label(RichText::new(format!("{margin:.0}")).monospace().color(margin_colour(margin, 500.0)));
                ui.label(RichText::new(format!("{:+.1}", t.gamma_rad[k].to_degrees())).monospace());
                let gt =
                    if sequencing { format!("{:+.1}", seq.gimbal_target_rad[k].to_degrees()) } else { "—".into() };
                ui.label(RichText::new(gt).monospace().color(style::DIM));
                let gm = m.gimbal_margin_rad[k].to_degrees();
                ui.label(RichText::new(format!("{gm:.1}")).monospace().color(margin_colour(gm, 3.0)));
                ui.end_row();
            }
        });
        ui.label(
            RichText::new("margin: to the overspeed trip [rpm] / to the gimbal travel trip [deg]")
                .color(style::DIM)
                .small(),
        );
        let limit = self.session.store().platform.as_ref().map(|p| p.tilt_trip());
        let tilt = t.health.tilt_rad.to_degrees();
        ui.horizontal(|ui| {
            let text = match limit {
                Some(l) => format!("tilt {tilt:.2}° (trip {l:.0}°, margin {:.1}°)", l - tilt),
                None => format!("tilt {tilt:.2}°"),
            };
            ui.label(RichText::new(text).monospace());
        });
        match super::status::sequence_text(&seq) {
            Some(text) => {
                ui.label(RichText::new(text).color(style::WARN).strong());
                let bar =
                    egui::ProgressBar::new(seq.progress.clamp(0.0, 1.0) as f32).show_percentage().desired_height(12.0);
                let r = ui.add(bar);
                self.rects.push(("sequence_progress".to_string(), r.rect));
            }
            None => {
                // The same rows as a sequence takes, so the panels below do not jump when one
                // starts or ends (an operator's click lands where it was aimed).
                ui.label(RichText::new("no mode sequence running").color(style::DIM));
                ui.add_enabled(false, egui::ProgressBar::new(0.0).desired_height(12.0));
            }
        }
        ui.horizontal_wrapped(|ui| {
            // Calm while an automatic dump will come first: red only when nothing will act
            // in time (auto dump off and under a minute, or so close a dump is overdue).
            let ttt = match (m.time_to_trip_s, m.auto_dump) {
                (None, _) => "no trip in sight".to_string(),
                (Some(s), true) => format!("trip in {s:.0} s: an automatic dump comes first"),
                (Some(s), false) => format!("trip in {s:.0} s (auto dump off)"),
            };
            let c = match (m.time_to_trip_s, m.auto_dump) {
                (Some(s), true) if s < AUTO_DUMP_OVERDUE_S => style::DANGER,
                (Some(s), false) if s < 60.0 => style::DANGER,
                _ => style::DIM,
            };
            ui.label(RichText::new(ttt).color(c));
            ui.label(format!("{} dumps", m.dumps));
            ui.label(if m.auto_dump {
                RichText::new("auto dump on").color(style::OK)
            } else {
                RichText::new("auto dump off").color(style::DIM)
            });
        });
        ui.add_enabled_ui(!self.session.store().replaying, |ui| {
            ui.horizontal_wrapped(|ui| {
                let b = ui.add_enabled(sequencing, egui::Button::new("Cancel sequence"));
                if self.track("cancel_sequence", b).on_hover_text("stop the spin-up / slew / spin-down where it is").clicked() {
                    self.command(Command::CancelSequence);
                }
                let b = ui.button("Momentum dump…");
                if self.track("momentum_dump", b).on_hover_text("thrusters hold attitude while the wheels return to their operating speeds").clicked() {
                    self.ask_confirm(
                        Command::MomentumDump { confirm: true },
                        "Dump the cluster's momentum: the cold-gas thrusters fire to hold attitude while the wheels and gimbals return to their operating point.".into(),
                    );
                }
                let label = if m.auto_dump { "Auto dump: on" } else { "Auto dump: off" };
                let b = ui.add(egui::Button::new(label).selected(m.auto_dump));
                if self.track("auto_dump", b).on_hover_text("dump by itself when a margin falls below the configured level").clicked() {
                    self.command(Command::SetAutoDump { enabled: !m.auto_dump });
                }
            });
        })
        .response
        .on_disabled_hover_text(REPLAY_LOCK);
    }

    fn connection_panel(&mut self, ui: &mut Ui) {
        ui.horizontal(|ui| {
            let l = ui.label("URL");
            ui.add(TextEdit::singleline(&mut self.forms.url).desired_width(170.0).hint_text("ws://HOST:PORT/ws"))
                .labelled_by(l.id);
            let b = ui.button("Connect");
            if self.track("connect", b).clicked() {
                let u = self.forms.url.trim().to_string();
                if (u.starts_with("ws://") || u.starts_with("wss://")) && self.session.holds_authority() {
                    // A new connection drops the authority this one holds (and with it the
                    // watchdog's operator): ask first.
                    self.pending_reconnect = Some(u);
                } else if u.starts_with("ws://") || u.starts_with("wss://") {
                    self.connect(&u);
                } else {
                    self.session.set_notice(format!("`{u}` is not a WebSocket URL (ws://HOST:PORT/ws)"));
                }
            }
        });
        ui.horizontal(|ui| {
            let l = ui.label("Telemetry rate [Hz]");
            ui.add(egui::DragValue::new(&mut self.forms.rate_hz).range(MIN_RATE_HZ..=MAX_RATE_HZ).speed(1.0))
                .labelled_by(l.id);
            if ui.button("Set rate").clicked() {
                self.rate.reset();
                self.send(ClientMessage::Subscribe { rate_hz: self.forms.rate_hz });
            }
        });
        ui.horizontal(|ui| {
            let l = ui.label("Operator token");
            let r = ui
                .add(TextEdit::singleline(&mut self.forms.token).password(true).desired_width(120.0))
                .labelled_by(l.id);
            self.rects.push(("token_field".to_string(), r.rect));
            let b = ui.button("Authenticate");
            if self.track("authenticate", b).clicked() {
                let t = self.forms.token.trim().to_string();
                if t.is_empty() || t.len() > MAX_TOKEN_BYTES {
                    self.session.set_notice(format!("the token must be 1–{MAX_TOKEN_BYTES} bytes"));
                } else {
                    self.session.authenticate(t);
                }
            }
        });
        ui.horizontal(|ui| {
            let b = ui.button("Request authority");
            if self.track("request_authority", b).clicked() {
                self.send(ClientMessage::RequestAuthority { take_over: false });
            }
            let b = ui.button("Take over").on_hover_text("take command authority from the operator holding it");
            if self.track("take_over", b).clicked() {
                self.send(ClientMessage::RequestAuthority { take_over: true });
            }
            if ui.button("Release").clicked() {
                self.send(ClientMessage::ReleaseAuthority);
            }
        });
        let (c, t) = if self.session.store().replaying {
            (style::WARN, "replaying: only SAFE NOW / ABORT act on the live rig")
        } else if self.session.holds_authority() {
            (style::OK, "you hold command authority")
        } else if self.session.store().role == Some(Role::Operator) {
            (style::WARN, "operator without authority: commands will be rejected")
        } else {
            (style::WARN, "viewer: authenticate to command")
        };
        ui.label(RichText::new(t).color(c));
    }

    fn mode_panel(&mut self, ui: &mut Ui) {
        let current = self.session.store().latest.as_ref().map(|t| t.mode);
        let target = self.session.store().latest.as_ref().and_then(|t| t.sequence.target);
        let commanding = !self.session.store().replaying;
        ui.horizontal_wrapped(|ui| {
            for (mode, label) in MODE_BUTTONS {
                // The mode being sequenced to is marked too, with its progress on hover.
                let text = if target == Some(mode) && current != Some(mode) {
                    format!("{label} …")
                } else {
                    label.to_string()
                };
                let b = ui
                    .add_enabled(commanding, egui::Button::new(text).selected(current == Some(mode)))
                    .on_disabled_hover_text(REPLAY_LOCK);
                let b = self.track(&format!("mode_{}", mode.name()), b);
                if b.clicked() {
                    if mode == Mode::Thrusters {
                        self.ask_confirm(
                            Command::SetMode { mode, confirm: true },
                            "Switch to THRUSTERS mode: the cold-gas thrusters fire under closed-loop control.".into(),
                        );
                    } else {
                        self.command(Command::SetMode { mode, confirm: false });
                    }
                }
            }
        });
        if !commanding {
            ui.label(
                RichText::new("SAFE NOW and ABORT act on the live rig during the replay").color(style::WARN).small(),
            );
        } else {
            self.trip_guidance(ui);
        }
        ui.horizontal(|ui| {
            let b = ui.add(egui::Button::new(RichText::new("SAFE NOW").strong()).fill(style::DANGER_FILL));
            if self.track("safe_now", b).on_hover_text("go to Safe now (the live rig, also while replaying)").clicked()
            {
                self.command(Command::Safe);
            }
            let b = ui.add(egui::Button::new(RichText::new("ABORT").strong()).fill(style::DANGER_FILL));
            if self.track("abort", b).on_hover_text("Safe, and cancel excitation, pulses and identification").clicked()
            {
                self.command(Command::Abort);
            }
        });
    }

    /// After a trip, what happened and the way back: a platform tilted beyond the trip level
    /// refuses every mode until it is level, and `recover` is the one action that levels it.
    fn trip_guidance(&mut self, ui: &mut Ui) {
        let Some(t) = self.session.store().latest.as_ref() else { return };
        let (mode, h) = (t.mode, t.health);
        let (trip, rearm) = match self.session.store().platform.as_ref() {
            Some(p) => (p.tilt_trip(), p.recover_rearm_deg),
            None => return,
        };
        let tilt = h.tilt_rad.to_degrees();
        if h.recovering {
            ui.label(
                RichText::new(format!(
                    "Recovering: RW levels the platform from {tilt:.1}°; the tilt interlock is armed again below {rearm:.0}°."
                ))
                .color(style::WARN),
            );
            return;
        }
        if !(h.tilt_interlock && matches!(mode, Mode::Idle | Mode::Safe | Mode::Rw)) {
            return;
        }
        let overridden = h.overridden[shared::rig::Interlock::Tilt.index()];
        if overridden {
            return;
        }
        ui.label(
            RichText::new(format!(
                "The platform is tilted {tilt:.1}°, beyond the {trip:.0}° tilt interlock: every mode is refused until it is level."
            ))
            .color(style::DANGER),
        );
        ui.horizontal_wrapped(|ui| {
            let b = ui.add(egui::Button::new(RichText::new("Recover").strong()).fill(style::WARN_FILL)).on_hover_text(
                format!(
                    "RW mode levels the platform (at the yaw it has) with the tilt interlock relaxed until it is below {rearm:.0}°, \
                     then holds it level in RW; the platform goes to Safe if that takes over a minute"
                ),
            );
            if self.track("recover", b).clicked() {
                self.command(Command::Recover);
            }
            ui.label(RichText::new(format!("rights it in RW, then re-arms the interlock below {rearm:.0}°")).small());
        });
    }

    fn gains_panel(&mut self, ui: &mut Ui) {
        let mut fields = Vec::new();
        egui::Grid::new("gains_grid").num_columns(6).spacing([4.0, 2.0]).show(ui, |ui| {
            for (k, ax) in ["x", "y", "z"].iter().enumerate() {
                let r = num_field(ui, &format!("Gp {ax}"), &mut self.forms.gp[k]);
                fields.push((format!("gain_gp_{ax}"), r.rect));
            }
            ui.end_row();
            for (k, ax) in ["x", "y", "z"].iter().enumerate() {
                let r = num_field(ui, &format!("Gr {ax}"), &mut self.forms.gr[k]);
                fields.push((format!("gain_gr_{ax}"), r.rect));
            }
            ui.end_row();
            let r = num_field(ui, "γ", &mut self.forms.gamma);
            fields.push(("gain_gamma".to_string(), r.rect));
            ui.end_row();
        });
        self.rects.extend(fields);
        // The gains the controller flies now, read back from the platform.
        if let Some(t) = self.session.store().latest.as_ref() {
            let g = t.gains;
            let text = format!(
                "in force: Gp {:?}  Gr {:?}  γ {}",
                g.gp.map(|v| (v * 1000.0).round() / 1000.0),
                g.gr.map(|v| (v * 1000.0).round() / 1000.0),
                (g.gamma * 1000.0).round() / 1000.0
            );
            let r = ui.label(RichText::new(text).monospace().small());
            self.rects.push(("gains_in_force".to_string(), r.rect));
            if t.gains_fixed {
                ui.label(
                    RichText::new(format!(
                        "{} mode flies the fixed [thruster_gains], sized for the thrusters' authority: Send gains changes the RW / CMG / VSCMG set only",
                        t.mode.name()
                    ))
                    .color(style::WARN)
                    .small(),
                );
            }
            if ui.small_button("Edit these").on_hover_text("copy the gains in force into the fields").clicked() {
                self.forms.gp = g.gp.map(|v| format!("{v}"));
                self.forms.gr = g.gr.map(|v| format!("{v}"));
                self.forms.gamma = format!("{}", g.gamma);
            }
        }
        ui.label(RichText::new("needs Gp, Gr > 0 and max Gp ≤ 2γ").color(style::DIM).small());
        let b = ui.button("Send gains");
        if self.track("gains_send", b).clicked() {
            let parsed = (|| {
                let gp = checks::parse3(["Gp x", "Gp y", "Gp z"], &self.forms.gp)?;
                let gr = checks::parse3(["Gr x", "Gr y", "Gr z"], &self.forms.gr)?;
                let gamma = checks::parse_field("γ", &self.forms.gamma)?;
                let g = GainSet { gp, gr, gamma };
                checks::check_gains(&g)?;
                Ok::<_, String>(g)
            })();
            match parsed {
                Ok(gains) => {
                    self.forms.gains_refusal = None;
                    self.command(Command::SetGains { gains });
                }
                Err(e) => self.forms.gains_refusal = Some(e),
            }
        }
        style::refusal(ui, &self.forms.gains_refusal);
    }

    fn target_panel(&mut self, ui: &mut Ui) {
        ui.horizontal(|ui| {
            for (k, n) in ["φ target [deg]", "θ target [deg]", "ψ target [deg]"].iter().enumerate() {
                num_field(ui, n, &mut self.forms.target_deg[k]);
            }
        });
        let limit = self.session.store().platform.as_ref().map(|p| p.tilt_trip());
        let parsed = checks::parse3(["φ", "θ", "ψ"], &self.forms.target_deg);
        let hint = match (&parsed, limit) {
            (Ok(e), Some(l)) => {
                format!("tilt {:.1}°, allowed below {:.1}°", checks::target_tilt_deg(*e), l - TILT_MARGIN_DEG)
            }
            (Ok(e), None) => format!("tilt {:.1}°", checks::target_tilt_deg(*e)),
            (Err(_), _) => String::new(),
        };
        ui.label(RichText::new(hint).color(style::DIM).small());
        let b = ui.button("Send set-point");
        if self.track("target_send", b).clicked() {
            match parsed.and_then(|e| checks::check_target(e, limit).map(|()| e)) {
                Ok(euler_deg) => {
                    self.forms.target_refusal = None;
                    self.command(Command::SetAttitudeTarget { euler_deg });
                }
                Err(e) => self.forms.target_refusal = Some(e),
            }
        }
        style::refusal(ui, &self.forms.target_refusal);
    }

    fn moi_panel(&mut self, ui: &mut Ui) {
        ui.horizontal(|ui| {
            let b = ui.button("Start MOI");
            if self.track("moi_start", b).on_hover_text("start the estimator (in MOI-ID mode)").clicked() {
                self.command(Command::StartMoi);
            }
            let b = ui.button("Stop MOI");
            if self.track("moi_stop", b).clicked() {
                self.command(Command::StopMoi);
            }
        });
        let Some(t) = self.session.store().shown() else {
            ui.label(RichText::new("no telemetry").color(style::DIM));
            return;
        };
        let m = t.moi;
        let state = if m.running {
            RichText::new("running").color(style::OK)
        } else {
            RichText::new("stopped").color(style::DIM)
        };
        ui.horizontal(|ui| {
            ui.label(state);
            ui.label(format!("{} samples", m.samples));
            let cond = m.condition_number.map_or("cond —".to_string(), |c| format!("cond {c:.3e}"));
            ui.label(cond).on_hover_text("condition number of the regressor (Fig. 17)");
        });
        if m.samples == 0 && !m.running {
            return;
        }
        const NAMES: [&str; 9] = ["Ix", "Ixy", "Ixz", "Iy", "Iyz", "Iz", "mg rx", "mg ry", "mg rz"];
        egui::Grid::new("moi_grid").num_columns(3).spacing([8.0, 1.0]).show(ui, |ui| {
            for k in 0..9 {
                ui.label(NAMES[k]);
                ui.label(format!("{:+.4}", m.x[k]));
                ui.label(m.sigma.map_or("σ —".to_string(), |s| format!("σ {:.1e}", s[k])));
                ui.end_row();
            }
        });
        ui.label(RichText::new("[kg m²], mg r [N m]").color(style::DIM).small());
    }

    fn excitation_panel(&mut self, ui: &mut Ui) {
        ui.horizontal(|ui| {
            for (k, ax) in ["x", "y", "z"].iter().enumerate() {
                num_field(ui, &format!("amp {ax} [N m]"), &mut self.forms.amplitude_n_m[k]);
            }
        });
        ui.horizontal(|ui| {
            num_field(ui, "frequency [Hz]", &mut self.forms.frequency_hz);
            num_field(ui, "duration [s]", &mut self.forms.duration_s);
        });
        let b = ui.button("Start excitation");
        if self.track("excite_send", b).clicked() {
            let parsed = (|| {
                let a = checks::parse3(["amp x", "amp y", "amp z"], &self.forms.amplitude_n_m)?;
                let f = checks::parse_field("frequency", &self.forms.frequency_hz)?;
                let d = checks::parse_field("duration", &self.forms.duration_s)?;
                checks::check_excitation(f, d)?;
                Ok::<_, String>(Command::Excitation { amplitude_n_m: a, frequency_hz: f, duration_s: d })
            })();
            match parsed {
                Ok(c) => {
                    self.forms.excitation_refusal = None;
                    self.command(c);
                }
                Err(e) => self.forms.excitation_refusal = Some(e),
            }
        }
        style::refusal(ui, &self.forms.excitation_refusal);
    }

    fn misc_panel(&mut self, ui: &mut Ui) {
        ui.horizontal(|ui| {
            num_field(ui, "wheel bias [rpm]", &mut self.forms.wheel_bias_rpm);
            if ui.button("Set bias").clicked() {
                match checks::parse_field("wheel bias", &self.forms.wheel_bias_rpm) {
                    Ok(rpm) => {
                        self.forms.bias_refusal = None;
                        self.command(Command::SetWheelBias { rpm });
                    }
                    Err(e) => self.forms.bias_refusal = Some(e),
                }
            }
        });
        style::refusal(ui, &self.forms.bias_refusal);
        ui.horizontal(|ui| {
            ui.label("attitude source");
            if ui.button("DMU").on_hover_text("the paper's DMU + rate-gyro path").clicked() {
                self.command(Command::SetAttitudeSource { source: AttitudeSource::Dmu });
            }
            if ui.button("MEKF").on_hover_text("multiplicative EKF").clicked() {
                self.command(Command::SetAttitudeSource { source: AttitudeSource::Mekf });
            }
        });
        ui.horizontal(|ui| {
            let l = ui.label("valve");
            egui::ComboBox::from_id_salt("pulse_valve")
                .width(40.0)
                .selected_text(format!("{}", self.forms.pulse_valve))
                .show_ui(ui, |ui| {
                    for v in 0..N_THRUSTERS {
                        ui.selectable_value(&mut self.forms.pulse_valve, v, format!("{v}"));
                    }
                })
                .response
                .labelled_by(l.id);
            num_field(ui, "pulse [s]", &mut self.forms.pulse_duration_s);
            let b = ui.button("Fire pulse");
            if self.track("pulse_fire", b).clicked() {
                match checks::parse_field("pulse", &self.forms.pulse_duration_s) {
                    Ok(d) if d > 0.0 => {
                        self.forms.pulse_refusal = None;
                        let valve = self.forms.pulse_valve;
                        self.ask_confirm(
                            Command::ThrusterPulse { valve, duration_s: d, confirm: true },
                            format!("Fire thruster valve {valve} for {d} s."),
                        );
                    }
                    Ok(d) => self.forms.pulse_refusal = Some(format!("pulse {d} s must be > 0")),
                    Err(e) => self.forms.pulse_refusal = Some(e),
                }
            }
        });
        style::refusal(ui, &self.forms.pulse_refusal);
    }

    fn interlock_panel(&mut self, ui: &mut Ui) {
        let health = self.session.store().latest.as_ref().map(|t| t.health);
        egui::Grid::new("interlocks_grid").num_columns(3).spacing([8.0, 2.0]).show(ui, |ui| {
            for i in Interlock::ALL {
                let over = health.is_some_and(|h| h.overridden[i.index()]);
                let trip = health.is_some_and(|h| tripped(&h, i));
                ui.label(interlock_name(i));
                let (c, s) = match (health.is_some(), trip, over) {
                    (false, ..) => (style::DIM, "—"),
                    (_, true, _) => (style::DANGER, "tripped"),
                    (_, _, true) => (style::OVERRIDE, "overridden"),
                    _ => (style::OK, "armed"),
                };
                ui.label(RichText::new(s).color(c));
                let name = format!("override_{}", interlock_name(i).replace(' ', "_"));
                if over {
                    let b = ui.button(format!("Restore {}", interlock_name(i)));
                    if self.track(&name, b).clicked() {
                        self.command(Command::OverrideInterlock { interlock: i, overridden: false, confirm: false });
                    }
                } else {
                    let b = ui.button(format!("Override {}", interlock_name(i)));
                    if self.track(&name, b).clicked() {
                        self.ask_confirm(
                            Command::OverrideInterlock { interlock: i, overridden: true, confirm: true },
                            format!(
                                "Override (disable) the {} interlock: it will no longer send the platform to Safe.",
                                interlock_name(i)
                            ),
                        );
                    }
                }
                ui.end_row();
            }
        });
    }
}
