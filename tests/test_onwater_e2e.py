"""End to end without a boat: the companion over MAVLink against the Rover emulator running the
package's plant, a drifting target sent by a simulated perception as bearing and range.

Every test but the CLI one runs in lockstep (`onwater_emulator.LockstepWorld`): companion,
emulator and perception on one simulated clock and an in-memory MAVLink pipe, so each run is the
same whatever the load on the machine, and the assertions are about behaviour (every period runs,
what was commanded, what was received), never about wall time."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time

import pytest

from onwater_emulator import HOLD, MANUAL, EmulatorProcess, LockstepWorld
from onwater_harness import capture_figures, free_udp_port
from usv_salvage.onwater import Companion, CompanionSettings, load_companion_boat, replay_log
from usv_salvage.onwater.clock import SteppedClock
from usv_salvage.sim import Environment, TargetMotion
from usv_salvage.types import VesselState

BOAT = load_companion_boat("paper-sim")  # the predictive controller, the package's default
PAPER = load_companion_boat("paper-sim", "paper")  # the published STT
CURRENT = Environment.from_current(0.2, math.pi / 4)
TARGET = TargetMotion(30.0, 12.0, CURRENT.current_x_mps, CURRENT.current_y_mps)
PERIOD_S = 0.1


class Mission:
    """A lockstep world and the companion on its clock; `cycles` = [(inputs, outputs)]."""

    def __init__(self, output, tmp_path=None, boat=BOAT, arm=True, form="polar", settings=None, target=TARGET,
                 environment=CURRENT, **emulator_kw):
        self.world = LockstepWorld(boat.vessel, target, form=form, initial=VesselState(),
                                   environment=environment, autopilot=boat.autopilot, **emulator_kw)
        self.emu = self.world.emu
        self.log = None if tmp_path is None else tmp_path / f"{output}.mcap"
        self.cycles = []
        self.comp = Companion(
            self.world.companion_port, boat, self.world.feed,
            settings or CompanionSettings(output=output, arm=arm),
            log_path=self.log, clock=self.world.clock, on_cycle=lambda i, o: self.cycles.append((i, o)),
        )

    def run(self, duration_s):
        self.summary = self.comp.run(duration_s)
        return self.summary

    def outputs_between(self, t0, t1):
        return [o for i, o in self.cycles if t0 <= i.t_s < t1]

    def first(self, predicate):
        return next((i.t_s for i, o in self.cycles if predicate(i, o)), None)


def every_period_commanded(times, t0, t1, period=PERIOD_S):
    """Each period in [t0, t1) has at least one command received by the emulator."""
    first, last = int(round(t0 / period)), int(round(t1 / period))
    bins = {int(math.floor(t / period + 1e-6)) for t in times}
    return bins >= set(range(first, last))


@pytest.mark.parametrize("output,boat", [("guided", BOAT), ("thrust", BOAT), ("guided", PAPER)],
                         ids=["guided", "thrust", "guided-paper"])
def test_capture_of_a_drifting_target_through_mavlink(output, boat, tmp_path):
    """The boat's controller (paper-sim: the predictive one; `--controller paper`: the published
    STT) captures through MAVLink in both output modes, and the log replays exactly."""
    m = Mission(output, tmp_path, boat=boat)
    summary = m.run(150.0)
    fig = capture_figures(m.world.track(), boat.salvage.workspace_radius_m)
    print(f"\n{output} ({boat.controller}): first capture {fig.first_capture_s} s, final distance "
          f"{fig.final_distance_m:.2f} m, {summary.cycles} periods")
    assert fig.first_capture_s is not None and fig.captured_at_end
    assert fig.final_distance_m < boat.salvage.workspace_radius_m
    # every period ran, on time (simulated clock), and each engaged one reached the autopilot
    assert summary.cycles == 1500 and summary.missed_deadlines == 0
    engaged = m.first(lambda i, o: o.state == "active")
    assert engaged is not None and engaged < 10.0
    assert {o.state for o in m.outputs_between(engaged, 150.0)} == {"active"}
    times = m.emu.guided_times if output == "guided" else m.emu.rc_times
    assert every_period_commanded(times, engaged + PERIOD_S, 150.0)
    # replay reproduces every recorded output (commands, phase, diagnostics) exactly
    report, result = replay_log(m.log)
    assert report.identical, report.first_mismatch
    assert report.controller == boat.controller and report.settings_difference is None
    assert report.cycles == summary.cycles and report.controller_cycles > 0
    assert "holding" in report.phases and len(result) > 0


def test_the_target_given_by_latitude_longitude():
    m = Mission("guided", form="geo")
    m.run(150.0)
    fig = capture_figures(m.world.track(), BOAT.salvage.workspace_radius_m)
    assert fig.first_capture_s is not None and fig.captured_at_end
    assert m.comp.feed.accepted > 1000


def test_the_run_is_deterministic():
    """Two lockstep runs give the same commands, bit for bit: what the tests assert does not depend
    on the machine's load."""
    runs = []
    for _ in range(2):
        m = Mission("thrust")
        m.run(30.0)
        runs.append([json.dumps(o.to_dict(), sort_keys=True) for _i, o in m.cycles])
    assert runs[0] == runs[1]


