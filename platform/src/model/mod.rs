//! The plant model: one composable model of the rig's physics (DESIGN.md "One plant model, two
//! uses"). Each effect lives in its own module, named as the paper names it.

pub mod cluster;
pub mod eom;
pub mod integrator;
