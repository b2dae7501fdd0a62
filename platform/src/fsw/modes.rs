//! The mode manager: which mode runs, which transitions are allowed, and the interlocks that trip
//! to Safe. A refused transition changes nothing and says why; every transition and trip is an
//! event.

use crate::config::check::positive;
use crate::config::{ConfigError, invalid};
use serde::{Deserialize, Serialize};
use shared::mode::{Event, EventKind, Mode};
use shared::rig::Interlock;
use shared::rig::N_UNITS;
use shared::units::{DEG_TO_RAD, PSI_TO_PA, RPM_TO_RAD_S};

/// `[modes]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModesConfig {
    /// Gimbal angle at which RW mode locks the gimbals [deg].
    pub rw_lock_angle_deg: f64,
    /// The gimbals count as at the lock angle within this [deg] and below this rate [deg/s].
    pub lock_tolerance_deg: f64,
    pub lock_rate_tolerance_deg_s: f64,
    /// Gimbal slew to the lock angle: rate command = gain · error, capped [1/s], [deg/s].
    pub slew_gain_per_s: f64,
    pub slew_max_rate_deg_s: f64,
    /// CMG and VSCMG modes need every wheel at least this fast [rpm].
    pub cmg_min_wheel_rpm: f64,
    pub vscmg_min_wheel_rpm: f64,
    /// Thruster mode needs at least these pressures [psi].
    pub thruster_min_supply_psi: f64,
    pub thruster_min_regulated_psi: f64,
}

/// `[interlocks]`: trip levels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InterlocksConfig {
    /// Tilt from level [deg] (the stops are at 30°).
    pub tilt_trip_deg: f64,
    /// Any wheel faster than this [rpm].
    pub wheel_overspeed_rpm: f64,
    /// Any gimbal beyond this [deg] (travel ±100°).
    pub gimbal_travel_trip_deg: f64,
    /// Supply pressure below this in thruster mode [psi].
    pub low_supply_psi: f64,
    /// `recover`: the tilt interlock is re-armed once the tilt is back below this [deg].
    pub recover_rearm_deg: f64,
    /// `recover`: Safe if the tilt is not back below `recover_rearm_deg` within this [s].
    pub recover_timeout_s: f64,
}

impl ModesConfig {
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(self.rw_lock_angle_deg.is_finite() && self.rw_lock_angle_deg.abs() <= 100.0) {
            return Err(invalid!(
                "modes.rw_lock_angle_deg must be within the ±100° travel, got {}",
                self.rw_lock_angle_deg
            ));
        }
        positive("modes.lock_tolerance_deg", self.lock_tolerance_deg)?;
        positive("modes.lock_rate_tolerance_deg_s", self.lock_rate_tolerance_deg_s)?;
        positive("modes.slew_gain_per_s", self.slew_gain_per_s)?;
        positive("modes.slew_max_rate_deg_s", self.slew_max_rate_deg_s)?;
        positive("modes.cmg_min_wheel_rpm", self.cmg_min_wheel_rpm)?;
        positive("modes.vscmg_min_wheel_rpm", self.vscmg_min_wheel_rpm)?;
        positive("modes.thruster_min_supply_psi", self.thruster_min_supply_psi)?;
        positive("modes.thruster_min_regulated_psi", self.thruster_min_regulated_psi)
    }
}

impl InterlocksConfig {
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("interlocks.tilt_trip_deg", self.tilt_trip_deg)?;
        positive("interlocks.wheel_overspeed_rpm", self.wheel_overspeed_rpm)?;
        positive("interlocks.gimbal_travel_trip_deg", self.gimbal_travel_trip_deg)?;
        positive("interlocks.low_supply_psi", self.low_supply_psi)?;
        positive("interlocks.recover_timeout_s", self.recover_timeout_s)?;
        if !(self.recover_rearm_deg > 0.0 && self.recover_rearm_deg < self.tilt_trip_deg) {
            return Err(invalid!(
                "interlocks.recover_rearm_deg must be above 0 and below tilt_trip_deg ({}°), got {}",
                self.tilt_trip_deg,
                self.recover_rearm_deg
            ));
        }
        Ok(())
    }
}