def test_failsafes_and_operator_takeover_on_the_emulator(tmp_path):
    """Heartbeat lost -> stop; navigation stale by its time stamps while still arriving -> stop;
    both recover; the operator's mode change -> released, and nothing is sent after it."""
    m = Mission("guided", tmp_path)
    m.emu.at(40.0, "silence", 3.0, 0.0)
    m.emu.at(60.0, "delay_nav", 1.0, 3.0)  # messages keep arriving, measured 1 s ago
    m.emu.at(80.0, "operator_set_mode", HOLD)
    m.run(100.0)
    by_reason = [(i.t_s, o) for i, o in m.cycles]
    hb = [(t, o) for t, o in by_reason if o.reason.startswith("no autopilot heartbeat for")]
    stale = [(t, o) for t, o in by_reason if o.reason.startswith("navigation stale")]
    # the heartbeats (1 Hz) stop at 40 s: the failsafe starts once the last one is 1.5 s old, and
    # ends when they are back at 43 s
    assert hb and 40.5 < hb[0][0] < 41.6 and 42.0 < hb[-1][0] < 43.2
    # a jump of the link's delay shows for TimeSync's window (1 s); a delay that stays is taken as
    # the new clock offset (a constant latency is not observable without a shared clock)
    assert stale and 60.0 < stale[0][0] < 60.7 and stale[-1][0] - stale[0][0] >= 0.8
    assert {o.command.kind for _t, o in hb + stale} == {"guided_stop"}
    recovered = [o for t, o in by_reason if 65.0 <= t < 80.0]
    assert all(o.state == "active" and o.control is not None for o in recovered)
    released_at = m.first(lambda i, o: o.state == "released")
    assert released_at is not None and 80.0 <= released_at <= 80.2
    after = m.outputs_between(released_at, 100.0)
    assert all(o.state == "released" and o.command.kind == "none" and not o.requests for o in after)
    assert not [t for t in m.emu.guided_times if t > released_at + PERIOD_S]
    assert m.emu.mode == HOLD  # the companion never took the mode back
    events = [e for _t, e in m.summary.events]
    assert any(e.startswith("failsafe: no autopilot heartbeat") for e in events)
    assert any(e.startswith("failsafe: navigation stale") for e in events)
    assert "released: mode changed to HOLD" in events
    report, _ = replay_log(m.log)
    assert report.identical, report.first_mismatch


def test_thrust_takeover_releases_the_rc_overrides():
    m = Mission("thrust")
    m.emu.at(30.0, "operator_set_mode", HOLD)
    m.run(40.0)
    released_at = m.first(lambda i, o: o.state == "released")
    kinds = [o.command.kind for o in m.outputs_between(released_at, 40.0)]
    assert kinds[:3] == ["rc_release"] * 3 and set(kinds[3:]) == {"none"}
    # the emulator got the three releases and no override after them
    late = [t for t in m.emu.rc_times if t > released_at + 3 * PERIOD_S + 1e-9]
    assert not late
    assert not m.emu._rc and m.emu.mode == HOLD


