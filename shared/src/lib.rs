//! What the platform and the ground station must agree on: attitude math, units, modes,
//! commands, events and the telemetry frame.

pub mod attitude;
pub mod mode;
pub mod protocol;
#[cfg(test)]
mod protocol_tests;
pub mod telemetry;
pub mod units;
