//! What each operator command does to the flight software's state, checked against
//! `[commands]` ([`CommandLimits`](crate::fsw::commands::CommandLimits)); the answer, with the
//! command's number, goes into the tick report.

use super::{FlightSoftware, TickReport};
use crate::fsw::commands::{Answered, Incoming};
use crate::fsw::control::stabilizer::validate_gains;
use crate::fsw::modes::ModeInputs;
use nalgebra::Vector3;
use shared::attitude::{Euler321, quat_from_euler, tilt};
use shared::mode::{Command, CommandOutcome, Event, EventKind, Mode};
use shared::rig::N_THRUSTERS;
use shared::units::{DEG_TO_RAD, RPM_TO_RAD_S};

/// An open-loop sine excitation added to the torque demand.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Excitation {
    amplitude_n_m: [f64; 3],
    frequency_hz: [f64; 3],
    t_end_s: f64,
}

impl FlightSoftware {
    /// Decides one command (in the order they came) and notes the answer in `report`.
    pub(super) fn handle(&mut self, c: Incoming, x: &ModeInputs, report: &mut TickReport) {
        let outcome = match self.apply(&c.command, x, report) {
            Ok(()) => CommandOutcome::Accepted,
            Err(reason) => {
                report.events.push(Event {
                    t_s: x.t_s,
                    kind: if matches!(c.command, Command::SetMode { .. }) {
                        EventKind::TransitionRefused
                    } else {
                        EventKind::CommandRejected
                    },
                    message: format!("{} rejected: {reason}", c.command.name()),
                });
                CommandOutcome::Rejected { reason }
            }
        };
        report.outcomes.push(Answered { seq: c.seq, source: c.source, command: c.command, outcome });
    }

    /// Applies one command; the error is the reason it is refused.
    fn apply(&mut self, c: &Command, x: &ModeInputs, report: &mut TickReport) -> Result<(), String> {
        let lim = self.cfg.commands;
        let t = x.t_s;
        let finite = |v: &[f64]| v.iter().all(|a| a.is_finite());
        match c {
            Command::SetMode { mode, confirm } => self.request_mode(*mode, *confirm, x, report)?,
            Command::SetGains { gains } => {
                validate_gains(gains).map_err(|e| e.to_string())?;
                self.gains = *gains;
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
                let (f, trip) = (lim.wheel_bias_max_fraction_of_overspeed, self.cfg.interlocks.wheel_overspeed_rpm);
                let limit = f * trip;
                if !(rpm.is_finite() && rpm.abs() <= limit) {
                    return Err(format!(
                        "rpm must be within ±{limit} ({f} of the {trip} rpm overspeed trip), got {rpm}"
                    ));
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
                let (a_max, f_max, d_max) =
                    (lim.excitation_max_amplitude_n_m, lim.excitation_max_frequency_hz, lim.excitation_max_duration_s);
                if !(finite(amplitude_n_m) && amplitude_n_m.iter().all(|a| a.abs() <= a_max)) {
                    return Err(format!(
                        "amplitude_n_m must be finite and within ±{a_max} N m per axis, got {amplitude_n_m:?}"
                    ));
                }
                if !(frequency_hz.is_finite() && *frequency_hz > 0.0 && *frequency_hz <= f_max) {
                    return Err(format!("frequency_hz must be in (0, {f_max}], got {frequency_hz}"));
                }
                if !(duration_s.is_finite() && *duration_s > 0.0 && *duration_s <= d_max) {
                    return Err(format!("duration_s must be in (0, {d_max}], got {duration_s}"));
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
                let max = lim.pulse_max_duration_s;
                if !(duration_s.is_finite() && *duration_s >= min - 1e-9 && *duration_s <= max) {
                    return Err(format!(
                        "duration_s must be within [{min}, {max}] s (the valves' minimum pulse), got {duration_s}"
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
            Command::SetAttitudeSource { source } => self.attitude.select(*source),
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
            Command::Recover => {
                let e = self.modes.recover(x)?;
                // Level, at the yaw it has now: the manoeuvre rights the platform, nothing else.
                self.target_q = quat_from_euler(&Euler321 { phi: 0.0, theta: 0.0, psi: x.yaw_rad });
                self.sequencer.cancel();
                self.momentum.cancel();
                self.excitation = None;
                report.events.push(e);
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

    /// The excitation's torque at `t` [N m]; it ends itself at its end time.
    pub(super) fn excitation_torque(&mut self, t: f64) -> Vector3<f64> {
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
}