def test_malformed_mavlink_and_udp_do_not_break_the_period():
    """Garbage on the MAVLink link and on the target feed for 10 s: every period still runs and
    commands the autopilot, every bad item is counted under its reason, nothing raises."""
    from pymavlink.dialects.v20 import ardupilotmega as apm

    m = Mission("thrust")
    enc = apm.MAVLink(None, srcSystem=1, srcComponent=1)
    nan_attitude = enc.attitude_encode(1, 0, 0, float("nan"), 0, 0, float("inf")).pack(enc)
    bad_crc = bytearray(nan_attitude)
    bad_crc[-1] ^= 0xFF
    absurd = enc.global_position_int_encode(1, 2_000_000_000, 0, 0, 0, 0, 0, 0, 0).pack(enc)
    raw = [
        b"\xfd\x09garbage\x00\xff" * 20,
        bytes(bad_crc),
        nan_attitude,
        absurd,
        bytes(range(256)) * 4,
        enc.heartbeat_encode(6, 8, 0, 0, 0).pack(enc),
    ]
    epoch = m.world.clock.epoch_unix_s
    datagrams = [
        b"\x00\xff",
        b"{]",
        b"[]",
        b"{}",
        b'{"time_s": 1e308, "range_m": 1, "bearing_deg": 1}',
        b'{"time_s": "x"}',
        b"9" * 6000,
    ]
    t0, t1 = 30.0, 40.0
    n_bursts = 20
    for k in range(n_bursts):
        t = t0 + 0.5 * k
        out_of_range = json.dumps({"time_s": epoch + t, "bearing_deg": 1e9, "range_m": 5}).encode()
        m.emu.at(t, "raw_mavlink", raw)
        for d in [*datagrams, out_of_range]:
            m.emu.at(t, "call", m.world.feed.deliver, d)
    s = m.run(50.0)
    assert s.cycles == 500 and s.missed_deadlines == 0
    during = m.outputs_between(t0, t1 + 1.0)
    assert len(during) == 110 and all(o.state == "active" and o.command.kind == "rc" for o in during)
    assert every_period_commanded(m.emu.rc_times, t0, t1 + 1.0)
    assert s.link_errors.get("bad_data", 0) >= n_bursts
    assert s.nav_rejected.get("attitude_not_finite", 0) >= n_bursts // 2
    assert s.nav_rejected.get("global_position_out_of_range", 0) >= n_bursts // 2
    feed = s.feed
    for reason in ("not_json", "not_object", "bad_time", "too_large", "out_of_range", "from_future"):
        assert feed.get(f"rejected_{reason}", 0) >= n_bursts, (reason, feed)
    assert sum(v for k, v in feed.items() if k.startswith("rejected_")) >= n_bursts * (len(datagrams) + 1)
    assert not any(k.startswith("cycle_") or k.startswith("handle_") for k in s.link_errors), s.link_errors


def test_a_slow_period_is_counted_and_the_loop_resumes_at_the_next_slot():
    """The deadline logic on simulated time: periods whose work overruns are counted as missed,
    the lateness is measured, and the loop goes on at the next slot of the grid (no burst of
    catch-up periods)."""
    m = Mission("thrust")
    clock: SteppedClock = m.world.clock
    slow = {100: 0.25, 200: 0.05, 300: 0.35}

    def on_cycle(i, o):
        m.cycles.append((i, o))
        extra = slow.get(len(m.cycles) - 1)
        if extra:
            clock.spend(extra)

    m.comp.on_cycle = on_cycle
    s = m.run(40.0)
    assert s.missed_deadlines == 2  # 0.05 s of work fits in the 0.1 s period
    assert s.max_lateness_s == pytest.approx(0.35 - 0.1, abs=1e-9)
    t = [i.t_s for i, _o in m.cycles]
    gaps = [round(b - a, 6) for a, b in zip(t, t[1:], strict=False)]
    assert gaps[100] == pytest.approx(0.3) and gaps[300] == pytest.approx(0.4)
    assert all(g == pytest.approx(0.1) for k, g in enumerate(gaps) if k not in (100, 300))
    assert s.cycles == 400 - 2 - 3


def test_a_mismatched_autopilot_parameter_is_reported():
    m = Mission("thrust", slew_pct_per_s=100.0, params={"MOT_SLEWRATE": 100.0})
    s = m.run(20.0)
    assert s.parameter_mismatches == {"MOT_SLEWRATE": (100.0, 0.0)}
    assert any("MOT_SLEWRATE = 100" in e for _t, e in s.events)


def test_a_boat_directory_with_its_own_thrust_calibration(tmp_path):
    """--boat DIR: a boat.toml (here the small-boat preset's vessel and gains) with an [autopilot]
    section; the emulator's ESCs use the same calibration, and the capture works through it."""
    import dataclasses

    from usv_salvage.boat import load_boat

    cfg = load_boat("small-boat")
    sections = {"autopilot": {"pwm_range_us": 400.0, "servo_min_us": 1100, "servo_max_us": 1900}}
    boat_dir = tmp_path / "my-boat"
    dataclasses.replace(cfg, sections=sections).write(boat_dir)
    boat = load_companion_boat(boat_dir)
    assert boat.autopilot.pwm_range_us == 400.0 and boat.vessel.kind == "general"
    target = TargetMotion(12.0, 6.0, 0.03, 0.03)
    m = Mission("thrust", boat=boat, target=target, environment=Environment.from_current(0.05, math.pi / 4))
    m.run(150.0)
    fig = capture_figures(m.world.track(), boat.salvage.workspace_radius_m)
    print(f"\nsmall-boat via boat.toml: first capture {fig.first_capture_s} s, "
          f"final distance {fig.final_distance_m:.2f} m")
    assert fig.first_capture_s is not None and fig.captured_at_end


