//! The top bar, always visible and always the live rig's (also while replaying): the link, this
//! client's role and authority, the live mode and mode sequence, the rig time, the interlocks,
//! and the last refusal.

/// Width of the top bar's LIVE / "DISPLAY N s BEHIND" slot [points].
const LIVE_SLOT_W: f32 = 170.0;

use super::GroundApp;
use super::checks::TILT_MARGIN_DEG;
use super::style;
use crate::link::Status;
use egui::RichText;
use shared::protocol::Role;
use shared::rig::Interlock;
use shared::telemetry::{Health, Sequence, SequencePhase};

/// An interlock's name for people.
pub fn interlock_name(i: Interlock) -> &'static str {
    match i {
        Interlock::Tilt => "tilt",
        Interlock::WheelOverspeed => "wheel overspeed",
        Interlock::GimbalTravel => "gimbal travel",
        Interlock::LowSupplyPressure => "supply pressure",
    }
}

/// Whether interlock `i` is tripped in `h`.
pub fn tripped(h: &Health, i: Interlock) -> bool {
    match i {
        Interlock::Tilt => h.tilt_interlock,
        Interlock::WheelOverspeed => h.wheel_overspeed,
        Interlock::GimbalTravel => h.gimbal_travel,
        Interlock::LowSupplyPressure => h.low_supply_pressure,
    }
}

/// A mode sequence in words, `None` when nothing is sequenced: "wheel spin-up -> CMG 45 %, 12 s left"
/// (ASCII arrows: the default fonts of the native and test builds have no U+2192).
pub fn sequence_text(s: &Sequence) -> Option<String> {
    let phase = match s.phase {
        SequencePhase::None => return None,
        SequencePhase::SpinUp => "wheel spin-up",
        SequencePhase::GimbalSlew => "gimbal slew",
        SequencePhase::SpinDown => "wheel spin-down",
        SequencePhase::MomentumDump => "momentum dump",
    };
    let target = s.target.map_or(String::new(), |m| format!(" -> {}", m.name().to_uppercase()));
    Some(format!("{phase}{target} {:.0} %, {:.0} s left", 100.0 * s.progress.clamp(0.0, 1.0), s.time_left_s.max(0.0)))
}

