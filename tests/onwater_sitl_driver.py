"""Runs inside a private network namespace (`unshare -n`): ArduPilot Rover SITL (motorboat-skid),
the companion as a user runs it (`usv-salvage mavlink`, its own process) on SERIAL0 (tcp 5760),
and an operator's link on SERIAL1 (tcp 5762) that sets the parameters the operator is told to
set, reads the boat's pose for a perception sender (the drifting target, given by lat/lon, sent
as bearing and range over the UDP feed), records RC_CHANNELS and SERVO_OUTPUT_RAW for the mixer
check, and optionally changes the mode. Prints one line `RESULT {json}`.

SITL boots at `BOOT_SPEEDUP` until its EKF has a position (~42 s simulated), then runs at the
test's `speedup` (SIM_SPEEDUP set at run time), the companion's `--time-scale`.

Usage: python onwater_sitl_driver.py '{"binary": ..., "folder": ..., "speedup": 4, ...}'
(see `tests/test_onwater_sitl.py` for the keys).
"""

from __future__ import annotations

import bisect
import json
import math
import os
import subprocess
import sys
import threading
import time
from dataclasses import fields

sys.path.insert(0, os.path.dirname(__file__))
os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402

from onwater_harness import PerceptionSender, capture_figures, free_udp_port  # noqa: E402
from usv_salvage.onwater import Datum, load_companion_boat  # noqa: E402
from usv_salvage.onwater.autopilot import skid_steer_servo_outputs  # noqa: E402
from usv_salvage.onwater.frames import compass_to_psi  # noqa: E402
from usv_salvage.onwater.recorder import read_log  # noqa: E402
from usv_salvage.salvage import MissionSettings, body_offset, in_starboard_workspace  # noqa: E402
from usv_salvage.salvage.mission.kernels import hull_disc_clearance  # noqa: E402

HOME = (-35.363261, 149.165230)
MAV = mavutil.mavlink
BOOT_SPEEDUP = 20
MODES = {"guided": 15, "thrust": 0}
# the target's disc for the hull clearance: the boat's, else the package's default (a person)
DEFAULT_TARGET_RADIUS_M = next(f.default for f in fields(MissionSettings) if f.name == "target_radius_m")


