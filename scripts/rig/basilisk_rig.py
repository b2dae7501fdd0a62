#!/usr/bin/env python3
"""A rig for `platform serve --rig-connect`, written from docs/rig-protocol.md alone, on an
independent simulator's physics: Basilisk's `spacecraft` hub with a `vscmgStateEffector` of four
VSCMGs (PyPI `bsk`, 2.12.1), fixed-step RK4 at the rig's period.

    basilisk_rig.py --listen 127.0.0.1:PORT [--rig assets/iacs.toml] [--flight assets/flight.toml]
                    [--hardware assets/hardware.toml] [--tilt-deg PHI THETA] [--gamma0-deg G]
                    [--seed N] [--no-noise] [--once] [--port-file FILE] [--period-s P]

    then: platform serve --rig-connect 127.0.0.1:PORT [--rig-timing lockstep|real_time]
    or:   python3 scripts/rig/check_rig.py --connect 127.0.0.1:PORT [--faults]

Python 3.11+ with numpy and bsk: scripts/independent-recordings.sh installs both into
.tools/bsk-venv (run this script with .tools/bsk-venv/bin/python). At start it checks Basilisk's
angular momentum against the project's bookkeeping of the locked body (self-check on stderr).

What it models (every number from the rig file, assets/iacs.toml, unless said):
- Hub: [platform] inertia_kg_m2 is B_I, the platform without the cluster; the vscmgStateEffector
  adds each unit's gimbal frame (IG1..3 = gimbal_inertia_stg) and wheel (IW1 = I_ws,
  IW2 = IW3 = I_wt) about s(gamma), t(gamma), g, so the locked body is the project's
  J(gamma) = B_I + sum [I_cs s s^T + I_ct t t^T + I_cg g g^T]. All masses at the pivot (the
  0.1 mm CM offset changes the inertia about the pivot by 1e-6 kg m^2): the translation is free
  and does not matter; the pivot's gravity torque is an external torque.
- Gravity torque (paper Eq. 3): tau = r_cm x (m g k), r_cm = [platform] cm_offset_m, k the
  inertial down axis (inertial Z) in body axes, evaluated at the start of each period and held.
- Air-bearing tilt stop: a one-sided spring-damper ([air_bearing] stop_stiffness/damping) on the
  tilt beyond tilt_limit_deg (the angle between body z and the inertial vertical); truth's
  bearing_stop is true while the tilt is beyond the limit.
- Wheel motors: u_s = DAC volts (clipped to +-[daq] dac_range_v) x [drive_interface]
  wheel_torque_n_m_per_v, clipped to [wheel_drive] max_torque_nm; torque that would drive a
  wheel beyond max_rpm is cut. No friction, dead zone or motor electrics.
- Gimbal rate servos: the command volts x gimbal_rate_deg_s_per_v, saturated at
  [gimbal_servo] max_rate_deg_s, feeds the first-order reference K/(tau s + 1) of Fig. 7
  (integrated exactly over the period); near the travel limit the outward rate is capped at
  limit_approach_gain_per_s x (limit - |gamma|). A gimbal motor torque makes gamma_dot follow that
  reference: u_g = I_cg (r(t+dt) - gamma_dot(t)) / dt - G - d, G the gimbal equation's gyroscopic
  torque (I_cs - I_ct) w_s w_t + I_ws Omega w_t at the period's start, d an estimate of the rest
  (mostly the hub's coupling -I_cg g.w_dot) from the last period's response
  (I_cg (gamma_dot(t) - gamma_dot(t-dt)) / dt - u_g(t-dt) - G(t-dt)). Deadbeat on the rate, the
  slowly varying torques cancelled: the gimbal rate is the first-order response to within what
  those torques change over one period (4e-4 deg/s with 1500 rpm wheels on a turning body). Clipped to [gimbal_servo] max_torque_nm.
  gimbal_lock: the same torque law with a position loop, rate reference -20/s x (gamma - hold),
  hold = the angle where the lock engaged (the relay's brake: clipped at 10x the motor's torque).
- Thrusters: not modelled; every valve stays closed whatever the platform asks (an open valve is
  logged once per session). Pressures are constant: [thrusters] tank_initial_pressure_psi and
  regulated_pressure_psi, read as gauge.
- Sensors: truth + Gaussian noise of Table 1's 1-sigma ([sensors.*] noise_1sigma_*), seeded by
  --seed (--no-noise: none), converted to volts with the platform's own calibration
  ([calibration] of flight.toml, volts = zero_v + scale_v_per_unit x value), clipped to each
  channel's ADC range and quantised to the 12-bit ADC ([daq]). The DMU packet per
  docs/rig-protocol.md, one new packet per sample.

Between platforms the rig keeps its state and its clock stands still (no platform, no time); tick
numbers start at 0 for each platform, inputs.t_s is the rig's own time and goes on.
"""

import argparse
import json
import math
import select
import socket
import sys
import time
import tomllib
from pathlib import Path

sys.dont_write_bytecode = True

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
DEG = math.pi / 180.0
RPM = math.pi / 30.0
PSI_PA = 6894.757293168361  # 1 psi in Pa (0.45359237 kg x 9.80665 m/s^2 / 0.0254^2 m^2)
GAUSS_PER_T = 1.0e4
PROTOCOL = 1
MAX_LINE = 65536
INPUTS = ["t_s", "sun_v", "sun_present", "gyro_v", "mag_v", "gimbal_angle_v", "gimbal_rate_v", "tach_v",
          "supply_pressure_v", "regulated_pressure_v", "dmu_frame"]
OUTPUTS = ["wheel_torque_v", "gimbal_rate_v", "gimbal_lock", "valves"]
TIMINGS = ["lockstep", "real_time"]
LOCK_GAIN_PER_S = 20.0  # chosen: the lock's position loop, 50 ms (10 periods) time constant
LOCK_TORQUE_FACTOR = 10.0  # chosen: the lock's brake holds 10x the gimbal motor's torque


def log(*a):
    print("[basilisk-rig]", *a, file=sys.stderr, flush=True)


# ------------------------------------------------------------------------------------------------
# The rig's numbers


def _vec(x):
    return np.array(x, dtype=float)


