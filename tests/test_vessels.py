"""The general 3-DOF model, the one vessel interface, presets and capabilities."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from usv_salvage.errors import ParameterError
from usv_salvage.model import actuate_propeller, advance_state, propeller_thrust_n, vessel_derivative
from usv_salvage.vessels import (
    PAPER_EXPERIMENT,
    PAPER_SIM,
    PAPER_SIM_YV16,
    SMALL_BOAT,
    VESSEL_PRESETS,
    GeneralVesselParams,
    capabilities,
    vessel_from_mapping,
    vessel_preset,
    vessel_to_dict,
)

# A general vessel with every term switched on (coupled mass, cross damping, quadratic damping,
# asymmetric thrust, lag, disturbance), for the structural tests.
FULL = SMALL_BOAT.replace(name="full", m_vr_kgm=9.0, y_r_kgmps=12.0, n_v_kgmps=-7.0, x_uu_kgpm=20.0,
                          thrust_deduction=0.1, disturbance_x_n=3.0, disturbance_y_n=-2.0,
                          disturbance_n_nm=0.5)


def matrix_derivative(vessel: GeneralVesselParams, nu, n_l, n_r):
    """M^-1 (tau - C(nu) nu - D(nu) nu) with explicit matrices (Fossen 2021, eqs. 6.95-6.101)."""
    u, v, r = nu
    m11, m22, m23, m33 = vessel.m_u_kg, vessel.m_v_kg, vessel.m_vr_kgm, vessel.m_r_kgm2
    M = np.array([[m11, 0, 0], [0, m22, m23], [0, m23, m33]])
    C = np.array([[0, 0, -m22 * v - m23 * r], [0, 0, m11 * u], [m22 * v + m23 * r, -m11 * u, 0]])
    D = np.array([[vessel.x_u_kgps + vessel.x_uu_kgpm * abs(u), 0, 0],
                  [0, vessel.y_v_kgps + vessel.y_vv_kgpm * abs(v), vessel.y_r_kgmps],
                  [0, vessel.n_v_kgmps, vessel.n_r_kgm2ps + vessel.n_rr_kgm2 * abs(r)]])

    def thrust(n):
        return (vessel.k_ahead_ns2 if n >= 0 else vessel.k_astern_ns2) * n * abs(n)

    f_l, f_r = thrust(n_l), thrust(n_r)
    tau = np.array([(1 - vessel.thrust_deduction) * (f_l + f_r) + vessel.disturbance_x_n,
                    vessel.disturbance_y_n,
                    vessel.prop_half_spacing_m * (f_r - f_l) + vessel.disturbance_n_nm])
    return np.linalg.solve(M, tau - C @ np.asarray(nu) - D @ np.asarray(nu))


@given(u=st.floats(-2, 4), v=st.floats(-1, 1), r=st.floats(-1, 1), nl=st.floats(-16, 16),
       nr=st.floats(-16, 16))
@settings(max_examples=60, deadline=None)
def test_general_model_is_fossens_matrix_form(u, v, r, nl, nr):
    d = vessel_derivative(0.3, u, v, r, nl, nr, FULL.as_array(), 0.0, 0.0)
    np.testing.assert_allclose(d[3:], matrix_derivative(FULL, (u, v, r), nl, nr), rtol=1e-9, atol=1e-9)


@given(u=st.floats(-2, 4), v=st.floats(-1, 1), r=st.floats(-1, 1))
@settings(max_examples=40, deadline=None)
def test_coriolis_does_no_work_damping_removes_energy(u, v, r):
    """With no thrust and no disturbance, dT/dt = -nu . D(nu) nu <= 0 (C is skew-symmetric)."""
    vessel = FULL.without_disturbance()
    d = np.array(vessel_derivative(0.0, u, v, r, 0.0, 0.0, vessel.as_array(), 0.0, 0.0)[3:])
    m = np.array([[vessel.m_u_kg, 0, 0], [0, vessel.m_v_kg, vessel.m_vr_kgm],
                  [0, vessel.m_vr_kgm, vessel.m_r_kgm2]])
    nu = np.array([u, v, r])
    dT = nu @ m @ d
    damping = (vessel.x_u_kgps * u * u + vessel.x_uu_kgpm * abs(u) * u * u
               + vessel.y_v_kgps * v * v + vessel.y_vv_kgpm * abs(v) * v * v + vessel.y_r_kgmps * v * r
               + vessel.n_v_kgmps * r * v + vessel.n_r_kgm2ps * r * r + vessel.n_rr_kgm2 * abs(r) * r * r)
    assert dT == pytest.approx(-damping, rel=1e-9, abs=1e-9)


def test_munk_moment_turns_a_sliding_hull():
    """(m_u - m_v) u v: a hull moving ahead with sway to port (v > 0) yaws to starboard when the
    sway added mass exceeds the surge one (the textbook Munk moment, absent in the printed model)."""
    boat = SMALL_BOAT.replace(n_v_kgmps=0.0, y_r_kgmps=0.0, m_vr_kgm=0.0)
    d = vessel_derivative(0.0, 2.0, 0.3, 0.0, 0.0, 0.0, boat.as_array(), 0.0, 0.0)
    assert d[5] == pytest.approx((boat.m_u_kg - boat.m_v_kg) * 2.0 * 0.3 / boat.m_r_kgm2, rel=1e-12)
    assert d[5] < 0.0


@pytest.mark.parametrize("vessel", list(VESSEL_PRESETS.values()), ids=lambda v: v.name)
def test_every_model_kind_mirrors_and_equal_thrust_does_not_yaw(vessel):
    p = vessel.as_array()

    def run(nl, nr, psi0):
        s = np.array([0.0, 0.0, psi0, 0.0, 0.0, 0.0])
        for _ in range(200):
            advance_state(s, nl, nr, p, 0.0, 0.0, 0.1, 5, s)
        return s

    a, b = run(0.3 * vessel.n_max_rps, 0.6 * vessel.n_max_rps, 0.4), run(0.6 * vessel.n_max_rps,
                                                                          0.3 * vessel.n_max_rps, -0.4)
    np.testing.assert_allclose(b, a * np.array([1, -1, -1, 1, -1, -1]), atol=1e-9)
    s = run(0.5 * vessel.n_max_rps, 0.5 * vessel.n_max_rps, 0.7)
    assert s[5] == pytest.approx(0.0, abs=1e-12)
    assert math.atan2(s[1], s[0]) == pytest.approx(0.7, abs=1e-9)


def test_general_integrator_matches_solve_ivp():
    p = FULL.as_array()
    n_l, n_r = 9.0, 14.0
    cur = (0.2, -0.1)

    def f(_t, s):
        return np.array(vessel_derivative(s[2], s[3], s[4], s[5], n_l, n_r, p, *cur))

    ref = solve_ivp(f, (0.0, 20.0), np.array([0, 0, 0.2, 0.5, 0.1, 0.0]), rtol=1e-11, atol=1e-11).y[:, -1]
    s = np.array([0, 0, 0.2, 0.5, 0.1, 0.0])
    for _ in range(200):
        advance_state(s, n_l, n_r, p, cur[0], cur[1], 0.1, 5, s)
    np.testing.assert_allclose(s, ref, atol=1e-6)


def test_no_thrust_drifts_with_the_water():
    boat = FULL.without_disturbance()
    p = boat.as_array()
    s = np.zeros(6)
    for _ in range(1200):
        advance_state(s, 0.0, 0.0, p, 0.3, -0.2, 0.1, 5, s)
    vx = s[3] * math.cos(s[2]) - s[4] * math.sin(s[2])
    vy = s[3] * math.sin(s[2]) + s[4] * math.cos(s[2])
    assert (vx, vy) == pytest.approx((0.3, -0.2), abs=1e-4)


@pytest.mark.parametrize("boat", ["full", "paper-sim"])
def test_a_gust_carries_a_boat_without_thrust_with_the_water_and_the_target(boat):
    """A floating hull and a floating target in the same gusty water stay where they are relative
    to each other: the plant carries the hull with the water's change (Froude-Krylov); without
    that, paper-sim's hull drifts 0.85 m from the target in a minute of this gust."""
    from usv_salvage.params import PAPER_SIM
    from usv_salvage.sim.environment import Environment, Gust, TargetMotion
    from usv_salvage.sim.plant import VesselPlant

    vessel = FULL.without_disturbance() if boat == "full" else PAPER_SIM
    env = Environment.from_current(0.3, 0.5, gust=Gust(0.1, 30.0, 1.2, 0.0))
    plant = VesselPlant(vessel)
    start = np.array([0.0, 0.0, 0.7, *(0.0,) * 3])
    # start at rest in the water: the over-ground velocity is the current's at t = 0
    cx, cy = env.current_at(0.0)
    start[3], start[4] = cx * math.cos(0.7) + cy * math.sin(0.7), -cx * math.sin(0.7) + cy * math.cos(0.7)
    plant.reset(start)
    target = TargetMotion(3.0, -2.0, env.current_x_mps, env.current_y_mps, env.gust)
    gaps = []
    for k in range(600):
        x, _nl, _nr = plant.step(0.1 * k, 0.0, 0.0, 0.1, env)
        tx, ty = target.position(0.1 * (k + 1))
        gaps.append(math.hypot(tx - x[0] - 3.0, ty - x[1] + 2.0))
    assert max(gaps) < 0.02, max(gaps)


