//! The ground station's screen, driven like a person would (egui_kittest: clicks and text
//! through AccessKit), rendered with kittest's wgpu renderer (lavapipe here). The app is
//! offline: server messages are fed with `GroundApp::apply`, and `GroundApp::sent` shows what
//! each click sent.
//!
//! Snapshots are `tests/snapshots/ui_*.png`; `UPDATE_SNAPSHOTS=1 cargo test -p ground --test ui`
//! rewrites them. They are compared at kittest's per-pixel threshold 0.6 (weighted squared YIQ
//! distance) with at most `MAX_FAILED_PIXELS` differing pixels, and they mask the 3-D view (a
//! magenta rectangle): it is drawn by `view3d` and checked by its own tests, so these snapshots
//! stay those of the panels around it.
//!
//! One test binary, split by concern: [`fixtures`] (the made-up platform, frames, harness and
//! snapshot helpers), [`commands`] (command panels, confirmation, connection, reports,
//! snapshots of the main screen), [`replay`] (the replay panel, timeline, seeks, live alerts),
//! [`panels`] (live readouts and plots).

mod commands;
mod fixtures;
mod model;
mod panels;
mod replay;
