"""The predictive controller's water observer when the thrust is not the controller's."""

from __future__ import annotations

import math

from usv_salvage.params import PAPER_SIM
from usv_salvage.salvage.mission import MissionSettings, PredictiveSalvageController
from usv_salvage.types import VesselState


def test_without_thrust_applied_no_water_is_observed():
    """Guided output: the autopilot, not the controller, drives the propellers, so a boat that
    moves unlike the model under the controller's commands is not a current (a pinned boat
    under full thrust would read one of 0.8 m/s against it)."""
    water = {}
    for applied in (True, False):
        ctrl = PredictiveSalvageController(
            PAPER_SIM, MissionSettings(workspace_radius_m=6.25, thrust_applied=applied))
        for k in range(30):
            out = ctrl.update(0.5 * k, VesselState(1.0, 2.0, 0.5, 0.25, 0.0, 0.01), 0.3, 20.0 - 0.1 * k)
            assert out.diagnostics["obs_rejected"] == 0.0
        water[applied] = math.hypot(out.diagnostics["water_x_est_mps"], out.diagnostics["water_y_est_mps"])
    assert water[True] > 0.5 and water[False] == 0.0
