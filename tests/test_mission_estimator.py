"""The predictive controller's target filter works in the water frame: a floating target is
carried by the water the boat's own observer measures, plus a slow drift through it. Under a
gusty current the filter must stay consistent (its error within what its covariance says);
a ground-frame constant-velocity filter, fed no water, is not (it lags the gust)."""

from __future__ import annotations

import math

import numpy as np

from usv_salvage.boat import load_boat
from usv_salvage.salvage.mission import MissionSettings, derive
from usv_salvage.salvage.mission import layout as LY
from usv_salvage.salvage.mission.kernels import kf_position_std, kf_predict, kf_update


def _errors_over_sigma(feed_water: bool, seed: int = 0) -> np.ndarray:
    vessel = load_boat("small-boat").vessel
    q = derive(vessel, MissionSettings(workspace_radius_m=1.5, range_std_m=0.45)).as_array()
    cs = np.zeros(LY.N_CS)
    rng = np.random.default_rng(seed)
    dt, leeway = 0.1, (0.06, -0.03)
    tx, ty = 1.2, -0.3          # target relative to the observer at the origin
    out = []
    for k in range(3000):       # 300 s: ten gust periods
        t = k * dt
        g = 0.1 * math.sin(2.0 * math.pi * t / 30.0)
        wx, wy = 0.3 + g * math.cos(0.7), g * math.sin(0.7)
        tx += dt * (wx + leeway[0])
        ty += dt * (wy + leeway[1])
        kf_predict(cs, q, dt, wx if feed_water else 0.0, wy if feed_water else 0.0)
        rng_m = math.hypot(tx, ty) + 0.45 * rng.standard_normal()
        bearing = math.atan2(ty, tx) + 0.01 * rng.standard_normal()
        assert kf_update(cs, q, 0.0, 0.0, bearing, rng_m) or k > 0
        if t > 60.0:            # after the filter has settled
            err = math.hypot(cs[LY.CS_KX] - tx, cs[LY.CS_KY] - ty)
            out.append(err / kf_position_std(cs))
    return np.array(out)


def test_target_filter_in_the_water_frame_is_consistent_under_a_gust():
    z = _errors_over_sigma(feed_water=True)
    # 2-D position error over the reported per-axis std: a consistent filter stays below 3 almost always
    assert np.mean(z > 3.0) < 0.05, np.mean(z > 3.0)
    assert np.median(z) < 2.0
    # the same filter without the water (the former ground-frame model) lags the gust
    lagging = _errors_over_sigma(feed_water=False)
    assert np.mean(lagging > 3.0) > 0.2, np.mean(lagging > 3.0)


def test_without_thrust_applied_no_water_is_observed():
    """Guided output: the autopilot, not the controller, drives the propellers, so a boat that
    moves unlike the model under the controller's commands is not a current (a pinned boat
    under full thrust would read one of 0.8 m/s against it)."""
    from usv_salvage.params import PAPER_SIM
    from usv_salvage.salvage.mission import PredictiveSalvageController
    from usv_salvage.types import VesselState

    water = {}
    for applied in (True, False):
        ctrl = PredictiveSalvageController(
            PAPER_SIM, MissionSettings(workspace_radius_m=6.25, thrust_applied=applied))
        for k in range(30):
            out = ctrl.update(0.5 * k, VesselState(1.0, 2.0, 0.5, 0.25, 0.0, 0.01), 0.3, 20.0 - 0.1 * k)
            assert out.diagnostics["obs_rejected"] == 0.0
        water[applied] = math.hypot(out.diagnostics["water_x_est_mps"], out.diagnostics["water_y_est_mps"])
    assert water[True] > 0.5 and water[False] == 0.0