/// What the mode manager looks at, from the estimators and calibrated sensors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeInputs {
    pub t_s: f64,
    pub tilt_rad: f64,
    /// Estimated yaw (Eq. 6's ψ) [rad]: where `recover` levels the platform to.
    pub yaw_rad: f64,
    pub wheel_speed_rad_s: [f64; N_UNITS],
    pub gamma_rad: [f64; N_UNITS],
    pub gamma_dot_rad_s: [f64; N_UNITS],
    pub supply_pressure_pa: f64,
    pub regulated_pressure_pa: f64,
    /// RW mode has reached the lock angle and engaged the relays.
    pub gimbals_locked: bool,
}

#[derive(Debug, Clone)]
pub struct ModeManager {
    mode: Mode,
    modes: ModesConfig,
    interlocks: InterlocksConfig,
    overridden: [bool; 4],
    /// Which interlock conditions hold now (for telemetry).
    active: [bool; 4],
    /// A `recover` manoeuvre under way: the rig time it started [s]. The tilt interlock is
    /// relaxed while it is.
    recovering_since: Option<f64>,
}

impl ModeManager {
    pub fn new(modes: &ModesConfig, interlocks: &InterlocksConfig) -> ModeManager {
        ModeManager {
            mode: Mode::Idle,
            modes: modes.clone(),
            interlocks: interlocks.clone(),
            overridden: [false; 4],
            active: [false; 4],
            recovering_since: None,
        }
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }
    pub fn config(&self) -> &ModesConfig {
        &self.modes
    }
    pub fn overridden(&self) -> [bool; 4] {
        self.overridden
    }
    /// Whether a `recover` manoeuvre is under way (the tilt interlock relaxed).
    pub fn is_recovering(&self) -> bool {
        self.recovering_since.is_some()
    }

    /// Starts `recover`: RW with the tilt interlock relaxed until the tilt is back below
    /// `recover_rearm_deg`. Refused while another interlock holds (and not overridden), and from
    /// modes other than Idle, Safe and RW (they have their own way back to level).
    pub fn recover(&mut self, x: &ModeInputs) -> Result<Event, String> {
        let from = self.mode;
        if self.recovering_since.is_some() {
            return Err("a recover is already under way".into());
        }
        if !matches!(from, Mode::Idle | Mode::Safe | Mode::Rw) {
            return Err(format!("recover starts from idle, safe or rw mode (now {}): go to rw first", from.name()));
        }
        let rearm = self.interlocks.recover_rearm_deg;
        if x.tilt_rad < rearm * DEG_TO_RAD {
            return Err(format!(
                "nothing to recover: tilt {:.1}° is below {rearm:.1}° (set_mode rw levels it with the interlock armed)",
                x.tilt_rad / DEG_TO_RAD
            ));
        }
        let c = self.conditions(Mode::Rw, x);
        for il in Interlock::ALL {
            if il == Interlock::Tilt {
                continue;
            }
            if let Some(why) = &c[il.index()]
                && !self.overridden[il.index()]
            {
                return Err(format!("recover refused: interlock {il:?} holds ({why})"));
            }
        }
        let tilt_deg = x.tilt_rad / DEG_TO_RAD;
        self.mode = Mode::Rw;
        self.recovering_since = Some(x.t_s);
        Ok(Event {
            t_s: x.t_s,
            kind: EventKind::ModeChange,
            message: format!(
                "recover: mode {} -> rw, levelling from {tilt_deg:.1}° with the tilt interlock relaxed until the tilt is below {:.1}° (at most {:.0} s)",
                from.name(),
                self.interlocks.recover_rearm_deg,
                self.interlocks.recover_timeout_s
            ),
        })
    }

    /// Whether `il`'s condition held at the last check (overridden or not).
    pub fn is_tripped(&self, il: Interlock) -> bool {
        self.active[il.index()]
    }

