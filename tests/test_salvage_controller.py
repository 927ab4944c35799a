"""`SalvageController`: the real-boat API, bad measurements, loss of the target, equivalence with
the simulator."""

from __future__ import annotations

import dataclasses
import math
from collections import namedtuple

import numpy as np
import pytest

from usv_salvage.errors import MeasurementError, ParameterError
from usv_salvage.model import actuate_propeller
from usv_salvage.params import PAPER_SIM
from usv_salvage.salvage import REJECT_CODES, Phase, SalvageController, SalvageParams
from usv_salvage.scenarios import load_scenario, run_scenario
from usv_salvage.scenarios.base import KIND_HANDLERS
from usv_salvage.scenarios.kinds.target import build_controller
from usv_salvage.sim import Environment, TargetMotion, VesselPlant, simulate
from usv_salvage.types import VesselState

Nav = namedtuple("Nav", "x_m y_m psi_rad u_mps v_mps r_radps")


def terminal_controller(**kw) -> SalvageController:
    return SalvageController(PAPER_SIM, SalvageParams(rapid_approach_enabled=False, **kw))


def polar(x, y, xt, yt):
    return math.atan2(yt - y, xt - x), math.hypot(xt - x, yt - y)


def finite(out) -> bool:
    vals = [out.propellers.n_left_rps, out.propellers.n_right_rps, out.psi_d_rad, out.u_d_mps,
            *out.diagnostics.values()]
    return all(math.isfinite(v) for v in vals)


def test_readme_loop_with_a_user_plant():
    """The README example: the controller drives a plant the user supplies, in a plain loop."""
    ctrl = SalvageController(PAPER_SIM, SalvageParams(workspace_radius_m=6.25, rapid_approach_enabled=False))
    plant = VesselPlant(PAPER_SIM)
    state = np.zeros(6)                      # x, y, psi, u, v, r
    target = (41.0, 43.0)
    n_left = n_right = 0.0
    p = PAPER_SIM.as_array()

    def my_boat(state, n_left_cmd, n_right_cmd, dt):  # the user's plant (here: the package model)
        nonlocal n_left, n_right
        n_left = actuate_propeller(n_left_cmd, n_left, p, dt)
        n_right = actuate_propeller(n_right_cmd, n_right, p, dt)
        return plant.advance(state, n_left, n_right, dt, Environment())

    for k in range(1200):
        t = 0.1 * k
        nav = Nav(*state)
        bearing, rng = polar(state[0], state[1], *target)
        out = ctrl.update(t, nav, bearing, rng)
        state = my_boat(state, out.propellers.n_left_rps, out.propellers.n_right_rps, 0.1)
    assert out.phase == "holding"
    assert math.hypot(target[0] - state[0], target[1] - state[1]) < 6.25


def test_waiting_before_the_first_observation():
    ctrl = terminal_controller()
    out = ctrl.update(0.0, VesselState())
    assert out.phase == "waiting" and out.propellers.n_left_rps == 0.0 == out.propellers.n_right_rps
    out = ctrl.update(0.1, VesselState(), 0.3, 20.0)
    assert out.phase == "terminal_tracking"
    assert [t.to_phase for t in ctrl.transitions] == [Phase.TERMINAL_TRACKING]


def test_bearing_frames_agree():
    psi = 0.7
    nav = VesselState(psi_rad=psi)
    glob = 1.1
    outs = []
    for frame, b in (("global", glob), ("body", glob - psi), ("body_cw", psi - glob)):
        ctrl = terminal_controller(bearing_frame=frame)
        for k in range(5):
            out = ctrl.update(0.1 * k, nav, b, 25.0)
        outs.append(out)
    for out in outs[1:]:
        assert out.psi_d_rad == pytest.approx(outs[0].psi_d_rad, abs=1e-12)
        assert out.diagnostics["target_x_est_m"] == pytest.approx(outs[0].diagnostics["target_x_est_m"])
    # The per-call override wins over the parameter.
    ctrl = terminal_controller(bearing_frame="global")
    out = ctrl.update(0.0, nav, glob - psi, 25.0, bearing_frame="body")
    assert out.diagnostics["target_x_est_m"] == pytest.approx(25.0 * math.cos(glob))


