//! One tick of the flight software, a plain function of (state, raw inputs, commands) →
//! (state, raw outputs, telemetry): read → calibrate → estimate → commands and mode manager →
//! control → write. DESIGN.md, "Data flow on the platform".

use super::calibration::Calibration;
use super::config::FlightConfig;
use super::control::pwpm::Pwpm;
use super::control::stabilizer::{Gains, attitude_error, control_torque, wheel_accel_for_torque};
use super::control::steering::{
    actuator_axes, cmg_null_motion, cmg_steering, travel_guard, vscmg_null_motion, vscmg_steering,
};
use super::control::wheel_servo::WheelAccelServo;
use super::estimation::moi::{MoiEstimator, MoiSample};
use super::estimation::{AttitudeEstimates, AttitudeEstimator, AttitudeSource as EstSource};
use super::measurements::Measurements;
use super::modes::{ModeInputs, ModeManager};
use super::momentum::{DumpEnd, MomentumManager, OperatingPoint};
use super::sequencer::{AfterSlew, Guidance, Sequencer};
use crate::hardware::{RawInputs, RawOutputs};
use crate::model::cluster::{N_UNITS, Unit};
use crate::model::thrusters::N_THRUSTERS;
use nalgebra::{Matrix3x4, Quaternion, Vector3, Vector4};
use shared::attitude::{Euler321, euler_from_quat, quat_from_euler, tilt};
use shared::mode::{AttitudeSource, Command, CommandOutcome, Event, EventKind, Mode};
use shared::telemetry::{
    ActuatorCommands, AttitudeEstimate, Health, LoopTiming, MoiEstimate, MomentumStatus, Telemetry,
};
use shared::units::{DEG_TO_RAD, RPM_TO_RAD_S};

/// An open-loop sine excitation added to the torque demand.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Excitation {
    amplitude_n_m: [f64; 3],
    frequency_hz: [f64; 3],
    t_end_s: f64,
}

/// What one tick produced besides its outputs.
#[derive(Debug, Default)]
pub struct TickReport {
    pub events: Vec<Event>,
    pub outcomes: Vec<(Command, CommandOutcome)>,
}

pub struct FlightSoftware {
    cfg: FlightConfig,
    units: [Unit; N_UNITS],
    i_ws: [f64; N_UNITS],
    calibration: Calibration,
    attitude: AttitudeEstimator,
    moi: MoiEstimator,
    modes: ModeManager,
    gains: Gains,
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
}

fn est_source(s: AttitudeSource) -> EstSource {
    match s {
        AttitudeSource::Dmu => EstSource::Dmu,
        AttitudeSource::Mekf => EstSource::Mekf,
    }
}

fn attitude_of(q: &Quaternion<f64>, omega: &Vector3<f64>) -> AttitudeEstimate {
    let e = euler_from_quat(q);
    AttitudeEstimate { q: [q.w, q.i, q.j, q.k], euler_rad: [e.phi, e.theta, e.psi], omega_rad_s: (*omega).into() }
}

/// Unit null vector of `M` (3×4, rank 3): the generalised cross product of its rows, sign fixed
/// so that its largest component is positive. Wheel accelerations along it make no torque.
fn null_vector(m: &Matrix3x4<f64>) -> Vector4<f64> {
    let minor = |skip: usize| {
        // The three columns other than `skip` (no allocation: this runs every tick).
        let cols: [usize; 3] = std::array::from_fn(|c| if c < skip { c } else { c + 1 });
        nalgebra::Matrix3::from_fn(|r, c| m[(r, cols[c])]).determinant()
    };
    let n = Vector4::new(minor(0), -minor(1), minor(2), -minor(3));
    let n = n / n.norm();
    if n[n.iamax()] < 0.0 { -n } else { n }
}

/// `A_s I_ws` at the gimbal angles `gamma`: the wheels' momentum per unit speed (columns).
fn spin_momentum_matrix(units: &[Unit; N_UNITS], i_ws: &[f64; N_UNITS], gamma: &[f64; N_UNITS]) -> Matrix3x4<f64> {
    let (mut mm, _) = actuator_axes(units, gamma);
    for k in 0..N_UNITS {
        mm.column_mut(k).scale_mut(i_ws[k]);
    }
    mm
}

impl FlightSoftware {
    pub fn new(cfg: &FlightConfig) -> Result<FlightSoftware, String> {
        cfg.validate()?;
        let rig = &cfg.nominal_rig;
        let cluster = rig.cluster();
        let units = *cluster.units();
        let i_ws = units.map(|u| u.wheel_spin);
        let dt = cfg.executive.period_s;
        let trcs = crate::model::thrusters::Trcs::new(&rig.thrusters, &crate::model::effects::Effects::NONE)?;
        let valve_torque: [[f64; 3]; N_THRUSTERS] = std::array::from_fn(|i| {
            (trcs.thrusters()[i].torque_arm_m * rig.thrusters.thrust_ref_n * rig.thrusters.set_level[i]).into()
        });
        let lock = cfg.modes.rw_lock_angle_deg * DEG_TO_RAD;
        let null_lock = null_vector(&spin_momentum_matrix(&units, &i_ws, &[lock; N_UNITS]));
        Ok(FlightSoftware {
            null_lock,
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
            calibration: Calibration::new(&cfg.calibration, &rig.sensors.dmu, rig.platform.gravity_m_s2),
            attitude: AttitudeEstimator::new(&cfg.estimation, EstSource::Mekf),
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
            cfg: cfg.clone(),
        })
    }

