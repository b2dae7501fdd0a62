//! `platform bench`: the speed benchmarks, kept out of the library's paths and out of the tests.
//!
//! - [`plant`]: the plant and the closed loop, in µs per step and multiples of real time
//!   (`platform bench`).
//! - [`closed_loop`]: the closed loop alone per mode, and where its tick goes by stage
//!   (`platform bench --closed-loop`).
//! - [`replay`]: a synthetic session written, opened, seeked, replayed and queried
//!   (`platform bench --replay-dir DIR`).
//! - [`recorder`]: the recorder's messages per second by each way in
//!   (`platform bench --recorder`).
//! - [`session`]: a real session's size per minute of rig time and batch recording speed, by
//!   chunk compression (`platform bench --sessions`).
//! - [`link`]: loop→client latency, loop jitter and overruns with viewers over real sockets
//!   (`platform bench --link --viewers 32 --rate 50 --seconds 60`).
//! - [`soak`]: an endurance run with churning clients, memory and acks
//!   (`platform bench --soak SECONDS`).
//! - [`downloads`]: parallel HTTP downloads of a one-hour session, server memory
//!   (`platform bench --downloads 8`).
//! - [`served`]: the real `platform serve` process and protocol client the last two use.

pub mod closed_loop;
pub mod downloads;
pub mod link;
pub mod plant;
pub mod recorder;
pub mod replay;
pub mod rig;
pub mod served;
pub mod session;
pub mod soak;
