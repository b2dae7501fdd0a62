//! The telemetry frame: one per 200 Hz tick, recorded in every session and (with the link) sent
//! to the ground station. Plain arrays, SI units, names carry the unit.

use crate::mode::Mode;
use crate::rig::{GainSet, N_THRUSTERS, N_UNITS};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// An attitude estimate: quaternion (scalar first, body from inertial) and its 3-2-1 Euler angles.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct AttitudeEstimate {
    pub q: [f64; 4],
    /// φ, θ, ψ [rad].
    pub euler_rad: [f64; 3],
    /// Body rates p, q, r [rad/s].
    pub omega_rad_s: [f64; 3],
}

/// Mass-property identification (paper Eq. 7–9, Figs 16–17).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MoiEstimate {
    pub running: bool,
    /// X = [Ix Ixy Ixz Iy Iyz Iz] [kg m²] and [mg rx, mg ry, mg rz] [N m].
    pub x: [f64; 9],
    /// 1σ of each element of X; `None` until there are more equations than unknowns.
    pub sigma: Option<[f64; 9]>,
    /// Condition number of the regressor (Fig. 17); `None` until it can be computed.
    pub condition_number: Option<f64>,
    /// Samples used so far.
    pub samples: u64,
}

/// What the flight software commanded this tick, in engineering units.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ActuatorCommands {
    pub wheel_torque_n_m: [f64; N_UNITS],
    /// Ω̇_c of Eq. 14 / the steering law [rad/s²].
    pub wheel_accel_rad_s2: [f64; N_UNITS],
    pub gimbal_rate_rad_s: [f64; N_UNITS],
    pub gimbal_lock: [bool; N_UNITS],
    pub valves: [bool; N_THRUSTERS],
    /// Control torque demand of Eq. 11 [N m].
    pub torque_demand_n_m: [f64; 3],
}

/// Interlock and health flags.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Health {
    /// Tilt from level [rad] (estimated).
    pub tilt_rad: f64,
    pub tilt_interlock: bool,
    pub wheel_overspeed: bool,
    pub gimbal_travel: bool,
    pub low_supply_pressure: bool,
    /// Interlocks the operator has overridden (names).
    pub overridden: [bool; 4],
    pub sun_present: bool,
    /// DMU frames that failed their checks since start.
    pub dmu_bad_frames: u64,
    /// Ticks whose DMU packet was the previous one again (its timer word unchanged).
    #[serde(default)]
    pub dmu_stale_frames: u64,
    /// DMU packets its timer word says were sent and never arrived.
    #[serde(default)]
    pub dmu_lost_frames: u64,
    /// CMG singularity measure m = sqrt(det(B Bᵀ)) (CMG/VSCMG modes).
    pub singularity_measure: f64,
    /// A `recover` manoeuvre is under way: RW levels the platform with the tilt interlock
    /// relaxed until it is back below the re-arm level.
    #[serde(default)]
    pub recovering: bool,
}

/// Loop timing of the executive.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LoopTiming {
    /// Wall time this tick took [s].
    pub tick_s: f64,
    /// Deviation of this tick's start from its schedule [s] (real-time runs; 0 in batch).
    pub jitter_s: f64,
    pub overruns: u64,
    /// Wall-clock time at the start of the tick this frame is from [Unix ns] (0 in batch runs).
    /// A client's receive time less this is the loop→client latency (same clock or synced ones).
    #[serde(default)]
    pub wall_unix_ns: u64,
}

/// The true state of the simulated rig (never on real hardware).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TruthFrame {
    pub attitude: AttitudeEstimate,
    pub gamma_rad: [f64; N_UNITS],
    pub gamma_dot_rad_s: [f64; N_UNITS],
    pub wheel_speed_rad_s: [f64; N_UNITS],
    pub supply_pressure_pa: f64,
    pub regulated_pressure_pa: f64,
    pub bearing_stop: bool,
}

/// The phase of a mode sequence (DESIGN.md, "Operating the rig").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum SequencePhase {
    /// Nothing being sequenced.
    #[default]
    None,
    /// RW mode, gimbals locked: the wheels are brought to the operating speeds along the null
    /// vector of A_s (no net momentum), attitude held by Eq. 14.
    SpinUp,
    /// Gimbals slewed together from the RW lock to the CMG operating angle (no net momentum:
    /// the cluster's symmetry), wheels held at speed.
    GimbalSlew,
    /// Wheels brought to rest along the null vector before Idle.
    SpinDown,
    /// Thrusters hold attitude while the wheels and gimbals return to their operating point.
    MomentumDump,
}

