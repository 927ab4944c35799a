"""Physics of the 3-DOF vessel model and its integrator."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from usv_salvage.model import (
    actuate_propeller,
    advance_batch,
    advance_state,
    propeller_thrust_n,
    state_derivative_batch,
    vessel_derivative,
)
from usv_salvage.params import PAPER_EXPERIMENT, PAPER_SIM


def run_open_loop(p, n_left, n_right, duration_s, state=None, current=(0.0, 0.0), dt=0.1, n_sub=5):
    s = np.zeros(6) if state is None else np.array(state, dtype=float)
    for _ in range(int(round(duration_s / dt))):
        advance_state(s, n_left, n_right, p, current[0], current[1], dt, n_sub, s)
    return s


def test_thrust_formula(p):
    # F = rho n|n| D^4 K_T (eq. 29): 1000 * 10^2 * 0.1^4 * 0.32 = 3.2 N, sign follows n.
    assert propeller_thrust_n(10.0, p) == pytest.approx(3.2, rel=1e-12)
    assert propeller_thrust_n(-10.0, p) == pytest.approx(-3.2, rel=1e-12)


def test_equal_propellers_give_no_yaw(p):
    s = run_open_loop(p, 4.0, 4.0, 120.0, state=[0, 0, 0.7, 0, 0, 0])
    assert s[5] == 0.0 and s[2] == pytest.approx(0.7, abs=1e-15)
    # and the track is a straight line along the heading
    assert math.atan2(s[1], s[0]) == pytest.approx(0.7, abs=1e-12)


def test_right_propeller_harder_turns_to_port(p):
    # right = starboard propeller; pushing harder turns the bow counter-clockwise (r > 0)
    s = run_open_loop(p, 2.0, 4.0, 5.0)
    assert s[5] > 0.0 and s[2] > 0.0


@given(nl=st.floats(-15, 15), nr=st.floats(-15, 15), psi0=st.floats(-3, 3))
@settings(max_examples=30, deadline=None)
def test_mirrored_commands_give_mirrored_motion(nl, nr, psi0):
    p = PAPER_SIM.as_array()
    a = run_open_loop(p, nl, nr, 20.0, state=[0, 0, psi0, 0, 0, 0])
    b = run_open_loop(p, nr, nl, 20.0, state=[0, 0, -psi0, 0, 0, 0])
    # mirror about the x axis: y -> -y, psi -> -psi, v -> -v, r -> -r
    np.testing.assert_allclose(b, a * np.array([1, -1, -1, 1, -1, -1]), atol=1e-9)


@pytest.mark.parametrize("vessel", [PAPER_SIM, PAPER_EXPERIMENT], ids=lambda v: v.name)
@pytest.mark.parametrize("n_rps", [2.0, 5.0, 9.0])
def test_steady_surge_speed_is_thrust_equals_drag(vessel, n_rps):
    p = vessel.as_array()
    tau = vessel.m_u_kg / vessel.x_u_kgps  # surge time constant
    s = run_open_loop(p, n_rps, n_rps, 12 * tau, dt=0.5)
    expected = (1 - vessel.thrust_deduction) * 2 * vessel.thrust_coeff_ns2 * n_rps**2 / vessel.x_u_kgps
    assert s[3] == pytest.approx(expected, rel=1e-4)
    assert vessel.steady_speed_mps(n_rps) == pytest.approx(expected, rel=1e-12)


def _manoeuvre_error(p, n_sub):
    # Piecewise-constant propeller schedule: accelerate, turn, spin with one propeller reversed.
    schedule = [(0.0, 20.0, 6.0, 6.0), (20.0, 40.0, 3.0, 9.0), (40.0, 60.0, -5.0, 8.0)]
    s = np.zeros(6)
    ref = np.zeros(6)
    for t0, t1, nl, nr in schedule:
        for _ in range(int(round((t1 - t0) / 0.1))):
            advance_state(s, nl, nr, p, 0.2, -0.1, 0.1, n_sub, s)

        def f(t, x, nl=nl, nr=nr):
            return np.array(vessel_derivative.py_func(x[2], x[3], x[4], x[5], nl, nr, p, 0.2, -0.1))

        ref = solve_ivp(f, (t0, t1), ref, rtol=1e-11, atol=1e-11, method="DOP853").y[:, -1]
    return np.max(np.abs(s - ref))


def test_integrator_agrees_with_solve_ivp_on_a_manoeuvre(p):
    # Default sub-step 0.02 s (5 per control period): within 1e-4 over 60 s of a manoeuvre that
    # ends spinning at 4.3 rad/s (24 rad of heading), and fourth-order convergence when halved.
    err_02 = _manoeuvre_error(p, 5)
    err_01 = _manoeuvre_error(p, 10)
    assert err_02 < 1e-4
    assert err_01 < err_02 / 10.0


def test_stable_at_5mps_with_heading_changes(p):
    """Forward Euler at the 0.1 s control period diverges here; RK4 sub-steps must not."""
    from usv_salvage.controller import HeadingSpeedController

    ctl = HeadingSpeedController(PAPER_SIM)
    s = np.zeros(6)
    n = [0.0, 0.0]
    for k in range(3000):
        t = 0.1 * k
        psi_d = 1.2 * math.copysign(1.0, math.sin(0.02 * t))  # heading steps of 2.4 rad
        cmd = ctl.step(5.0, psi_d, s[3], s[2], 0.1)
        n[0] = actuate_propeller(cmd.n_left_rps, n[0], p, 0.1)
        n[1] = actuate_propeller(cmd.n_right_rps, n[1], p, 0.1)
        advance_state(s, n[0], n[1], p, 0.0, 0.0, 0.1, 5, s)
        assert np.all(np.isfinite(s))
    assert abs(s[3]) < 8.0 and abs(s[5]) < 3.0


def test_forward_euler_at_control_period_would_diverge(p):
    """Documents why sub-stepping exists: one Euler step of 0.1 s per period is unstable at 5 m/s."""
    s = np.array([0.0, 0.0, 0.0, 5.0, 0.0, 0.05])
    for _ in range(200):
        d = np.array(vessel_derivative.py_func(s[2], s[3], s[4], s[5], 7.4, 7.5, p, 0.0, 0.0))
        s = s + 0.1 * d
        if not np.all(np.isfinite(s)) or abs(s[5]) > 1e3:
            break
    assert not np.all(np.isfinite(s)) or abs(s[5]) > 1e3


def test_no_thrust_boat_drifts_with_current(p):
    s = run_open_loop(p, 0.0, 0.0, 200.0, state=[0, 0, 0.3, 0.0, 0.0, 0.0], current=(0.4, -0.2))
    # accelerated by drag towards the water's velocity (surge time constant ~85 s)
    u_c = 0.4 * math.cos(0.3) - 0.2 * math.sin(0.3)
    assert s[3] == pytest.approx(u_c, abs=0.05)
    # a boat already moving with the water, yawing, keeps drifting exactly with it
    cx, cy, psi = 0.4, -0.2, 0.3
    u0 = cx * math.cos(psi) + cy * math.sin(psi)
    v0 = -cx * math.sin(psi) + cy * math.cos(psi)
    start = [0, 0, psi, u0, v0, 0.0]
    s = run_open_loop(p, 0.0, 0.0, 50.0, state=start, current=(cx, cy))
    np.testing.assert_allclose(s[:2], [cx * 50, cy * 50], atol=1e-9)


def test_rate_limit_and_saturation():
    p = PAPER_SIM.as_array()
    assert actuate_propeller(100.0, 0.0, p, 0.1) == pytest.approx(0.5)  # 5 r/s^2 * 0.1 s
    assert actuate_propeller(100.0, 14.8, p, 0.1) == pytest.approx(15.0)  # saturation
    assert actuate_propeller(-100.0, -14.9, p, 0.1) == pytest.approx(-15.0)
    assert actuate_propeller(3.0, 2.9, p, 0.1) == pytest.approx(3.0)


def test_batch_matches_scalar_kernel(p):
    rng = np.random.default_rng(1)
    states = rng.normal(size=(7, 6))
    n = rng.uniform(-10, 10, size=(7, 2))
    cur = rng.normal(scale=0.3, size=(7, 2))
    batch = advance_batch(states, n, p, 0.1, 5, cur)
    for i in range(7):
        one = states[i].copy()
        advance_state(one, n[i, 0], n[i, 1], p, cur[i, 0], cur[i, 1], 0.1, 5, one)
        np.testing.assert_allclose(batch[i], one, atol=1e-12)
    d = state_derivative_batch(states, n, p, cur)
    assert d.shape == (7, 6)


def test_compiled_and_interpreted_kernels_agree(p):
    s = np.array([1.0, 2.0, 0.4, 3.0, 0.2, 0.1])
    a = np.empty(6)
    b = np.empty(6)
    advance_state(s, 4.0, 6.0, p, 0.1, 0.2, 0.1, 5, a)
    advance_state.py_func(s, 4.0, 6.0, p, 0.1, 0.2, 0.1, 5, b)
    np.testing.assert_allclose(a, b, atol=1e-12)