class Operator:
    """The operator's link (tcp 5762): parameters, the boat's pose, RC input and servo output."""

    def __init__(self, url: str, datum: Datum) -> None:
        self.conn = None
        for _ in range(100):
            try:
                self.conn = mavutil.mavlink_connection(url, source_system=254, source_component=190)
                break
            except OSError:
                time.sleep(0.1)
        if self.conn is None:
            raise RuntimeError(f"no operator link on {url}")
        self.datum = datum
        self.lock = threading.Lock()
        self.pose = None  # (x, y, psi)
        self.t_boot = None
        self.track = []  # (t, x, y, psi)
        self.rc = []  # (t, ch1, ch3)
        self.servo = []  # (t, servo1, servo3)
        self.params = {}
        self.mode = None
        self.armed = False
        self.ekf_ok = False
        self.companion_alive = False  # SITL forwards the companion's heartbeat (system 255)
        self.halt = threading.Event()
        self._latlon = None
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def send(self, fn, *args):
        with self.lock:
            fn(*args)

    def request(self, msg_id: int, hz: float) -> None:
        self.send(self.conn.mav.command_long_send, 1, 1, MAV.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id,
                  1e6 / hz, 0, 0, 0, 0, 0)

    def set_param(self, name: str, value: float, timeout_s: float = 10.0) -> bool:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            self.send(self.conn.mav.param_set_send, 1, 1, name.encode(), float(value),
                      MAV.MAV_PARAM_TYPE_REAL32)
            t = time.monotonic() + 1.0
            while time.monotonic() < t:
                if abs(self.params.get(name, math.nan) - value) < 1e-6:
                    return True
                time.sleep(0.02)
        return False

    def arm(self) -> None:
        self.send(self.conn.mav.command_long_send, 1, 1, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0,
                  0, 0)

    def set_mode(self, mode: int) -> None:
        self.send(self.conn.mav.command_long_send, 1, 1, MAV.MAV_CMD_DO_SET_MODE, 0,
                  MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode, 0, 0, 0, 0, 0)

    def _read(self) -> None:
        while not self.halt.is_set():
            with self.lock:
                msg = self.conn.recv_match(blocking=False)
            if msg is None:
                time.sleep(0.002)
                continue
            if msg.get_srcSystem() == 255 and msg.get_type() == "HEARTBEAT":
                self.companion_alive = True
            if msg.get_srcSystem() != 1 or msg.get_srcComponent() != 1:
                continue
            kind = msg.get_type()
            if kind == "GLOBAL_POSITION_INT" and msg.lat != 0:
                self._latlon = (msg.lat * 1e-7, msg.lon * 1e-7)
                self.t_boot = msg.time_boot_ms * 1e-3
            elif kind == "ATTITUDE" and self._latlon is not None:
                x, y = self.datum.to_local(*self._latlon)
                self.pose = (x, y, compass_to_psi(msg.yaw))
                self.track.append((msg.time_boot_ms * 1e-3, *self.pose))
            elif kind == "RC_CHANNELS":
                self.rc.append((msg.time_boot_ms * 1e-3, msg.chan1_raw, msg.chan3_raw))
            elif kind == "SERVO_OUTPUT_RAW":
                self.servo.append((msg.time_usec * 1e-6, msg.servo1_raw, msg.servo3_raw))
            elif kind == "PARAM_VALUE":
                name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode()
                self.params[name.rstrip("\x00")] = float(msg.param_value)
            elif kind == "HEARTBEAT":
                self.mode = msg.custom_mode
                self.armed = bool(msg.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED)
            elif kind == "EKF_STATUS_REPORT":
                self.ekf_ok = bool(msg.flags & 0x10) and not msg.flags & 0x80

    def close(self) -> None:
        self.halt.set()
        self.thread.join(timeout=2)
        self.conn.close()


def mixer_check(rc, servo, cfg, sent_rc):
    """Steady samples: a servo report whose RC input was the same in the RC reports before and after
    it. Returns the errors of the forward model (RC -> servo) on them, and how many of their RC
    inputs were ones the companion sent."""
    times = [r[0] for r in rc]
    errors, from_companion = [], 0
    for ts, s1, s3 in servo:
        j = bisect.bisect_right(times, ts) - 1
        if j < 1 or j + 1 >= len(rc):
            continue
        (t0, a0, b0), (_t1, a1, b1), (t2, a2, b2) = rc[j - 1], rc[j], rc[j + 1]
        if (a0, b0) != (a1, b1) or (a1, b1) != (a2, b2) or t2 - t0 > 0.15 or (a1, b1) not in sent_rc:
            continue
        m_l, m_r = skid_steer_servo_outputs(a1, b1, cfg)
        pl = cfg.servo_pwm_for_motor(m_l, cfg.left_reversed)
        pr = cfg.servo_pwm_for_motor(m_r, cfg.right_reversed)
        errors.append(max(abs(pl - s1), abs(pr - s3)))
        from_companion += 1
    return errors, from_companion


