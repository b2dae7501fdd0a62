#!/usr/bin/env python3
"""A tiny stand-in platform for testing a rig that speaks docs/rig-protocol.md. Python 3.11+
standard library only.

    check_rig.py --connect 127.0.0.1:PORT [--ticks 200] [--torque-ticks 400] [--volts 5]
                 [--timing lockstep|real_time] [--faults] [--rig assets/iacs.toml]

Flight: the handshake, `safe`, `start`, then --ticks lockstep ticks with safe outputs and
--torque-ticks with wheel_torque_v = --volts on unit 1 (gimbals locked). It checks that the ticks
are consecutive and t_s steps by the period, every DMU packet (header, checksum, a timer that
counts down by one period's worth of 0.79 us ticks), the analogue inputs against the truth through
the platform's calibration (assets/flight.toml), and that the body rate grows about the axis the
rig file's geometry says: M^-1 (-s1 u + r_cm x m g z), M = J(gamma) - sum I_ws s s^T, with the CM
offset's gravity torque on the level platform. Exit status 0 when every check passed.

--faults: against a rig that stays up (no --once), the fault cases: a malformed line, an unknown
type, unknown / missing / mistyped fields, an oversized line, another protocol, outputs before
start, a wrong tick, a second platform while one flies, EOF mid-run, a platform that goes silent
in real time, a goodbye; after each the rig must accept the next platform.
"""

import argparse
import json
import math
import socket
import sys
import time
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
DEG = math.pi / 180.0
RPM = math.pi / 30.0
NEEDED_INPUTS = ["t_s", "sun_v", "sun_present", "gyro_v", "mag_v", "gimbal_angle_v", "gimbal_rate_v", "tach_v",
                 "supply_pressure_v", "regulated_pressure_v", "dmu_frame"]
NEEDED_OUTPUTS = ["wheel_torque_v", "gimbal_rate_v", "gimbal_lock", "valves"]

FAILS = []


def check(ok, what):
    print(f"  {'ok  ' if ok else 'FAIL'} {what}")
    if not ok:
        FAILS.append(what)
    return ok


class Link:
    def __init__(self, addr, timeout=10.0):
        host, _, port = addr.rpartition(":")
        self.sock = socket.create_connection((host, int(port)), timeout=timeout)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.f = self.sock.makefile("rb")

    def send(self, msg):
        self.sock.sendall((json.dumps(msg) + "\n").encode())

    def send_raw(self, data):
        self.sock.sendall(data)

    def recv(self):
        """The next message, or None at EOF."""
        line = self.f.readline(1 << 20)
        if not line:
            return None
        return json.loads(line)

    def expect_goodbye(self, what, contains=None):
        """The next message should be a goodbye, then EOF."""
        try:
            m = self.recv()
            while m is not None and m.get("type") == "sample":  # real time: samples may be in flight
                m = self.recv()
        except (ConnectionError, socket.timeout) as e:
            return check(False, f"{what}: goodbye expected, got {e!r}")
        ok = m is not None and m.get("type") == "goodbye" and (contains is None or contains in m.get("reason", ""))
        check(ok, f"{what}: goodbye {m.get('reason') if m else None!r}")
        try:
            rest = self.recv()
        except (ConnectionError, socket.timeout) as e:
            rest = e
        check(rest is None, f"{what}: then the rig closes")
        return ok

    def close(self):
        try:
            self.sock.close()
        except OSError:
            pass


def hello(timing="lockstep", period=0.005, protocol=1):
    return {"type": "hello", "protocol": protocol, "role": "platform", "software": "check_rig.py",
            "period_s": period, "timing": timing}


def outputs(tick, wheel=(0.0, 0.0, 0.0, 0.0), rate=(0.0, 0.0, 0.0, 0.0), lock=(True, True, True, True)):
    return {"type": "outputs", "tick": tick, "outputs": {"wheel_torque_v": list(wheel), "gimbal_rate_v": list(rate),
                                                        "gimbal_lock": list(lock), "valves": [False] * 8}}