class RigFile:
    """What the rig needs from assets/iacs.toml (the rig's truth), assets/flight.toml (the
    platform's calibration, inverted here) and assets/hardware.toml ([remote_rig], if present)."""

    def __init__(self, rig_path, flight_path, hardware_path=None):
        with open(rig_path, "rb") as f:
            c = tomllib.load(f)
        with open(flight_path, "rb") as f:
            fl = tomllib.load(f)
        self.dt = float(c["integrator"]["control_period_s"])
        p = c["platform"]
        self.platform_inertia = _vec(p["inertia_kg_m2"])
        self.mass = float(p["mass_kg"])
        self.gravity = float(p["gravity_m_s2"])
        self.cm_offset = _vec(p["cm_offset_m"])
        ab = c["air_bearing"]
        self.tilt_limit = float(ab["tilt_limit_deg"]) * DEG
        self.stop_k = float(ab["stop_stiffness_n_m_per_rad"])
        self.stop_c = float(ab["stop_damping_n_m_s_per_rad"])
        units = c["vscmg"]
        if len(units) != 4:
            raise SystemExit(f"{rig_path}: the rig has {len(units)} [[vscmg]], the protocol has four units")
        self.g = [_vec(u["gimbal_axis"]) for u in units]
        self.s0 = [_vec(u["spin_axis_at_gamma0"]) for u in units]
        self.t0 = [_vec(u["transverse_axis_at_gamma0"]) for u in units]
        self.i_ws = [float(u["wheel_spin_inertia_kg_m2"]) for u in units]
        self.i_wt = [float(u["wheel_transverse_inertia_kg_m2"]) for u in units]
        self.i_g = [[float(x) for x in u["gimbal_inertia_stg_kg_m2"]] for u in units]
        for k in range(4):
            if abs(np.cross(self.s0[k], self.t0[k]) @ self.g[k] - 1.0) > 1e-9:
                raise SystemExit(f"{rig_path}: unit {k + 1}: (s0, t0, g) is not right-handed orthonormal")
        wd = c["wheel_drive"]
        self.max_wheel_torque = float(wd["max_torque_nm"])
        self.max_wheel_speed = float(wd["max_rpm"]) * RPM
        di = c["drive_interface"]
        self.wheel_nm_per_v = float(di["wheel_torque_n_m_per_v"])
        self.gimbal_deg_s_per_v = float(di["gimbal_rate_deg_s_per_v"])
        daq = c["daq"]
        self.adc_bits = int(daq["adc_bits"])
        self.dac_range = float(daq["dac_range_v"])
        gs = c["gimbal_servo"]
        self.servo_gain = [float(x) for x in gs["gain"]]
        self.servo_tau = [float(x) for x in gs["time_constant_s"]]
        self.servo_max_rate = float(gs["max_rate_deg_s"]) * DEG
        self.travel_limit = float(gs["travel_limit_deg"]) * DEG
        self.limit_gain = float(gs["limit_approach_gain_per_s"])
        self.gimbal_max_torque = float(gs["max_torque_nm"])
        th = c["thrusters"]
        self.supply_psi = float(th["tank_initial_pressure_psi"])
        self.regulated_psi = float(th["regulated_pressure_psi"])
        se = c["sensors"]
        env = se["environment"]
        self.lamp_n = _vec(env["lamp_direction_inertial"])
        self.lamp_n /= np.linalg.norm(self.lamp_n)
        self.field_n = _vec(env["magnetic_field_inertial_t"])
        self.g_sense = float(env.get("gravity_m_s2", self.gravity))
        ss = se["sun_sensor"]
        self.sun_b = _vec(ss["boresight_body"])
        self.sun_b /= np.linalg.norm(self.sun_b)
        self.sun_a1 = _vec(ss["axis1_body"])
        self.sun_a1 /= np.linalg.norm(self.sun_a1)
        # The protocol names a2 but the rig file gives only a1; its comment says "second b x a1".
        self.sun_a2 = np.cross(self.sun_b, self.sun_a1)
        self.sun_fov = float(ss["field_of_view_deg"])
        self.sun_no_light_v = float(ss["no_light_v"])
        self.sun_min_v = float(ss["output_min_v"])
        self.sun_max_v = float(ss["output_max_v"])
        self.sun_adc = float(ss["adc_range_v"])
        self.adc_range = {
            "sun": self.sun_adc,
            "gyro": float(se["rate_gyro"]["adc_range_v"]),
            "mag": float(se["magnetometer"]["adc_range_v"]),
            "pot": float(se["gimbal_potentiometer"]["adc_range_v"]),
            "grate": float(se["gimbal_rate"]["adc_range_v"]),
            "tach": float(se["tachometer"]["adc_range_v"]),
            "supply": float(se["supply_pressure"]["adc_range_v"]),
            "regulated": float(se["regulated_pressure"]["adc_range_v"]),
        }
        # Table 1's 1-sigma levels, in the calibration's units.
        self.noise = {
            "sun": float(ss["noise_1sigma_deg"]),
            "gyro": float(se["rate_gyro"]["noise_1sigma_deg_s"]),
            "mag": float(se["magnetometer"]["noise_1sigma_gauss"]),
            "pot": float(se["gimbal_potentiometer"]["noise_1sigma_deg"]),
            "grate": float(se["gimbal_rate"]["noise_1sigma_deg_s"]),
            "tach": float(se["tachometer"]["noise_1sigma_rpm"]),
            "supply": float(se["supply_pressure"]["noise_1sigma_psi"]),
            "regulated": float(se["regulated_pressure"]["noise_1sigma_psi"]),
            "dmu_acc_g": float(se["dmu"]["accelerometer"]["noise_1sigma_g"]),
            "dmu_rate": float(se["dmu"]["rate_gyro"]["noise_1sigma_deg_s"]),
            "dmu_mag": float(se["dmu"]["magnetometer"]["noise_1sigma_gauss"]),
            "dmu_rp": float(se["dmu"]["attitude"]["roll_pitch_noise_1sigma_deg"]),
            "dmu_hdg": float(se["dmu"]["attitude"]["heading_noise_1sigma_deg"]),
        }
        dmu = se["dmu"]
        self.dmu_loc = _vec(dmu["location_body_m"])
        self.dmu_wire = float(dmu["wire_full_scale_factor"])
        self.dmu_tick_s = float(dmu["timer_tick_us"]) * 1e-6
        self.dmu_temp_c = float(dmu["temperature_c"])
        self.dmu_rate_range = float(dmu["rate_gyro"]["range_deg_s"])
        self.dmu_acc_range = float(dmu["accelerometer"]["range_g"])
        self.dmu_mag_range = float(dmu["magnetometer"]["range_gauss"])
        cal = fl["calibration"]
        self.cal = {k: (float(cal[k]["zero_v"]), float(cal[k]["scale_v_per_unit"]))
                    for k in ["sun_sensor_deg", "rate_gyro_deg_s", "magnetometer_gauss", "gimbal_angle_deg",
                              "gimbal_rate_deg_s", "tachometer_rpm", "supply_pressure_psi", "regulated_pressure_psi"]}
        # Real time: safe outputs when none came for this many periods. The protocol names the
        # platform's own remote_rig.max_repeated_samples ([remote_rig] of assets/hardware.toml);
        # "a few periods" (5) when there is no such file.
        self.max_stale_periods = 5
        if hardware_path and Path(hardware_path).exists():
            with open(hardware_path, "rb") as f:
                rr = tomllib.load(f).get("remote_rig", {})
            if "max_repeated_samples" in rr:
                self.max_stale_periods = int(rr["max_repeated_samples"])

    def axes(self, k, gamma):
        c, s = math.cos(gamma), math.sin(gamma)
        return c * self.s0[k] + s * self.t0[k], -s * self.s0[k] + c * self.t0[k], self.g[k]

    def i_cg(self, k):
        return self.i_g[k][2] + self.i_wt[k]

    def locked_inertia(self, gammas):
        j = self.platform_inertia.copy()
        for k in range(4):
            s, t, g = self.axes(k, gammas[k])
            j += (self.i_g[k][0] + self.i_ws[k]) * np.outer(s, s) + (self.i_g[k][1] + self.i_wt[k]) * np.outer(t, t)
            j += self.i_cg(k) * np.outer(g, g)
        return j