    pub fn mode(&self) -> Mode {
        self.modes.mode()
    }
    pub fn config(&self) -> &FlightConfig {
        &self.cfg
    }
    pub fn gains(&self) -> Gains {
        self.gains
    }

    /// One tick. `commands` are applied after estimation, before control, in order.
    pub fn tick(
        &mut self,
        raw: &RawInputs,
        commands: &[Command],
        timing: LoopTiming,
        report: &mut TickReport,
    ) -> (RawOutputs, Telemetry) {
        let m = self.calibration.measurements(raw);
        let est = self.attitude.tick(&m);
        let sol = est.solution();
        let tilt_rad = tilt(&sol.q);
        let x = ModeInputs {
            t_s: m.t_s,
            tilt_rad,
            wheel_speed_rad_s: m.wheel_speed_rad_s,
            gamma_rad: m.gimbal_angle_rad,
            gamma_dot_rad_s: m.gimbal_rate_rad_s,
            supply_pressure_pa: m.supply_pressure_pa,
            regulated_pressure_pa: m.regulated_pressure_pa,
            gimbals_locked: self.rw_locked,
        };
        for c in commands {
            let outcome = match self.apply(c, &x, report) {
                Ok(()) => CommandOutcome::Accepted,
                Err(reason) => {
                    report.events.push(Event {
                        t_s: m.t_s,
                        kind: if matches!(c, Command::SetMode { .. }) {
                            EventKind::TransitionRefused
                        } else {
                            EventKind::CommandRejected
                        },
                        message: format!("{} rejected: {reason}", c.name()),
                    });
                    CommandOutcome::Rejected { reason }
                }
            };
            report.outcomes.push((c.clone(), outcome));
        }
        if let Some(e) = self.modes.check(&x) {
            report.events.push(e);
        }
        let dt = self.cfg.executive.period_s;
        let guidance = self.sequencer.step(
            m.t_s,
            self.modes.mode(),
            self.rw_locked,
            self.momentum.is_dumping(),
            &self.null_lock,
            &m.wheel_speed_rad_s,
            &m.gimbal_angle_rad,
            dt,
        );
        if let Some(pattern) = guidance.trim_to
            && let Err(reason) = if self.momentum.auto_dump() {
                self.start_dump_to(
                    OperatingPoint { wheel_speed_rad_s: pattern, gimbal_rad: None },
                    m.t_s,
                    m.supply_pressure_pa,
                )
            } else {
                Err("automatic dumps are off (set_auto_dump)".to_string())
            }
        {
            // No gas: slew with what the wheels hold; the steering and later dumps cope.
            report.events.push(Event { t_s: m.t_s, kind: EventKind::Info, message: format!("trim skipped: {reason}") });
        }
        if let Some(to) = guidance.request {
            match self.modes.request(to, false, &x) {
                Ok(e) => report.events.push(e),
                Err(reason) => report.events.push(Event {
                    t_s: m.t_s,
                    kind: EventKind::TransitionRefused,
                    message: format!("sequence to {} stopped: {reason}", to.name()),
                }),
            }
        }
        let mode = self.modes.mode();
        if mode != self.last_mode {
            self.enter(mode, &m);
            if guidance.request.is_some() && matches!(mode, Mode::Cmg | Mode::Vscmg) {
                // Out of a spin-up: hold the momentum-free pattern, not the speeds of this
                // instant (they carry what the wheels absorbed of the gravity torque).
                self.hold_speed = self.sequencer.wheel_goal();
            }
        }
        self.last_mode = mode;
        self.momentum_tick(mode, &m, report);

        let (cmds, singularity) = self.control(mode, &m, &sol.q, &sol.omega, &guidance);
        if let Some(end) = self.dump_ended.take() {
            report.events.push(Event {
                t_s: m.t_s,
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
        let out =
            self.calibration.outputs(&cmds.wheel_torque_n_m, &cmds.gimbal_rate_rad_s, cmds.gimbal_lock, cmds.valves);

        let moi = self.moi_tick(&m, &sol.q, &sol.omega, &cmds.wheel_accel_rad_s2);
        let tel = self.telemetry(&m, &est, tilt_rad, cmds, singularity, moi, timing);
        self.seq += 1;
        (out, tel)
    }

    /// Margins, time to trip and automatic dumps.
    fn momentum_tick(&mut self, mode: Mode, m: &Measurements, report: &mut TickReport) {
        let home = self.cfg.sequencer.operating_gimbal_rad();
        self.momentum_status =
            self.momentum.observe(&m.wheel_speed_rad_s, &m.gimbal_angle_rad, home, self.cfg.executive.period_s);
        if !self.sequencer.allows_dumps() || !self.momentum.auto_dump_due(mode) {
            return;
        }
        match self.start_dump(mode, m.t_s, m.supply_pressure_pa) {
            Ok(()) => {
                self.dump_blocked_said = false;
                report.events.push(Event {
                    t_s: m.t_s,
                    kind: EventKind::Info,
                    message: format!("automatic momentum dump in {} mode: {}", mode.name(), self.margin_summary()),
                });
            }
            Err(reason) if !self.dump_blocked_said => {
                self.dump_blocked_said = true;
                report.events.push(Event {
                    t_s: m.t_s,
                    kind: EventKind::Info,
                    message: format!("automatic momentum dump needed but impossible: {reason}"),
                });
            }
            Err(_) => {}
        }
    }

    /// The smallest margins, for events.
    fn margin_summary(&self) -> String {
        let s = &self.momentum_status;
        let w = s.wheel_margin_rad_s.iter().fold(f64::INFINITY, |a, b| a.min(*b)) / RPM_TO_RAD_S;
        let g = s.gimbal_margin_rad.iter().fold(f64::INFINITY, |a, b| a.min(*b)) / DEG_TO_RAD;
        format!("smallest wheel margin {w:.0} rpm, smallest gimbal margin {g:.1}°")
    }

    /// Starts a momentum dump in `mode` (RW, CMG, VSCMG) if the thrusters can hold attitude.
    fn start_dump(&mut self, mode: Mode, t_s: f64, supply_pa: f64) -> Result<(), String> {
        if !matches!(mode, Mode::Rw | Mode::Cmg | Mode::Vscmg) {
            return Err(format!("a momentum dump needs RW, CMG or VSCMG mode (now {})", mode.name()));
        }
        let to = match mode {
            Mode::Rw => {
                OperatingPoint { wheel_speed_rad_s: (self.null_lock * self.wheel_bias_rad_s).into(), gimbal_rad: None }
            }
            _ => OperatingPoint {
                wheel_speed_rad_s: self.hold_speed,
                gimbal_rad: Some(self.cfg.sequencer.operating_gimbal_rad()),
            },
        };
        self.start_dump_to(to, t_s, supply_pa)
    }

    /// Starts a dump to `to` if the thrusters have the gas to hold attitude.
    fn start_dump_to(&mut self, to: OperatingPoint, t_s: f64, supply_pa: f64) -> Result<(), String> {
        let need = self.cfg.modes.thruster_min_supply_psi;
        let have = supply_pa / shared::units::PSI_TO_PA;
        if have < need {
            return Err(format!(
                "the thrusters hold attitude during a dump, and the supply is at {have:.0} psi, below {need:.0} psi"
            ));
        }
        self.momentum.start(to, t_s);
        self.pwpm.reset();
        self.servo.reset();
        Ok(())
    }

    /// A mode request: sequenced when the mode needs wheel speed or a gimbal slew first.
    fn request_mode(&mut self, to: Mode, confirm: bool, x: &ModeInputs, report: &mut TickReport) -> Result<(), String> {
        let from = self.modes.mode();
        let was = self.sequencer.target();
        if to == from && was.is_some() {
            self.sequencer.cancel();
            self.momentum.cancel();
            report.events.push(Event {
                t_s: x.t_s,
                kind: EventKind::ModeChange,
                message: format!(
                    "sequence to {} cancelled: staying in {} mode",
                    was.map_or("", |m| m.name()),
                    from.name()
                ),
            });
            return Ok(());
        }
        let w = &x.wheel_speed_rad_s;
        let slowest = w.iter().fold(f64::INFINITY, |a, v| a.min(v.abs()));
        let fastest = w.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let (mc, sc) = (&self.cfg.modes, &self.cfg.sequencer);
        // Farther than three times the slew's tolerance is worth a slew.
        let far = |to: f64| x.gamma_rad.iter().any(|g| (g - to).abs() > 3.0 * sc.gimbal_tolerance_deg * DEG_TO_RAD);
        let (home, lock) = (sc.operating_gimbal_rad(), mc.rw_lock_angle_deg * DEG_TO_RAD);
        let in_cluster_mode = matches!(from, Mode::Cmg | Mode::Vscmg);
        let spinning = fastest > sc.speed_tolerance_rpm * RPM_TO_RAD_S;
        let min = match to {
            Mode::Cmg => mc.cmg_min_wheel_rpm,
            Mode::Vscmg => mc.vscmg_min_wheel_rpm,
            _ => f64::NAN,
        } * RPM_TO_RAD_S;
        // (the mode that flies the first phase, what it is, and how to start it)
        enum Plan {
            SpinUp,
            Slew(f64, AfterSlew),
            SpinDown,
        }
        let plan = match to {
            Mode::Cmg | Mode::Vscmg if slowest < min && !in_cluster_mode => Some((Mode::Rw, Plan::SpinUp)),
            // (between CMG and VSCMG no slew: either steering works anywhere inside the travel,
            // and its null motion brings the gimbals home)
            Mode::Cmg | Mode::Vscmg if slowest >= min && far(home) && !in_cluster_mode => {
                Some((Mode::Vscmg, Plan::Slew(home, AfterSlew::Mode(to))))
            }
            Mode::Rw if in_cluster_mode && far(lock) => {
                Some((Mode::Vscmg, Plan::Slew(lock, AfterSlew::Mode(Mode::Rw))))
            }
            Mode::Idle if in_cluster_mode && spinning => Some((Mode::Vscmg, Plan::Slew(lock, AfterSlew::SpinDown))),
            Mode::Idle if matches!(from, Mode::Rw | Mode::MoiId) && spinning => Some((Mode::Rw, Plan::SpinDown)),
            _ => None,
        };
        let Some((via, plan)) = plan else {
            self.sequencer.cancel();
            let e = self.modes.request(to, confirm, x)?;
            report.events.push(e);
            return Ok(());
        };
        // The mode manager checks the first phase's mode (its interlocks, its wheel speed).
        if from != via {
            let e = self.modes.request(via, confirm, x).map_err(|e| {
                format!("{} is reached through {} mode (wheel spin-up, gimbal slew), and {e}", to.name(), via.name())
            })?;
            report.events.push(e);
        }
        self.momentum.cancel();
        let (secs, what) = match plan {
            Plan::SpinUp => {
                let secs = self.sequencer.start_spin_up(to, &self.null_lock, w, &x.gamma_rad);
                let rpm = sc.operating_speed_rad_s(to).unwrap_or(0.0) / RPM_TO_RAD_S;
                (
                    secs,
                    format!(
                        "spinning the wheels up to {rpm:.0} rpm in RW mode, trimming, then slewing the gimbals to {:.0}°",
                        sc.operating_gimbal_deg
                    ),
                )
            }
            Plan::Slew(angle, then) => {
                let secs = self.sequencer.start_slew(angle, then, w, &x.gamma_rad);
                let more = if then == AfterSlew::SpinDown { ", then spinning the wheels down" } else { "" };
                // Out of CMG / VSCMG to the lock: dump the momentum the cluster holds first (the
                // slew would hand it to the wheels); without gas, slew with it.
                let dump = in_cluster_mode
                    && angle == lock
                    && self.momentum.auto_dump()
                    && self.start_dump(Mode::Vscmg, x.t_s, x.supply_pressure_pa).is_ok();
                let first = if dump { "dumping momentum, then " } else { "" };
                (secs, format!("{first}slewing the gimbals to {:.0}° in VSCMG mode{more}", angle / DEG_TO_RAD))
            }
            Plan::SpinDown => {
                let secs = self.sequencer.start_spin_down(&self.null_lock, w, &x.gamma_rad);
                (secs, "spinning the wheels down in RW mode".to_string())
            }
        };
        report.events.push(Event {
            t_s: x.t_s,
            kind: EventKind::ModeChange,
            message: format!("set_mode {}: {what} (about {secs:.0} s)", to.name()),
        });
        Ok(())
    }

    /// Resets the controllers' memories on a mode change.
    fn enter(&mut self, mode: Mode, m: &Measurements) {
        self.servo.reset();
        self.pwpm.reset();
        self.pulse = None;
        // CMG ↔ VSCMG keeps the operating point (hold speeds) and any dump towards it.
        let within_cluster =
            matches!(self.last_mode, Mode::Cmg | Mode::Vscmg) && matches!(mode, Mode::Cmg | Mode::Vscmg);
        if !within_cluster {
            self.momentum.cancel();
        }
        match mode {
            Mode::Rw => {}
            Mode::MoiId => self.moi_t0_s = m.t_s,
            Mode::Cmg | Mode::Vscmg if within_cluster => {}
            Mode::Cmg | Mode::Vscmg => {
                self.hold_speed = m.wheel_speed_rad_s;
                self.rw_locked = false;
            }
            Mode::Idle | Mode::Safe | Mode::Thrusters => {
                self.rw_locked = false;
                self.excitation = None;
                if self.moi.is_running() && !matches!(mode, Mode::Thrusters) {
                    self.moi.stop();
                }
            }
        }
    }

    fn apply(&mut self, c: &Command, x: &ModeInputs, report: &mut TickReport) -> Result<(), String> {
        let t = x.t_s;
        let finite = |v: &[f64]| v.iter().all(|a| a.is_finite());
        match c {
            Command::SetMode { mode, confirm } => self.request_mode(*mode, *confirm, x, report)?,
            Command::SetGains { gains } => {
                let g = Gains { gp: gains.gp, gr: gains.gr, gamma: gains.gamma };
                g.validate()?;
                self.gains = g;
                report.events.push(Event {
                    t_s: t,
                    kind: EventKind::CommandAccepted,
                    message: format!("gains set: {gains:?}"),
                });
            }
            Command::SetAttitudeTarget { euler_deg } => {
                if !finite(euler_deg) {
                    return Err(format!("euler_deg must be finite, got {euler_deg:?}"));
                }
                let e = euler_deg.map(|a| a * DEG_TO_RAD);
                let q = quat_from_euler(&Euler321 { phi: e[0], theta: e[1], psi: e[2] });
                let trip = self.cfg.interlocks.tilt_trip_deg;
                if tilt(&q) >= trip * DEG_TO_RAD {
                    return Err(format!(
                        "target tilt {:.1}° is at or beyond the {trip}° tilt interlock",
                        tilt(&q) / DEG_TO_RAD
                    ));
                }
                self.target_q = q;
            }
            Command::SetWheelBias { rpm } => {
                let limit = 0.5 * self.cfg.interlocks.wheel_overspeed_rpm;
                if !(rpm.is_finite() && rpm.abs() <= limit) {
                    return Err(format!("rpm must be within ±{limit} (half the overspeed trip), got {rpm}"));
                }
                self.wheel_bias_rad_s = rpm * RPM_TO_RAD_S;
            }
            Command::StartMoi => {
                if self.modes.mode() != Mode::MoiId {
                    return Err(format!("start_moi needs moi_id mode (now {})", self.modes.mode().name()));
                }
                self.moi.start();
                report.events.push(Event {
                    t_s: t,
                    kind: EventKind::Estimation,
                    message: "MOI estimation started".into(),
                });
            }
            Command::StopMoi => {
                self.moi.stop();
                report.events.push(Event {
                    t_s: t,
                    kind: EventKind::Estimation,
                    message: "MOI estimation stopped".into(),
                });
            }
            Command::Excitation { amplitude_n_m, frequency_hz, duration_s } => {
                if !(finite(amplitude_n_m) && amplitude_n_m.iter().all(|a| a.abs() <= 0.3)) {
                    return Err(format!(
                        "amplitude_n_m must be finite and within ±0.3 N m per axis, got {amplitude_n_m:?}"
                    ));
                }
                if !(frequency_hz.is_finite() && *frequency_hz > 0.0 && *frequency_hz <= 5.0) {
                    return Err(format!("frequency_hz must be in (0, 5], got {frequency_hz}"));
                }
                if !(duration_s.is_finite() && *duration_s > 0.0 && *duration_s <= 600.0) {
                    return Err(format!("duration_s must be in (0, 600], got {duration_s}"));
                }
                if !self.modes.mode().is_active() {
                    return Err(format!("excitation needs an active mode (now {})", self.modes.mode().name()));
                }
                self.excitation = Some(Excitation {
                    amplitude_n_m: *amplitude_n_m,
                    frequency_hz: [*frequency_hz; 3],
                    t_end_s: t + duration_s,
                });
            }
            Command::ThrusterPulse { valve, duration_s, confirm } => {
                if self.modes.mode() != Mode::Thrusters {
                    return Err(format!("thruster_pulse needs thrusters mode (now {})", self.modes.mode().name()));
                }
                if *valve >= N_THRUSTERS {
                    return Err(format!("valve must be 0..{}, got {valve}", N_THRUSTERS - 1));
                }
                let min = self.cfg.control.pwpm.min_pulse_ticks(self.cfg.executive.period_s) as f64
                    * self.cfg.executive.period_s;
                if !(duration_s.is_finite() && *duration_s >= min - 1e-9 && *duration_s <= 1.0) {
                    return Err(format!(
                        "duration_s must be within [{min}, 1] s (the valves' minimum pulse), got {duration_s}"
                    ));
                }
                if !confirm {
                    return Err("a thruster pulse is hazardous: send it again with confirm: true".into());
                }
                self.pulse = Some((*valve, t + duration_s));
            }
            Command::OverrideInterlock { interlock, overridden, confirm } => {
                let e = self.modes.set_override(*interlock, *overridden, *confirm, t)?;
                report.events.push(e);
            }
            Command::SetAttitudeSource { source } => self.attitude.select(est_source(*source)),
            Command::Safe => {
                let e = self.modes.safe(t, "safe commanded");
                report.events.push(e);
            }
            Command::CancelSequence => {
                let what = match (self.sequencer.target(), self.momentum.is_dumping()) {
                    (Some(to), _) => format!("sequence to {}", to.name()),
                    (None, true) => "momentum dump".to_string(),
                    (None, false) => return Err("no mode sequence or momentum dump is running".into()),
                };
                self.sequencer.cancel();
                self.momentum.cancel();
                self.pwpm.reset();
                report.events.push(Event {
                    t_s: t,
                    kind: EventKind::CommandAccepted,
                    message: format!("{what} cancelled: staying in {} mode", self.modes.mode().name()),
                });
            }
            Command::MomentumDump { confirm } => {
                if self.sequencer.is_running() {
                    return Err("a mode sequence is running: wait for it or send cancel_sequence".into());
                }
                if self.momentum.is_dumping() {
                    return Err("a momentum dump is already running".into());
                }
                if !confirm {
                    return Err("a momentum dump fires the thrusters: send it again with confirm: true".into());
                }
                self.start_dump(self.modes.mode(), t, x.supply_pressure_pa)?;
                report.events.push(Event {
                    t_s: t,
                    kind: EventKind::CommandAccepted,
                    message: format!("momentum dump in {} mode: {}", self.modes.mode().name(), self.margin_summary()),
                });
            }
            Command::SetAutoDump { enabled } => {
                self.momentum.set_auto_dump(*enabled);
                report.events.push(Event {
                    t_s: t,
                    kind: EventKind::CommandAccepted,
                    message: format!("automatic momentum dumps {}", if *enabled { "on" } else { "off" }),
                });
            }
            Command::Abort => {
                self.excitation = None;
                self.pulse = None;
                self.moi.stop();
                let e = self.modes.safe(t, "abort commanded");
                report.events.push(e);
            }
        }
        Ok(())
    }

    fn excitation_torque(&mut self, t: f64) -> Vector3<f64> {
        match self.excitation {
            Some(e) if t < e.t_end_s => {
                Vector3::from_fn(|i, _| e.amplitude_n_m[i] * (2.0 * std::f64::consts::PI * e.frequency_hz[i] * t).sin())
            }
            Some(_) => {
                self.excitation = None;
                Vector3::zeros()
            }
            None => Vector3::zeros(),
        }
    }

    /// The actuator commands of `mode`, and the CMG singularity measure.
    fn control(
        &mut self,
        mode: Mode,
        m: &Measurements,
        q: &Quaternion<f64>,
        omega: &Vector3<f64>,
        guidance: &Guidance,
    ) -> (ActuatorCommands, f64) {
        let t = m.t_s;
        let mut c = ActuatorCommands { gimbal_lock: [true; N_UNITS], ..ActuatorCommands::default() };
        let alpha = attitude_error(q, &self.target_q);
        let gains = if mode == Mode::Thrusters { &self.cfg.thruster_gains } else { &self.gains };
        let mut tau = control_torque(gains, &alpha, omega) + self.excitation_torque(t);
        let mut singularity = 0.0;
        // A momentum dump: the thrusters hold attitude while the wheels and gimbals go home.
        let dump = match self.momentum.dump_step(t, &m.wheel_speed_rad_s, &m.gimbal_angle_rad) {
            Ok(d) => Some(d),
            Err(DumpEnd::NotDumping) => None,
            Err(end) => {
                self.pwpm.reset();
                self.servo.reset();
                self.dump_ended = Some(end);
                None
            }
        };
        if let Some(d) = &dump {
            tau = control_torque(&self.cfg.thruster_gains, &alpha, omega);
            c.valves = self.pwpm.step(&tau).valves;
            c.wheel_accel_rad_s2 = d.wheel_accel_rad_s2;
            if let Some(g) = d.gimbal_rate_rad_s {
                c.gimbal_rate_rad_s = g;
                c.gimbal_lock = [false; N_UNITS];
            }
        }
        match mode {
            Mode::Idle | Mode::Safe => return (c, singularity),
            Mode::Rw | Mode::MoiId => {
                self.rw_gimbals(&mut c, m);
                if mode == Mode::MoiId {
                    let cyc = &self.cfg.moi_id;
                    let phase = (t - self.moi_t0_s).rem_euclid(cyc.excite_s + cyc.stabilise_s);
                    if phase < cyc.excite_s {
                        tau = Vector3::from_fn(|i, _| {
                            cyc.excitation_amplitude_n_m[i]
                                * (2.0 * std::f64::consts::PI * cyc.excitation_frequency_hz[i] * (t - self.moi_t0_s))
                                    .sin()
                        });
                    }
                }
                if dump.is_none() {
                    c.wheel_accel_rad_s2 = self.rw_wheel_accel(m, omega, &tau, guidance);
                }
                c.wheel_torque_n_m = self.servo.step(&c.wheel_accel_rad_s2, &m.wheel_speed_rad_s).torque_nm;
            }
            Mode::Cmg | Mode::Vscmg => {
                c.gimbal_lock = [false; N_UNITS];
                let (a_s, a_t) = actuator_axes(&self.units, &m.gimbal_angle_rad);
                let w = &m.wheel_speed_rad_s;
                let hold: [f64; N_UNITS] =
                    std::array::from_fn(|k| self.cfg.wheels.speed_hold_gain_per_s * (self.hold_speed[k] - w[k]));
                if dump.is_some() {
                    c.wheel_accel_rad_s2 = hold;
                } else {
                    let h_w: Vector3<f64> = (0..N_UNITS).map(|k| a_s.column(k) * (self.i_ws[k] * w[k])).sum();
                    // The cluster must supply −ḣ = u + ω × h (Eq. 1 with Eq. 10's u).
                    let demand = tau + omega.cross(&h_w);
                    let sc = &self.cfg.control.steering;
                    let seq = &self.cfg.sequencer;
                    // Null motion back to the operating angle keeps the gimbals inside their travel;
                    // the sequencer's slew is the same motion, faster.
                    let home = seq.operating_gimbal_rad();
                    let (gain, null_max) = match guidance.gimbal_target_rad {
                        Some(_) => (self.cfg.modes.slew_gain_per_s, seq.slew_rate_deg_s * DEG_TO_RAD),
                        None => (seq.null_motion_gain_per_s, seq.null_motion_max_deg_s * DEG_TO_RAD),
                    };
                    // (towards where the gimbals will be after the servo lag, as in `rw_gimbals`)
                    let lead = self.cfg.nominal_rig.gimbal_servo.time_constant_s;
                    let target = guidance.gimbal_target_rad.unwrap_or(home);
                    let pref: [f64; N_UNITS] = std::array::from_fn(|k| {
                        gain * (target - m.gimbal_angle_rad[k] - lead[k] * m.gimbal_rate_rad_s[k])
                    });
                    let rate_max = sc.max_gimbal_rate_rad_s();
                    if mode == Mode::Cmg {
                        let s = cmg_steering(sc, &demand, &a_t, &self.i_ws, w);
                        let n = cmg_null_motion(&a_t, &self.i_ws, w, &pref, null_max);
                        c.gimbal_rate_rad_s =
                            std::array::from_fn(|k| (s.gamma_dot[k] + n[k]).clamp(-rate_max, rate_max));
                        c.wheel_accel_rad_s2 = hold;
                        singularity = s.singularity;
                    } else {
                        let s = vscmg_steering(sc, &demand, &a_s, &a_t, &self.i_ws, w);
                        let (ng, nw) = vscmg_null_motion(sc, &a_s, &a_t, &self.i_ws, w, &pref, &hold, null_max);
                        c.gimbal_rate_rad_s =
                            std::array::from_fn(|k| (s.gamma_dot[k] + ng[k]).clamp(-rate_max, rate_max));
                        c.wheel_accel_rad_s2 = std::array::from_fn(|k| s.wheel_accel[k] + nw[k]);
                        singularity = s.singularity;
                    }
                }
                let sc = &self.cfg.control.steering;
                c.gimbal_rate_rad_s = travel_guard(
                    &c.gimbal_rate_rad_s,
                    &m.gimbal_angle_rad,
                    &m.gimbal_rate_rad_s,
                    &self.cfg.nominal_rig.gimbal_servo.time_constant_s,
                    sc.soft_travel_limit_deg * DEG_TO_RAD,
                    self.cfg.modes.slew_gain_per_s,
                );
                c.wheel_torque_n_m = self.servo.step(&c.wheel_accel_rad_s2, &m.wheel_speed_rad_s).torque_nm;
            }
            Mode::Thrusters => {
                let p = self.pwpm.step(&tau);
                c.valves = p.valves;
                if let Some((v, end)) = self.pulse {
                    if t < end {
                        c.valves = [false; N_THRUSTERS];
                        c.valves[v] = true;
                    } else {
                        self.pulse = None;
                    }
                }
            }
        }
        c.torque_demand_n_m = tau.into();
        (c, singularity)
    }

    /// RW mode's gimbals: slewed to and locked at the lock angle.
    fn rw_gimbals(&mut self, c: &mut ActuatorCommands, m: &Measurements) {
        let mc = &self.cfg.modes;
        if self.rw_locked {
            return;
        }
        let (target, max) = (mc.rw_lock_angle_deg * DEG_TO_RAD, mc.slew_max_rate_deg_s * DEG_TO_RAD);
        let mut done = true;
        let lead = self.cfg.nominal_rig.gimbal_servo.time_constant_s;
        for k in 0..N_UNITS {
            let err = target - m.gimbal_angle_rad[k];
            // Aim at where the gimbal will be once the servo's lag (Fig. 7's τ) has played out, so
            // the slew stops at the lock instead of overshooting by τ times the slew rate (6.6° at
            // 10°/s, more than the 5° between the lock and the travel trip).
            let ahead = err - lead[k] * m.gimbal_rate_rad_s[k];
            c.gimbal_rate_rad_s[k] = (mc.slew_gain_per_s * ahead).clamp(-max, max);
            done &= err.abs() <= mc.lock_tolerance_deg * DEG_TO_RAD
                && m.gimbal_rate_rad_s[k].abs() <= mc.lock_rate_tolerance_deg_s * DEG_TO_RAD;
        }
        c.gimbal_lock = [false; N_UNITS];
        if done {
            self.rw_locked = true;
            c.gimbal_rate_rad_s = [0.0; N_UNITS];
            c.gimbal_lock = [true; N_UNITS];
        }
    }

    /// RW mode's wheels: Eq. 14 for the torque `tau` (Eq. 11, plus any excitation), plus the
    /// null-space bias servo (the operator's bias, or the sequencer's ramp with its rate as
    /// feed-forward), which puts no torque on the platform.
    fn rw_wheel_accel(
        &mut self,
        m: &Measurements,
        omega: &Vector3<f64>,
        tau: &Vector3<f64>,
        guidance: &Guidance,
    ) -> [f64; N_UNITS] {
        let lock = self.cfg.modes.rw_lock_angle_deg * DEG_TO_RAD;
        // RW geometry: the lock angle once locked (the potentiometers are noisy), measured while slewing.
        let gamma = if self.rw_locked { [lock; N_UNITS] } else { m.gimbal_angle_rad };
        let (a_s, _) = actuator_axes(&self.units, &gamma);
        let mut accel = Vector4::from(wheel_accel_for_torque(tau, omega, &a_s, &self.i_ws, &m.wheel_speed_rad_s));
        let n = null_vector(&spin_momentum_matrix(&self.units, &self.i_ws, &gamma));
        // One sign for every null vector, so a bias keeps its meaning while the gimbals move.
        let n = if n.dot(&self.null_lock) < 0.0 { -n } else { n };
        let (bias, feed_forward) = guidance.bias_rad_s.unwrap_or((self.wheel_bias_rad_s, 0.0));
        self.wheel_bias_rad_s = bias;
        let w = Vector4::from(m.wheel_speed_rad_s);
        accel += n * (feed_forward + self.cfg.wheels.bias_gain_per_s * (bias - n.dot(&w)));
        accel.into()
    }

    fn moi_tick(
        &mut self,
        m: &Measurements,
        q: &Quaternion<f64>,
        omega: &Vector3<f64>,
        accel: &[f64; N_UNITS],
    ) -> MoiEstimate {
        let lock = self.cfg.modes.rw_lock_angle_deg * DEG_TO_RAD;
        let (a_s, _) = actuator_axes(&self.units, &[lock; N_UNITS]);
        let s = MoiSample {
            omega: *omega,
            euler: euler_from_quat(q),
            a_s,
            i_ws: self.i_ws,
            wheel_speed: m.wheel_speed_rad_s,
            wheel_accel: *accel,
        };
        let e = self.moi.tick(&s);
        MoiEstimate {
            running: e.running,
            x: std::array::from_fn(|i| e.x[i]),
            sigma: e.std_dev.iter().all(|v| v.is_finite()).then(|| std::array::from_fn(|i| e.std_dev[i])),
            condition_number: e.conditioning.scaled.is_finite().then_some(e.conditioning.scaled),
            samples: e.updates,
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn telemetry(
        &self,
        m: &Measurements,
        est: &AttitudeEstimates,
        tilt_rad: f64,
        commands: ActuatorCommands,
        singularity: f64,
        moi: MoiEstimate,
        timing: LoopTiming,
    ) -> Telemetry {
        let sol = est.solution();
        let active = self.modes.active();
        Telemetry {
            seq: self.seq,
            t_s: m.t_s,
            mode: self.modes.mode(),
            attitude: attitude_of(&sol.q, &sol.omega),
            attitude_dmu: attitude_of(&est.dmu.q, &est.dmu.omega),
            attitude_mekf: attitude_of(&est.mekf.q, &est.mekf.omega),
            target_q: [self.target_q.w, self.target_q.i, self.target_q.j, self.target_q.k],
            wheel_speed_rad_s: m.wheel_speed_rad_s,
            gamma_rad: m.gimbal_angle_rad,
            gamma_dot_rad_s: m.gimbal_rate_rad_s,
            commands,
            supply_pressure_pa: m.supply_pressure_pa,
            regulated_pressure_pa: m.regulated_pressure_pa,
            moi,
            health: Health {
                tilt_rad,
                tilt_interlock: active[0],
                wheel_overspeed: active[1],
                gimbal_travel: active[2],
                low_supply_pressure: active[3],
                overridden: self.modes.overridden(),
                sun_present: m.sun_angles_rad.is_some(),
                dmu_bad_frames: self.calibration.bad_dmu_frames(),
                singularity_measure: singularity,
            },
            timing,
            truth: None,
            sequence: match (self.sequencer.is_running(), self.momentum.is_dumping()) {
                // A dump inside a sequence (the trim, before a slew) keeps the sequence's target.
                (true, true) => shared::telemetry::Sequence {
                    phase: shared::telemetry::SequencePhase::MomentumDump,
                    ..self.sequencer.telemetry()
                },
                (true, false) => self.sequencer.telemetry(),
                (false, true) => shared::telemetry::Sequence {
                    phase: shared::telemetry::SequencePhase::MomentumDump,
                    target: Some(self.modes.mode()),
                    ..Default::default()
                },
                (false, false) => Default::default(),
            },
            momentum: self.momentum_status,
            gains: {
                let g = if self.modes.mode() == Mode::Thrusters { &self.cfg.thruster_gains } else { &self.gains };
                shared::mode::GainSet { gp: g.gp, gr: g.gr, gamma: g.gamma }
            },
            gains_fixed: self.modes.mode() == Mode::Thrusters,
        }
    }
}
