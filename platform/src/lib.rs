//! IACS on-board software.

pub mod batch;
pub mod bench;
pub mod config;
pub mod diagnosis;
pub mod executive;
pub mod experiment;
pub mod fsw;
pub mod hardware;
pub mod link;
pub mod model;
pub mod replay;
pub mod scenario;
pub mod sensors;
pub mod session;
