"""Still water: nothing to weathervane into, so the hold rests on the planner's cost-to-go (from
the boat's rest point, see `salvage.mission.kernels`). The README's "On a real boat" loop: a
stationary target at (41, 43) m, the boat at rest at the origin heading east, no current, no
noise, the package model as the plant, 10 Hz `update`. Before the rest-point cost-to-go the
paper-sim boat held at 48 s, then orbited the target and ended 7.4 m away in terminal_tracking."""

from __future__ import annotations

import math

import numpy as np
import pytest

from usv_salvage.boat import load_boat
from usv_salvage.model import actuate_propeller
from usv_salvage.salvage import SalvageController
from usv_salvage.sim import Environment, VesselPlant
from usv_salvage.types import VesselState


def _still_water_hold(boat: str, duration_s: float = 240.0, target=(41.0, 43.0)):
    vessel = load_boat(boat).vessel
    ctrl = SalvageController.from_boat(boat)
    plant, p = VesselPlant(vessel), vessel.as_array()
    state, n_l, n_r = np.zeros(6), 0.0, 0.0
    phases, ranges = [], []
    for k in range(int(round(duration_s / 0.1))):
        t = 0.1 * k
        rng = math.hypot(target[0] - state[0], target[1] - state[1])
        bearing = math.atan2(target[1] - state[1], target[0] - state[0])
        out = ctrl.update(t, VesselState.from_array(state), bearing, rng)
        n_l = actuate_propeller(out.propellers.n_left_rps, n_l, p, 0.1)
        n_r = actuate_propeller(out.propellers.n_right_rps, n_r, p, 0.1)
        state = np.asarray(plant.advance(state, n_l, n_r, 0.1, Environment()))
        phases.append(out.phase)
        ranges.append(rng)
    c, s = math.cos(state[2]), math.sin(state[2])
    dx, dy = target[0] - state[0], target[1] - state[1]
    yb = -s * dx + c * dy
    return ctrl, phases, np.array(ranges), yb


@pytest.mark.parametrize("boat", ["paper-sim", "small-boat"])
def test_still_water_target_is_held(boat):
    ctrl, phases, ranges, yb = _still_water_hold(boat)
    radius = ctrl.settings.workspace_radius_m
    assert phases[-1] == "holding", (phases[-1], ranges[-1])
    assert ranges[-1] <= radius and yb < 0.0          # in the starboard workspace at the end
    # held for the last minute, not re-captured at the end of an orbit
    assert all(ph == "holding" for ph in phases[-600:])
    assert np.all(ranges[-600:] <= radius)


@pytest.mark.parametrize("boat, run", [("small-boat", 439), ("small-boat", 238),
                                       ("paper-experiment", 23)])
def test_campaign_runs_lost_before_are_held(boat, run):
    """Runs of `montecarlo --seed 0 --boat BOAT` (shipped ranges) that main lost: small-boat 439
    (the target crept in across the hull at its leeway, every goal candidate of the period
    predicted contact and the full-astern escape pushed it out of the workspace), 238 (held
    0.78 m abeam, inside the constraint, where every candidate's minimum clearance was the
    present one, so the planner kept its choice: contact), paper-experiment 23 (lost after
    capture). Each is replayed alone (the compiled loop)."""
    from usv_salvage.campaign.engine import replay

    row = replay(0, run, boat=boat)
    assert row["captured"] and row["hull_contacts"] == 0 and row["min_hull_clearance_m"] > 0.0
