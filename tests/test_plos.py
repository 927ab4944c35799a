"""PLOS: drift-angle bounds, straight segments, the beta search against a fine grid, and the
prediction being the closed loop of the simulator's own kernels."""

from __future__ import annotations

import math

import numpy as np
import pytest

from usv_salvage.guidance import kernels as K
from usv_salvage.guidance import make_guidance
from usv_salvage.guidance import plos_kernels as PK
from usv_salvage.guidance.closed_loop import (
    L_BETA,
    L_CTE,
    L_CURVED,
    L_N_LEFT,
    L_N_RIGHT,
    L_S,
    run_closed_loop,
)
from usv_salvage.guidance.laws import readonly_table
from usv_salvage.params import PAPER_SIM, TABLE1_GAINS
from usv_salvage.paths import DubinsPath, LinePath, StraightArcPath
from usv_salvage.types import VesselState

DUBINS = DubinsPath.shortest((-100.0, 300.0, 0.0), (700.0, -200.0, -math.pi / 2), 500.0)
BETA_MAX = math.radians(15.0)
H = 40  # a short horizon keeps the tests fast; the shipped one is in guidance_defaults.toml


def plos(**kw):
    kw.setdefault("horizon_steps", H)
    return make_guidance("plos", PAPER_SIM, TABLE1_GAINS, **kw)


@pytest.fixture(scope="module")
def dubins_run():
    return run_closed_loop(plos(), DUBINS, PAPER_SIM, TABLE1_GAINS, VesselState(-100.0, 310.0, 0.0),
                           160.0, 5.0)


def test_beta_within_bounds_and_zero_on_straight_segments(dubins_run):
    log = dubins_run.log
    beta, curved = log[:, L_BETA], log[:, L_CURVED] > 0.5
    assert np.all(np.abs(beta) <= BETA_MAX + 1e-12)
    assert np.all(beta[~curved] == 0.0)
    assert curved.any() and (~curved).any()
    assert np.count_nonzero(beta[curved]) > 0.9 * np.count_nonzero(curved)
    # The straight stretch of the Dubins path is straight (eq. 10), the arc curved.
    s = log[:, L_S]
    assert not curved[s < 299.0].any() and curved[(s > 301.0) & (s < DUBINS.length_m - 1.0)].all()


def test_plos_is_los_on_a_straight_line():
    line = LinePath((0.0, 0.0), (2000.0, 0.0))
    p, q = plos(), make_guidance("los", PAPER_SIM, TABLE1_GAINS)
    rng = np.random.default_rng(3)
    for i in range(20):
        st = VesselState(50.0 * i, float(rng.uniform(-30, 30)), float(rng.uniform(-1, 1)), 4.0)
        a, b = p.update(line, st, 0.1), q.update(line, st, 0.1)
        assert a.psi_d_rad == b.psi_d_rad and a.diagnostics["beta_rad"] == 0.0
        assert a.diagnostics["cost_evaluations"] == 0.0


def _search_cases(run, every=23):
    """Curved-segment states of a real run with the context the law saw there."""
    log = run.log
    for k in range(1, len(log), every):
        if log[k, L_CURVED] > 0.5:
            yield k, log[k]


def test_beta_search_matches_a_fine_grid(dubins_run):
    """Brent's search (cold start at 0 and warm start at the logged beta) against 301 candidates:
    its predicted cost is within 1% of the grid's minimum (measured worst case ~0.4%; two nearly
    equal minima at opposite bounds are the only cases above 0.1%)."""
    grid = PK.grid_betas(BETA_MAX, 301)
    g = plos()
    table = readonly_table(DUBINS.table)
    n = 0
    for k, row in _search_cases(dubins_run):
        prev = dubins_run.log[k - 1]
        g.set_context(5.0, prev[L_N_LEFT], prev[L_N_RIGHT])  # propellers as they were at t_k
        g.gstate[K.GS_HINT] = prev[L_S]
        costs = np.empty_like(grid)
        PK.plos_cost_grid(g.gstate, g.gparams, table, g.ctx, *row[:6], grid, costs)
        gs = g.gstate.copy()
        s0, gam, kap, ye = K.project_hinted(gs, g.gparams, table, row[0], row[1])
        for start in (0.0, float(prev[L_BETA])):
            beta, cost, n_eval = PK.plos_search(gs, g.gparams, table, g.ctx, *row[:6],
                                                s0, gam, kap, ye, start)
            assert abs(beta) <= BETA_MAX
            assert cost <= costs.min() * (1.0 + 1e-2) + 1e-9, (k, start, beta, cost, costs.min())
            assert n_eval <= g.params.max_evaluations
        n += 1
    assert n >= 20


