//! One tick of the flight software, a plain function of (state, raw inputs, commands) →
//! (state, raw outputs, telemetry). This file is the pipeline only; each stage is a call into the
//! module that names it (the stages that change the flight software's state are its children:
//! `commanding`, `mode_logic`, `mode_control`, `moi_id`, `telemetry`) (DESIGN.md, "Data flow on the platform"):
//!
//! ```text
//! raw inputs ─ calibration ─ estimation ─ commands ─ mode_logic ─ mode_control ─ calibration
//!            (volts → SI)   (attitude)   (operator)  (sequences,   (Eq. 11/14,   (SI → volts)
//!                                                     dumps)        steering,
//!                                                                   servo, PWPM) ─ telemetry
//! ```

use super::calibration::Calibration;
use super::commands::{Answered, Incoming};
use super::config::FlightConfig;
use super::control::null_space::{null_vector, spin_momentum_matrix};
use super::control::pwpm::Pwpm;
use super::control::steering::actuator_axes;
use super::control::wheel_servo::WheelAccelServo;
use super::estimation::AttitudeEstimator;
use super::estimation::moi::MoiEstimator;
use super::modes::{ModeInputs, ModeManager};
use super::momentum::{DumpEnd, MomentumManager};
use super::sequencer::Sequencer;
use crate::config::ConfigError;
use crate::fsw::nominal::UnitGeometry;
use crate::hardware::{RawInputs, RawOutputs};
use nalgebra::{Matrix3x4, Quaternion, Vector4};
use shared::attitude::tilt;
use shared::mode::{CommandOutcome, Event, EventKind, Mode};
use shared::rig::{AttitudeSource, GainSet, N_UNITS};
use shared::telemetry::{LoopTiming, MomentumStatus, Telemetry};
use shared::units::DEG_TO_RAD;

mod commanding;
mod mode_control;
mod mode_logic;
mod moi_id;
mod telemetry;

use commanding::Excitation;

/// What one tick produced besides its outputs: the answers to its commands (in their order) and
/// its events.
#[derive(Debug, Default)]
pub struct TickReport {
    pub events: Vec<Event>,
    pub outcomes: Vec<Answered>,
}

/// The flight software's state between ticks.
pub struct FlightSoftware {
    cfg: FlightConfig,
    units: [UnitGeometry; N_UNITS],
    i_ws: [f64; N_UNITS],
    calibration: Calibration,
    attitude: AttitudeEstimator,
    moi: MoiEstimator,
    modes: ModeManager,
    gains: GainSet,
    servo: WheelAccelServo,
    pwpm: Pwpm,
    target_q: Quaternion<f64>,
    wheel_bias_rad_s: f64,
    hold_speed: [f64; N_UNITS],
    excitation: Option<Excitation>,
    pulse: Option<(usize, f64)>,
    rw_locked: bool,
    /// Null vector of `A_s I_ws` at the RW lock: the sign reference of every null vector.
    null_lock: Vector4<f64>,
    /// The wheels' spin axes `A_s` at the RW lock (constant while locked, and the MoI-ID geometry).
    lock_axes: Matrix3x4<f64>,
    sequencer: Sequencer,
    momentum: MomentumManager,
    momentum_status: MomentumStatus,
    /// An automatic dump was impossible (low supply); said once until it is possible again.
    dump_blocked_said: bool,
    /// How the last dump ended, for this tick's event.
    dump_ended: Option<DumpEnd>,
    moi_t0_s: f64,
    seq: u64,
    last_mode: Mode,
    /// The last frame made from the rig's inputs: what a tick without a rig repeats, marked.
    last_telemetry: Option<Telemetry>,
}

impl FlightSoftware {
    pub fn new(cfg: &FlightConfig) -> Result<FlightSoftware, ConfigError> {
        cfg.validate()?;
        let rig = &cfg.nominal_rig;
        let units = rig.units;
        let i_ws = rig.i_ws();
        let dt = cfg.executive.period_s;
        let valve_torque = rig.valve_torque_n_m;
        let lock = cfg.modes.rw_lock_angle_deg * DEG_TO_RAD;
        let null_lock = null_vector(&spin_momentum_matrix(&units, &i_ws, &[lock; N_UNITS]));
        let (lock_axes, _) = actuator_axes(&units, &[lock; N_UNITS]);
        Ok(FlightSoftware {
            null_lock,
            lock_axes,
            sequencer: Sequencer::new(&cfg.sequencer, lock),
            momentum: MomentumManager::new(
                &cfg.momentum,
                cfg.interlocks.wheel_overspeed_rpm,
                cfg.interlocks.gimbal_travel_trip_deg,
            ),
            momentum_status: MomentumStatus::default(),
            dump_blocked_said: false,
            dump_ended: None,
            units,
            i_ws,
            calibration: Calibration::new(&cfg.calibration, &rig.dmu, cfg.executive.period_s),
            attitude: AttitudeEstimator::new(&cfg.estimation, AttitudeSource::Mekf),
            moi: MoiEstimator::new(&cfg.estimation.moi),
            modes: ModeManager::new(&cfg.modes, &cfg.interlocks),
            gains: cfg.control.stabilizer,
            servo: WheelAccelServo::new(&cfg.control.wheel_servo, dt, i_ws)?,
            pwpm: Pwpm::new(&cfg.control.pwpm, &valve_torque, dt)?,
            target_q: Quaternion::identity(),
            wheel_bias_rad_s: 0.0,
            hold_speed: [0.0; N_UNITS],
            excitation: None,
            pulse: None,
            rw_locked: false,
            moi_t0_s: 0.0,
            seq: 0,
            last_mode: Mode::Idle,
            last_telemetry: None,
            cfg: cfg.clone(),
        })
    }

