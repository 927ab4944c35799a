"""Guidance laws: one contract suite over every law, LOS/ILOS/ALOS behaviour, compiled kernels."""

from __future__ import annotations

import math

import numpy as np
import pytest

from usv_salvage.controller import HeadingSpeedController
from usv_salvage.errors import ParameterError
from usv_salvage.guidance import (
    LAW_NAMES,
    PathFollowingSystem,
    make_guidance,
)
from usv_salvage.guidance import kernels as K
from usv_salvage.guidance.closed_loop import L_CTE, run_closed_loop
from usv_salvage.guidance.defaults import law_defaults, shipped_defaults
from usv_salvage.guidance.laws import readonly_table
from usv_salvage.params import PAPER_SIM, TABLE1_GAINS
from usv_salvage.paths import DubinsPath, LinePath
from usv_salvage.sim import Environment, VesselPlant, simulate
from usv_salvage.types import VesselState

LINE = LinePath((0.0, 0.0), (3000.0, 0.0))
LONG_LINE = LinePath((0.0, 0.0), (5000.0, 0.0))
# Straight-line convergence is checked at 1 m/s: at 3-5 m/s the printed model with Table 1 gains
# makes LOS with Delta = 13 m unstable (measured; see the report), which is a property of the
# plant and controller, not of the guidance contract.
SLOW_MPS = 1.0


def law(name: str, **kw):
    return make_guidance(name, PAPER_SIM, TABLE1_GAINS, **kw)


def states_near_line(n: int = 30) -> list[VesselState]:
    rng = np.random.default_rng(7)
    return [VesselState(float(10.0 * i), float(rng.uniform(-20, 20)), float(rng.uniform(-1, 1)),
                        float(rng.uniform(0, 5)), float(rng.uniform(-1, 1)), float(rng.uniform(-0.1, 0.1)))
            for i in range(n)]


def outputs(g, path, states, dt=0.1):
    res = []
    for st in states:
        g.set_context(5.0)
        o = g.update(path, st, dt)
        res.append((o.psi_d_rad, o.cross_track_m, o.s_m, o.tangent_rad, o.curved, o.diagnostics["beta_rad"]))
    return res


# --- contract suite over every law ------------------------------------------------------------

@pytest.mark.parametrize("name", LAW_NAMES)
def test_contract_determinism(name):
    path = DubinsPath.shortest((0.0, 0.0, 0.0), (700.0, -500.0, -math.pi / 2), 500.0)
    sts = states_near_line()
    assert outputs(law(name), path, sts) == outputs(law(name), path, sts)


@pytest.mark.parametrize("name", LAW_NAMES)
def test_contract_reset_restores_initial_behaviour(name):
    path = DubinsPath.shortest((0.0, 0.0, 0.0), (700.0, -500.0, -math.pi / 2), 500.0)
    sts = states_near_line()
    g = law(name)
    first = outputs(g, path, sts)
    g.reset()
    assert np.array_equal(g.gstate, K.initial_gstate())
    assert outputs(g, path, sts) == first


@pytest.mark.parametrize("name", LAW_NAMES)
def test_contract_converges_on_a_straight_line(name):
    run = run_closed_loop(law(name), LINE, PAPER_SIM, TABLE1_GAINS, VesselState(0.0, 8.0, 0.0, SLOW_MPS),
                          800.0, SLOW_MPS)
    e = np.abs(run.cross_track_m)
    assert run.ok
    assert e[-1000:].max() < 0.5, f"{name}: |y_e| over the last 100 s up to {e[-1000:].max():.3f} m"


@pytest.mark.parametrize("name", LAW_NAMES)
def test_contract_output_types_and_ranges(name):
    g = law(name)
    g.set_context(5.0)
    o = g.update(LINE, VesselState(100.0, 5.0, 0.2, 3.0), 0.1)
    assert -math.pi < o.psi_d_rad <= math.pi
    assert o.cross_track_m == pytest.approx(5.0)
    assert o.s_m == pytest.approx(100.0)
    assert o.curved is False and o.at_end is False
    assert {"beta_rad", "lookahead_m"} <= set(o.diagnostics)
    with pytest.raises(ParameterError, match="dt_s"):
        g.update(LINE, VesselState(), 0.0)


# --- LOS / ILOS / ALOS behaviour --------------------------------------------------------------