def main() -> None:
    a = json.loads(sys.argv[1])
    binary, folder, speedup = a["binary"], a["folder"], a["speedup"]
    defaults = ",".join(os.path.join(folder, f) for f in ("rover.parm", "motorboat.parm", "rover-skid.parm"))
    wall0 = time.monotonic()
    sitl = subprocess.Popen(
        [binary, "--model", "motorboat-skid", "--speedup", str(BOOT_SPEEDUP), "-I0", "--wipe", "--home",
         f"{HOME[0]},{HOME[1]},0,0", "--serial0", "tcp:0", "--defaults", defaults],
        stdout=open("sitl.log", "w"), stderr=subprocess.STDOUT,
    )
    out: dict = {}
    op = comp = sender = None
    try:
        datum = Datum(*HOME)
        boat = load_companion_boat(a["boat"], a.get("controller")) if a.get("boat") else None
        target0 = datum.to_local(*datum.to_geodetic(a.get("x0", 0.0), a.get("y0", 0.0)))  # given by lat/lon
        t_ref = {"t0": None}

        def target_xy(t=None):
            t = (op.t_boot or 0.0) if t is None else t
            t0 = t_ref["t0"] if t_ref["t0"] is not None else t
            return target0[0], target0[1] + a.get("drift_mps", 0.0) * max(0.0, t - t0)

        # the companion starts while SITL boots (its warm-up overlaps the boot); without --arm: the
        # operator arms once SITL runs at the test's speed and the companion has its mode
        prefix = a.get("companion_cmd", [sys.executable, "-m", "usv_salvage.cli", "mavlink"])
        cmd = [*prefix, "--connect", "tcp:127.0.0.1:5760",
               "--output", a["output"], "--time-scale", str(speedup),
               "--duration-s", str(a["duration_s"]), f"--datum={HOME[0]},{HOME[1]}", "--json", "--quiet"]
        cmd += ["--boat", str(a["boat"])] if a.get("boat") else ["--n-max-rps", str(a["n_max_rps"])]
        if a.get("controller"):
            cmd += ["--controller", a["controller"]]
        if a.get("autopilot"):
            cmd += ["--autopilot", a["autopilot"]]
        if a.get("log"):
            cmd += ["--log", a["log"]]
        port = None
        if a.get("trial"):
            cmd += ["--trial", a["trial"], "--log-csv", a["log_csv"]]
        else:
            port = free_udp_port()
            cmd += ["--target", f"udp:127.0.0.1:{port}"]
        time.sleep(0.3)
        op = Operator("tcp:127.0.0.1:5762", datum)
        for msg_id, hz in ((33, 10), (30, 10), (65, 25), (36, 25), (193, 2)):
            op.request(msg_id, hz)
        # the operator sets the boat's parameters before the companion starts (which reads them once,
        # as soon as it sees the autopilot: a fast warm-up would otherwise read the defaults)
        out["params_set"] = {name: op.set_param(name, value) for name, value in a.get("params", {}).items()}
        comp = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        end = time.monotonic() + 60
        while not op.ekf_ok and time.monotonic() < end:
            time.sleep(0.05)
        out["boot_wall_s"] = round(time.monotonic() - wall0, 2)
        out["params_set"]["SIM_SPEEDUP"] = op.set_param("SIM_SPEEDUP", speedup)
        if port is not None:
            sender = PerceptionSender(port, lambda: op.pose, target_xy, 0.1 / speedup)
            sender.start()
        mode = MODES[a["output"]]
        limit = time.monotonic() + a["duration_s"] / speedup + 120
        sent_hold = False
        last_arm = 0.0
        while comp.poll() is None and time.monotonic() < limit:
            ready = op.companion_alive and op.mode == mode
            if ready and not op.armed and t_ref["t0"] is None and time.monotonic() - last_arm > 0.5:
                op.arm()  # the operator arms, once the companion runs and has its mode
                last_arm = time.monotonic()
            if t_ref["t0"] is None and ready and op.armed:
                t_ref["t0"] = op.t_boot
            at = a.get("operator_mode_at_s")
            if at is not None and not sent_hold and t_ref["t0"] is not None and op.t_boot - t_ref["t0"] >= at:
                op.set_mode(4)  # the operator: HOLD
                sent_hold = True
                out["operator_mode_sent_s"] = op.t_boot - t_ref["t0"]
            time.sleep(0.01)
        stdout, stderr = comp.communicate(timeout=30)
        out["exit_code"] = comp.returncode
        out["summary"] = json.loads(stdout) if stdout.strip().startswith("{") else {"stderr": stderr[-2000:]}
        if sender is not None:
            sender.stop()
        time.sleep(2.0 / speedup + 0.2)
        out["final_mode"] = op.mode
        out["wall_s"] = round(time.monotonic() - wall0, 1)
        out["sim_s"] = op.t_boot
        out["engaged_at_sim_s"] = t_ref["t0"]
        if sender is not None and t_ref["t0"] is not None:
            t0 = t_ref["t0"]
            track = [(t - t0, x, y, psi, *target_xy(t)) for t, x, y, psi in op.track if t >= t0]
            fig = capture_figures(track, boat.salvage.workspace_radius_m)
            out["first_capture_s"] = fig.first_capture_s
            out["final_distance_m"] = fig.final_distance_m
            out["captured_at_end"] = fig.captured_at_end
            out["min_distance_m"] = min(math.hypot(t[4] - t[1], t[5] - t[2]) for t in track)
            radius = getattr(boat.salvage, "target_radius_m", DEFAULT_TARGET_RADIUS_M)
            out["min_hull_clearance_m"] = min(
                hull_disc_clearance(*body_offset(*t[1:]), boat.vessel.length_m, boat.vessel.beam_m, radius)
                for t in track
            )
            def held(rows):
                inside = [in_starboard_workspace(*t[1:], boat.salvage.workspace_radius_m) for t in rows]
                return round(sum(map(bool, inside)) / max(len(inside), 1), 3)

            out["held_fraction_last_30s"] = held([t for t in track if t[0] >= track[-1][0] - 30.0])
            if fig.first_capture_s is not None:
                out["held_fraction_after_capture"] = held([t for t in track if t[0] >= fig.first_capture_s])
            # the target in the body frame over the last 20 s (x ahead, y to port), for a failure's message
            out["end_body_xy"] = [
                (round(t, 1), *(round(c, 2) for c in body_offset(x, y, psi, xt, yt)))
                for t, x, y, psi, xt, yt in track
                if t >= track[-1][0] - 20.0
            ][::10]
        if a.get("log") and os.path.exists(a["log"]):
            meta, cycles, _other = read_log(a["log"])
            out["controller"] = meta.get("controller")
            outs = [c["outputs"] for c in cycles]
            released = [o for o in outs if o["state"] == "released"]
            out["released_commands"] = [o["command"].get("kind", "none") for o in released[:5]]
            out["released_reason"] = released[0]["reason"] if released else None
            out["states"] = sorted({o["state"] for o in outs})
            sent_rc = {(o["command"]["steering_pwm_us"], o["command"]["throttle_pwm_us"])
                       for o in outs if o["command"].get("kind") == "rc"}
            ap = boat.autopilot if boat is not None else None
            if ap is None:
                from usv_salvage.onwater.autopilot import AutopilotConfig
                from usv_salvage.onwater.boat import read_autopilot_file

                ap = read_autopilot_file(a["autopilot"]) if a.get("autopilot") else AutopilotConfig()
            errors, from_companion = mixer_check(op.rc, op.servo, ap, sent_rc)
            out["servo_samples"] = len(errors)
            out["servo_max_error_us"] = max(errors) if errors else None
            if errors:
                e = sorted(errors)
                out["servo_error_us_p50_p99"] = [e[len(e) // 2], e[min(len(e) - 1, int(0.99 * len(e)))]]
                out["servo_error_over_1us"] = sum(x > 1.0 for x in e)
    finally:
        if comp is not None and comp.poll() is None:
            comp.kill()
        if op is not None:
            op.close()
        sitl.terminate()
        try:
            sitl.wait(timeout=5)
        except subprocess.TimeoutExpired:
            sitl.kill()
    print("RESULT " + json.dumps(out, default=str))


if __name__ == "__main__":
    main()
