//! Colours and spacing: dense but readable, with one meaning per colour (green fine, amber
//! attention, red tripped or refused, orange overridden).

use egui::Color32;
use shared::mode::EventKind;
use shared::protocol::AckStatus;

pub const OK: Color32 = Color32::from_rgb(90, 200, 110);
pub const WARN: Color32 = Color32::from_rgb(230, 180, 60);
pub const DANGER: Color32 = Color32::from_rgb(235, 80, 70);
pub const DANGER_FILL: Color32 = Color32::from_rgb(120, 30, 25);
/// Fill of a button that acts now but is not an emergency stop (Recover).
pub const WARN_FILL: Color32 = Color32::from_rgb(110, 80, 20);
pub const OVERRIDE: Color32 = Color32::from_rgb(240, 130, 40);
pub const INFO: Color32 = Color32::from_rgb(120, 170, 230);
pub const DIM: Color32 = Color32::from_rgb(150, 150, 150);

/// Denser spacing than egui's default; applied once per context.
pub fn apply(ctx: &egui::Context) {
    ctx.all_styles_mut(|s| {
        s.spacing.item_spacing = egui::vec2(6.0, 3.0);
        s.spacing.button_padding = egui::vec2(5.0, 1.0);
        s.spacing.interact_size.y = 18.0;
    });
}

pub fn event_colour(k: EventKind) -> Color32 {
    match k {
        EventKind::InterlockTrip => DANGER,
        EventKind::InterlockOverride => OVERRIDE,
        EventKind::TransitionRefused | EventKind::CommandRejected => WARN,
        EventKind::ModeChange => INFO,
        EventKind::CommandAccepted | EventKind::Estimation => OK,
        EventKind::Info => DIM,
    }
}

pub fn ack_colour(s: AckStatus) -> Color32 {
    match s {
        AckStatus::Received => DIM,
        AckStatus::Accepted => INFO,
        AckStatus::Completed => OK,
        AckStatus::Rejected | AckStatus::Failed => DANGER,
    }
}

pub fn ack_word(s: AckStatus) -> &'static str {
    match s {
        AckStatus::Received => "received",
        AckStatus::Accepted => "accepted",
        AckStatus::Rejected => "rejected",
        AckStatus::Completed => "completed",
        AckStatus::Failed => "failed",
    }
}

/// A panel's place-holder text, centred.
pub fn placeholder(ui: &mut egui::Ui, text: &str) {
    ui.centered_and_justified(|ui| {
        ui.label(egui::RichText::new(text).color(DIM).size(15.0));
    });
}

/// A refusal shown under a form in place of sending.
pub fn refusal(ui: &mut egui::Ui, r: &Option<String>) {
    if let Some(r) = r {
        ui.label(egui::RichText::new(format!("not sent: {r}")).color(DANGER));
    }
}
