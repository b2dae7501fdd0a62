//! The shadow model: the reference model (what the operator believes the rig is) running beside
//! the rig, live (DESIGN.md, "One plant model, two uses"; docs/shadow.md). It re-simulates the
//! model on the rig's commands in the diagnosis's windows ([`runner`]), keeps the live where-table
//! ([`horizon`]) and runs on its own thread in `platform serve` ([`thread`]), never on the 200 Hz
//! path.

pub mod config;
pub mod horizon;
pub mod runner;
#[cfg(test)]
mod tests;
pub mod thread;

pub use config::ShadowConfig;
pub use runner::ShadowRunner;