def test_ahead_astern_thrust_and_lag():
    p = SMALL_BOAT.as_array()
    assert propeller_thrust_n(10.0, p) == pytest.approx(SMALL_BOAT.k_ahead_ns2 * 100.0, rel=1e-12)
    assert propeller_thrust_n(-10.0, p) == pytest.approx(-SMALL_BOAT.k_astern_ns2 * 100.0, rel=1e-12)
    # First-order lag (tau = 0.1 s) below the rate limit: the exact discrete step.
    boat = SMALL_BOAT.replace(ndot_max_rps2=1000.0, prop_lag_s=0.5)
    q = boat.as_array()
    n = 0.0
    for _ in range(10):
        n = actuate_propeller(10.0, n, q, 0.1)
    assert n == pytest.approx(10.0 * (1.0 - math.exp(-1.0 / 0.5)), rel=1e-12)
    # The rate limit still caps the lagged step.
    assert actuate_propeller(16.0, 0.0, SMALL_BOAT.replace(prop_lag_s=0.01).as_array(), 0.1) == \
        pytest.approx(0.1 * SMALL_BOAT.ndot_max_rps2, rel=1e-12)


def test_printed_kind_keeps_the_paper_arithmetic():
    """The printed model's derivative is eq. 7 as printed, term by term."""
    p, ves = PAPER_SIM.as_array(), PAPER_SIM
    u, v, r, nl, nr = 3.0, 0.2, 0.1, 10.0, 12.0
    k = ves.thrust_coeff_ns2
    fl, fr = k * nl * nl, k * nr * nr
    d = vessel_derivative(0.0, u, v, r, nl, nr, p, 0.0, 0.0)
    assert d[3] == pytest.approx(ves.m_v_kg / ves.m_u_kg * v * r - ves.x_u_kgps / ves.m_u_kg * u
                                 + (1 - ves.thrust_deduction) * (fl + fr) / ves.m_u_kg, rel=1e-14)
    assert d[5] == pytest.approx((ves.m_u_kg - ves.m_v_kg) / ves.m_r_kgm2 * u * r
                                 - ves.n_r_kgm2ps / ves.m_r_kgm2 * r
                                 + (1 + ves.yaw_moment_coeff) * ves.prop_half_spacing_m * (fr - fl)
                                 / ves.m_r_kgm2, rel=1e-14)


