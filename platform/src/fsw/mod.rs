//! Flight software: what the paper's on-board computer (xPC Target at 200 Hz) ran, rebuilt to
//! talk to the rig only through the hardware drivers. Data flow of one tick, top to bottom:
//! calibration (volts → SI) → estimation (attitude, rates, mass properties) → control (mode
//! manager, with the mode sequencer and momentum management → controller → steering → actuator
//! commands).

pub mod calibration;
pub mod config;
pub mod control;
pub mod estimation;
pub mod flight_software;
pub mod measurements;
pub mod modes;
pub mod momentum;
pub mod sequencer;
