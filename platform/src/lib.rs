//! IACS on-board software.

pub mod bench;
pub mod config;
pub mod model;
pub mod scenario;
pub mod sensors;
