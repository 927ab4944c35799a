"""End to end without a boat: the companion over MAVLink (UDP loopback) against the Rover
emulator running the package's plant, a drifting target sent by a simulated perception over the
UDP feed. Both output modes; the failsafes; malformed MAVLink and UDP data; replay."""

from __future__ import annotations

import math
import subprocess
import sys
import threading
import time

import pytest

from onwater_emulator import HOLD, MANUAL, EmulatorProcess
from onwater_harness import capture_figures
from usv_salvage.onwater import Companion, CompanionSettings, UdpTargetFeed, load_companion_boat, replay_log
from usv_salvage.sim import Environment, TargetMotion
from usv_salvage.types import VesselState

SCALE = 5.0
BOAT = load_companion_boat("paper-sim")
CURRENT = Environment.from_current(0.2, math.pi / 4)
TARGET = TargetMotion(30.0, 12.0, CURRENT.current_x_mps, CURRENT.current_y_mps)


class Mission:
    """Emulator + perception sender (child process) and the companion (a thread here)."""

    def __init__(
        self,
        output: str,
        tmp_path,
        arm: bool = True,
        form: str = "polar",
        log: bool = True,
        settings: CompanionSettings | None = None,
    ):
        self.feed = UdpTargetFeed("udp:127.0.0.1:0")
        self.log = tmp_path / f"{output}.mcap" if log else None
        self.cycles = []
        self.emu = EmulatorProcess(
            self.feed.port,
            TARGET,
            0.1 / SCALE,
            form=form,
            vessel=BOAT.vessel,
            initial=VesselState(),
            environment=CURRENT,
            time_scale=SCALE,
        )
        self.comp = Companion(
            f"udpout:127.0.0.1:{self.emu.port}",
            BOAT,
            self.feed,
            settings or CompanionSettings(output=output, arm=arm),
            log_path=self.log,
            time_scale=SCALE,
            on_cycle=lambda i, o: self.cycles.append((i, o)),
        )
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.summary = None
        self.comp.warm_up()

    def _run(self):
        self.summary = self.comp.run(self.duration)

    def start(self, duration_s: float):
        self.duration = duration_s
        self.thread.start()

    def wait(self):
        self.thread.join(timeout=self.duration / SCALE + 30)
        self.result = self.emu.stop()
        assert self.summary is not None, "the companion did not finish"

    def run(self, duration_s: float):
        self.start(duration_s)
        self.wait()
        return self.summary

    def wait_until(self, predicate, timeout_sim_s: float) -> bool:
        end = time.monotonic() + timeout_sim_s / SCALE
        while time.monotonic() < end:
            if predicate():
                return True
            time.sleep(0.005)
        return False

    def engaged(self) -> bool:
        return any(o.state == "active" for _i, o in self.cycles[-3:])

    def track(self):
        return [(t, x, y, psi, *TARGET.position(t)) for t, x, y, psi, *_rest in self.result["track"]]


@pytest.mark.parametrize("output", ["guided", "thrust"])
def test_capture_of_a_drifting_target_through_mavlink(output, tmp_path):
    m = Mission(output, tmp_path)
    summary = m.run(150.0)
    fig = capture_figures(m.track(), BOAT.salvage.workspace_radius_m)
    print(
        f"\n{output}: first capture {fig.first_capture_s} s, final distance {fig.final_distance_m:.2f} m, "
        f"{summary.cycles} periods, {summary.missed_deadlines} missed deadlines, "
        f"max work {summary.max_work_s * 1000:.1f} ms"
    )
    assert fig.first_capture_s is not None and fig.captured_at_end
    assert fig.final_distance_m < BOAT.salvage.workspace_radius_m
    states = {o.state for _i, o in m.cycles}
    assert "active" in states and "released" not in states
    sent = m.result["guided_received" if output == "guided" else "rc_received"]
    assert sent > 0.8 * summary.cycles * 0.5
    # replay reproduces every recorded output (commands, phase, diagnostics) exactly
    report, result = replay_log(m.log)
    assert report.identical, report.first_mismatch
    assert report.cycles == summary.cycles and report.controller_cycles > 0
    assert "holding" in report.phases
    assert len(result) > 0


def _reasons(m, since_t=-1.0):
    return [o.reason for i, o in m.cycles if i.t_s >= since_t]


def test_failsafes_and_operator_takeover_on_the_emulator(tmp_path):
    """Heartbeat lost -> stop; navigation stale by its time stamps while still arriving -> stop;
    both recover; the operator's mode change -> released, and nothing is sent after it."""
    m = Mission("guided", tmp_path)
    m.start(120.0)
    assert m.wait_until(m.engaged, 60.0)
    m.emu.call("silence", 3.0, 0.0)
    assert m.wait_until(lambda: any("heartbeat" in r for r in _reasons(m)), 10.0)
    assert m.wait_until(lambda: _reasons(m)[-1] in ("",) or "lost" not in _reasons(m)[-1], 20.0)
    m.emu.call("delay_nav", 1.0, 3.0)  # messages keep arriving, measured 1 s ago
    assert m.wait_until(lambda: any("navigation stale" in r for r in _reasons(m)), 10.0)
    stops = [
        o.command.kind
        for _i, o in m.cycles
        if o.state == "active"
        and ("navigation stale" in o.reason or "no autopilot heartbeat for" in o.reason)
    ]
    assert stops and set(stops) == {"guided_stop"}
    assert m.wait_until(lambda: m.cycles[-1][1].control is not None, 20.0)  # recovered
    m.emu.call("operator_set_mode", HOLD)
    assert m.wait_until(lambda: m.cycles[-1][1].state == "released", 5.0)
    n_before = len(m.cycles)
    time.sleep(2.0 / SCALE * 5)
    m.comp.stop("test done")
    m.wait()
    after = [o for _i, o in m.cycles[n_before:]]
    assert after and all(o.state == "released" and o.command.kind == "none" and not o.requests for o in after)
    assert m.result["mode"] == HOLD  # the companion never took the mode back
    events = [e for _t, e in m.summary.events]
    assert any(e.startswith("failsafe: no autopilot heartbeat") for e in events)
    assert any(e.startswith("failsafe: navigation stale") for e in events)
    assert any(e == "released: mode changed to HOLD" for e in events)
    report, _ = replay_log(m.log)
    assert report.identical, report.first_mismatch


