//! What the platform and the ground station must agree on: attitude math and units.
//! (Protocol messages join here with the link.)

pub mod attitude;
pub mod units;