# ------------------------------------------------------------------------------------------------
# Attitude helpers: quaternions scalar first, the Euler parameters of [BN] (inertial -> body).


def mrp_to_quat(sig):
    s2 = float(sig @ sig)
    return np.concatenate(([(1.0 - s2) / (1.0 + s2)], 2.0 * sig / (1.0 + s2)))


def quat_to_mrp(q):
    q = q if q[0] >= 0 else -q
    return q[1:] / (1.0 + q[0])


def quat_to_dcm(q):
    """[BN] from its Euler parameters: v_B = C v_N."""
    b0, b1, b2, b3 = q
    return np.array([
        [b0 * b0 + b1 * b1 - b2 * b2 - b3 * b3, 2 * (b1 * b2 + b0 * b3), 2 * (b1 * b3 - b0 * b2)],
        [2 * (b1 * b2 - b0 * b3), b0 * b0 - b1 * b1 + b2 * b2 - b3 * b3, 2 * (b2 * b3 + b0 * b1)],
        [2 * (b1 * b3 + b0 * b2), 2 * (b2 * b3 - b0 * b1), b0 * b0 - b1 * b1 - b2 * b2 + b3 * b3],
    ])


def euler321(c):
    """(phi, theta, psi) with C = R1(phi) R2(theta) R3(psi)."""
    return (math.atan2(c[1, 2], c[2, 2]), -math.asin(max(-1.0, min(1.0, c[0, 2]))), math.atan2(c[0, 1], c[0, 0]))


def quat_from_euler321(phi, theta, psi):
    cf, sf = math.cos(phi / 2), math.sin(phi / 2)
    ct, st = math.cos(theta / 2), math.sin(theta / 2)
    cp, sp = math.cos(psi / 2), math.sin(psi / 2)
    return np.array([cf * ct * cp + sf * st * sp, sf * ct * cp - cf * st * sp,
                     cf * st * cp + sf * ct * sp, cf * ct * sp - sf * st * cp])


# ------------------------------------------------------------------------------------------------
# Basilisk plant


