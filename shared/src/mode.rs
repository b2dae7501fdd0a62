//! Operating modes of the flight software, operator commands and events.

use crate::rig::{AttitudeSource, GainSet, Interlock};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// The mode manager's modes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Nothing commanded: gimbals held by their relays, wheel torque zero, valves closed.
    #[default]
    Idle,
    /// As Idle, entered by command or by an interlock; the reason is an event.
    Safe,
    /// Reaction wheels: gimbals driven to and held at the lock angle, Eq. 14 on four wheels.
    Rw,
    /// Control moment gyros: wheels held at speed, gimbal-rate steering.
    Cmg,
    /// Variable-speed CMGs: weighted blend of wheel acceleration and gimbal rate.
    Vscmg,
    /// Cold-gas thrusters through the PWPM modulator.
    Thrusters,
    /// Mass-property identification: excite-then-stabilise cycles in RW mode, Eq. 7–9.
    MoiId,
}

impl Mode {
    pub const ALL: [Mode; 7] = [Mode::Idle, Mode::Safe, Mode::Rw, Mode::Cmg, Mode::Vscmg, Mode::Thrusters, Mode::MoiId];

    pub fn name(self) -> &'static str {
        match self {
            Mode::Idle => "idle",
            Mode::Safe => "safe",
            Mode::Rw => "rw",
            Mode::Cmg => "cmg",
            Mode::Vscmg => "vscmg",
            Mode::Thrusters => "thrusters",
            Mode::MoiId => "moi_id",
        }
    }

    /// Modes that move actuators (the interlocks and the link watchdog watch these).
    pub fn is_active(self) -> bool {
        !matches!(self, Mode::Idle | Mode::Safe)
    }
}

/// What an operator (or an experiment script) asks of the flight software.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "command", rename_all = "snake_case", deny_unknown_fields)]
pub enum Command {
    /// Change mode. Thrusters need `confirm: true`.
    SetMode {
        mode: Mode,
        #[serde(default)]
        confirm: bool,
    },
    /// Replace the Eq. 11 gains (checked against its condition).
    SetGains {
        gains: GainSet,
    },
    /// Attitude set-point, 3-2-1 Euler angles [deg].
    SetAttitudeTarget {
        euler_deg: [f64; 3],
    },
    /// Null-space wheel speed in RW mode (momentum-free bias) [rpm].
    SetWheelBias {
        rpm: f64,
    },
    /// Start or stop the mass-property estimator (the RLS of Eq. 9).
    StartMoi,
    StopMoi,
    /// Open-loop excitation added to the control torque for `duration_s`: a sine of amplitude
    /// `amplitude_n_m` per axis at `frequency_hz`.
    Excitation {
        amplitude_n_m: [f64; 3],
        frequency_hz: f64,
        duration_s: f64,
    },
    /// One thruster pulse (valve 0..7) of `duration_s`, Thrusters mode only; needs confirm.
    ThrusterPulse {
        valve: usize,
        duration_s: f64,
        #[serde(default)]
        confirm: bool,
    },
    /// Override (disable) or restore an interlock; overriding needs confirm.
    OverrideInterlock {
        interlock: Interlock,
        overridden: bool,
        #[serde(default)]
        confirm: bool,
    },
    /// Select the attitude estimate the controllers use.
    SetAttitudeSource {
        source: AttitudeSource,
    },
    /// Go to Safe now.
    Safe,
    /// Stop everything now: Safe, and cancel excitation, pulses and identification.
    Abort,
    /// Stop a mode sequence (spin-up, gimbal slew, spin-down, momentum dump) where it is: the
    /// platform stays in the mode it is flying (RW holds attitude with the wheels at their
    /// present speeds).
    CancelSequence,
    /// Dump the cluster's momentum now: the thrusters hold attitude while the wheels and gimbals
    /// return to their operating point (RW, CMG and VSCMG modes; needs `confirm: true`).
    MomentumDump {
        #[serde(default)]
        confirm: bool,
    },
    /// Dump momentum by itself whenever a wheel's or gimbal's margin to its trip falls below
    /// the configured level (`[momentum]` in assets/flight.toml).
    SetAutoDump {
        enabled: bool,
    },
    /// Right the platform after a tilt trip: RW mode with a level attitude target (the yaw it
    /// has), the tilt interlock relaxed for this manoeuvre only, re-armed by itself once the
    /// tilt is back below `[interlocks] recover_rearm_deg` (and the platform sent to Safe if it
    /// is not back within `recover_timeout_s`). Refused while another interlock holds.
    Recover,
}

impl Command {
    pub fn name(&self) -> &'static str {
        match self {
            Command::SetMode { .. } => "set_mode",
            Command::SetGains { .. } => "set_gains",
            Command::SetAttitudeTarget { .. } => "set_attitude_target",
            Command::SetWheelBias { .. } => "set_wheel_bias",
            Command::StartMoi => "start_moi",
            Command::StopMoi => "stop_moi",
            Command::Excitation { .. } => "excitation",
            Command::ThrusterPulse { .. } => "thruster_pulse",
            Command::OverrideInterlock { .. } => "override_interlock",
            Command::SetAttitudeSource { .. } => "set_attitude_source",
            Command::Safe => "safe",
            Command::Abort => "abort",
            Command::CancelSequence => "cancel_sequence",
            Command::MomentumDump { .. } => "momentum_dump",
            Command::SetAutoDump { .. } => "set_auto_dump",
            Command::Recover => "recover",
        }
    }
}

/// The outcome of one command in the flight software.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "status", rename_all = "snake_case", deny_unknown_fields)]
pub enum CommandOutcome {
    Accepted,
    Rejected { reason: String },
}

/// Something that happened, for the session log and the operators.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Event {
    pub t_s: f64,
    pub kind: EventKind,
    pub message: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    ModeChange,
    TransitionRefused,
    InterlockTrip,
    InterlockOverride,
    CommandAccepted,
    CommandRejected,
    Estimation,
    Info,
}