    /// The interlock conditions that hold at `x` in mode `mode` (whether overridden or not).
    fn conditions(&self, mode: Mode, x: &ModeInputs) -> [Option<String>; 4] {
        let il = &self.interlocks;
        let mut c: [Option<String>; 4] = Default::default();
        if x.tilt_rad >= il.tilt_trip_deg * DEG_TO_RAD {
            c[Interlock::Tilt.index()] = Some(format!(
                "tilt {:.1}° at or beyond the {:.1}° trip level",
                x.tilt_rad / DEG_TO_RAD,
                il.tilt_trip_deg
            ));
        }
        if let Some((k, w)) =
            x.wheel_speed_rad_s.iter().enumerate().find(|(_, w)| w.abs() >= il.wheel_overspeed_rpm * RPM_TO_RAD_S)
        {
            c[Interlock::WheelOverspeed.index()] = Some(format!(
                "wheel {} at {:.0} rpm, over the {:.0} rpm limit",
                k + 1,
                w / RPM_TO_RAD_S,
                il.wheel_overspeed_rpm
            ));
        }
        if let Some((k, g)) =
            x.gamma_rad.iter().enumerate().find(|(_, g)| g.abs() >= il.gimbal_travel_trip_deg * DEG_TO_RAD)
        {
            c[Interlock::GimbalTravel.index()] = Some(format!(
                "gimbal {} at {:.1}°, beyond the {:.1}° travel trip",
                k + 1,
                g / DEG_TO_RAD,
                il.gimbal_travel_trip_deg
            ));
        }
        if mode == Mode::Thrusters && x.supply_pressure_pa < il.low_supply_psi * PSI_TO_PA {
            c[Interlock::LowSupplyPressure.index()] = Some(format!(
                "supply pressure {:.0} psi below the {:.0} psi trip level",
                x.supply_pressure_pa / PSI_TO_PA,
                il.low_supply_psi
            ));
        }
        c
    }

    /// Asks for `to`. On refusal the mode is unchanged and the reason says what to do.
    pub fn request(&mut self, to: Mode, confirm: bool, x: &ModeInputs) -> Result<Event, String> {
        let from = self.mode;
        if to == from {
            return Err(format!("already in {} mode", to.name()));
        }
        if to.is_active() {
            let c = self.conditions(to, x);
            for il in Interlock::ALL {
                if let Some(why) = &c[il.index()]
                    && !self.overridden[il.index()]
                {
                    return Err(format!("{} refused: interlock {:?} holds ({why})", to.name(), il));
                }
            }
        }
        let m = &self.modes;
        let slowest = x.wheel_speed_rad_s.iter().map(|w| w.abs()).fold(f64::INFINITY, f64::min) / RPM_TO_RAD_S;
        match to {
            Mode::Cmg | Mode::Vscmg => {
                let need = if to == Mode::Cmg { m.cmg_min_wheel_rpm } else { m.vscmg_min_wheel_rpm };
                if slowest < need {
                    return Err(format!(
                        "{} mode needs wheel momentum: slowest wheel at {slowest:.0} rpm, needs {need:.0} rpm (spin up with set_wheel_bias in RW mode)",
                        to.name()
                    ));
                }
            }
            Mode::Thrusters => {
                if !confirm {
                    return Err("thruster mode is hazardous: send it again with confirm: true".into());
                }
                let (s, r) = (x.supply_pressure_pa / PSI_TO_PA, x.regulated_pressure_pa / PSI_TO_PA);
                if s < m.thruster_min_supply_psi {
                    return Err(format!(
                        "thruster mode refused: supply pressure {s:.0} psi below {:.0} psi (recharge the tanks)",
                        m.thruster_min_supply_psi
                    ));
                }
                if r < m.thruster_min_regulated_psi {
                    return Err(format!(
                        "thruster mode refused: regulated pressure {r:.0} psi below {:.0} psi (check the regulator)",
                        m.thruster_min_regulated_psi
                    ));
                }
            }
            Mode::MoiId => {
                if from != Mode::Rw || !x.gimbals_locked {
                    return Err(format!(
                        "MOI identification runs from RW mode with the gimbals locked at {}° (now {} mode{})",
                        m.rw_lock_angle_deg,
                        from.name(),
                        if from == Mode::Rw { ", gimbals still slewing" } else { "" }
                    ));
                }
            }
            Mode::Idle | Mode::Safe | Mode::Rw => {}
        }
        self.mode = to;
        // Any other transition ends a recover: the tilt interlock is armed again at once.
        self.recovering_since = None;
        Ok(Event { t_s: x.t_s, kind: EventKind::ModeChange, message: format!("mode {} -> {}", from.name(), to.name()) })
    }

