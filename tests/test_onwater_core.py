"""The companion's per-period decision (CompanionCore) on made-up inputs: authority, each
failsafe, the operator's mode change, arming only on request, commands in both modes."""

from __future__ import annotations

import math

import pytest

from usv_salvage.errors import ParameterError
from usv_salvage.onwater import CompanionCore, CompanionSettings, CycleInputs, load_companion_boat
from usv_salvage.onwater.autopilot import AutopilotConfig
from usv_salvage.onwater.runner import controller_factory_for
from usv_salvage.types import ControlOutput, PropellerCommand, VesselState

BOAT = load_companion_boat("paper-sim")
GUIDED, MANUAL, HOLD = 15, 0, 4
NAV = VesselState(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def core(output="guided", arm=True):
    return CompanionCore(
        CompanionSettings(output=output, arm=arm),
        controller_factory_for(BOAT),
        BOAT.vessel.n_max_rps,
        BOAT.autopilot,
    )


def inp(t, mode, armed=True, hb=0.1, nav=NAV, nav_age=0.05, target=(0.3, 30.0), ekf=True):
    return CycleInputs(t, hb, mode, armed, ekf, nav, nav_age, *(target if target else (None, None)))


def engage(c, mode):
    c.step(inp(0.0, MANUAL if mode == GUIDED else HOLD, armed=False))
    out = c.step(inp(0.1, mode))
    assert out.state == "active", out.reason
    return 0.1


@pytest.mark.parametrize("output,mode", [("guided", GUIDED), ("thrust", MANUAL)])
def test_engages_by_requesting_the_mode_and_arming_only_with_arm(output, mode):
    c = core(output, arm=False)
    assert c.step(CycleInputs(0.0)).state == "waiting_autopilot"
    out = c.step(inp(0.1, HOLD, armed=False))
    assert out.requests == [f"set_mode:{mode}"]
    out = c.step(inp(0.2, mode, armed=False))
    assert out.reason == "waiting for the operator to arm" and out.requests == []
    assert c.step(inp(0.3, mode, armed=True)).state == "active"
    c = core(output, arm=True)
    c.step(inp(0.0, HOLD, armed=False))
    assert c.step(inp(0.1, mode, armed=False)).requests == ["arm"]


def test_guided_waits_for_the_ekf_and_fresh_navigation():
    c = core("guided")
    assert c.step(inp(0.0, MANUAL, armed=False, ekf=False)).reason == "waiting for the EKF position"
    assert c.step(inp(1.0, MANUAL, armed=False, nav_age=2.0)).reason == "waiting for navigation"
    assert c.step(inp(2.0, MANUAL, armed=False)).requests == ["set_mode:15"]


@pytest.mark.parametrize("output,mode", [("guided", GUIDED), ("thrust", MANUAL)])
def test_failsafes_stop_and_recover(output, mode):
    c = core(output)
    t = engage(c, mode)
    stop = c.stop_command()
    if output == "guided":
        assert stop.kind == "guided_stop" and stop.speed_mps == 0.0
    else:
        assert (stop.kind, stop.steering_pwm_us, stop.throttle_pwm_us) == ("rc", 1500, 1500)
    # the thresholds: heartbeat 1.5 s, navigation 0.5 s (just under: still controlling)
    out = c.step(inp(t + 0.05, mode, hb=1.45, nav_age=0.45))
    assert out.command != stop and out.control is not None and out.reason == "", out.reason
    out = c.step(inp(t + 0.1, mode, hb=1.6))
    assert out.command == stop and "heartbeat" in out.reason and out.state == "active"
    assert any(e.startswith("failsafe") for e in out.events)
    out = c.step(inp(t + 0.2, mode, nav_age=0.6))
    assert out.command == stop and "navigation stale" in out.reason
    out = c.step(inp(t + 0.3, mode, nav=None, nav_age=None))
    assert out.command == stop
    out = c.step(inp(t + 0.4, mode))
    assert "failsafe cleared" in out.events and out.controller_reset and out.control is not None


def test_target_lost_past_the_controller_timeout_stops():
    c = core("guided")
    t = engage(c, GUIDED)
    timeout = BOAT.salvage.lost_timeout_s
    c.step(inp(t + 0.1, GUIDED))  # one observation, then none
    out, first_stop = None, None
    for k in range(2, int((timeout + 1.0) / 0.1)):
        out = c.step(inp(t + 0.1 * k, GUIDED, target=None))
        if first_stop is None and out.command == c.stop_command():
            first_stop = 0.1 * (k - 1)
    assert out.control.phase == "target_lost"
    assert out.command == c.stop_command() and "target lost" in out.reason
    # stops once the last observation is older than the controller's timeout, not before
    assert first_stop is not None and timeout - 0.1 <= first_stop <= timeout + 0.2, (first_stop, timeout)


@pytest.mark.parametrize("output,mode", [("guided", GUIDED), ("thrust", MANUAL)])
def test_operator_mode_change_releases_for_good(output, mode):
    c = core(output)
    t = engage(c, mode)
    out = c.step(inp(t + 0.1, HOLD))
    assert out.state == "released" and "HOLD" in out.reason
    kinds = [out.command.kind]
    for k in range(2, 20):  # mode handed back: still released, never requests the mode
        out = c.step(inp(t + 0.1 * k, mode))
        assert out.state == "released" and out.requests == [] and out.control is None
        kinds.append(out.command.kind)
    if output == "thrust":
        assert kinds[:3] == ["rc_release"] * 3 and set(kinds[3:]) == {"none"}
    else:
        assert set(kinds) == {"none"}


def test_disarm_releases_and_a_mode_change_while_engaging_is_the_operators():
    c = core("thrust")
    t = engage(c, MANUAL)
    assert c.step(inp(t + 0.1, MANUAL, armed=False)).state == "released"
    c = core("guided", arm=False)
    c.step(inp(0.0, GUIDED, armed=False))  # mode seen set, waiting for the operator to arm
    out = c.step(inp(0.1, HOLD, armed=False))
    assert out.state == "released" and out.requests == []


def test_guided_command_is_signed_speed_and_compass_yaw():
    c = core("guided")
    engage(c, GUIDED)
    out = c.step(inp(0.2, GUIDED, target=(0.0, 30.0)))
    cmd = out.command
    if out.control.phase in ("waiting", "target_lost"):
        pytest.skip("controller not commanding")
    assert cmd.kind == "guided"
    assert cmd.speed_mps == out.control.u_d_mps
    psi_back = math.remainder(math.pi / 2 - cmd.yaw_cw_rad, 2 * math.pi)
    assert psi_back == pytest.approx(math.remainder(out.control.psi_d_rad, 2 * math.pi), abs=1e-12)


def test_a_controller_exception_stops_instead_of_raising():
    class Broken:
        def update(self, *a, **k):
            raise RuntimeError("boom")

    c = CompanionCore(CompanionSettings(output="thrust", arm=True), Broken, 15.0)
    engage(c, MANUAL)
    out = c.step(inp(0.3, MANUAL))
    assert out.command == c.stop_command() and "boom" in out.reason
    assert c.controller_errors >= 1


def test_shutdown_releases_overrides_or_stops():
    c = core("thrust")
    engage(c, MANUAL)
    assert c.shutdown().kind == "rc_release"
    c = core("guided")
    engage(c, GUIDED)
    assert c.shutdown().kind == "guided_stop"
    assert core("guided").shutdown().kind == "none"


class _Fixed:
    """A controller that asks for one heading and speed, whatever it sees."""

    def __init__(self, psi_d_rad, u_d_mps, range_m):
        self.out = ControlOutput(PropellerCommand(0.0, 0.0), psi_d_rad, u_d_mps, "terminal",
                                 {"target_range_est_m": range_m})

    def update(self, *args, **kwargs):
        return self.out


@pytest.mark.parametrize(
    "turn_mps,psi_d,u_d,range_m,expected",
    [
        (0.0, 1.5, 0.0, 20.0, 0.0),  # default: the boat turns in place, the controller's speed
        (0.5, 1.5, 0.0, 20.0, 0.5),  # a boat that turns only with way on: ahead while far off heading
        (0.5, -1.5, -0.2, 20.0, 0.5),
        (0.5, 0.4, 0.0, 20.0, 0.0),  # within 30 degrees: the controller's own speed
        (0.5, 1.5, 0.8, 20.0, 0.8),  # already faster
        (0.5, 1.5, 0.0, 5.0, 0.0),  # the target within a boat length (6 m): never ahead into it
    ],
)
def test_guided_turn_speed_for_a_boat_that_does_not_turn_at_rest(turn_mps, psi_d, u_d, range_m, expected):
    ap = AutopilotConfig(guided_turn_speed_mps=turn_mps)
    c = CompanionCore(CompanionSettings(output="guided"), lambda: _Fixed(psi_d, u_d, range_m), 15.0, ap,
                      length_m=6.0)
    t = engage(c, GUIDED)
    out = c.step(inp(t + 0.1, GUIDED))
    assert out.command.kind == "guided" and out.command.speed_mps == pytest.approx(expected)
    assert (out.reason == "turning with way on") == (expected != u_d)


def test_guided_turn_speed_is_checked():
    with pytest.raises(ParameterError, match="guided_turn_speed_mps"):
        AutopilotConfig(guided_turn_speed_mps=-0.1)
    with pytest.raises(ParameterError, match="guided_turn_speed_mps"):
        AutopilotConfig.from_mapping({"guided_turn_speed_mps": float("nan")})
