//! What the platform and the ground station must agree on: attitude math, units, the rig's
//! vocabulary (units, thrusters, interlocks, gains), modes, commands, events and the telemetry
//! frame.

pub mod attitude;
pub mod channels;
pub mod mode;
pub mod protocol;
pub mod rig;
pub mod shadow;
pub mod telemetry;
pub mod units;