def test_cli_rejects_a_bad_autopilot_section_naming_the_field(tmp_path, capsys):
    from usv_salvage.cli import main

    boat_dir = tmp_path / "bad"
    boat_dir.mkdir()
    text = (load_boat_text("paper-sim") + "\n[autopilot]\npwm_range_us = -5\n")
    (boat_dir / "boat.toml").write_text(text)
    code = main(["mavlink", "--connect", "udpout:127.0.0.1:9", "--boat", str(boat_dir), "--target",
                 "udp:127.0.0.1:0"])
    err = capsys.readouterr().err
    assert code == 2 and "autopilot.pwm_range_us" in err and str(boat_dir) in err


def load_boat_text(name: str) -> str:
    from usv_salvage.boat import boats_dir

    return (boats_dir() / f"{name}.toml").read_text()


@pytest.mark.parametrize("sig,output", [("SIGINT", "guided"), ("SIGINT", "thrust"), ("SIGTERM", "guided")])
def test_a_signal_stops_the_loop_and_releases(sig, output, tmp_path):
    """SIGINT/SIGTERM delivered to the process while engaged (lockstep, in this process): the loop
    ends at the next period, the companion sends a stop (guided: zero speed and turn rate) or
    releases the RC overrides (thrust), the autopilot gets it, the handlers are restored, the log
    replays. (SIGTERM to the CLI as its own process: the next test.)"""
    import os
    import signal

    signum = getattr(signal, sig)
    before = signal.getsignal(signum)
    m = Mission(output, tmp_path)
    sent = []

    def on_cycle(i, o):
        m.cycles.append((i, o))
        if o.state == "active" and i.t_s >= 20.0 and not sent:
            sent.append(i.t_s)
            os.kill(os.getpid(), signum)

    m.comp.on_cycle = on_cycle
    summary = m.run(60.0)
    assert sent and m.cycles[-1][0].t_s <= sent[0] + 2 * PERIOD_S  # stopped at once, not at 60 s
    assert m.comp.stop_reason == sig
    kind = "guided_stop" if output == "guided" else "rc_release"
    assert any(e == f"exit ({sig}): sent {kind}" for _t, e in summary.events), summary.events
    assert signal.getsignal(signum) is before
    m.world.advance(m.world.clock.now() + 0.5)  # let the emulator read what was sent at exit
    if output == "guided":
        assert m.emu._guided[1:] == ("rate", 0.0, 0.0)  # zero speed and zero turn rate
    else:
        assert not m.emu._rc  # overrides released: the transmitter has the channels
    report, _ = replay_log(m.log)
    assert report.identical, report.first_mismatch


def test_cli_sigterm_releases_and_exits_cleanly(tmp_path):
    """The CLI as a separate process against the emulator paced by the wall clock; SIGTERM while
    engaged -> the overrides are released, exit 0, the log replays exactly. (Only the order of
    events is asserted, so a loaded machine makes it slower, not different.)"""
    import os
    import signal

    scale = 2.0
    feed_port = free_udp_port()
    emu = EmulatorProcess(feed_port, TARGET, 0.1 / scale, vessel=BOAT.vessel, initial=VesselState(),
                          environment=CURRENT, time_scale=scale)
    log = tmp_path / "cli.mcap"
    proc = subprocess.Popen(
        [sys.executable, "-m", "usv_salvage.cli", "mavlink", "--connect", f"udpout:127.0.0.1:{emu.port}",
         "--boat", "paper-sim", "--target", f"udp:127.0.0.1:{feed_port}", "--output", "thrust", "--arm",
         "--log", str(log), "--time-scale", str(scale), "--json", "--quiet"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=dict(os.environ),
    )
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and emu.call("mode") != (MANUAL, True):
            time.sleep(0.1)
        engaged_at = emu.call("t")
        while time.monotonic() < deadline and emu.call("t") < engaged_at + 5.0:
            time.sleep(0.1)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
        result = emu.stop()
    assert proc.returncode == 0, err
    summary = json.loads(out)
    assert any("exit (SIGTERM): sent rc_release" in e for _t, e in summary["events"])
    assert result["rc_received"] > 0
    report, _ = replay_log(log)
    assert report.identical and report.cycles == summary["cycles"]


@pytest.mark.parametrize("output,expected", [("guided", "paper"), ("thrust", "predictive")])
def test_a_preset_name_gets_the_outputs_default_controller(output, expected):
    world = LockstepWorld(BOAT.vessel, TARGET, initial=VesselState(), environment=CURRENT,
                          autopilot=BOAT.autopilot)
    comp = Companion(world.companion_port, "paper-sim", world.feed, CompanionSettings(output=output),
                     clock=world.clock)
    assert comp.boat.controller == expected and comp.meta()["controller"] == expected
