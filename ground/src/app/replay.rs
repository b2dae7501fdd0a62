//! The replay panel: recorded sessions, open one, play/pause, speed, scrub, back to live. The
//! 3-D view and the plots follow the replay through `Store::shown`.

use super::{GroundApp, style};
use egui::{RichText, Ui};
use shared::protocol::{ClientMessage, MAX_REPLAY_SPEED, MIN_REPLAY_SPEED, ReplayAction};

impl GroundApp {
    pub(super) fn replay_panel(&mut self, ui: &mut Ui) {
        ui.horizontal(|ui| {
            let b = ui.button("List sessions");
            if self.track("replay_list", b).clicked() {
                self.send(ClientMessage::ListSessions);
            }
            if self.store.replaying {
                let b = ui.add(egui::Button::new(RichText::new("Back to live").strong()).fill(style::DANGER_FILL));
                if self.track("replay_close", b).clicked() {
                    self.send(ClientMessage::ReplayClose);
                }
            }
        });
        let mut open = None;
        egui::ScrollArea::vertical().id_salt("sessions").max_height(110.0).show(ui, |ui| {
            if self.store.sessions.is_empty() {
                ui.label(RichText::new("no sessions listed").color(style::DIM));
            }
            for s in &self.store.sessions {
                ui.horizontal(|ui| {
                    let d = s.duration_s.map_or("—".to_string(), |d| format!("{d:.0} s"));
                    let live = if s.live { " (live)" } else { "" };
                    if ui.small_button("Open").on_hover_text(&s.name).clicked() {
                        open = Some(s.name.clone());
                    }
                    ui.label(RichText::new(format!("{}{live}, {d}, {} kB", s.name, s.bytes / 1024)).small());
                });
            }
        });
        if let Some(session) = open {
            self.replay = Default::default();
            self.send(ClientMessage::ReplayOpen { session });
        }
        let Some((session, playing, speed, t_s, duration_s)) = self.store.replay.clone() else { return };
        ui.label(RichText::new(format!("replaying {session}")).color(style::WARN));
        ui.horizontal(|ui| {
            let (label, action) = if playing { ("Pause", ReplayAction::Pause) } else { ("Play", ReplayAction::Play) };
            let b = ui.button(label);
            if self.track("replay_play", b).clicked() {
                self.send(ClientMessage::ReplayControl { control: action });
            }
            let mut v = self.replay.speed.unwrap_or(speed).clamp(MIN_REPLAY_SPEED, MAX_REPLAY_SPEED);
            let l = ui.label("speed");
            let r = ui
                .add(egui::Slider::new(&mut v, MIN_REPLAY_SPEED..=MAX_REPLAY_SPEED).logarithmic(true).suffix("×"))
                .labelled_by(l.id);
            self.replay.speed = Some(v);
            // One message per gesture: when a drag ends, or on a click or keyboard change.
            if r.drag_stopped() || (r.changed() && !r.dragged()) {
                self.send(ClientMessage::ReplayControl { control: ReplayAction::Speed { factor: v } });
            }
            if !r.dragged() && !r.changed() {
                self.replay.speed = None;
            }
        });
        let mut t = self.replay.seek_s.unwrap_or(t_s).clamp(0.0, duration_s.max(0.0));
        ui.horizontal(|ui| {
            let l = ui.label("t [s]");
            let r = ui.add(egui::Slider::new(&mut t, 0.0..=duration_s.max(0.0)).fixed_decimals(1)).labelled_by(l.id);
            self.rects.push(("replay_timeline".to_string(), r.rect));
            self.replay.seek_s = Some(t);
            if r.drag_stopped() || (r.changed() && !r.dragged()) {
                self.send(ClientMessage::ReplayControl { control: ReplayAction::Seek { t_s: t } });
            }
            if !r.dragged() && !r.changed() {
                self.replay.seek_s = None;
            }
            ui.label(format!("/ {duration_s:.1}"));
        });
    }
}