@pytest.mark.parametrize(
    ("bearing", "rng", "code", "field"),
    [
        (float("nan"), 10.0, 2, "target_bearing_rad"),
        (float("inf"), 10.0, 2, "target_bearing_rad"),
        (0.3, float("nan"), 3, "target_range_m"),
        (0.3, float("inf"), 3, "target_range_m"),
        (0.3, -1.0, 4, "target_range_m"),
        (0.3, 1e6, 4, "target_range_m"),
        (0.3, None, 1, "target_range_m"),
        (None, 10.0, 1, "target_bearing_rad"),
    ],
)
def test_bad_observation_is_rejected_and_treated_as_missing(bearing, rng, code, field):
    ctrl = terminal_controller()
    for k in range(10):
        ctrl.update(0.1 * k, VesselState(), 0.3, 10.0)
    before = ctrl.estimator.position_m
    out = ctrl.update(1.0, VesselState(), bearing, rng)
    assert out.diagnostics["obs_rejected"] == 1.0 and out.diagnostics["reject_code"] == float(code)
    assert out.diagnostics["target_seen"] == 0.0
    assert isinstance(ctrl.last_rejection, MeasurementError) and ctrl.last_rejection.field == field
    assert code in REJECT_CODES
    assert finite(out)
    assert ctrl.estimator.position_m == pytest.approx(before, abs=1e-9)   # nothing fused
    out = ctrl.update(1.1, VesselState(), 0.3, 10.0)
    assert out.diagnostics["obs_rejected"] == 0.0 and ctrl.last_rejection is None


def test_outlier_is_rejected_by_the_gate():
    ctrl = terminal_controller()
    for k in range(20):
        ctrl.update(0.1 * k, VesselState(), 0.3, 20.0)
    out = ctrl.update(2.0, VesselState(), 0.3, 45.0)
    assert out.diagnostics["reject_code"] == 5.0 and "sigma" in str(ctrl.last_rejection)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), None, "1.0", True])