    /// Checks the interlocks; a trip in an active mode goes to Safe and returns the event. A
    /// `recover` ends here: re-armed once level enough, Safe when it takes too long, and
    /// abandoned (re-armed) when the mode is no longer RW.
    pub fn check(&mut self, x: &ModeInputs) -> Option<Event> {
        let c = self.conditions(self.mode, x);
        for il in Interlock::ALL {
            self.active[il.index()] = c[il.index()].is_some();
        }
        if let Some(t0) = self.recovering_since {
            let il = &self.interlocks;
            if self.mode != Mode::Rw {
                self.recovering_since = None;
            } else if x.tilt_rad < il.recover_rearm_deg * DEG_TO_RAD {
                self.recovering_since = None;
                return Some(Event {
                    t_s: x.t_s,
                    kind: EventKind::InterlockOverride,
                    message: format!(
                        "recover done in {:.1} s: tilt {:.1}°, below {:.1}°; the tilt interlock is armed again (rw holds level)",
                        x.t_s - t0,
                        x.tilt_rad / DEG_TO_RAD,
                        il.recover_rearm_deg
                    ),
                });
            } else if x.t_s - t0 > il.recover_timeout_s {
                self.recovering_since = None;
                self.mode = Mode::Safe;
                return Some(Event {
                    t_s: x.t_s,
                    kind: EventKind::InterlockTrip,
                    message: format!(
                        "recover failed: tilt still {:.1}° after {:.0} s (re-arm below {:.1}°); now safe",
                        x.tilt_rad / DEG_TO_RAD,
                        il.recover_timeout_s,
                        il.recover_rearm_deg
                    ),
                });
            }
        }
        if !self.mode.is_active() {
            return None;
        }
        for il in Interlock::ALL {
            if il == Interlock::Tilt && self.recovering_since.is_some() {
                continue;
            }
            if let Some(why) = &c[il.index()]
                && !self.overridden[il.index()]
            {
                let from = self.mode;
                self.mode = Mode::Safe;
                return Some(Event {
                    t_s: x.t_s,
                    kind: EventKind::InterlockTrip,
                    message: format!("interlock {il:?} tripped in {} mode: {why}; now safe", from.name()),
                });
            }
        }
        None
    }

    /// Overrides (disables) or restores an interlock; overriding needs confirmation.
    pub fn set_override(&mut self, il: Interlock, overridden: bool, confirm: bool, t_s: f64) -> Result<Event, String> {
        if overridden && !confirm {
            return Err(format!("overriding the {il:?} interlock is hazardous: send it again with confirm: true"));
        }
        self.overridden[il.index()] = overridden;
        Ok(Event {
            t_s,
            kind: EventKind::InterlockOverride,
            message: format!("interlock {il:?} {}", if overridden { "overridden" } else { "restored" }),
        })
    }

    /// Goes to Safe at once (command or link watchdog).
    pub fn safe(&mut self, t_s: f64, why: &str) -> Event {
        let from = self.mode;
        self.mode = Mode::Safe;
        self.recovering_since = None;
        Event { t_s, kind: EventKind::ModeChange, message: format!("mode {} -> safe: {why}", from.name()) }
    }
}