    pub fn mode(&self) -> Mode {
        self.modes.mode()
    }
    pub fn config(&self) -> &FlightConfig {
        &self.cfg
    }
    pub fn gains(&self) -> GainSet {
        self.gains
    }

    /// One tick: calibrate → estimate → commands (in the order they came) → mode logic →
    /// control (with the wheel servo) → outputs → telemetry. The answers to `commands` and the
    /// tick's events are in `report`, which the caller clears.
    pub fn tick(
        &mut self,
        raw: &RawInputs,
        commands: impl IntoIterator<Item = Incoming>,
        timing: LoopTiming,
        report: &mut TickReport,
    ) -> (RawOutputs, Telemetry) {
        // Calibration: volts and counts to SI (Table 1).
        let m = self.calibration.measurements(raw);
        // Estimation: attitude and rates (DMU path or MEKF).
        let est = self.attitude.tick(&m);
        let sol = est.solution();
        let tilt_rad = tilt(&sol.q);
        let x = ModeInputs {
            t_s: m.t_s,
            tilt_rad,
            yaw_rad: shared::attitude::euler_from_quat(&sol.q).psi,
            wheel_speed_rad_s: m.wheel_speed_rad_s,
            gamma_rad: m.gimbal_angle_rad,
            gamma_dot_rad_s: m.gimbal_rate_rad_s,
            supply_pressure_pa: m.supply_pressure_pa,
            regulated_pressure_pa: m.regulated_pressure_pa,
            gimbals_locked: self.rw_locked,
        };
        // Commands, then the interlocks on what they left.
        for c in commands {
            self.handle(c, &x, report);
        }
        if let Some(e) = self.modes.check(&x) {
            report.events.push(e);
        }
        // Mode logic: sequences, mode entry, momentum management.
        let guidance = self.mode_logic(&m, &x, report);
        // Control: the mode's law, steering and wheel servo.
        let mode = self.modes.mode();
        let (cmds, singularity) = self.control(mode, &m, &sol.q, &sol.omega, &guidance);
        self.report_dump_end(m.t_s, report);
        // Outputs: SI back to volts and valve states.
        let out =
            self.calibration.outputs(&cmds.wheel_torque_n_m, &cmds.gimbal_rate_rad_s, cmds.gimbal_lock, cmds.valves);
        // Mass properties (Eq. 7–9) and the telemetry frame.
        let att = telemetry::Attitudes::of(&est);
        let moi = self.moi_tick(&m, &att.solution, &cmds.wheel_accel_rad_s2);
        let tel = self.telemetry(&m, &att, tilt_rad, cmds, singularity, moi, timing);
        self.seq += 1;
        self.last_telemetry = Some(tel);
        (out, tel)
    }

    /// The rig is lost (`why`): the flight software goes to Safe at once and stays there until
    /// the operator commands a mode after the rig is back. The event says so.
    pub fn rig_lost(&mut self, t_s: f64, why: &str) -> Event {
        self.sequencer = Sequencer::new(&self.cfg.sequencer, self.cfg.modes.rw_lock_angle_deg * DEG_TO_RAD);
        let why = if why.starts_with("rig ") { why.to_string() } else { format!("rig lost: {why}") };
        let mut e = self.modes.safe(t_s, &why);
        e.kind = EventKind::InterlockTrip;
        e
    }

    /// The rig answers again: its estimates start afresh (the platform may have moved while
    /// nobody watched), and the mode stays Safe.
    pub fn rig_back(&mut self, t_s: f64, rig: &str) -> Event {
        self.attitude = AttitudeEstimator::new(&self.cfg.estimation, self.attitude.selected());
        self.calibration.restart_dmu();
        Event {
            t_s,
            kind: EventKind::Info,
            message: format!("rig back: {rig}; the mode stays safe until you command one"),
        }
    }

    /// A tick without the rig: no inputs, so no estimation and no control; the operators'
    /// commands are answered (refused: nothing can be flown), and the frame is the last one
    /// made from the rig's inputs, at time `t_s`, in Safe, numbered on.
    pub fn tick_without_rig(
        &mut self,
        t_s: f64,
        why: &str,
        commands: impl IntoIterator<Item = Incoming>,
        timing: LoopTiming,
        report: &mut TickReport,
    ) -> Telemetry {
        for c in commands {
            let reason = format!("the rig is lost ({why}); the platform is in Safe and waits for it");
            report.events.push(Event {
                t_s,
                kind: EventKind::CommandRejected,
                message: format!("{} rejected: {reason}", c.command.name()),
            });
            report.outcomes.push(Answered {
                seq: c.seq,
                source: c.source,
                command: c.command,
                outcome: CommandOutcome::Rejected { reason },
            });
        }
        let mut tel = self.last_telemetry.unwrap_or_default();
        tel.seq = self.seq;
        tel.t_s = t_s;
        tel.mode = self.modes.mode();
        tel.health.recovering = self.modes.is_recovering();
        tel.timing = timing;
        tel.truth = None;
        self.seq += 1;
        tel
    }

    /// How a momentum dump that ended this tick ended, as an event.
    fn report_dump_end(&mut self, t_s: f64, report: &mut TickReport) {
        let Some(end) = self.dump_ended.take() else { return };
        report.events.push(Event {
            t_s,
            kind: EventKind::Info,
            message: match end {
                DumpEnd::TimedOut => format!(
                    "momentum dump gave up after {} s short of the operating point: {}",
                    self.cfg.momentum.dump_timeout_s,
                    self.margin_summary()
                ),
                _ => format!("momentum dump done: {}", self.margin_summary()),
            },
        });
    }
}