class Plant:
    WHEEL_MASS_KG = 1.5  # chosen (as the reference scenario): only the total mass sees it
    GIMBAL_MASS_KG = 1.5

    def __init__(self, rig, tilt=(0.0, 0.0), gamma0=0.0):
        from Basilisk.architecture import messaging
        from Basilisk.simulation import extForceTorque, spacecraft, vscmgStateEffector
        from Basilisk.utilities import SimulationBaseClass

        self.rig = rig
        self.dt_ns = int(round(rig.dt * 1e9))
        if abs(self.dt_ns * 1e-9 - rig.dt) > 1e-12:
            raise SystemExit(f"period {rig.dt} s is not a whole number of nanoseconds")
        self.sim = SimulationBaseClass.SimBaseClass()
        proc = self.sim.CreateNewProcess("dynamics")
        proc.addTask(self.sim.CreateNewTask("step", self.dt_ns))
        sc = spacecraft.Spacecraft()
        sc.ModelTag = "iacs-platform"
        sc.hub.mHub = rig.mass - 4 * (self.WHEEL_MASS_KG + self.GIMBAL_MASS_KG)
        sc.hub.r_BcB_B = [[0.0], [0.0], [0.0]]
        sc.hub.IHubPntBc_B = rig.platform_inertia.tolist()
        q0 = quat_from_euler321(tilt[0] * DEG, tilt[1] * DEG, 0.0)
        sc.hub.sigma_BNInit = [[float(v)] for v in quat_to_mrp(q0)]
        sc.hub.omega_BN_BInit = [[0.0], [0.0], [0.0]]
        eff = vscmgStateEffector.VSCMGStateEffector()
        eff.ModelTag = "cluster"
        self._units = []
        for k in range(4):
            u = messaging.VSCMGConfigMsgPayload()
            u.VSCMGModel = 0  # balanced wheels
            u.rGB_B = [[0.0], [0.0], [0.0]]
            u.gsHat0_B = [[float(v)] for v in rig.s0[k]]
            u.gtHat0_B = [[float(v)] for v in rig.t0[k]]
            u.ggHat_B = [[float(v)] for v in rig.g[k]]
            u.rGcG_G = [[0.0], [0.0], [0.0]]
            u.IW1, u.IW2, u.IW3 = rig.i_ws[k], rig.i_wt[k], rig.i_wt[k]
            u.IG1, u.IG2, u.IG3 = rig.i_g[k]
            u.massW, u.massG = self.WHEEL_MASS_KG, self.GIMBAL_MASS_KG
            u.U_s = u.U_d = u.l = u.L = u.d = 0.0
            u.Omega, u.gamma, u.gammaDot = 0.0, float(gamma0), 0.0
            # Limits and friction off: this script applies the rig's own limits.
            u.u_s_max = u.u_g_max = -1.0
            u.u_s_min = u.u_g_min = 0.0
            u.u_s_f = u.u_g_f = 0.0
            u.Omega_max = -1.0
            u.gammaDot_max = -1.0
            u.wheelLinearFrictionRatio = u.gimbalLinearFrictionRatio = -1.0
            eff.AddVSCMG(u)
            self._units.append(u)
        sc.addStateEffector(eff)
        self.ext = extForceTorque.ExtForceTorque()
        self.ext.ModelTag = "bearing"
        sc.addDynamicEffector(self.ext)
        self.cmd = messaging.VSCMGArrayTorqueMsgPayload()
        self.cmd.wheelTorque = [0.0] * 4
        self.cmd.gimbalTorque = [0.0] * 4
        self.cmd_msg = messaging.VSCMGArrayTorqueMsg().write(self.cmd)
        eff.cmdsInMsg.subscribeTo(self.cmd_msg)
        # The effector reads its command before the hub integrates up to the task's time.
        self.sim.AddModelToTask("step", eff, None, 2)
        self.sim.AddModelToTask("step", sc, None, 1)
        self.sc, self.eff = sc, eff
        self.sim.InitializeSimulation()
        dm = sc.dynManager
        self._sigma = dm.getStateObject(sc.hub.nameOfHubSigma)
        self._omega = dm.getStateObject(sc.hub.nameOfHubOmega)
        self._Omega = dm.getStateObject(eff.nameOfVSCMGOmegasState)
        self._gamma = dm.getStateObject(eff.nameOfVSCMGGammasState)
        self._gamma_dot = dm.getStateObject(eff.nameOfVSCMGGammaDotsState)
        self.steps = 0

    def state(self):
        def get(s):
            return np.array(s.getState(), float).ravel()
        sig = get(self._sigma)
        if float(sig @ sig) > 1.0:  # Basilisk switches to the shadow set itself; keep |sigma| <= 1 here too
            sig = -sig / float(sig @ sig)
        return {"q": mrp_to_quat(sig), "omega": get(self._omega), "Omega": get(self._Omega),
                "gamma": get(self._gamma), "gamma_dot": get(self._gamma_dot)}

    def set_state(self, omega=None, Omega=None, gamma=None, gamma_dot=None):
        for obj, v in ((self._omega, omega), (self._Omega, Omega), (self._gamma, gamma), (self._gamma_dot, gamma_dot)):
            if v is not None:
                obj.setState([[float(x)] for x in v])

    @property
    def t(self):
        return self.steps * self.rig.dt

    def step(self, u_s, u_g, torque_ext):
        """Holds wheel torques u_s, gimbal torques u_g [N m] and the external torque [N m, body]
        over one period; RK4 (the spacecraft's default integrator) over exactly that period."""
        self.cmd.wheelTorque = [float(x) for x in u_s]
        self.cmd.gimbalTorque = [float(x) for x in u_g]
        self.cmd_msg.write(self.cmd)
        self.ext.extTorquePntB_B = [[float(v)] for v in torque_ext]
        self.steps += 1
        self.sim.ConfigureStopTime(self.steps * self.dt_ns)
        self.sim.ExecuteSimulation()

    def angular_momentum_n(self):
        return np.array(self.sc.totRotAngMomPntC_N, float).ravel()


# ------------------------------------------------------------------------------------------------
# Actuators: from the boards' output volts to motor torques


def safe_outputs():
    return {"wheel_torque_v": [0.0] * 4, "gimbal_rate_v": [0.0] * 4, "gimbal_lock": [True] * 4,
            "valves": [False] * 8}


class Actuators:
    def __init__(self, rig, gamma_now):
        self.rig = rig
        self.ref = np.zeros(4)  # first-order reference of the gimbal rate [rad/s]
        self.locked = [True] * 4
        self.hold = np.array(gamma_now, float)
        self.dist = np.zeros(4)  # estimate of the rest of each gimbal equation [N m]
        self.last_u_g = np.zeros(4)
        self.last_gyro = np.zeros(4)
        self.last_gamma_dot = None

    def torques(self, out, st):
        """Motor torques over the coming period from outputs `out` at state `st`."""
        rig, dt = self.rig, self.rig.dt
        vmax = rig.dac_range
        u_s = np.zeros(4)
        u_g = np.zeros(4)
        # The gimbal equation's known gyroscopic torque, (I_cs - I_ct) w_s w_t + I_ws Omega w_t, is fed
        # forward; the rest (the hub's coupling, -I_cg g.w_dot, and what changes over a period) is
        # estimated from the last period's response.
        gyro = np.zeros(4)
        for k in range(4):
            s, t, _ = rig.axes(k, st["gamma"][k])
            ws, wt = float(s @ st["omega"]), float(t @ st["omega"])
            i_cs, i_ct = rig.i_g[k][0] + rig.i_ws[k], rig.i_g[k][1] + rig.i_wt[k]
            gyro[k] = (i_cs - i_ct) * ws * wt + rig.i_ws[k] * st["Omega"][k] * wt
        if self.last_gamma_dot is not None:
            for k in range(4):
                self.dist[k] = (rig.i_cg(k) * (st["gamma_dot"][k] - self.last_gamma_dot[k]) / dt - self.last_u_g[k]
                                - self.last_gyro[k])
        self.last_gyro = gyro
        for k in range(4):
            v = min(max(float(out["wheel_torque_v"][k]), -vmax), vmax)
            tq = min(max(v * rig.wheel_nm_per_v, -rig.max_wheel_torque), rig.max_wheel_torque)
            om = st["Omega"][k]
            if abs(om) >= rig.max_wheel_speed and tq * om > 0:
                tq = 0.0  # the amplifier cuts current that would drive beyond max_rpm
            u_s[k] = tq
            gamma, gdot = st["gamma"][k], st["gamma_dot"][k]
            lock = bool(out["gimbal_lock"][k])
            if lock and not self.locked[k]:
                self.hold[k] = gamma  # "true holds the gimbal where it is"
            if not lock and self.locked[k]:
                self.ref[k] = gdot  # bumpless: the servo starts from the rate it has
            self.locked[k] = lock
            if lock:
                target = -LOCK_GAIN_PER_S * (gamma - self.hold[k])
                limit = LOCK_TORQUE_FACTOR * rig.gimbal_max_torque
            else:
                vg = min(max(float(out["gimbal_rate_v"][k]), -vmax), vmax)
                cmd = vg * rig.gimbal_deg_s_per_v * DEG
                cmd = min(max(cmd, -rig.servo_max_rate), rig.servo_max_rate)
                a = math.exp(-dt / rig.servo_tau[k])
                self.ref[k] = a * self.ref[k] + (1.0 - a) * rig.servo_gain[k] * cmd
                target = self.ref[k]
                room = rig.limit_gain * max(0.0, rig.travel_limit - abs(gamma))
                if gamma > 0 and target > room:
                    target = room
                elif gamma < 0 and target < -room:
                    target = -room
                limit = rig.gimbal_max_torque
            u = rig.i_cg(k) * (target - gdot) / dt - gyro[k] - self.dist[k]
            u_g[k] = min(max(u, -limit), limit)
        self.last_u_g = u_g.copy()
        self.last_gamma_dot = np.array(st["gamma_dot"], float)
        return u_s, u_g


