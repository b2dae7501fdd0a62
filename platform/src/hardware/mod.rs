//! The hardware drivers: the rig's I/O at the level of the paper's boards ("On-board Computer and
//! I/O Boards"): ADC channels in volts (two PCI-6023E), digital lines (valves, CMG/RW mode relays),
//! DAC outputs (PCI-6703: wheel torque and gimbal-rate commands) and the DMU's RS-232 frames.
//!
//! The flight software sees the rig only through [`Hardware`]. Implementations: the simulated rig
//! ([`simulated::SimulatedRig`], the plant with every effect on at its own "true" parameters),
//! a rig in another process ([`remote::RemoteRig`], `docs/rig-protocol.md`), replay
//! ([`replay::ReplayRig`], a recorded session's raw inputs fed back). [`dmu`] is the DMU's wire
//! format on the driver side; [`dmu_serial`] reads it off a real serial port. [`comedi`] is the
//! NI boards' driver through Linux Comedi (channel map, the boards' checks and per-tick
//! instruction lists; libcomedi behind the `comedi` feature).

pub mod boards;
pub mod comedi;
pub mod dmu;
pub mod dmu_serial;
pub mod remote;
pub mod replay;
pub mod simulated;

use dmu::DMU_FRAME_LEN;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use shared::rig::N_THRUSTERS;
use shared::rig::N_UNITS;
use shared::telemetry::{RigHealth, TruthFrame};

/// Everything the on-board computer reads in one tick.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawInputs {
    /// Rig time of the sample [s].
    pub t_s: f64,
    /// Sun-sensor axis 1 and 2 outputs [V].
    pub sun_v: [f64; 2],
    /// Sun-present discrete (digital input).
    pub sun_present: bool,
    /// RG02 rate gyro x, y, z [V].
    pub gyro_v: [f64; 3],
    /// FM02 magnetometer x, y, z [V].
    pub mag_v: [f64; 3],
    /// Gimbal potentiometers [V].
    pub gimbal_angle_v: [f64; N_UNITS],
    /// Gimbal rate signals [V].
    pub gimbal_rate_v: [f64; N_UNITS],
    /// Wheel tachometers [V].
    pub tach_v: [f64; N_UNITS],
    /// Supply and regulated pressure transducers [V].
    pub supply_pressure_v: f64,
    pub regulated_pressure_v: f64,
    /// The DMU's serial frame received this tick.
    pub dmu_frame: [u8; DMU_FRAME_LEN],
}

/// Everything the on-board computer writes in one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawOutputs {
    /// DAC: wheel amplifier torque commands [V].
    pub wheel_torque_v: [f64; N_UNITS],
    /// DAC: gimbal servo rate commands [V].
    pub gimbal_rate_v: [f64; N_UNITS],
    /// Digital: CMG/RW mode relays (true = gimbal locked).
    pub gimbal_lock: [bool; N_UNITS],
    /// Digital: thruster solenoid valves (true = open).
    pub valves: [bool; N_THRUSTERS],
}

impl RawOutputs {
    /// Everything off, gimbals held: what a driver applies before the first write and on Safe.
    pub fn safe() -> RawOutputs {
        RawOutputs { gimbal_lock: [true; N_UNITS], ..RawOutputs::default() }
    }
}

/// Why a driver could not do its job.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HardwareError {
    /// This tick's I/O failed but the rig is still there (a late sample, a busy board): the
    /// executive holds Safe and tries again next tick, without reopening.
    #[error("{0} (the tick may be retried)")]
    Retry(String),
    /// The rig is gone (its process ended, the connection or cable was cut, the device
    /// vanished): the outputs go safe and the executive reopens it from time to time.
    #[error("rig lost: {0}")]
    Lost(String),
    /// The rig answered but cannot be flown as configured (protocol version, control period,
    /// a board or channel the configuration needs is missing): the reason says which.
    #[error("rig refused: {0}")]
    Refused(String),
    #[error("replay: recorded inputs exhausted after {ticks} ticks")]
    EndOfRecording { ticks: u64 },
}

