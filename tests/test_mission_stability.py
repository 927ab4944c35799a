"""The planner keeps its predictions where the model itself is stable: astern, the printed
model's yaw diverges beyond 0.2 m/s through the water (the u*r yaw coupling outgrows the yaw
damping), and every paper-sim campaign contact traced in docs/decisions.md ("Astern where the
model diverges") went through such a state."""

from __future__ import annotations

import numpy as np
import pytest

from usv_salvage.boat import load_boat
from usv_salvage.salvage.mission import kernels as K
from usv_salvage.salvage.mission import layout as LY
from usv_salvage.salvage.mission.settings import (
    MissionSettings,
    _max_growth,
    boat_figures,
    derive,
)
from usv_salvage.vessels import vessel_preset


@pytest.mark.parametrize("name", ["paper-sim", "paper-experiment", "small-boat"])
def test_stable_astern_speed_is_the_models_stability_boundary(name):
    vessel = vessel_preset(name)
    fig = boat_figures(vessel)
    p = vessel.as_array()
    s = fig.astern_stable_mps
    assert 0.0 < s <= fig.top_speed_astern_mps
    # every mode decays up to s; beyond it (when s is below the top astern speed) one grows
    for u in np.linspace(0.0, s, 9):
        assert _max_growth(p, -float(u)) <= 0.0
    if s < fig.top_speed_astern_mps:
        assert _max_growth(p, -1.02 * s) > 0.0


def test_paper_sim_reverse_speed_is_capped_by_its_stable_astern_speed():
    vessel = vessel_preset("paper-sim")
    fig = boat_figures(vessel)
    assert fig.astern_stable_mps == pytest.approx(0.197, abs=0.002)
    q = derive(vessel, MissionSettings(workspace_radius_m=6.25)).values
    assert q["reverse_speed_mps"] == pytest.approx(fig.astern_stable_mps)
    assert q["astern_stable_mps"] == pytest.approx(fig.astern_stable_mps)
    # a boat stable astern beyond its planned reverse speed keeps the usual rule
    sb = derive(vessel_preset("small-boat"), MissionSettings(workspace_radius_m=1.5)).values
    assert sb["reverse_speed_mps"] < sb["astern_stable_mps"] + 1e-12


def _rollout(q, p, u0):
    """A HOLD (stop through the water) from surge u0, the target far to starboard."""
    return K.rollout(K.KIND_HOLD, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, u0, 0.0, 0.0, 0.0, 0.0,
                     0.0, 0.0, -30.0, 0.0, 0.0, 0.0, 0.0, 0.3, 0.05, 0.01, q, p, K.BIG, 0.0)


def test_rollout_flags_a_prediction_through_the_unstable_astern_region():
    boat = load_boat("paper-sim")
    q = derive(boat.vessel, MissionSettings(workspace_radius_m=6.25)).as_array()
    p = boat.vessel.as_array()
    u_s = q[LY.Q_U_STABLE]
    *_, done, stable = _rollout(q, p, 0.0)
    assert done and stable
    # already well astern: the propellers cannot take it back inside within the actuator delay
    *_, done, stable = _rollout(q, p, -4.0 * u_s)
    assert done and not stable