def test_prediction_is_the_simulators_closed_loop():
    """With beta = 0 the predicted cost equals the cross-track error of a real closed-loop LOS run
    (controller, actuators, plant) from the same state: same kernels, same sub-steps."""
    arc = StraightArcPath((0.0, 0.0), 0.0, 0.0, 500.0, -math.pi / 2)  # curved everywhere
    init = VesselState(0.0, 6.0, 0.05)  # at rest, controller reset, propellers still
    n_p, n_sub = 60, 2
    for norm in (1, 2):
        g = plos(horizon_steps=n_p, substeps=n_sub, error_norm=norm)
        cost = g.cost_curve(arc, init, np.array([0.0]))[0]
        los = make_guidance("los", PAPER_SIM, TABLE1_GAINS)
        run = run_closed_loop(los, arc, PAPER_SIM, TABLE1_GAINS, init, (n_p + 1) * 0.1, 5.0,
                              plant_substep_s=0.1 / n_sub)
        e = run.log[1:n_p + 1, L_CTE]
        expected = np.mean(np.abs(e)) if norm == 1 else np.mean(e * e)
        assert cost == pytest.approx(expected, rel=1e-12)


def test_prediction_substeps_and_stability():
    """RK4 with 2 sub-steps of 0.05 s (the default) is within 1e-5 (relative) of 5 sub-steps of
    0.02 s (the plant's); forward Euler at 0.1 s, the paper's discretisation, diverges at 5 m/s."""
    arc = StraightArcPath((0.0, 0.0), 0.0, 0.0, 500.0, -math.pi / 2)
    st = VesselState(0.0, 4.0, -0.1, 5.0, 0.3, -0.01)
    betas = np.linspace(-BETA_MAX, BETA_MAX, 7)
    c2 = plos(horizon_steps=80, substeps=2).cost_curve(arc, st, betas)
    c5 = plos(horizon_steps=80, substeps=5).cost_curve(arc, st, betas)
    np.testing.assert_allclose(c2, c5, rtol=1e-5)
    # Forward Euler at h = 0.1 s: |1 + h lambda| > 1 for the yaw mode (lambda ~ -22 1/s at 5 m/s).
    p = PAPER_SIM.as_array()
    lam = -(p[5] + (p[1] - p[0]) * 5.0) / p[2]
    assert abs(1.0 + 0.1 * lam) > 1.0
    assert abs(1 + 0.05 * lam + (0.05 * lam) ** 2 / 2 + (0.05 * lam) ** 3 / 6 + (0.05 * lam) ** 4 / 24) < 1.0


def test_cost_curve_leaves_the_law_state_alone():
    g = plos()
    st = VesselState(300.0, 280.0, -0.3, 5.0)
    g.update(DUBINS, st, 0.1)
    before = g.gstate[:K.GS_CS0].copy()
    g.cost_curve(DUBINS, st, np.linspace(-0.2, 0.2, 5))
    np.testing.assert_array_equal(g.gstate[:K.GS_CS0], before)


def test_plos_diagnostics_report_the_search():
    g = plos()
    g.set_context(5.0)
    o = g.update(DUBINS, VesselState(400.0, 280.0, -0.4, 5.0, 0.5, -0.01), 0.1)
    assert o.curved and 1 <= o.diagnostics["cost_evaluations"] <= g.params.max_evaluations
    assert o.diagnostics["predicted_cost"] >= 0.0
    assert abs(o.diagnostics["beta_rad"]) <= BETA_MAX


def test_newton_tracking_in_the_prediction_matches_the_windowed_projection(dubins_run):
    """The prediction tracks the closest point with one Newton step per step (default); the exact
    windowed search gives the same costs to 1e-6 (measured ~1e-8 on the paper's paths)."""
    from usv_salvage.paths import PAPER_WAYPOINTS, CubicPath

    betas = np.linspace(-BETA_MAX, BETA_MAX, 9)
    cubic = CubicPath(PAPER_WAYPOINTS)
    for path, st in ((DUBINS, VesselState(450.0, 250.0, -0.5, 5.0, 1.0, -0.02)),
                     (cubic, VesselState(300.0, 120.0, 0.3, 5.0, -1.5, 0.03))):
        c = [plos(horizon_steps=100, exact_projection=ex).cost_curve(path, st, betas) for ex in (True, False)]
        np.testing.assert_allclose(c[1], c[0], rtol=1e-6)
