"""Runs inside a private network namespace (`unshare -n`): ArduPilot Rover SITL (motorboat-skid),
the companion (Python API), a perception sender that reads the boat's pose from the operator's
link (SERIAL1, tcp 5762) and sends the drifting target (given by lat/lon) as bearing and range
over the UDP feed, and optionally the operator's mode change. Prints one JSON object."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import threading
import time

sys.path.insert(0, os.path.dirname(__file__))
os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402

from onwater_harness import PerceptionSender, capture_figures  # noqa: E402
from usv_salvage.onwater import Companion, CompanionSettings, Datum, UdpTargetFeed, load_companion_boat  # noqa: E402
from usv_salvage.onwater.frames import compass_to_psi  # noqa: E402

HOME = (-35.363261, 149.165230)


def main() -> None:
    a = json.loads(sys.argv[1])
    binary, folder, speedup = a["binary"], a["folder"], a["speedup"]
    defaults = ",".join(os.path.join(folder, f) for f in ("rover.parm", "motorboat.parm", "rover-skid.parm"))
    sitl = subprocess.Popen(
        [
            binary,
            "--model",
            "motorboat-skid",
            "--speedup",
            str(speedup),
            "-I0",
            "--wipe",
            "--home",
            f"{HOME[0]},{HOME[1]},0,0",
            "--serial0",
            "tcp:0",
            "--defaults",
            defaults,
        ],
        stdout=open("sitl.log", "w"),
        stderr=subprocess.STDOUT,
    )
    out: dict = {}
    try:
        time.sleep(1.0)
        op = None
        for _ in range(50):
            try:
                op = mavutil.mavlink_connection("tcp:127.0.0.1:5762", source_system=254, source_component=190)
                break
            except OSError:
                time.sleep(0.2)
        datum = Datum(*HOME)
        pose = {"v": None, "t": None}
        servo = {"v": None}
        op_lock = threading.Lock()

        def reader():
            op.mav.command_long_send(1, 1, 511, 0, 33, 1e5, 0, 0, 0, 0, 0)
            op.mav.command_long_send(1, 1, 511, 0, 30, 1e5, 0, 0, 0, 0, 0)
            op.mav.command_long_send(1, 1, 511, 0, 36, 1e5, 0, 0, 0, 0, 0)
            lat = lon = None
            while not stop.is_set():
                with op_lock:
                    msg = op.recv_match(
                        type=["GLOBAL_POSITION_INT", "ATTITUDE", "SERVO_OUTPUT_RAW"],
                        blocking=True,
                        timeout=0.05,
                    )
                if msg is None:
                    continue
                if msg.get_srcSystem() != 1:
                    continue
                if msg.get_type() == "SERVO_OUTPUT_RAW":
                    servo["v"] = (msg.servo1_raw, msg.servo3_raw)
                elif msg.get_type() == "GLOBAL_POSITION_INT" and msg.lat != 0:
                    lat, lon = msg.lat * 1e-7, msg.lon * 1e-7
                    pose["t"] = msg.time_boot_ms * 1e-3
                elif msg.get_type() == "ATTITUDE" and lat is not None:
                    x, y = datum.to_local(lat, lon)
                    pose["v"] = (x, y, compass_to_psi(msg.yaw))

        stop = threading.Event()
        threading.Thread(target=reader, daemon=True).start()
        t_ref = {"t0": None}

        def target_xy():
            # the target: given by lat/lon, drifting north at drift_mps from (x0, y0) after engagement
            t = pose["t"] or 0.0
            t0 = t_ref["t0"] if t_ref["t0"] is not None else t
            lat, lon = datum.to_geodetic(a["x0"], a["y0"] + a["drift_mps"] * (t - t0))
            return datum.to_local(lat, lon)

        boat = load_companion_boat(a["boat"])
        feed = UdpTargetFeed("udp:127.0.0.1:0")
        sender = PerceptionSender(feed.port, lambda: pose["v"], target_xy, 0.1 / speedup)
        track = []
        cycles = []
        sent = []

        servo_pairs = []
        ap = load_companion_boat(a["boat"]).autopilot

        def on_cycle(i, o):
            cycles.append((i.t_s, o.state, o.reason, o.command.kind))
            c = o.command
            sent.append(
                None
                if c.kind != "rc"
                else (
                    round(ap.servo_pwm_for_motor(c.motor_left, False)),
                    round(ap.servo_pwm_for_motor(c.motor_right, False)),
                )
            )
            # the mixer's servo outputs against the inversion's prediction, once a command has been
            # steady for 3 periods (ArduPilot slews the throttle)
            if (
                len(sent) > 4
                and sent[-4] is not None
                and len(set(sent[-4:-1])) == 1
                and servo["v"] is not None
            ):
                servo_pairs.append((sent[-4], servo["v"]))
            if o.state == "active" and t_ref["t0"] is None:
                t_ref["t0"] = pose["t"]
            if pose["v"] is not None and t_ref["t0"] is not None and pose["t"] is not None:
                track.append((pose["t"] - t_ref["t0"], *pose["v"], *target_xy()))

        comp = Companion(
            "tcp:127.0.0.1:5760",
            boat,
            feed,
            CompanionSettings(output=a["output"], arm=True),
            log_path=a.get("log"),
            time_scale=speedup,
            datum=datum,
            on_cycle=on_cycle,
        )
        comp.warm_up()
        sender.start()
        th = threading.Thread(
            target=lambda: out.update(summary=comp.run(a["duration_s"]).to_dict()), daemon=True
        )
        th.start()
        if a.get("operator_mode_at_s") is not None:
            while th.is_alive() and (
                t_ref["t0"] is None or (pose["t"] or 0) - t_ref["t0"] < a["operator_mode_at_s"]
            ):
                time.sleep(0.01)
            with op_lock:
                op.mav.command_long_send(1, 1, 176, 0, 1, 4, 0, 0, 0, 0, 0)  # operator: HOLD
            out["operator_mode_sent_s"] = (pose["t"] or 0) - (t_ref["t0"] or 0)
        th.join(timeout=a["duration_s"] / speedup + 60)
        stop.set()
        sender.stop()
        # the mode the autopilot ends in (from the operator's link)
        mode = None
        t_end = time.monotonic() + 3
        while time.monotonic() < t_end and mode is None:
            with op_lock:
                hb = op.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
            if hb is not None and hb.get_srcSystem() == 1 and hb.autopilot != 8:
                mode = hb.custom_mode
        out["final_mode"] = mode
        if track:
            fig = capture_figures(track, boat.salvage.workspace_radius_m)
            out["first_capture_s"] = fig.first_capture_s
            out["final_distance_m"] = fig.final_distance_m
            out["captured_at_end"] = fig.captured_at_end
        released = [c for c in cycles if c[1] == "released"]
        out["released_commands"] = sorted({c[3] for c in released})
        out["released_reason"] = released[0][2] if released else None
        out["states"] = sorted({c[1] for c in cycles})
        errs = [max(abs(e[0] - g[0]), abs(e[1] - g[1])) for e, g in servo_pairs]
        out["servo_samples"] = len(errs)
        out["servo_within_10us"] = (sum(1 for e in errs if e <= 10) / len(errs)) if errs else None
        out["servo_median_error_us"] = sorted(errs)[len(errs) // 2] if errs else None
        out["min_distance_m"] = min((math.hypot(t[4] - t[1], t[5] - t[2]) for t in track), default=None)
    finally:
        sitl.terminate()
        try:
            sitl.wait(timeout=5)
        except subprocess.TimeoutExpired:
            sitl.kill()
    print("RESULT " + json.dumps(out, default=str))


if __name__ == "__main__":
    main()
