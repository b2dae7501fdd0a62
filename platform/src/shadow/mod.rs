//! The shadow model: the reference model (what the operator believes the rig is) running beside
//! the rig, live (DESIGN.md, "One plant model, two uses"; docs/shadow.md). It re-simulates the
//! model on the rig's commands in the diagnosis's windows ([`runner`]), keeps the live where-table
//! ([`horizon`]) and runs on its own thread in `platform serve` ([`thread`]), never on the 200 Hz
//! path. A session recorded without a shadow gets one computed for its replay ([`recompute`]).

pub mod config;
pub mod horizon;
pub mod recompute;
pub mod runner;
#[cfg(test)]
mod tests;
pub mod thread;

pub use config::ShadowConfig;

/// A model for the shadow's thread to run from its next frame (`apply_model`).
pub struct ModelChange {
    pub spec: crate::diagnosis::library::ModelSpec,
    pub name: String,
    /// Its rig configuration as TOML, for the session's `/shadow/models`.
    pub toml: String,
}
pub use runner::ShadowRunner;