def bearing_torque(rig, st):
    """Gravity torque of the CM offset (Eq. 3) and the tilt stop, body axes [N m]; also the tilt."""
    c = quat_to_dcm(st["q"])
    k_b = c[:, 2]  # inertial Z (down) in body axes
    tau = np.cross(rig.cm_offset, rig.mass * rig.gravity * k_b)
    cos_tilt = max(-1.0, min(1.0, float(k_b[2])))
    tilt = math.acos(cos_tilt)
    on_stop = tilt > rig.tilt_limit
    if on_stop:
        axis = np.cross(np.array([0.0, 0.0, 1.0]), k_b)  # the torque that levels the body
        axis /= np.linalg.norm(axis)
        tilt_rate = -float(axis @ st["omega"])
        tq = rig.stop_k * (tilt - rig.tilt_limit) + rig.stop_c * tilt_rate
        tau = tau + max(0.0, tq) * axis
    return tau, tilt, on_stop


# ------------------------------------------------------------------------------------------------
# Sensors: truth -> the boards' input volts


def int16_wrap(c):
    return ((int(c) + 32768) % 65536) - 32768


def int16_sat(c):
    return max(-32767, min(32767, int(c)))


def dmu_frame(words, temp_counts, timer):
    b = bytearray([0xFF])
    for w in words:
        b += (w & 0xFFFF).to_bytes(2, "big")
    b += (temp_counts & 0xFFFF).to_bytes(2, "big")
    b += (timer & 0xFFFF).to_bytes(2, "big")
    b.append(sum(b[1:29]) % 256)
    assert len(b) == 30
    return list(b)


class Sensors:
    def __init__(self, rig, seed, noise=True):
        self.rig = rig
        self.rng = np.random.default_rng(seed)
        self.noise = noise
        self.quantise = noise

    def n(self, key, size=None):
        if not self.noise:
            return 0.0 if size is None else np.zeros(size)
        return self.rng.normal(0.0, self.rig.noise[key], size)

    def volts(self, cal, value, adc):
        zero, scale = self.rig.cal[cal]
        v = zero + scale * np.asarray(value, float)
        v = np.clip(v, -adc, adc)
        if self.quantise:
            lsb = 2.0 * adc / (1 << self.rig.adc_bits)
            v = np.round(v / lsb) * lsb
        return v

    def sample(self, t, st, omega_dot):
        rig = self.rig
        c = quat_to_dcm(st["q"])
        w = st["omega"]
        # Sun sensor: alpha_i = atan2(s.a_i, s.b), s the lamp direction in body axes.
        s = c @ rig.lamp_n
        sb = float(s @ rig.sun_b)
        a1 = math.degrees(math.atan2(float(s @ rig.sun_a1), sb))
        a2 = math.degrees(math.atan2(float(s @ rig.sun_a2), sb))
        present = sb > 0.0 and abs(a1) <= rig.sun_fov and abs(a2) <= rig.sun_fov
        if present:
            ang = np.array([a1, a2]) + self.n("sun", 2)
            sun_v = self.volts("sun_sensor_deg", ang, rig.adc_range["sun"])
            sun_v = np.clip(sun_v, rig.sun_min_v, rig.sun_max_v)
        else:
            sun_v = [rig.sun_no_light_v] * 2  # [sensors.sun_sensor] no_light_v
        gyro_v = self.volts("rate_gyro_deg_s", np.degrees(w) + self.n("gyro", 3), rig.adc_range["gyro"])
        b_gauss = (c @ rig.field_n) * GAUSS_PER_T
        mag_v = self.volts("magnetometer_gauss", b_gauss + self.n("mag", 3), rig.adc_range["mag"])
        pot_v = self.volts("gimbal_angle_deg", np.degrees(st["gamma"]) + self.n("pot", 4), rig.adc_range["pot"])
        grate_v = self.volts("gimbal_rate_deg_s", np.degrees(st["gamma_dot"]) + self.n("grate", 4), rig.adc_range["grate"])
        tach_v = self.volts("tachometer_rpm", st["Omega"] / RPM + self.n("tach", 4), rig.adc_range["tach"])
        sup_v = self.volts("supply_pressure_psi", rig.supply_psi + self.n("supply"), rig.adc_range["supply"])
        reg_v = self.volts("regulated_pressure_psi", rig.regulated_psi + self.n("regulated"), rig.adc_range["regulated"])
        # DMU: angles, body rates, specific force at its location (pivot fixed), field.
        phi, theta, psi = euler321(c)
        ang = np.array([phi, theta, psi]) + np.radians([self.n("dmu_rp"), self.n("dmu_rp"), self.n("dmu_hdg")])
        r = rig.dmu_loc
        f = np.cross(omega_dot, r) + np.cross(w, np.cross(w, r)) - rig.g_sense * c[:, 2]
        f_g = f / rig.g_sense + self.n("dmu_acc_g", 3)
        rate_dps = np.degrees(w) + self.n("dmu_rate", 3)
        mag_g = b_gauss + self.n("dmu_mag", 3)
        words = [int16_wrap(round(a * 32768.0 / math.pi)) for a in ang]
        words += [int16_sat(round(x / (rig.dmu_wire * rig.dmu_rate_range / 32768.0))) for x in rate_dps]
        words += [int16_sat(round(x / (rig.dmu_wire * rig.dmu_acc_range / 32768.0))) for x in f_g]
        words += [int16_sat(round(x / (rig.dmu_wire * rig.dmu_mag_range / 32768.0))) for x in mag_g]
        temp = int(round((rig.dmu_temp_c / 44.44 + 1.375) * 4096.0 / 5.0))
        timer = (65535 - int(round(t / rig.dmu_tick_s))) % 65536
        return {
            "t_s": float(t),
            "sun_v": [float(x) for x in sun_v],
            "sun_present": bool(present),
            "gyro_v": [float(x) for x in gyro_v],
            "mag_v": [float(x) for x in mag_v],
            "gimbal_angle_v": [float(x) for x in pot_v],
            "gimbal_rate_v": [float(x) for x in grate_v],
            "tach_v": [float(x) for x in tach_v],
            "supply_pressure_v": float(sup_v),
            "regulated_pressure_v": float(reg_v),
            "dmu_frame": dmu_frame(words, temp, timer),
        }