impl GroundApp {
    pub(super) fn status_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            let (dot, text) = match self.session.link().map(|l| (l.status().clone(), l.url().to_string())) {
                None => (style::DIM, "offline: no link".to_string()),
                Some((Status::Connected, url)) => (style::OK, format!("connected {url}")),
                Some((Status::Connecting { attempt }, url)) => {
                    (style::WARN, format!("connecting to {url} (attempt {attempt})"))
                }
                Some((Status::Waiting { reason, retry_in_s }, url)) => {
                    (style::DANGER, format!("{url}: {reason}; retrying in {retry_in_s:.1} s"))
                }
            };
            let (r, _) = ui.allocate_exact_size(egui::vec2(10.0, 10.0), egui::Sense::hover());
            ui.painter().circle_filled(r.center(), 4.5, dot);
            ui.label(RichText::new(text).color(dot)).on_hover_text("the WebSocket link to the platform");
            ui.separator();
            let role = match self.session.store().role {
                None => RichText::new("role: —").color(style::DIM),
                Some(Role::Viewer) => RichText::new("viewer").color(style::WARN),
                Some(Role::Operator) => RichText::new("operator").color(style::OK),
            };
            ui.label(role);
            let mine = self.session.holds_authority();
            let auth = match (&self.session.store().authority, mine) {
                (_, true) => RichText::new("authority: you").color(style::OK),
                (Some(h), false) => RichText::new(format!("authority: {h}")).color(style::WARN),
                (None, _) => RichText::new("authority: free").color(style::DIM),
            };
            ui.label(auth);
            ui.separator();
            // Always the live rig, also while replaying (the replay has its own header).
            if let Some(t) = self.session.store().latest.as_ref()
                && t.rig.state == shared::telemetry::RigState::Lost
            {
                // The frames go on, but their sensor values are the last ones the rig sent.
                ui.label(
                    RichText::new(" RIG LOST ").color(egui::Color32::WHITE).background_color(style::DANGER).strong(),
                )
                .on_hover_text("the platform has lost its rig: outputs safe, mode Safe; the values shown are not live");
                ui.label(RichText::new(format!("mode {}", t.mode.name().to_uppercase())).strong().size(15.0));
                ui.label(format!("t {:.2} s", t.t_s));
            } else if let Some(t) = self.session.store().latest.as_ref() {
                let age = self.live_age();
                // LIVE and the warning take the same width: the bar must not re-wrap (and move
                // every panel under an operator's pointer) when the warning comes and goes.
                let slot = egui::vec2(LIVE_SLOT_W, ui.spacing().interact_size.y);
                if age.stale {
                    let behind = super::liveness::lag_words(age.behind_s.unwrap_or(0.0));
                    let lowered = self
                        .rate
                        .lowered_hz
                        .map(|hz| format!(" Telemetry is lowered to {hz:.0} Hz until it catches up."))
                        .unwrap_or_default();
                    let r = ui
                        .add_sized(
                            slot,
                            egui::Label::new(
                                RichText::new(format!(" DISPLAY {behind} BEHIND "))
                                    .color(egui::Color32::WHITE)
                                    .background_color(style::DANGER)
                                    .strong(),
                            ),
                        )
                        .on_hover_text(format!(
                            "the display is behind the rig: the newest frame drawn is {} old by this computer's clock and \
                             the screen is redrawn every {} or so, so this computer is too busy to keep up. Commands ask \
                             first while this shows.{lowered} (If this computer's clock is ahead of the platform's, \
                             the lag is the clocks' difference.)",
                            super::liveness::lag_words(age.lag_s.unwrap_or(0.0)),
                            super::liveness::lag_words((age.behind_s.unwrap_or(0.0) - age.lag_s.unwrap_or(0.0)).max(0.0)),
                        ));
                    self.rects.push(("display_behind".to_string(), r.rect));
                } else {
                    ui.add_sized(slot, egui::Label::new(RichText::new("LIVE").color(style::OK).strong()));
                }
                let r = ui.label(RichText::new(format!("mode {}", t.mode.name().to_uppercase())).strong().size(15.0));
                self.rects.push(("live_mode".to_string(), r.rect));
                ui.label(format!("t {:.2} s", t.t_s));
                if let Some(text) = sequence_text(&t.sequence) {
                    ui.label(RichText::new(text).color(style::WARN).strong());
                }
            } else {
                ui.label(RichText::new("no live telemetry").color(style::DIM));
            }
            if self.session.store().replaying {
                ui.label(RichText::new(" REPLAY open ").color(egui::Color32::BLACK).background_color(style::WARN))
                    .on_hover_text("the 3-D view and the plots show a recording; this bar shows the live rig");
            }
            ui.label(
                RichText::new(format!(
                    "{} frames, {} live dropped",
                    self.session.store().frames,
                    self.session.store().dropped_frames
                ))
                .color(style::DIM),
            );
            if let Some(p) = self.session.store().platform.as_ref() {
                ui.label(RichText::new(format!("rig {}", p.hardware)).color(style::DIM))
                    .on_hover_text("the rig behind the platform's hardware boundary: sim, remote or hardware");
            }
            ui.separator();
            self.interlock_badges(ui);
        });
        let err = self.session.store().last_error.clone();
        if self.session.notice().is_some() || err.is_some() {
            ui.horizontal_wrapped(|ui| {
                if let Some(n) = self.session.notice() {
                    ui.label(RichText::new(n).color(style::WARN));
                }
                if let Some(e) = err {
                    ui.label(RichText::new(format!("platform: {e}")).color(style::DANGER));
                }
                if ui.small_button("dismiss").clicked() {
                    self.session.clear_notice();
                    self.session.store_mut().last_error = None;
                }
            });
        }
    }

    fn interlock_badges(&self, ui: &mut egui::Ui) {
        let Some(t) = self.session.store().latest.as_ref() else { return };
        let h = &t.health;
        let limit = self.session.store().platform.as_ref().map(|p| p.tilt_trip());
        ui.label(RichText::new("interlocks:").color(style::DIM));
        for i in Interlock::ALL {
            let over = h.overridden[i.index()];
            let trip = tripped(h, i);
            let mut text = interlock_name(i).to_string();
            if i == Interlock::Tilt {
                let tilt = h.tilt_rad.to_degrees();
                text = match limit {
                    Some(l) => format!("tilt {tilt:.1}°/{l:.0}°"),
                    None => format!("tilt {tilt:.1}°"),
                };
            }
            let near = i == Interlock::Tilt && limit.is_some_and(|l| h.tilt_rad.to_degrees() >= l - TILT_MARGIN_DEG);
            let (colour, state) = if trip {
                (style::DANGER, " TRIPPED")
            } else if over {
                (style::OVERRIDE, " OVERRIDDEN")
            } else if near {
                (style::WARN, "")
            } else {
                (style::OK, "")
            };
            ui.label(RichText::new(format!("{text}{state}")).color(colour));
        }
    }
}