def test_presets_and_roundtrip():
    assert vessel_preset("small-boat") is SMALL_BOAT
    assert PAPER_SIM_YV16.y_v_kgps == 16.0 and PAPER_SIM_YV16.m_u_kg == PAPER_SIM.m_u_kg
    for vessel in VESSEL_PRESETS.values():
        again = vessel_from_mapping(vessel_to_dict(vessel))
        assert again == vessel and type(again) is type(vessel)
    with pytest.raises(ParameterError, match="model"):
        vessel_from_mapping({"model": "submarine"})
    with pytest.raises(ParameterError, match="m_vr_kgm"):
        SMALL_BOAT.replace(m_vr_kgm=1e3)
    with pytest.raises(ParameterError, match="beam_m"):
        SMALL_BOAT.replace(beam_m=3.0)
    with pytest.raises(ParameterError, match="prop_half_spacing_m"):
        PAPER_SIM.replace(prop_half_spacing_m=2.0)


def test_small_boat_is_the_published_otter():
    """6 knots top speed and 24.4 kgf of ahead bollard thrust (MSS otter.m), 2.0 x 1.08 m, 80 kg."""
    caps = capabilities(SMALL_BOAT)
    assert caps.top_speed_mps == pytest.approx(6 * 0.5144, rel=1e-9)
    assert 2 * propeller_thrust_n(SMALL_BOAT.n_max_rps, SMALL_BOAT.as_array()) == pytest.approx(24.4 * 9.81)
    assert SMALL_BOAT.length_m == 2.0 and SMALL_BOAT.beam_m == 1.08
    assert caps.top_speed_astern_mps < caps.top_speed_mps  # astern thrust is weaker


@pytest.mark.parametrize("vessel", [PAPER_SIM, PAPER_EXPERIMENT, SMALL_BOAT], ids=lambda v: v.name)
def test_capabilities_agree_with_direct_simulation(vessel):
    caps = capabilities(vessel)
    assert caps.top_speed_mps == pytest.approx(vessel.steady_speed_mps(vessel.n_max_rps), rel=1e-9)
    # Stopping from cruise, re-simulated here with the actuator in the loop at 0.05 s.
    p = vessel.as_array()
    s = np.array([0.0, 0.0, 0.0, caps.cruise_speed_mps, 0.0, 0.0])
    nl = nr = caps.cruise_propeller_rps
    t = 0.0
    while s[3] > 0.0:
        nl = actuate_propeller(-vessel.n_max_rps, nl, p, 0.05)
        nr = actuate_propeller(-vessel.n_max_rps, nr, p, 0.05)
        advance_state(s, nl, nr, p, 0.0, 0.0, 0.05, 3, s)
        t += 0.05
    assert caps.stopping_distance_m == pytest.approx(s[0], rel=0.05)
    assert caps.stopping_time_s == pytest.approx(t, rel=0.05)
    assert caps.spin_rate_radps > 0.0 and caps.min_turn_radius_m > 0.0
    # The tightest turn keeps the cruise speed.
    assert caps.turn_rate_at_cruise_radps * caps.min_turn_radius_m >= 0.99 * caps.cruise_speed_mps


def test_cruise_above_top_speed_is_an_error():
    with pytest.raises(ParameterError, match="top speed"):
        capabilities(SMALL_BOAT, cruise_speed_mps=5.0)
