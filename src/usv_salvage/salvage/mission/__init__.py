"""The predictive mission controller (the default for missions, Monte Carlo and a real boat):
the paper's key-point guidance as the reference of a short-horizon sampling planner over the
vessel model, with hull contact as a constraint of every manoeuvre.

    from usv_salvage.salvage.mission import MissionSettings, PredictiveSalvageController
    ctrl = PredictiveSalvageController(vessel, MissionSettings(workspace_radius_m=6.25))
    out = ctrl.update(t_s, nav, bearing_rad, range_m)

Modules: `settings` (the short user-facing list and everything derived from the boat),
`layout` (slots of the packed arrays), `kernels` (the compiled per-cycle kernels: target filter,
water observer, phase logic, policy, inner law, planner), `controller` (the validated wrapper).
"""

from usv_salvage.salvage.mission.controller import PHASE_NAMES, PredictiveSalvageController
from usv_salvage.salvage.mission.settings import DerivedSettings, MissionSettings, derive

__all__ = ["PHASE_NAMES", "DerivedSettings", "MissionSettings", "PredictiveSalvageController", "derive"]