def handshake(addr, timing="lockstep", quiet=True):
    link = Link(addr)
    link.send(hello(timing))
    h = link.recv()
    if h is None or h.get("type") != "hello":
        raise SystemExit(f"rig answered {h!r} to hello")
    link.send({"type": "safe"})
    link.send({"type": "start", "timing": timing})
    s0 = link.recv()
    if s0 is None or s0.get("type") != "sample" or s0.get("tick") != 0:
        raise SystemExit(f"rig answered {s0!r} to start")
    return link, h, s0


# ------------------------------------------------------------------------------------------------
# The rig's geometry, the platform's calibration: the expectations


class Book:
    def __init__(self, rig_path, flight_path):
        with open(rig_path, "rb") as f:
            c = tomllib.load(f)
        with open(flight_path, "rb") as f:
            self.cal = tomllib.load(f)["calibration"]
        self.c = c
        self.dt = c["integrator"]["control_period_s"]
        self.units = c["vscmg"]
        self.bi = c["platform"]["inertia_kg_m2"]
        self.dmu = c["sensors"]["dmu"]
        self.nm_per_v = c["drive_interface"]["wheel_torque_n_m_per_v"]
        p = c["platform"]
        r, mg = p["cm_offset_m"], p["mass_kg"] * p["gravity_m_s2"]
        # The CM offset's gravity torque on the level platform, r x (m g z): the small-tilt part.
        self.gravity_torque_level = [r[1] * mg, -r[0] * mg, 0.0]

    def value(self, key, volts):
        z, s = self.cal[key]["zero_v"], self.cal[key]["scale_v_per_unit"]
        return (volts - z) / s

    def axes(self, k, gamma):
        u = self.units[k]
        cg, sg = math.cos(gamma), math.sin(gamma)
        s = [cg * a + sg * b for a, b in zip(u["spin_axis_at_gamma0"], u["transverse_axis_at_gamma0"])]
        t = [-sg * a + cg * b for a, b in zip(u["spin_axis_at_gamma0"], u["transverse_axis_at_gamma0"])]
        return s, t, u["gimbal_axis"]

    def reduced_inertia(self, gammas):
        """M = J(gamma) - sum I_ws s s^T: the body's inertia with the wheels free to spin."""
        m = [row[:] for row in self.bi]
        for k, u in enumerate(self.units):
            s, t, g = self.axes(k, gammas[k])
            igs, igt, igg = u["gimbal_inertia_stg_kg_m2"]
            iwt = u["wheel_transverse_inertia_kg_m2"]
            for i in range(3):
                for j in range(3):
                    m[i][j] += igs * s[i] * s[j] + (igt + iwt) * t[i] * t[j] + (igg + iwt) * g[i] * g[j]
        return m


def solve3(a, b):
    """a x = b for 3x3 a (Cramer)."""
    def det(m):
        return (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))
    d = det(a)
    out = []
    for c in range(3):
        m = [row[:] for row in a]
        for r in range(3):
            m[r][c] = b[r]
        out.append(det(m) / d)
    return out


def norm(v):
    return math.sqrt(sum(x * x for x in v))


def s16(hi, lo):
    w = (hi << 8) | lo
    return w - 65536 if w >= 32768 else w


def decode_dmu(frame, book):
    wire = book.dmu["wire_full_scale_factor"]
    words = [s16(frame[1 + 2 * i], frame[2 + 2 * i]) for i in range(12)]
    ang = [w * math.pi / 32768.0 for w in words[0:3]]
    rate = [w * wire * book.dmu["rate_gyro"]["range_deg_s"] / 32768.0 for w in words[3:6]]
    acc = [w * wire * book.dmu["accelerometer"]["range_g"] / 32768.0 for w in words[6:9]]
    mag = [w * wire * book.dmu["magnetometer"]["range_gauss"] / 32768.0 for w in words[9:12]]
    temp = ((frame[25] << 8 | frame[26]) * 5 / 4096 - 1.375) * 44.44
    timer = frame[27] << 8 | frame[28]
    return {"angles_rad": ang, "rates_deg_s": rate, "f_g": acc, "mag_gauss": mag, "temp_c": temp, "timer": timer}


