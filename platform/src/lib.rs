//! IACS on-board software. The folders are the architecture, in the order data flows:
//!
//! - [`config`]: reading the TOML config files (one `load_toml`, one `ConfigError`) and the
//!   value checks their sections share.
//! - [`sim`]: the simulated rig — plant model (Eq. 1–2 and each effect), simulated sensors, the
//!   rig configuration (`assets/iacs.toml`).
//! - [`hardware`]: the [`hardware::Hardware`] trait the flight software runs against, with the
//!   simulated rig and a recorded session (replay) behind it.
//! - [`fsw`]: the flight software — calibration, estimation, modes, control, momentum
//!   management, the tick pipeline.
//! - [`executive`]: the 200 Hz loop (read → flight software → write → record), batch runs of
//!   scripted experiments, re-running a recorded session.
//! - [`link`]: the WebSocket server the ground station talks to.
//! - [`session`]: recorded sessions (MCAP): recorder, reader, index, replay, export.
//! - [`diagnosis`]: the sim-to-real gap diagnosis.
//! - [`bench`]: the speed benchmarks behind `platform bench`.

pub mod bench;
pub mod config;
pub mod diagnosis;
pub mod executive;
pub mod fsw;
pub mod hardware;
pub mod link;
pub mod priority;
pub mod session;
pub mod shadow;
pub mod sim;
