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
from onwater_emulator import GUIDED, HOLD, MANUAL, EmulatorProcess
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

    def __init__(self, output: str, tmp_path, arm: bool = True, form: str = "polar", log: bool = True,
                 settings: CompanionSettings | None = None):
        self.feed = UdpTargetFeed("udp:127.0.0.1:0")
        self.log = tmp_path / f"{output}.mcap" if log else None
        self.cycles = []
        self.emu = EmulatorProcess(self.feed.port, TARGET, 0.1 / SCALE, form=form, vessel=BOAT.vessel,
                                   initial=VesselState(), environment=CURRENT, time_scale=SCALE)
        self.comp = Companion(f"udpout:127.0.0.1:{self.emu.port}", BOAT, self.feed,
                              settings or CompanionSettings(output=output, arm=arm), log_path=self.log,
                              time_scale=SCALE, on_cycle=lambda i, o: self.cycles.append((i, o)))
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
    print(f"\n{output}: first capture {fig.first_capture_s} s, final distance {fig.final_distance_m:.2f} m, "
          f"{summary.cycles} periods, {summary.missed_deadlines} missed deadlines, "
          f"max work {summary.max_work_s * 1000:.1f} ms")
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
