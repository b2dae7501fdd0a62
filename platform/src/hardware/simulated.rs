//! The simulated rig: the plant (`model`) and the sensors (`sensors`) behind the [`Hardware`]
//! interface, at the rig's "true" parameters, which the flight software never reads.

use super::{Hardware, HardwareError, RawInputs, RawOutputs, RigDescription, RigKind};
use crate::config::{ConfigError, invalid};
use crate::sim::config::{DriveInterfaceConfig, RigConfig};
use crate::sim::model::commands::Commands;
use crate::sim::model::plant::{Plant, PlantState};
use crate::sim::sensors::Sensors;
use crate::sim::sensors::daq::Dac;
use serde::{Deserialize, Serialize};
use shared::attitude::{Euler321, euler_from_quat, quat_from_euler};
use shared::rig::N_UNITS;
use shared::telemetry::{AttitudeEstimate, TruthFrame};
use shared::units::DEG_TO_RAD;

/// The simulated rig's truth (`assets/iacs.toml` format), as the driver's users name it: a
/// batch experiment picks the simulated rig it flies through the driver, not the plant.
pub type SimulatedRigConfig = RigConfig;

/// Where the simulated rig starts.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialState {
    /// 3-2-1 Euler angles φ, θ, ψ [deg].
    #[serde(default)]
    pub euler_deg: [f64; 3],
    /// Body rates [deg/s].
    #[serde(default)]
    pub omega_deg_s: [f64; 3],
    /// Gimbal angles [deg].
    #[serde(default)]
    pub gimbal_deg: [f64; N_UNITS],
    /// Wheel speeds [rpm].
    #[serde(default)]
    pub wheel_rpm: [f64; N_UNITS],
}

impl InitialState {
    pub fn validate(&self) -> Result<(), ConfigError> {
        let all = self.euler_deg.iter().chain(&self.omega_deg_s).chain(&self.gimbal_deg).chain(&self.wheel_rpm);
        if all.clone().any(|v| !v.is_finite()) {
            return Err(invalid!("initial state: every value must be finite"));
        }
        Ok(())
    }
}

pub struct SimulatedRig {
    /// The rig file it was built from, for its description.
    pub name: String,
    plant: Plant,
    state: PlantState,
    sensors: Sensors,
    dac: Dac,
    quantise: bool,
    interface: DriveInterfaceConfig,
}

impl SimulatedRig {
    /// The rig of `cfg`, starting at `init`; `seed` makes its sensor noise reproducible.
    pub fn new(cfg: &RigConfig, init: &InitialState, seed: u64) -> Result<SimulatedRig, ConfigError> {
        init.validate()?;
        let plant = Plant::new(cfg)?;
        let sensors = Sensors::new(&cfg.sensors, &cfg.daq, cfg.effects, seed)?;
        let mut state = plant.initial_state(
            init.gimbal_deg.map(|g| g * DEG_TO_RAD),
            init.wheel_rpm.map(|w| w * shared::units::RPM_TO_RAD_S),
        );
        let e = init.euler_deg.map(|a| a * DEG_TO_RAD);
        state.body.q = quat_from_euler(&Euler321 { phi: e[0], theta: e[1], psi: e[2] });
        state.body.omega = nalgebra::Vector3::from(init.omega_deg_s.map(|w| w * DEG_TO_RAD));
        Ok(SimulatedRig {
            name: "assets/iacs.toml".into(),
            plant,
            state,
            sensors,
            dac: Dac::new(&cfg.daq),
            quantise: cfg.effects.quantisation,
            interface: cfg.drive_interface.clone(),
        })
    }

    /// Names the rig (the file its configuration came from).
    pub fn named(mut self, name: impl Into<String>) -> SimulatedRig {
        self.name = name.into();
        self
    }

    pub fn state(&self) -> &PlantState {
        &self.state
    }

    pub fn plant(&self) -> &Plant {
        &self.plant
    }
}

impl Hardware for SimulatedRig {
    fn read(&mut self) -> Result<RawInputs, HardwareError> {
        let truth = self.plant.truth(&self.state);
        let r = self.sensors.sample(&truth);
        Ok(RawInputs {
            t_s: r.t_s,
            sun_v: r.sun.map(|s| s.volts),
            sun_present: r.sun_present,
            gyro_v: r.rate_gyro.map(|s| s.volts),
            mag_v: r.magnetometer.map(|s| s.volts),
            gimbal_angle_v: r.gimbal_angle.map(|s| s.volts),
            gimbal_rate_v: r.gimbal_rate.map(|s| s.volts),
            tach_v: r.wheel_speed.map(|s| s.volts),
            supply_pressure_v: r.supply_pressure.volts,
            regulated_pressure_v: r.regulated_pressure.volts,
            dmu_frame: r.dmu_bytes,
        })
    }

    /// Applies the outputs through the DAC and the amplifiers and advances the plant one period.
    fn write(&mut self, out: &RawOutputs) -> Result<(), HardwareError> {
        let i = &self.interface;
        let dac = |v: f64| self.dac.output(v, self.quantise);
        let cmd = Commands {
            wheel_torque_n_m: out.wheel_torque_v.map(|v| dac(v) * i.wheel_torque_n_m_per_v),
            gimbal_rate_rad_s: out.gimbal_rate_v.map(|v| dac(v) * i.gimbal_rate_deg_s_per_v * DEG_TO_RAD),
            gimbal_lock: out.gimbal_lock,
            valves: out.valves,
        };
        self.plant.step(&mut self.state, &cmd);
        Ok(())
    }

    fn truth(&self) -> Option<TruthFrame> {
        let st = &self.state;
        let q = st.body.q;
        let e = euler_from_quat(&q);
        let t = self.plant.truth(st);
        Some(TruthFrame {
            attitude: AttitudeEstimate {
                q: [q.w, q.i, q.j, q.k],
                euler_rad: [e.phi, e.theta, e.psi],
                omega_rad_s: st.body.omega.into(),
            },
            gamma_rad: st.body.gamma,
            gamma_dot_rad_s: st.body.gamma_dot,
            wheel_speed_rad_s: st.body.wheel_speed,
            supply_pressure_pa: t.supply_pressure_pa,
            regulated_pressure_pa: t.regulated_pressure_pa,
            bearing_stop: st.contacts.bearing_stop,
        })
    }

    /// The plant holds no outputs between writes (each write is one step with its outputs), so
    /// there is nothing to switch off; the next write is the next step's.
    fn safe(&mut self) -> Result<(), HardwareError> {
        Ok(())
    }

    fn period_s(&self) -> f64 {
        self.plant.control_period_s()
    }

    fn describe(&self) -> RigDescription {
        RigDescription { kind: RigKind::Sim, name: self.name.clone() }
    }
}