def test_thrust_takeover_releases_the_rc_overrides(tmp_path):
    m = Mission("thrust", tmp_path, log=False)
    m.start(60.0)
    assert m.wait_until(m.engaged, 60.0)
    assert m.wait_until(lambda: len(m.cycles) > 50, 20.0)
    m.emu.call("operator_set_mode", HOLD)
    assert m.wait_until(lambda: sum(o.state == "released" for _i, o in m.cycles) >= 10, 10.0)
    m.comp.stop("test done")
    m.wait()
    kinds = [o.command.kind for _i, o in m.cycles if o.state == "released"]
    assert kinds[:3] == ["rc_release"] * 3 and set(kinds[3:]) <= {"none"}


def test_malformed_mavlink_and_udp_do_not_break_the_period(tmp_path):
    from pymavlink.dialects.v20 import ardupilotmega as apm

    m = Mission("thrust", tmp_path, log=False)
    m.start(60.0)
    assert m.wait_until(m.engaged, 60.0)
    enc = apm.MAVLink(None, srcSystem=1, srcComponent=1)
    good = enc.attitude_encode(1, 0, 0, float("nan"), 0, 0, float("inf")).pack(enc)
    bad_crc = bytearray(good)
    bad_crc[-1] ^= 0xFF
    absurd = enc.global_position_int_encode(1, 2_000_000_000, 0, 0, 0, 0, 0, 0, 0).pack(enc)
    raw = [
        b"\xfd\x09garbage\x00\xff" * 20,
        bytes(bad_crc),
        good,
        absurd,
        bytes(range(256)) * 4,
        enc.heartbeat_encode(6, 8, 0, 0, 0).pack(enc),
    ]
    datagrams = [
        b"\x00\xff",
        b"{]",
        b"[]",
        b"{}",
        b'{"time_s": 1e308, "range_m": 1, "bearing_deg": 1}',
        b'{"time_s": "x"}',
        b"9" * 6000,
        json_bytes({"time_s": time.time(), "bearing_deg": 1e9, "range_m": 5}),
    ]
    n0 = len(m.cycles)
    for _ in range(20):
        m.emu.call("raw_mavlink", raw)
        m.emu.call("datagrams", datagrams)
        time.sleep(0.5 / SCALE)
    n1 = len(m.cycles)
    m.comp.stop("test done")
    m.wait()
    s = m.summary
    ran = n1 - n0
    assert ran >= 0.8 * (20 * 0.5 / SCALE) * SCALE / 0.1 * 0.9
    assert s.missed_deadlines <= 0.1 * s.cycles, (s.missed_deadlines, s.cycles)
    assert s.link_errors.get("bad_data", 0) > 0
    assert (
        s.nav_rejected.get("attitude_not_finite", 0) > 0
        and s.nav_rejected.get("global_position_out_of_range", 0) > 0
    )
    assert sum(v for k, v in s.feed.items() if k.startswith("rejected_")) >= 20 * len(datagrams) * 0.9
    assert all(o.state == "active" for _i, o in m.cycles[n0:n1])


def json_bytes(obj) -> bytes:
    import json

    return json.dumps(obj).encode()


def test_cli_sigterm_releases_and_exits_cleanly(tmp_path):
    import json
    import os
    import signal

    feed_port = _free_udp_port()
    emu = EmulatorProcess(
        feed_port,
        TARGET,
        0.1 / SCALE,
        vessel=BOAT.vessel,
        initial=VesselState(),
        environment=CURRENT,
        time_scale=SCALE,
    )
    log = tmp_path / "cli.mcap"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "usv_salvage.cli",
            "mavlink",
            "--connect",
            f"udpout:127.0.0.1:{emu.port}",
            "--boat",
            "paper-sim",
            "--target",
            f"udp:127.0.0.1:{feed_port}",
            "--output",
            "thrust",
            "--arm",
            "--log",
            str(log),
            "--time-scale",
            str(SCALE),
            "--json",
            "--quiet",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=dict(os.environ),
    )
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and emu.call("mode") != (MANUAL, True):
            time.sleep(0.1)
        while time.monotonic() < deadline and emu.call("t") < 40.0:
            time.sleep(0.1)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
        result = emu.stop()
    assert proc.returncode == 0, err
    summary = json.loads(out)
    assert summary["state"] == "active" or summary["state"] == "released"
    assert any("exit (SIGTERM): sent rc_release" in e for _t, e in summary["events"])
    assert result["rc_received"] > 0
    report, _ = replay_log(log)
    assert report.identical and report.cycles == summary["cycles"]


def _free_udp_port() -> int:
    import socket

    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port
