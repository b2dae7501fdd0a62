//! The actuator commands of each mode, from the attitude error and the torque demand:
//! RW (Eq. 11 → Eq. 14 on four wheels, the null-space bias servo, gimbals slewed to the lock),
//! CMG / VSCMG (the steering laws with null motion and the travel guard), thrusters (PWPM), and
//! a momentum dump on top of any of them (the thrusters hold attitude while the wheels and
//! gimbals go home). The laws themselves are in [`crate::fsw::control`].

use super::FlightSoftware;
use crate::fsw::control::null_space::{null_vector, spin_momentum_matrix};
use crate::fsw::control::stabilizer::{attitude_error, control_torque, wheel_accel_for_torque};
use crate::fsw::control::steering::{
    actuator_axes, cmg_null_motion, cmg_steering, travel_guard, vscmg_null_motion, vscmg_steering,
};
use crate::fsw::measurements::Measurements;
use crate::fsw::momentum::DumpEnd;
use crate::fsw::sequencer::Guidance;
use nalgebra::{Quaternion, Vector3, Vector4};
use shared::mode::Mode;
use shared::rig::{N_THRUSTERS, N_UNITS};
use shared::telemetry::ActuatorCommands;
use shared::units::DEG_TO_RAD;

impl FlightSoftware {
    /// The actuator commands of `mode`, and the CMG singularity measure.
    pub(super) fn control(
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
                if mode == Mode::MoiId
                    && let Some(excite) = self.moi_cycle_torque(t)
                {
                    tau = excite;
                }
                if dump.is_none() {
                    c.wheel_accel_rad_s2 = self.rw_wheel_accel(m, omega, &tau, guidance);
                }
                c.wheel_torque_n_m = self.servo.step(&c.wheel_accel_rad_s2, &m.wheel_speed_rad_s).torque_nm;
            }
            Mode::Cmg | Mode::Vscmg => {
                singularity = self.cluster(mode, m, omega, &tau, guidance, dump.is_some(), &mut c);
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

    /// CMG and VSCMG modes: the torque demand `tau` through the steering law (Fig. 13's gimbal
    /// rates, VSCMG's wheel accelerations too) with null motion towards the operating angle (or the
    /// sequencer's slew target), the travel guard, then the wheel servo. Returns the singularity
    /// measure.
    #[allow(clippy::too_many_arguments)]
    fn cluster(
        &mut self,
        mode: Mode,
        m: &Measurements,
        omega: &Vector3<f64>,
        tau: &Vector3<f64>,
        guidance: &Guidance,
        dumping: bool,
        c: &mut ActuatorCommands,
    ) -> f64 {
        let mut singularity = 0.0;
        c.gimbal_lock = [false; N_UNITS];
        let (a_s, a_t) = actuator_axes(&self.units, &m.gimbal_angle_rad);
        let w = &m.wheel_speed_rad_s;
        let hold: [f64; N_UNITS] =
            std::array::from_fn(|k| self.cfg.wheels.speed_hold_gain_per_s * (self.hold_speed[k] - w[k]));
        if dumping {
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
            let lead = self.cfg.nominal_rig.gimbal_servo_time_constant_s;
            let target = guidance.gimbal_target_rad.unwrap_or(home);
            let pref: [f64; N_UNITS] =
                std::array::from_fn(|k| gain * (target - m.gimbal_angle_rad[k] - lead[k] * m.gimbal_rate_rad_s[k]));
            let rate_max = sc.max_gimbal_rate_rad_s();
            if mode == Mode::Cmg {
                let s = cmg_steering(sc, &demand, &a_t, &self.i_ws, w);
                let n = cmg_null_motion(&a_t, &self.i_ws, w, &pref, null_max);
                c.gimbal_rate_rad_s = std::array::from_fn(|k| (s.gamma_dot[k] + n[k]).clamp(-rate_max, rate_max));
                c.wheel_accel_rad_s2 = hold;
                singularity = s.singularity;
            } else {
                let s = vscmg_steering(sc, &demand, &a_s, &a_t, &self.i_ws, w);
                let (ng, nw) = vscmg_null_motion(sc, &a_s, &a_t, &self.i_ws, w, &pref, &hold, null_max);
                c.gimbal_rate_rad_s = std::array::from_fn(|k| (s.gamma_dot[k] + ng[k]).clamp(-rate_max, rate_max));
                c.wheel_accel_rad_s2 = std::array::from_fn(|k| s.wheel_accel[k] + nw[k]);
                singularity = s.singularity;
            }
        }
        let sc = &self.cfg.control.steering;
        c.gimbal_rate_rad_s = travel_guard(
            &c.gimbal_rate_rad_s,
            &m.gimbal_angle_rad,
            &m.gimbal_rate_rad_s,
            &self.cfg.nominal_rig.gimbal_servo_time_constant_s,
            sc.soft_travel_limit_deg * DEG_TO_RAD,
            self.cfg.modes.slew_gain_per_s,
        );
        c.wheel_torque_n_m = self.servo.step(&c.wheel_accel_rad_s2, &m.wheel_speed_rad_s).torque_nm;
        singularity
    }

    /// RW mode's gimbals: slewed to and locked at the lock angle.
    fn rw_gimbals(&mut self, c: &mut ActuatorCommands, m: &Measurements) {
        let mc = &self.cfg.modes;
        if self.rw_locked {
            return;
        }
        let (target, max) = (mc.rw_lock_angle_deg * DEG_TO_RAD, mc.slew_max_rate_deg_s * DEG_TO_RAD);
        let mut done = true;
        let lead = self.cfg.nominal_rig.gimbal_servo_time_constant_s;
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
        // RW geometry: the lock's (computed once) once locked, as the potentiometers are noisy;
        // measured while slewing.
        let (a_s, n) = if self.rw_locked {
            (self.lock_axes, self.null_lock)
        } else {
            let gamma = m.gimbal_angle_rad;
            let n = null_vector(&spin_momentum_matrix(&self.units, &self.i_ws, &gamma));
            // One sign for every null vector, so a bias keeps its meaning while the gimbals move.
            (actuator_axes(&self.units, &gamma).0, if n.dot(&self.null_lock) < 0.0 { -n } else { n })
        };
        let mut accel = Vector4::from(wheel_accel_for_torque(tau, omega, &a_s, &self.i_ws, &m.wheel_speed_rad_s));
        let (bias, feed_forward) = guidance.bias_rad_s.unwrap_or((self.wheel_bias_rad_s, 0.0));
        self.wheel_bias_rad_s = bias;
        let w = Vector4::from(m.wheel_speed_rad_s);
        accel += n * (feed_forward + self.cfg.wheels.bias_gain_per_s * (bias - n.dot(&w)));
        accel.into()
    }
}