def test_los_converges_to_zero_cross_track_on_a_straight_line():
    run = run_closed_loop(law("los"), LINE, PAPER_SIM, TABLE1_GAINS, VesselState(0.0, 10.0, 0.0), 900.0,
                          SLOW_MPS)
    e = run.cross_track_m
    assert abs(e[0]) == pytest.approx(10.0)
    assert np.abs(e[-500:]).max() < 0.05


def test_los_heading_formula_and_sign_steer_back():
    g = law("los")
    for y0 in (-30.0, -2.0, 2.0, 30.0):
        o = g.update(LINE, VesselState(50.0, y0, 0.0), 0.1)
        assert o.psi_d_rad == pytest.approx(-math.atan(y0 / 13.0), abs=1e-12)
        assert np.sign(o.psi_d_rad) == -np.sign(y0)  # left of the path -> turn right


@pytest.mark.parametrize("name,kw", [("ilos", {"sigma_mps": 0.1}), ("alos", {"adaptation_gain_1pms": 3e-4})])
def test_integral_and_adaptive_laws_remove_the_offset_los_keeps_in_a_cross_current(name, kw):
    """Eastward line, 0.3 m/s current towards north at 1 m/s: LOS settles to a constant offset
    (it steers the heading, the boat crabs); ILOS and ALOS drive it to zero. Explicit gains so
    the test does not depend on the shipped tuning."""
    init = VesselState(0.0, 0.0, 0.0, SLOW_MPS)
    cur = (0.0, 0.3)

    def tail(g):
        run = run_closed_loop(g, LONG_LINE, PAPER_SIM, TABLE1_GAINS, init, 2000.0, SLOW_MPS,
                              current_xy_mps=cur)
        assert run.ok
        return run.cross_track_m[-1000:]

    e_los = tail(law("los"))
    e_int = tail(law(name, **kw))
    assert np.ptp(e_los) < 0.05 and abs(e_los.mean()) > 1.0  # steady and clearly offset
    assert np.abs(e_int).max() < 0.1 * abs(e_los.mean())


def test_alos_estimate_approaches_the_crab_angle():
    init = VesselState(0.0, 0.0, 0.0, SLOW_MPS)
    g = law("alos", adaptation_gain_1pms=3e-4)
    run = run_closed_loop(g, LONG_LINE, PAPER_SIM, TABLE1_GAINS, init, 2000.0, SLOW_MPS,
                          current_xy_mps=(0.0, 0.3))
    u, v, psi = run.log[-1, 3], run.log[-1, 4], run.log[-1, 2]
    vx = u * math.cos(psi) - v * math.sin(psi)
    vy = u * math.sin(psi) + v * math.cos(psi)
    course_minus_heading = math.atan2(vy, vx) - psi
    # psi_d = gamma - beta_hat and course = gamma at steady state: beta_hat = course - heading
    assert abs(course_minus_heading) > 0.2
    assert g.gstate[K.GS_BETA] == pytest.approx(course_minus_heading, abs=0.01)


def test_end_of_path_holds_the_last_tangent():
    path = DubinsPath.shortest((0.0, 0.0, 0.0), (500.0, -500.0, -math.pi / 2), 500.0)
    g = law("los")
    for y in np.linspace(-480.0, -540.0, 7):  # drive past the end in 10 m steps (window 50 m)
        o = g.update(path, VesselState(503.0, float(y), -1.5), 0.1)  # 40 m past the end, 3 m west of it
    assert o.at_end and o.s_m == pytest.approx(path.length_m)
    assert o.tangent_rad == pytest.approx(-math.pi / 2, abs=1e-9)
    assert o.cross_track_m == pytest.approx(3.0, abs=1e-9)  # offset from the extended tangent line
    assert o.psi_d_rad == pytest.approx(-math.pi / 2 - math.atan(3.0 / 13.0), abs=1e-9)


def test_new_path_object_resets_the_projection_hint():
    g = law("los")
    a = LinePath((0.0, 0.0), (1000.0, 0.0))
    b = LinePath((0.0, 500.0), (1000.0, 500.0))
    g.update(a, VesselState(900.0, 0.0, 0.0), 0.1)
    o = g.update(b, VesselState(100.0, 490.0, 0.0), 0.1)  # far outside the 50 m window of the old hint
    assert o.s_m == pytest.approx(100.0) and o.cross_track_m == pytest.approx(-10.0)


# --- kernels: compiled == interpreted; compiled loop == simulate ------------------------------

