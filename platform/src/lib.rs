//! IACS on-board software.

pub mod model;
pub mod scenario;
pub mod sensors;