def test_bad_navigation_raises_and_changes_nothing(bad):
    ctrl = terminal_controller()
    ctrl.update(0.0, VesselState(), 0.3, 20.0)
    est_before = ctrl.estimator.x.copy()
    nav = Nav(0.0, bad, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(MeasurementError) as info:
        ctrl.update(0.1, nav, 0.3, 20.0)
    assert info.value.field == "nav.y_m"
    assert np.array_equal(ctrl.estimator.x, est_before)
    assert finite(ctrl.update(0.1, VesselState(), 0.3, 20.0))


def test_bad_control_interval():
    ctrl = terminal_controller()
    ctrl.update(0.0, VesselState(), 0.3, 20.0)
    with pytest.raises(MeasurementError, match="dt_s"):
        ctrl.update(0.0, VesselState(), 0.3, 20.0)             # same time stamp: dt = 0
    with pytest.raises(MeasurementError, match="dt_s"):
        ctrl.update(5e-324, VesselState(), 0.3, 20.0)          # a hair later: below min_dt_s
    with pytest.raises(MeasurementError, match="t_s.*backwards"):
        ctrl.update(-1.0, VesselState(), 0.3, 20.0)            # time went backwards: re-based
    assert finite(ctrl.update(-0.9, VesselState(), 0.3, 20.0))  # measured from the new base
    with pytest.raises(MeasurementError, match="dt_s"):
        ctrl.update(5.0, VesselState(), 0.3, 20.0)             # a 5.9 s gap > max_dt_s = 1 s
    out = ctrl.update(5.1, VesselState(), 0.3, 20.0)           # the late stamp is the new reference
    assert finite(out)
    with pytest.raises(MeasurementError, match="t_s"):
        ctrl.update(float("nan"), VesselState(), 0.3, 20.0)
    with pytest.raises(MeasurementError, match="dt_s"):
        ctrl.step(type("O", (), {"t_s": 6.0, "vessel": VesselState(), "target_bearing_rad": None,
                                 "target_range_m": None})(), float("nan"))


def test_lost_target_coasts_then_stops():
    ctrl = terminal_controller(water_velocity_model="none", lost_timeout_s=10.0)
    nav = VesselState()
    # A target moving north at 0.4 m/s, seen for 30 s.
    for k in range(300):
        t = 0.1 * k
        ctrl.update(t, nav, *polar(0.0, 0.0, 30.0, 0.4 * t))
    x_seen, y_seen = ctrl.estimator.position_m
    vy = ctrl.estimator.velocity_mps[1]
    assert vy == pytest.approx(0.4, abs=0.02)
    # Not seen: the estimate is propagated with its velocity, the guidance goes on...
    for k in range(300, 399):
        out = ctrl.update(0.1 * k, nav)
    assert out.phase != "target_lost" and out.diagnostics["target_seen"] == 0.0
    assert out.diagnostics["target_y_est_m"] == pytest.approx(y_seen + vy * 9.9, abs=1e-6)
    # ...until the lost timeout: zero propeller command, phase TARGET_LOST.
    for k in range(399, 420):
        out = ctrl.update(0.1 * k, nav)
    assert out.phase == "target_lost"
    assert out.propellers.n_left_rps == 0.0 and out.propellers.n_right_rps == 0.0
    assert finite(out)
    # Seen again: back to work (the estimator restarts from the new observation).
    out = ctrl.update(42.0, nav, *polar(0.0, 0.0, 30.0, 16.8))
    assert out.phase == "terminal_tracking"
    assert out.diagnostics["target_y_est_m"] == pytest.approx(16.8, abs=1e-6)
    assert [t.to_phase for t in ctrl.transitions][-2:] == [Phase.TARGET_LOST, Phase.TERMINAL_TRACKING]


def test_target_faster_than_the_boat():
    # A target running away at 4 m/s, faster than terminal_speed_max (3 m/s): the boat chases at
    # its cap, reports target_outrunning, never holds, never produces a NaN.
    ctrl = terminal_controller(water_velocity_model="none")
    env = Environment(target=TargetMotion(20.0, 0.0, 4.0, 0.0))
    res = simulate(ctrl, VesselPlant(PAPER_SIM), VesselState(), 60.0, 0.1, env)
    dist = np.hypot(res.target_xy_m[:, 0] - res.x_m, res.target_xy_m[:, 1] - res.y_m)
    assert dist[-1] > dist[0] + 50.0 and dist[-1] > dist[-100]   # it keeps running away
    assert res.diagnostics["target_outrunning"][-100:].min() == 1.0
    assert "holding" not in set(res.phase)
    assert np.all(np.isfinite(res.states)) and np.all(np.isfinite(res.n_cmd_rps))
    assert res.u_d_mps.max() <= 3.0 + 1e-9


def test_rejects_an_auxiliary_circle_inside_the_hull():
    with pytest.raises(ParameterError, match="inside the hull"):
        SalvageController(PAPER_SIM, SalvageParams(workspace_radius_m=0.9))


def _manual_loop(scenario, use_dt: bool):
    """The real-boat API driven by hand against the plant, exactly like the simulator does."""
    ctrl = build_controller(scenario)
    env = KIND_HANDLERS[scenario.kind].environment(scenario)
    plant = scenario.plant
    p = scenario.vessel.as_array()
    dt = scenario.dt_control_s
    n_steps = int(round(scenario.duration_s / dt))
    x = scenario.initial_state.as_array()
    n_l = n_r = 0.0
    states = np.empty((n_steps, 6))
    for k in range(n_steps):
        t = k * dt
        states[k] = x
        seen = env.observe_target(t, x[0], x[1], None)
        b, r = seen if seen is not None else (None, None)
        out = ctrl.update(t, Nav(*x), b, r, dt_s=dt if use_dt else None)
        n_l = actuate_propeller(out.propellers.n_left_rps, n_l, p, dt)
        n_r = actuate_propeller(out.propellers.n_right_rps, n_r, p, dt)
        x = plant.advance(x, n_l, n_r, dt, env, p)
    return states


@pytest.mark.parametrize(("name", "duration_s"), [("target-stationary", 120.0), ("mission", 110.0)])
def test_real_boat_api_reproduces_the_scenario_run(name, duration_s):
    scenario = dataclasses.replace(load_scenario(name), duration_s=duration_s)
    reference = run_scenario(scenario).result.states
    exact = _manual_loop(scenario, use_dt=True)
    assert np.array_equal(exact, reference)                      # bit-identical
    from_clock = _manual_loop(scenario, use_dt=False)           # dt from the time stamps
    assert np.max(np.abs(from_clock - reference)) < 1e-9
