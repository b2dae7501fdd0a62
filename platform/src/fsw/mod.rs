//! Flight software: what the paper's on-board computer (xPC Target at 200 Hz) ran, rebuilt to
//! talk to the rig only through the hardware drivers. One tick, top to bottom
//! ([`flight_software::FlightSoftware::tick`] is this pipeline and nothing else):
//!
//! 1. [`calibration`]: volts and counts → SI [`measurements`] (Table 1).
//! 2. [`estimation`]: attitude and rates (the paper's DMU path, Eq. 15, or the MEKF); mass
//!    properties (Eq. 7–9, [`estimation::moi`]) at the end of the tick.
//! 3. [`commands`] (`flight_software/commanding.rs`): operator commands, each checked against
//!    `[commands]` and answered with its number; then the interlocks ([`modes`], the mode manager).
//! 4. `flight_software/mode_logic.rs`: mode requests planned as sequences ([`sequencer`]), mode entry, momentum
//!    management ([`momentum`]).
//! 5. `flight_software/mode_control.rs`: the mode's law — [`control`] (Eq. 11 stabiliser, Eq. 14 in RW mode, the
//!    CMG / VSCMG steering, the Fig. 13 wheel servo, the PWPM) — and a momentum dump on top.
//! 6. [`calibration`] again: SI → volts and valve states; `flight_software/telemetry.rs`: the frame.
//!
//! Configuration: `assets/flight.toml` ([`config::FlightConfig`]) and the files it names.

pub mod calibration;
pub mod commands;
pub mod config;
pub mod control;
pub mod estimation;
pub mod flight_software;
pub mod measurements;
pub mod modes;
pub mod momentum;
pub mod nominal;
pub mod sequencer;