def truth(rig, st, on_stop):
    c = quat_to_dcm(st["q"])
    return {
        "attitude": {"q": [float(x) for x in st["q"]], "euler_rad": [float(x) for x in euler321(c)],
                     "omega_rad_s": [float(x) for x in st["omega"]]},
        "gamma_rad": [float(x) for x in st["gamma"]],
        "gamma_dot_rad_s": [float(x) for x in st["gamma_dot"]],
        "wheel_speed_rad_s": [float(x) for x in st["Omega"]],
        "supply_pressure_pa": rig.supply_psi * PSI_PA,
        "regulated_pressure_pa": rig.regulated_psi * PSI_PA,
        "bearing_stop": bool(on_stop),
    }


# ------------------------------------------------------------------------------------------------
# Protocol: messages in, checked field by field


class ProtocolError(Exception):
    pass


def _num(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _reject_constant(name):
    raise ProtocolError(f"not JSON: {name} is not a number")


def _no_duplicates(pairs):
    d = {}
    for k, v in pairs:
        if k in d:
            raise ProtocolError(f"duplicate field {k!r}")
        d[k] = v
    return d


def parse_line(raw):
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ProtocolError(f"not UTF-8: {e}") from None
    try:
        msg = json.loads(text, parse_constant=_reject_constant, object_pairs_hook=_no_duplicates)
    except json.JSONDecodeError as e:
        raise ProtocolError(f"malformed JSON: {e}") from None
    if not isinstance(msg, dict):
        raise ProtocolError("a message must be a JSON object")
    if "type" not in msg:
        raise ProtocolError("message without a \"type\"")
    if not isinstance(msg["type"], str):
        raise ProtocolError("\"type\" must be a string")
    return msg


def check_fields(msg, spec, where):
    """spec: field -> checker(value) returning an error string or None."""
    for k in msg:
        if k not in spec:
            raise ProtocolError(f"{where}: unknown field {k!r}")
    for k, chk in spec.items():
        if k not in msg:
            raise ProtocolError(f"{where}: missing field {k!r}")
        err = chk(msg[k])
        if err:
            raise ProtocolError(f"{where}: field {k!r} {err}")


def is_str(v):
    return None if isinstance(v, str) else "must be a string"


def is_int(v):
    return None if isinstance(v, int) and not isinstance(v, bool) else "must be an integer"


def is_num(v):
    return None if _num(v) else "must be a finite number"


def is_type(name):
    return lambda v: None if v == name else f"must be {name!r}"


def arr(n, elem, what):
    def chk(v):
        if not isinstance(v, list) or len(v) != n:
            return f"must be an array of {n} {what}"
        for x in v:
            if not elem(x):
                return f"must be an array of {n} {what}"
        return None
    return chk


def is_outputs(v):
    if not isinstance(v, dict):
        return "must be an object"
    try:
        check_fields(v, {
            "wheel_torque_v": arr(4, _num, "numbers"),
            "gimbal_rate_v": arr(4, _num, "numbers"),
            "gimbal_lock": arr(4, lambda x: isinstance(x, bool), "booleans"),
            "valves": arr(8, lambda x: isinstance(x, bool), "booleans"),
        }, "outputs.outputs")
    except ProtocolError as e:
        return f"is wrong: {e}"
    return None


SPECS = {
    "hello": {"type": is_type("hello"), "protocol": is_int, "role": is_str, "software": is_str,
              "period_s": is_num, "timing": is_str},
    "start": {"type": is_type("start"), "timing": is_str},
    "outputs": {"type": is_type("outputs"), "tick": is_int, "outputs": is_outputs},
    "safe": {"type": is_type("safe")},
    "goodbye": {"type": is_type("goodbye"), "reason": is_str},
}


def check_message(msg):
    t = msg["type"]
    if t not in SPECS:
        raise ProtocolError(f"unknown message type {t!r}")
    check_fields(msg, SPECS[t], t)
    return msg


# ------------------------------------------------------------------------------------------------
# Connections


class Conn:
    def __init__(self, sock, peer):
        self.sock = sock
        self.peer = peer
        self.buf = bytearray()
        self.eof = False
        sock.setblocking(False)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)

    def fileno(self):
        return self.sock.fileno()

    def send(self, msg):
        self.send_bytes((json.dumps(msg, allow_nan=False, separators=(",", ":")) + "\n").encode("utf-8"))

    def send_bytes(self, data):
        view = memoryview(data)
        deadline = time.monotonic() + 10.0
        while view:
            try:
                n = self.sock.send(view)
                view = view[n:]
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise ConnectionError("send timed out (the platform does not read)")
                select.select([], [self.sock], [], 0.1)

    def pump(self):
        """Reads what is there; returns False at EOF."""
        while True:
            try:
                chunk = self.sock.recv(65536)
            except BlockingIOError:
                return True
            if not chunk:
                self.eof = True
                return False
            self.buf += chunk
            if len(chunk) < 65536:
                return True

    def next_line(self):
        """A complete line (without its newline), or None; ProtocolError if the line is too long."""
        i = self.buf.find(b"\n")
        if i < 0:
            if len(self.buf) > MAX_LINE:
                raise ProtocolError(f"line longer than {MAX_LINE} bytes")
            return None
        if i > MAX_LINE:
            raise ProtocolError(f"line longer than {MAX_LINE} bytes ({i} bytes)")
        line = bytes(self.buf[:i])
        del self.buf[:i + 1]
        return line


