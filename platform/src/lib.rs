//! IACS on-board software.

pub mod bench;
pub mod config;
pub mod fsw;
pub mod model;
pub mod scenario;
pub mod sensors;
pub mod session;