impl HardwareError {
    /// A tick that failed this way may simply be tried again.
    pub fn is_retryable(&self) -> bool {
        matches!(self, HardwareError::Retry(_))
    }
}

/// What kind of rig is behind the boundary, for the ground station and the session.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RigKind {
    /// The simulation compiled into this process.
    Sim,
    /// A rig in another process, over `docs/rig-protocol.md`.
    Remote,
    /// Real boards (serial DMU, Comedi DAQ), possibly composed with a simulated rig.
    Hardware,
    /// A recorded session's inputs.
    Replay,
}

/// The rig's kind and name (e.g. `sim`, `assets/iacs.toml`; `remote`, `basilisk-vscmg at
/// 127.0.0.1:7100`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RigDescription {
    pub kind: RigKind,
    pub name: String,
}

impl std::fmt::Display for RigDescription {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let k = match self.kind {
            RigKind::Sim => "sim",
            RigKind::Remote => "remote",
            RigKind::Hardware => "hardware",
            RigKind::Replay => "replay",
        };
        write!(f, "{k}: {}", self.name)
    }
}

/// The rig's I/O at the board level, with a lifecycle apart from the per-tick I/O (as
/// ros2_control's hardware interface has: configure and activate before the loop, an error in
/// read or write stops the controllers).
///
/// - [`open`](Hardware::open): connect and configure (handshake, channel checks). Called before
///   the first tick and again to reconnect after [`HardwareError::Lost`].
/// - [`activate`](Hardware::activate): the rig starts; its outputs are [`RawOutputs::safe()`]
///   until the first [`write`](Hardware::write).
/// - one tick: [`read`](Hardware::read) then [`write`](Hardware::write); the driver advances
///   its time on `write`.
/// - [`safe`](Hardware::safe): outputs to `RawOutputs::safe()` now, from any state (on Safe,
///   on a lost rig, on exit, on SIGTERM, on a panic of the loop). Best effort: a rig that is
///   gone cannot be told, and must go safe by itself when its link drops.
/// - [`close`](Hardware::close): outputs safe, then let go of the rig.
pub trait Hardware {
    fn open(&mut self) -> Result<(), HardwareError> {
        Ok(())
    }
    fn activate(&mut self) -> Result<(), HardwareError> {
        self.safe()
    }
    fn read(&mut self) -> Result<RawInputs, HardwareError>;
    fn write(&mut self, out: &RawOutputs) -> Result<(), HardwareError>;
    fn safe(&mut self) -> Result<(), HardwareError>;
    fn close(&mut self) {
        let _ = self.safe();
    }
    /// The true state, on a simulated rig only.
    fn truth(&self) -> Option<TruthFrame> {
        None
    }
    /// The control period this driver runs at [s].
    fn period_s(&self) -> f64;
    /// What the driver counted (late and repeated samples, serial DMU resyncs, ...); the
    /// executive sets `state` and `times_lost`.
    fn health(&self) -> RigHealth {
        RigHealth::default()
    }
    fn describe(&self) -> RigDescription;
}

impl<H: Hardware + ?Sized> Hardware for Box<H> {
    fn open(&mut self) -> Result<(), HardwareError> {
        (**self).open()
    }
    fn activate(&mut self) -> Result<(), HardwareError> {
        (**self).activate()
    }
    fn read(&mut self) -> Result<RawInputs, HardwareError> {
        (**self).read()
    }
    fn write(&mut self, out: &RawOutputs) -> Result<(), HardwareError> {
        (**self).write(out)
    }
    fn safe(&mut self) -> Result<(), HardwareError> {
        (**self).safe()
    }
    fn close(&mut self) {
        (**self).close()
    }
    fn truth(&self) -> Option<TruthFrame> {
        (**self).truth()
    }
    fn period_s(&self) -> f64 {
        (**self).period_s()
    }
    fn health(&self) -> RigHealth {
        (**self).health()
    }
    fn describe(&self) -> RigDescription {
        (**self).describe()
    }
}