/// What the platform is doing to reach the mode the operator asked for.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Sequence {
    pub phase: SequencePhase,
    /// The mode the sequence ends in (`None` when nothing is sequenced).
    pub target: Option<Mode>,
    /// The speed each wheel is being brought to [rad/s].
    pub wheel_target_rad_s: [f64; N_UNITS],
    /// The angle each gimbal is being brought to [rad].
    pub gimbal_target_rad: [f64; N_UNITS],
    /// Fraction done, 0–1.
    pub progress: f64,
    /// Estimated time left [s].
    pub time_left_s: f64,
}

/// Momentum management: how far each device is from its trip, and the dumps.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MomentumStatus {
    /// Each wheel's margin to the overspeed trip, trip speed − |Ω| [rad/s].
    pub wheel_margin_rad_s: [f64; N_UNITS],
    /// Each gimbal's margin to the travel trip, trip angle − |γ| [rad].
    pub gimbal_margin_rad: [f64; N_UNITS],
    /// Projected time to the first overspeed or travel trip at the present rates [s]; `None`
    /// when nothing approaches its trip.
    pub time_to_trip_s: Option<f64>,
    /// Momentum dumps this run (commanded and automatic).
    pub dumps: u64,
    /// Automatic dumps on.
    pub auto_dump: bool,
}

/// Whether the rig answers the platform.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum RigState {
    /// Samples arrive; the sensor values in this frame are the rig's of this tick.
    #[default]
    Connected,
    /// The rig is lost (its process ended, the connection was cut, its samples stopped): the
    /// outputs are safe, the mode is Safe, and the sensor values in this frame are not live.
    Lost,
}

/// The rig behind the platform's hardware boundary, as the driver sees it.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RigHealth {
    pub state: RigState,
    /// Times the rig was lost since start.
    pub times_lost: u64,
    /// Ticks whose sample came after the tick's deadline (a rig in real time).
    pub late_samples: u64,
    /// Ticks that repeated the previous sample because none came in time.
    pub repeated_samples: u64,
    /// Serial DMU: times the driver lost and found the packet boundary again.
    pub dmu_resyncs: u64,
    /// Serial DMU: packet headers whose checksum failed.
    pub dmu_bad_checksums: u64,
    /// Serial DMU: times the port was reopened after it went away.
    pub dmu_reopens: u64,
}

/// One telemetry frame.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Telemetry {
    pub seq: u64,
    pub t_s: f64,
    pub mode: Mode,
    /// The estimate the controllers use (the selected source).
    pub attitude: AttitudeEstimate,
    /// The paper's path: DMU Euler angles + RG02 rates.
    pub attitude_dmu: AttitudeEstimate,
    /// Multiplicative EKF on gyro + sun sensor + magnetometer.
    pub attitude_mekf: AttitudeEstimate,
    /// Attitude target (Euler parameters, scalar first).
    pub target_q: [f64; N_UNITS],
    pub wheel_speed_rad_s: [f64; N_UNITS],
    pub gamma_rad: [f64; N_UNITS],
    pub gamma_dot_rad_s: [f64; N_UNITS],
    pub commands: ActuatorCommands,
    pub supply_pressure_pa: f64,
    pub regulated_pressure_pa: f64,
    pub moi: MoiEstimate,
    pub health: Health,
    pub timing: LoopTiming,
    pub truth: Option<TruthFrame>,
    /// Mode sequencing (absent in sessions recorded before it existed).
    #[serde(default)]
    pub sequence: Sequence,
    #[serde(default)]
    pub momentum: MomentumStatus,
    /// The Eq. 11 gains the controller flies now (the thruster set in thrusters mode).
    #[serde(default)]
    pub gains: GainSet,
    /// True when `gains` are the fixed `[thruster_gains]` (set_gains does not change them).
    #[serde(default)]
    pub gains_fixed: bool,
    /// The rig behind the hardware boundary (absent in sessions recorded before it existed).
    #[serde(default)]
    pub rig: RigHealth,
}
