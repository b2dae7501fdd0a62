//! The telemetry frame of one tick (`shared::telemetry::Telemetry`): what the flight software
//! measured, estimated and commanded, its mode, sequence, margins and health.

use super::FlightSoftware;
use crate::fsw::estimation::AttitudeEstimates;
use crate::fsw::measurements::Measurements;
use nalgebra::{Quaternion, Vector3};
use shared::attitude::euler_from_quat;
use shared::mode::Mode;
use shared::rig::{AttitudeSource, Interlock};
use shared::telemetry::{ActuatorCommands, AttitudeEstimate, Health, LoopTiming, MoiEstimate, Telemetry};

fn attitude_of(q: &Quaternion<f64>, omega: &Vector3<f64>) -> AttitudeEstimate {
    let e = euler_from_quat(q);
    AttitudeEstimate { q: [q.w, q.i, q.j, q.k], euler_rad: [e.phi, e.theta, e.psi], omega_rad_s: (*omega).into() }
}

/// One tick's attitudes as telemetry shows them (with Euler angles): both paths and the one
/// the controller flies, worked out once for the MOI estimator and the frame.
#[derive(Debug, Clone, Copy)]
pub(super) struct Attitudes {
    pub dmu: AttitudeEstimate,
    pub mekf: AttitudeEstimate,
    pub solution: AttitudeEstimate,
}

impl Attitudes {
    pub fn of(est: &AttitudeEstimates) -> Attitudes {
        let dmu = attitude_of(&est.dmu.q, &est.dmu.omega);
        let mekf = attitude_of(&est.mekf.q, &est.mekf.omega);
        let solution = match est.solution().source {
            AttitudeSource::Mekf => mekf,
            AttitudeSource::Dmu => dmu,
        };
        Attitudes { dmu, mekf, solution }
    }
}

impl FlightSoftware {
    #[allow(clippy::too_many_arguments)]
    pub(super) fn telemetry(
        &self,
        m: &Measurements,
        att: &Attitudes,
        tilt_rad: f64,
        commands: ActuatorCommands,
        singularity: f64,
        moi: MoiEstimate,
        timing: LoopTiming,
    ) -> Telemetry {
        Telemetry {
            seq: self.seq,
            t_s: m.t_s,
            mode: self.modes.mode(),
            attitude: att.solution,
            attitude_dmu: att.dmu,
            attitude_mekf: att.mekf,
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
                tilt_interlock: self.modes.is_tripped(Interlock::Tilt),
                wheel_overspeed: self.modes.is_tripped(Interlock::WheelOverspeed),
                gimbal_travel: self.modes.is_tripped(Interlock::GimbalTravel),
                low_supply_pressure: self.modes.is_tripped(Interlock::LowSupplyPressure),
                overridden: self.modes.overridden(),
                sun_present: m.sun_angles_rad.is_some(),
                dmu_bad_frames: self.calibration.dmu_counts.bad,
                dmu_stale_frames: self.calibration.dmu_counts.stale,
                dmu_lost_frames: self.calibration.dmu_counts.lost,
                singularity_measure: singularity,
                recovering: self.modes.is_recovering(),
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
            gains: if self.modes.mode() == Mode::Thrusters { self.cfg.thruster_gains } else { self.gains },
            gains_fixed: self.modes.mode() == Mode::Thrusters,
            rig: shared::telemetry::RigHealth::default(),
        }
    }
}