@pytest.mark.parametrize("name", LAW_NAMES)
def test_compiled_kernel_agrees_with_py_func(name):
    path = DubinsPath.shortest((0.0, 0.0, 0.0), (700.0, -500.0, -math.pi / 2), 500.0)
    g = law(name, **({"horizon_steps": 15} if name == "plos" else {}))
    kernel, gstate, gparams, ctx = g.kernel_args()
    table = readonly_table(path.table)
    s_c, s_p = gstate.copy(), gstate.copy()
    for st in states_near_line(6):
        args = (gparams, table, ctx, st.x_m + 300.0, st.y_m, st.psi_rad, st.u_mps, st.v_mps, st.r_radps, 0.1)
        out_c = kernel(s_c, *args)
        out_p = kernel.py_func(s_p, *args)
        np.testing.assert_allclose(np.array(out_c, dtype=float), np.array(out_p, dtype=float),
                                   rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(s_c, s_p, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", ["los", "ilos", "plos"])
def test_compiled_closed_loop_agrees_with_simulate(name):
    path = DubinsPath.shortest((0.0, 0.0, 0.0), (700.0, -500.0, -math.pi / 2), 500.0)
    init = VesselState(0.0, 5.0, 0.1)
    kw = {"horizon_steps": 20} if name == "plos" else {}
    env = Environment(0.1, -0.05)
    system = PathFollowingSystem(path, law(name, **kw), HeadingSpeedController(PAPER_SIM, TABLE1_GAINS), 5.0)
    res = simulate(system, VesselPlant(PAPER_SIM), init, 90.0, 0.1, environment=env)
    run = run_closed_loop(law(name, **kw), path, PAPER_SIM, TABLE1_GAINS, init, 90.0, 5.0,
                          current_xy_mps=(0.1, -0.05))
    np.testing.assert_allclose(run.log[:, :6], res.states, rtol=0, atol=1e-9)
    np.testing.assert_allclose(run.log[:, L_CTE], res.diagnostics["cross_track_m"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(run.log[:, 6], res.psi_d_rad, rtol=0, atol=1e-9)


def test_kernels_share_one_signature():
    sigs = {tuple(law(n).kernel_args()[0].signatures) for n in LAW_NAMES}
    assert len(sigs) == 1


# --- construction -----------------------------------------------------------------------------

def test_bad_law_name_is_a_clear_error():
    with pytest.raises(ParameterError, match=r"'law' = 'lso'.*los, ilos, aeclos, alos, plos"):
        make_guidance("lso", PAPER_SIM, TABLE1_GAINS)


def test_unknown_or_invalid_override_names_the_field():
    with pytest.raises(ParameterError, match="sigma.*one of"):
        make_guidance("ilos", PAPER_SIM, TABLE1_GAINS, sigma=1.0)
    with pytest.raises(ParameterError, match="lookahead_m"):
        make_guidance("los", PAPER_SIM, TABLE1_GAINS, lookahead_m=-1.0)
    with pytest.raises(ParameterError, match="horizon_steps"):
        make_guidance("plos", PAPER_SIM, TABLE1_GAINS, horizon_steps=2.5)
    with pytest.raises(ParameterError, match="lookahead_max_m"):
        make_guidance("aeclos", PAPER_SIM, TABLE1_GAINS, lookahead_min_m=20.0, lookahead_max_m=10.0)


def test_shipped_defaults_build_every_law_with_paper_values():
    data = shipped_defaults()
    for name in LAW_NAMES:
        g = law(name)
        assert g.name == name
        for key, value in law_defaults(name, data).items():
            assert getattr(g.params, key) == pytest.approx(value)
    assert law("plos").params.beta_max_rad == pytest.approx(math.radians(15.0))
    assert law("plos").params.step_s == 0.1


def test_follower_reproduces_the_actuators_and_resets():
    path = LinePath((0.0, 0.0), (1000.0, 0.0))
    system = PathFollowingSystem(path, law("plos", horizon_steps=10),
                                 HeadingSpeedController(PAPER_SIM, TABLE1_GAINS), 5.0)
    res = simulate(system, VesselPlant(PAPER_SIM), VesselState(0.0, 3.0, 0.0), 5.0, 0.1)
    # What the law was told about the propellers is what the simulated actuators did.
    np.testing.assert_allclose(system.law.ctx[K.CTX_N_LEFT:K.CTX_N_RIGHT + 1], res.n_act_rps[-2], atol=1e-12)
    assert res.phase[0] == "path" and {"cross_track_m", "beta_rad", "curved", "s_m"} <= set(res.diagnostics)
    system.set_propeller_estimate(3.0, 4.0)
    system.reset()
    assert system._n_left == 0.0 and system.last_guidance is None