class Closer:
    """Says goodbye and closes without losing the goodbye: half-close, then read what the peer
    still sends until it closes too (or a second has passed), so that unread input does not turn
    the close into a reset that would discard the goodbye in flight."""

    def __init__(self):
        self.closing = []  # (sock, deadline)

    def close(self, sock, goodbye=None):
        try:
            sock.setblocking(False)
            if goodbye is not None:
                data = (json.dumps({"type": "goodbye", "reason": goodbye}) + "\n").encode("utf-8")
                try:
                    sock.send(data)
                except OSError:
                    pass
            sock.shutdown(socket.SHUT_WR)
            self.closing.append((sock, time.monotonic() + 1.0))
        except OSError:
            sock.close()

    def fds(self):
        return [s for s, _ in self.closing]

    def service(self, readable=()):
        keep = []
        now = time.monotonic()
        for s, dl in self.closing:
            done = now > dl
            if s in readable and not done:
                try:
                    done = not s.recv(65536)
                except BlockingIOError:
                    pass
                except OSError:
                    done = True
            if done:
                s.close()
            else:
                keep.append((s, dl))
        self.closing = keep


# ------------------------------------------------------------------------------------------------
# The rig


class Rig:
    def __init__(self, args):
        self.args = args
        self.rig = RigFile(args.rig, args.flight, args.hardware)
        if args.period_s is not None:  # for testing the platform's refusal only
            self.rig.dt = args.period_s
        self.plant = Plant(self.rig, tilt=args.tilt_deg, gamma0=args.gamma0_deg * DEG)
        self.sensors = Sensors(self.rig, args.seed, noise=not args.no_noise)
        st = self.plant.state()
        self.act = Actuators(self.rig, st["gamma"])
        self.outputs = safe_outputs()
        self.last_omega = st["omega"].copy()
        self.omega_dot = np.zeros(3)
        self.on_stop = False
        self.closer = Closer()
        self.self_check()

    def self_check(self):
        """Basilisk's total angular momentum against the project's bookkeeping,
        H = J(gamma) w + sum [I_cg gamma_dot g + I_ws Omega s], on a scratch plant: says the hub
        plus the effector make the rig file's locked body."""
        p = Plant(self.rig)
        w = np.array([0.02, -0.015, 0.03])
        om = np.array([150.0, -120.0, 90.0, -60.0])
        ga = np.array([0.3, -0.2, 1.2, 0.05])
        gd = np.array([0.01, -0.02, 0.015, 0.0])
        p.set_state(omega=w, Omega=om, gamma=ga, gamma_dot=gd)
        p.step(np.zeros(4), np.zeros(4), np.zeros(3))
        st = p.state()
        h_b = self.rig.locked_inertia(st["gamma"]) @ st["omega"]
        for k in range(4):
            s, _, g = self.rig.axes(k, st["gamma"][k])
            h_b += self.rig.i_cg(k) * st["gamma_dot"][k] * g + self.rig.i_ws[k] * st["Omega"][k] * s
        h_n = quat_to_dcm(st["q"]).T @ h_b
        err = np.abs(h_n - p.angular_momentum_n()).max() / np.linalg.norm(h_n)
        log(f"self-check: Basilisk's angular momentum and J(gamma) w + sum(I_cg gamma_dot g + I_ws Omega s) "
            f"agree to {err:.1e} (relative)")
        if err > 1e-6:
            raise SystemExit("self-check failed: the hub and effector inertias do not make the rig's body")

    # -- physics --------------------------------------------------------------------------------

    def step(self):
        st = self.plant.state()
        u_s, u_g = self.act.torques(self.outputs, st)
        tau, _, _ = bearing_torque(self.rig, st)
        self.plant.step(u_s, u_g, tau)
        st = self.plant.state()
        self.omega_dot = (st["omega"] - self.last_omega) / self.rig.dt
        self.last_omega = st["omega"].copy()

    def sample(self, tick):
        st = self.plant.state()
        _, tilt, on_stop = bearing_torque(self.rig, st)
        if on_stop and not self.on_stop:
            log(f"bearing on its tilt stop ({math.degrees(tilt):.1f} deg)")
        self.on_stop = on_stop
        return {"type": "sample", "tick": tick, "inputs": self.sensors.sample(self.plant.t, st, self.omega_dot),
                "truth": truth(self.rig, st, on_stop)}

    def go_safe(self, why):
        if self.outputs != safe_outputs():
            log(f"outputs safe ({why})")
        self.outputs = safe_outputs()

    def apply(self, outs):
        if any(outs["valves"]) and not self.valve_warned:
            log("valves asked open: thrusters are not modelled, every valve stays closed")
            self.valve_warned = True
        self.outputs = {"wheel_torque_v": list(outs["wheel_torque_v"]), "gimbal_rate_v": list(outs["gimbal_rate_v"]),
                        "gimbal_lock": list(outs["gimbal_lock"]), "valves": [False] * 8}

    # -- serving --------------------------------------------------------------------------------

    def hello(self):
        return {"type": "hello", "protocol": PROTOCOL, "role": "rig", "name": "basilisk-vscmg", "kind": "sim",
                "period_s": self.rig.dt, "timing": TIMINGS, "inputs": INPUTS, "outputs": OUTPUTS,
                "dmu_frame_bytes": 30, "truth": True}

    def serve(self, host, port):
        lsock = socket.create_server((host, port), reuse_port=False)
        lsock.setblocking(False)
        log(f"listening on {host}:{lsock.getsockname()[1]} (period {self.rig.dt} s, "
            f"noise {'off' if self.args.no_noise else 'Table 1, seed %d' % self.args.seed}, "
            f"real time: safe after {self.rig.max_stale_periods} periods without outputs)")
        if self.args.port_file:
            Path(self.args.port_file).write_text(f"{lsock.getsockname()[1]}\n")
        while True:
            r, _, _ = select.select([lsock] + self.closer.fds(), [], [], 0.2)
            self.closer.service(r)
            if lsock not in r:
                continue
            try:
                sock, peer = lsock.accept()
            except BlockingIOError:
                continue
            log(f"platform connected from {peer[0]}:{peer[1]}")
            reason = self.session(Conn(sock, peer), lsock)
            log(f"platform gone: {reason}")
            self.go_safe("platform gone")
            if self.args.once:
                deadline = time.monotonic() + 1.5
                while self.closer.closing and time.monotonic() < deadline:
                    r, _, _ = select.select(self.closer.fds(), [], [], 0.1)
                    self.closer.service(r)
                return

    def session(self, conn, lsock):
        """Flies one platform; returns why it ended. The rig is safe from hello to start."""
        self.go_safe("new platform")
        self.valve_warned = False
        phase = "hello"  # -> "start" -> "flying"
        timing = None
        platform_period = None
        tick = 0
        newest = None  # real time: (tick, outputs)
        since_outputs = 0
        next_deadline = None
        try:
            while True:
                # Complete lines first (several may have come in one read).
                line = conn.next_line()
                if line is not None:
                    msg = check_message(parse_line(line))
                    t = msg["type"]
                    if t == "goodbye":
                        self.closer.close(conn.sock)
                        return f"goodbye from the platform: {msg['reason']}"
                    if phase == "hello":
                        if t != "hello":
                            raise ProtocolError(f"expected hello first, got {t}")
                        if msg["protocol"] != PROTOCOL:
                            self.closer.close(conn.sock, f"protocol mismatch: the rig speaks protocol {PROTOCOL}, "
                                                         f"the platform {msg['protocol']}")
                            return "refused: protocol mismatch"
                        if msg["role"] != "platform":
                            raise ProtocolError(f"hello: role must be 'platform', not {msg['role']!r}")
                        if msg["timing"] not in TIMINGS:
                            self.closer.close(conn.sock, f"timing mismatch: the rig offers {', '.join(TIMINGS)}, "
                                                         f"the platform asks {msg['timing']!r}")
                            return "refused: timing"
                        platform_period = msg["period_s"]
                        log(f"hello from {msg['software']!r}: {msg['timing']}, period {platform_period} s")
                        conn.send(self.hello())
                        # Sample 0 made now (nothing moves before start), so that it leaves the
                        # moment start comes: in real time the platform's first tick is not far.
                        first = (json.dumps(self.sample(0), allow_nan=False, separators=(",", ":")) + "\n").encode()
                        phase = "start"
                    elif t == "hello":
                        raise ProtocolError("a second hello")
                    elif t == "safe":
                        self.go_safe("safe from the platform")
                        newest = None
                    elif phase == "start":
                        if t != "start":
                            raise ProtocolError(f"expected start (or safe, goodbye), got {t}")
                        if msg["timing"] not in TIMINGS:
                            raise ProtocolError(f"start: timing {msg['timing']!r} is not one the rig offered")
                        if abs(platform_period - self.rig.dt) > 1e-9:
                            self.closer.close(conn.sock, f"period mismatch: the rig runs at {self.rig.dt} s, "
                                                         f"the platform at {platform_period} s")
                            return "refused: period mismatch"
                        timing = msg["timing"]
                        phase = "flying"
                        log(f"start: {timing}")
                        conn.send_bytes(first)
                        next_deadline = time.monotonic() + self.rig.dt
                    elif t == "start":
                        raise ProtocolError("a second start")
                    else:  # outputs while flying
                        k = msg["tick"]
                        if timing == "lockstep":
                            if k != tick:
                                raise ProtocolError(f"outputs for tick {k}, the rig waits for tick {tick}")
                            self.apply(msg["outputs"])
                            self.step()
                            tick += 1
                            conn.send(self.sample(tick))
                        else:
                            if k > tick or k < 0:
                                raise ProtocolError(f"outputs for tick {k}: the rig has sent up to tick {tick}")
                            if newest is None or k >= newest[0]:
                                newest = (k, msg["outputs"])
                                self.apply(msg["outputs"])
                                since_outputs = 0
                    continue
                if conn.eof:
                    conn.sock.close()
                    return "EOF (the connection closed)"
                # Wait for input, a second platform, or (real time) the next tick.
                timeout = None
                if phase == "flying" and timing == "real_time":
                    timeout = max(0.0, next_deadline - time.monotonic())
                r, _, _ = select.select([conn, lsock] + self.closer.fds(), [], [], timeout if timeout is not None else 1.0)
                self.closer.service(r)
                if conn in r:
                    conn.pump()
                elif lsock in r:
                    # (after what this platform sent: a goodbye just before the next platform
                    # connects ends this session first, and the next one is accepted, not busy)
                    try:
                        s2, p2 = lsock.accept()
                        log(f"second platform from {p2[0]}:{p2[1]}: busy")
                        self.closer.close(s2, f"busy: the rig flies another platform ({conn.peer[0]}:{conn.peer[1]})")
                    except BlockingIOError:
                        pass
                if phase == "flying" and timing == "real_time" and time.monotonic() >= next_deadline:
                    since_outputs += 1
                    if since_outputs > self.rig.max_stale_periods and self.outputs != safe_outputs():
                        self.go_safe(f"no outputs for {since_outputs - 1} periods")
                    self.step()
                    tick += 1
                    conn.send(self.sample(tick))
                    next_deadline += self.rig.dt
                    late = time.monotonic() - next_deadline
                    if late > 10 * self.rig.dt:
                        log(f"real time: the rig fell {late * 1e3:.0f} ms behind its clock; clock re-set")
                        next_deadline = time.monotonic() + self.rig.dt
        except ProtocolError as e:
            self.closer.close(conn.sock, f"protocol error: {e}")
            return f"protocol error: {e}"
        except (ConnectionError, OSError) as e:
            conn.sock.close()
            return f"connection error: {e}"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--listen", required=True, metavar="HOST:PORT", help="address to listen on (port 0: any free port)")
    ap.add_argument("--rig", default=str(REPO / "assets" / "iacs.toml"), help="the rig file (default assets/iacs.toml)")
    ap.add_argument("--flight", default=str(REPO / "assets" / "flight.toml"),
                    help="the platform's configuration, for [calibration] (default assets/flight.toml)")
    ap.add_argument("--hardware", default=str(REPO / "assets" / "hardware.toml"),
                    help="the platform's hardware file, for [remote_rig] max_repeated_samples (default assets/hardware.toml)")
    ap.add_argument("--tilt-deg", nargs=2, type=float, default=[0.0, 0.0], metavar=("PHI", "THETA"),
                    help="initial roll and pitch [deg] (3-2-1, zero heading)")
    ap.add_argument("--gamma0-deg", type=float, default=0.0, help="initial gimbal angle of every unit [deg]")
    ap.add_argument("--seed", type=int, default=1, help="sensor-noise seed")
    ap.add_argument("--no-noise", action="store_true", help="no sensor noise and no ADC quantisation")
    ap.add_argument("--once", action="store_true", help="exit after the first platform leaves")
    ap.add_argument("--period-s", type=float, help="announce and run at another period (to test a refusal)")
    ap.add_argument("--port-file", help="write the port listened on to this file (with --listen HOST:0)")
    a = ap.parse_args()
    host, _, port = a.listen.rpartition(":")
    if not host or not port.isdigit():
        ap.error("--listen wants HOST:PORT")
    rig = Rig(a)
    try:
        rig.serve(host, int(port))
    except KeyboardInterrupt:
        log("interrupted")


if __name__ == "__main__":
    main()
