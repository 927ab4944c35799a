"""PID heading and speed controller (eqs. 21-23) and the paper's controller experiments."""

from __future__ import annotations

import math

import numpy as np
import pytest

from usv_salvage.controller import (
    N_CONTROLLER_STATE,
    HeadingSpeedController,
    controller_step,
)
from usv_salvage.errors import ParameterError
from usv_salvage.params import PAPER_SIM, TABLE1_GAINS, ControllerGains
from usv_salvage.scenarios import load_scenario, run_scenario


def test_mixing_signs_and_sum():
    g = ControllerGains(k_vp=2.0, k_vi=0.0, k_vd=0.0, k_hp=1.0, k_hi=0.0, k_hd=0.0).as_array()
    cs = np.zeros(N_CONTROLLER_STATE)
    p = PAPER_SIM.as_array()
    # heading error +0.5 rad (turn towards larger psi = port): right propeller faster
    nl, nr, e_u, e_psi, sat = controller_step(cs, g, p, 1.0, 0.5, 0.0, 0.0, 0.1)
    assert e_u == 1.0 and e_psi == 0.5 and not sat
    assert nl == pytest.approx(0.5 * 2.0 - 0.5) and nr == pytest.approx(0.5 * 2.0 + 0.5)
    assert nl + nr == pytest.approx(2.0)  # n_v = n_l + n_r


def test_heading_error_is_wrapped():
    ctl = HeadingSpeedController(PAPER_SIM)
    ctl.step(0.0, math.pi - 0.1, 0.0, -math.pi + 0.1, 0.1)
    assert ctl.last_heading_error_rad == pytest.approx(-0.2, abs=1e-12)


def test_no_derivative_kick_on_first_step():
    g = ControllerGains(k_vp=0.0, k_vi=0.0, k_vd=5.0, k_hp=0.0, k_hi=0.0, k_hd=5.0).as_array()
    cs = np.zeros(N_CONTROLLER_STATE)
    p = PAPER_SIM.as_array()
    nl, nr, *_ = controller_step(cs, g, p, 3.0, 1.0, 0.0, 0.0, 0.1)
    assert nl == 0.0 and nr == 0.0
    nl, nr, *_ = controller_step(cs, g, p, 3.0, 1.0, 0.0, 0.0, 0.1)  # constant error: no D either
    assert nl == 0.0 and nr == 0.0


def test_anti_windup_stops_integration_in_saturation():
    ctl = HeadingSpeedController(PAPER_SIM)
    for _ in range(500):  # huge speed error, the boat does not move: saturated throughout
        cmd = ctl.step(100.0, 0.0, 0.0, 0.0, 0.1)
        assert cmd.saturated
        assert abs(cmd.n_left_rps) <= PAPER_SIM.n_max_rps and abs(cmd.n_right_rps) <= 15.0
    assert ctl.state[0] < 1.0  # no integral wind-up despite 500 saturated steps


def test_reset_restores_initial_behaviour():
    ctl = HeadingSpeedController(PAPER_SIM)
    first = ctl.step(1.0, 0.3, 0.0, 0.0, 0.1)
    for _ in range(20):
        ctl.step(1.0, 0.3, 0.2, 0.1, 0.1)
    ctl.reset()
    assert ctl.step(1.0, 0.3, 0.0, 0.0, 0.1) == first


def test_bad_controller_inputs_are_rejected():
    ctl = HeadingSpeedController(PAPER_SIM)
    with pytest.raises(ParameterError, match="psi_rad"):
        ctl.step(1.0, 0.0, 0.0, float("nan"), 0.1)
    with pytest.raises(ParameterError, match="dt_s"):
        ctl.step(1.0, 0.0, 0.0, 0.0, 0.0)


def test_paper_gains_are_table1():
    assert TABLE1_GAINS.as_array().tolist() == [9.0, 0.08, 0.7, 5.0, 0.01, 1.0]


@pytest.fixture(scope="module")
def runs():
    return {name: run_scenario(load_scenario(name)) for name in ("controller-1ms", "controller-0ms")}


def test_controller_1ms_meets_fig12(runs):
    s = runs["controller-1ms"].summary
    assert s["heading_error_max_rad"] < 0.15
    assert abs(s["speed_final_mps"] - 1.0) < 0.05
    assert s["propeller_sum_std_rps"] < 0.5  # the sum of propeller speeds stays nearly constant


def test_controller_0ms_meets_fig13(runs):
    s = runs["controller-0ms"].summary
    assert s["heading_error_max_rad"] < 0.25
    assert abs(s["speed_final_mps"]) < 0.05
    assert s["propellers_opposite"]
    assert s["heading_error_max_rad"] > runs["controller-1ms"].summary["heading_error_max_rad"]


@pytest.mark.parametrize("name", ["controller-1ms", "controller-0ms"])
def test_saturation_and_rate_limit_never_exceeded(runs, name):
    r = runs[name].result
    v = PAPER_SIM
    assert np.max(np.abs(r.n_act_rps)) <= v.n_max_rps + 1e-12
    assert np.max(np.abs(r.n_cmd_rps)) <= v.n_max_rps + 1e-12
    rate = np.abs(np.diff(np.vstack([[0.0, 0.0], r.n_act_rps]), axis=0)) / 0.1
    assert np.max(rate) <= v.ndot_max_rps2 + 1e-9