# ------------------------------------------------------------------------------------------------


def flight(a, book):
    print(f"flight: {a.ticks} safe ticks, then {a.torque_ticks} ticks of {a.volts} V on wheel 1 ({a.timing})")
    link, h, s0 = handshake(a.connect, a.timing)
    print(f"  rig hello: {json.dumps(h)}")
    check(h.get("protocol") == 1 and abs(h.get("period_s", 0) - book.dt) < 1e-9, "rig hello: protocol 1, same period")
    check(all(x in h.get("inputs", []) for x in NEEDED_INPUTS) and all(x in h.get("outputs", []) for x in NEEDED_OUTPUTS)
          and h.get("dmu_frame_bytes") == 30 and a.timing in h.get("timing", []), "rig hello: inventory, DMU 30 bytes, timing")
    samples = [s0]
    tick = 0
    n = a.ticks + a.torque_ticks
    t_start = time.monotonic()
    while tick < n:
        wheel = (a.volts, 0.0, 0.0, 0.0) if tick >= a.ticks else (0.0, 0.0, 0.0, 0.0)
        link.send(outputs(samples[-1]["tick"], wheel=wheel))
        m = link.recv()
        if m is None or m.get("type") != "sample":
            check(False, f"sample expected after outputs {tick}, got {m!r}")
            return
        samples.append(m)
        tick = m["tick"]
    wall = time.monotonic() - t_start
    link.send({"type": "safe"})
    link.send({"type": "goodbye", "reason": "check_rig.py done"})
    link.close()
    print(f"  {len(samples)} samples in {wall:.2f} s ({len(samples) / wall:.0f} samples/s)")

    ticks = [s["tick"] for s in samples]
    check(ticks == list(range(len(samples))), f"ticks consecutive 0..{ticks[-1]}")
    ts = [s["inputs"]["t_s"] for s in samples]
    dts = [b - x for x, b in zip(ts, ts[1:])]
    check(max(abs(d - book.dt) for d in dts) < 1e-9, f"t_s steps by {book.dt} s (t_s {ts[0]:.3f} .. {ts[-1]:.3f})")
    bad_sum = bad_hdr = 0
    timer_steps = set()
    for s in samples:
        fr = s["inputs"]["dmu_frame"]
        if len(fr) != 30 or fr[0] != 0xFF:
            bad_hdr += 1
        if sum(fr[1:29]) % 256 != fr[29]:
            bad_sum += 1
    for x, y in zip(samples, samples[1:]):
        tx, ty = decode_dmu(x["inputs"]["dmu_frame"], book)["timer"], decode_dmu(y["inputs"]["dmu_frame"], book)["timer"]
        timer_steps.add((tx - ty) % 65536)
    want = book.dt / (book.dmu["timer_tick_us"] * 1e-6)
    check(bad_hdr == 0, f"DMU packets: 30 bytes, header 0xFF ({len(samples)} packets)")
    check(bad_sum == 0, "DMU packets: checksum = sum of bytes 1..28 mod 256")
    check(all(abs(d - want) <= 1 for d in timer_steps),
          f"DMU timer counts down by {sorted(timer_steps)} per sample (one period: {want:.1f} ticks of 0.79 us)")
    d0 = decode_dmu(samples[0]["inputs"]["dmu_frame"], book)
    print(f"  DMU at tick 0: angles {[round(x / DEG, 3) for x in d0['angles_rad']]} deg, rates "
          f"{[round(x, 3) for x in d0['rates_deg_s']]} deg/s, f {[round(x, 4) for x in d0['f_g']]} g, "
          f"B {[round(x, 4) for x in d0['mag_gauss']]} gauss, {d0['temp_c']:.2f} degC, timer {d0['timer']}")
    check(abs(d0["f_g"][2] + 1.0) < 0.01, "DMU: a level unit at rest reads f_z = -1 g")

    # Analogue inputs against the truth, through the platform's calibration.
    last = samples[-1]
    tr, inp = last["truth"], last["inputs"]
    w = tr["attitude"]["omega_rad_s"]
    gyro = [book.value("rate_gyro_deg_s", v) * DEG for v in inp["gyro_v"]]
    tach = [book.value("tachometer_rpm", v) * RPM for v in inp["tach_v"]]
    pot = [book.value("gimbal_angle_deg", v) * DEG for v in inp["gimbal_angle_v"]]
    sup = book.value("supply_pressure_psi", inp["supply_pressure_v"])
    reg = book.value("regulated_pressure_psi", inp["regulated_pressure_v"])
    sun = [book.value("sun_sensor_deg", v) for v in inp["sun_v"]]
    dl = decode_dmu(inp["dmu_frame"], book)
    print(f"  last sample (tick {last['tick']}, t {inp['t_s']:.3f} s):")
    print(f"    truth omega {[f'{x:+.5f}' for x in w]} rad/s; gyro_v -> {[f'{x:+.5f}' for x in gyro]} rad/s; "
          f"DMU -> {[f'{x * DEG:+.5f}' for x in dl['rates_deg_s']]} rad/s")
    print(f"    truth wheel speeds {[round(x, 3) for x in tr['wheel_speed_rad_s']]} rad/s; tach_v -> "
          f"{[round(x, 2) for x in tach]} rad/s")
    print(f"    truth gamma {[round(x, 5) for x in tr['gamma_rad']]} rad; pots -> {[round(x, 4) for x in pot]} rad")
    print(f"    truth euler {[round(x / DEG, 4) for x in tr['attitude']['euler_rad']]} deg; DMU angles "
          f"{[round(x / DEG, 3) for x in dl['angles_rad']]} deg; q {[round(x, 6) for x in tr['attitude']['q']]}")
    print(f"    sun {[round(x, 3) for x in sun]} deg present={inp['sun_present']}; pressures {sup:.1f} / {reg:.1f} psi "
          f"(truth {tr['supply_pressure_pa']:.0f} / {tr['regulated_pressure_pa']:.0f} Pa); bearing_stop {tr['bearing_stop']}")
    tol = max(0.2 * norm(w), 0.003)
    check(max(abs(x - y) for x, y in zip(gyro, w)) < tol, "gyro_v through the calibration matches the truth")
    check(max(abs(x - y) for x, y in zip(tach, tr["wheel_speed_rad_s"])) < 33 * RPM * 5 + 1.0,
          "tach_v through the calibration matches the truth (Table 1 noise 33 rpm)")
    check(abs(sup - 2000) < 10 and abs(reg - 100) < 5, "pressures 2000 / 100 psi")
    # The rate should grow about -M^-1 s1 (the wheel's reaction on the body), from rest.
    if a.torque_ticks > 0 and a.volts != 0.0:
        w_before = samples[a.ticks]["truth"]["attitude"]["omega_rad_s"]
        dw = [x - y for x, y in zip(w, w_before)]
        gam = samples[a.ticks]["truth"]["gamma_rad"]
        s1 = book.axes(0, gam[0])[0]
        u = a.volts * book.nm_per_v
        tg = book.gravity_torque_level
        exp = solve3(book.reduced_inertia(gam), [-x * u + y for x, y in zip(s1, tg)])  # rad/s^2
        t_on = a.torque_ticks * book.dt
        exp_dw = [x * t_on for x in exp]
        cosang = sum(x * y for x, y in zip(dw, exp_dw)) / (norm(dw) * norm(exp_dw))
        print(f"    omega change over {t_on:.2f} s of {u * 1e3:.1f} mN m on wheel 1: {[f'{x:+.5f}' for x in dw]} rad/s, "
              f"expected ~{[f'{x:+.5f}' for x in exp_dw]} rad/s (M^-1 (-s1 u + r_cm x m g z) t)")
        at_rest = max(abs(x) for x in samples[0]["truth"]["wheel_speed_rad_s"]) < 1.0 and norm(samples[0]["truth"]["attitude"]["omega_rad_s"]) < 1e-3
        if at_rest:
            check(cosang > 0.999 and abs(norm(dw) / norm(exp_dw) - 1) < 0.02,
                  f"rate grows about the expected axis (cos {cosang:.6f}, |dw| ratio {norm(dw) / norm(exp_dw):.4f})")
        else:
            print(f"  (the rig did not start at rest, wheels and body were moving: axis check skipped; cos {cosang:.4f})")
        om1 = tr["wheel_speed_rad_s"][0] - samples[a.ticks]["truth"]["wheel_speed_rad_s"][0]
        i_ws = book.units[0]["wheel_spin_inertia_kg_m2"]
        check(abs(om1 / (u / i_ws * t_on) - 1) < 0.01,
              f"wheel 1 speeds up by {om1:.3f} rad/s (u t / I_ws = {u / i_ws * t_on:.3f})")


# ------------------------------------------------------------------------------------------------


def faults(a, book):
    addr = a.connect
    print("faults:")

    print(" malformed line")
    link = Link(addr)
    link.send(hello())
    link.recv()
    link.send_raw(b"{this is not json\n")
    link.expect_goodbye("malformed line", "malformed")
    link.close()

    print(" unknown type")
    link = Link(addr)
    link.send(hello())
    link.recv()
    link.send({"type": "frobnicate"})
    link.expect_goodbye("unknown type", "unknown message type")
    link.close()

    print(" unknown field in hello")
    link = Link(addr)
    m = hello()
    m["colour"] = "blue"
    link.send(m)
    link.expect_goodbye("unknown field", "unknown field")
    link.close()

    print(" missing field in hello")
    link = Link(addr)
    m = hello()
    del m["period_s"]
    link.send(m)
    link.expect_goodbye("missing field", "missing field")
    link.close()

    print(" wrong type (gimbal_lock as numbers)")
    link, _, s0 = handshake(addr)
    m = outputs(0)
    m["outputs"]["gimbal_lock"] = [1, 1, 1, 1]
    link.send(m)
    link.expect_goodbye("wrong type", "booleans")
    link.close()

    print(" oversized line (70000 bytes)")
    link = Link(addr)
    link.send(hello())
    link.recv()
    try:
        link.send_raw(b"{" + b" " * 70000 + b"}\n")
    except OSError:
        pass
    link.expect_goodbye("oversized line", "longer than")
    link.close()

    print(" protocol 2")
    link = Link(addr)
    link.send(hello(protocol=2))
    link.expect_goodbye("protocol 2", "protocol")
    link.close()

    print(" period mismatch")
    link = Link(addr)
    link.send(hello(period=0.01))
    h = link.recv()
    check(h and h.get("type") == "hello", "period mismatch: the rig still says hello (the platform decides)")
    link.send({"type": "start", "timing": "lockstep"})
    link.expect_goodbye("period mismatch: start anyway", "period")
    link.close()

    print(" outputs before start")
    link = Link(addr)
    link.send(hello())
    link.recv()
    link.send(outputs(0))
    link.expect_goodbye("outputs before start", "expected start")
    link.close()

    print(" wrong tick (lockstep)")
    link, _, s0 = handshake(addr)
    link.send(outputs(5))
    link.expect_goodbye("wrong tick", "tick")
    link.close()

    print(" second platform while one flies")
    a_link, _, s = handshake(addr)
    for k in range(50):
        a_link.send(outputs(s["tick"]))
        s = a_link.recv()
    b_link = Link(addr)
    b_link.send(hello())
    b_link.expect_goodbye("second platform", "busy")
    b_link.close()
    ticks = []
    for k in range(50):
        a_link.send(outputs(s["tick"]))
        s = a_link.recv()
        ticks.append(s["tick"])
    check(ticks == list(range(51, 101)), "the first platform flies on, ticks 51..100")
    a_link.send({"type": "goodbye", "reason": "done"})
    a_link.close()

    print(" EOF mid-run (wheel 1 driven, gimbal 1 slewing), then a new platform in real time that sends nothing")
    link, _, s = handshake(addr)
    for k in range(40):
        link.send(outputs(s["tick"], wheel=(5.0, 0, 0, 0), rate=(2.0, 0, 0, 0), lock=(False, True, True, True)))
        s = link.recv()
    g_before = s["truth"]["gamma_dot_rad_s"][0]
    link.sock.shutdown(socket.SHUT_RDWR)  # no safe, no goodbye
    link.close()
    time.sleep(0.2)
    link, _, s0 = handshake(addr, timing="real_time")
    got = [s0]
    while len(got) < 60:
        m = link.recv()
        if m is None:
            break
        got.append(m)
    link.send({"type": "goodbye", "reason": "done"})
    link.close()
    om = [m["truth"]["wheel_speed_rad_s"][0] for m in got]
    gd = [m["truth"]["gamma_dot_rad_s"][0] for m in got]
    print(f"    gimbal 1 rate when the first left {g_before:+.4f} rad/s; wheel 1 over the next platform's first 6 "
          f"samples {[round(x, 4) for x in om[:6]]} rad/s; gimbal 1 rate {[round(x, 4) for x in gd[:6]]}")
    check(len(got) == 60, "the rig accepted the next platform (real time, 60 samples)")
    check(abs(om[5] - om[0]) < 0.01, "wheel 1 no longer driven (the rig went safe by itself)")
    check(abs(gd[-1]) < 0.005, "gimbal 1 locked (rate -> 0)")

    print(" real time: the platform stops answering after 20 samples")
    link, _, s = handshake(addr, timing="real_time")
    got = [s]
    while len(got) < 80:
        m = link.recv()
        got.append(m)
        if len(got) <= 20:
            link.send(outputs(m["tick"], wheel=(5.0, 0, 0, 0)))
    link.send({"type": "goodbye", "reason": "done"})
    link.close()
    om = [m["truth"]["wheel_speed_rad_s"][0] for m in got]
    steps = [b - x for x, b in zip(om, om[1:])]
    driven = [i for i, d in enumerate(steps) if abs(d) > 0.05]
    last_driven = max(driven) if driven else -1
    print(f"    wheel 1 speed steps per period: driven up to step {last_driven} (outputs stopped after sample 20); "
          f"{steps[15:32]}")
    check(driven and 20 <= last_driven <= 30, "the rig went safe a few periods after the outputs stopped")

    print(" goodbye mid-run, then a normal flight")
    link, _, s = handshake(addr)
    link.send({"type": "goodbye", "reason": "operator stopped the platform"})
    time.sleep(0.1)
    link.close()
    link, _, s = handshake(addr)
    for k in range(10):
        link.send(outputs(s["tick"]))
        s = link.recv()
    check(s is not None and s["tick"] == 10, "the rig accepts the next platform and flies it")
    link.send({"type": "goodbye", "reason": "done"})
    link.close()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--connect", required=True, metavar="HOST:PORT")
    ap.add_argument("--ticks", type=int, default=200)
    ap.add_argument("--torque-ticks", type=int, default=400)
    ap.add_argument("--volts", type=float, default=5.0)
    ap.add_argument("--timing", default="lockstep", choices=["lockstep", "real_time"])
    ap.add_argument("--faults", action="store_true", help="the fault cases too (the rig must stay up: no --once)")
    ap.add_argument("--rig", default=str(REPO / "assets" / "iacs.toml"))
    ap.add_argument("--flight", default=str(REPO / "assets" / "flight.toml"))
    a = ap.parse_args()
    book = Book(a.rig, a.flight)
    flight(a, book)
    if a.faults:
        faults(a, book)
    print("all checks passed" if not FAILS else f"{len(FAILS)} checks FAILED: {FAILS}")
    sys.exit(1 if FAILS else 0)


if __name__ == "__main__":
    main()
