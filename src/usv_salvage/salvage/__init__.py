"""Salvage target tracking (STT, Liu et al. 2025, sections 2.1, 3.2, 3.4): key-point guidance,
speed planning, target estimation, the phase machine and a controller a real boat can run.

Two controllers, one contract (`update(t_s, nav, bearing, range, bearing_frame=...)`,
`step(obs, dt_s)`, `reset()`, `STOP`, `from_boat(spec)`, `warm_up()`; the entry points and the
input checks are one implementation, `inputs.CheckedController`, which both inherit):
- `SalvageController` (the default, = `mission.PredictiveSalvageController`): the paper's
  key-point guidance as the reference of a predictive planner over the vessel model, hull
  contact a constraint, every setting derived from the boat;
- `PaperSalvageController` (`salvage.controller.SalvageController`): the STT as published, with
  this package's additions; what `reproduce` and the paper's scenarios run.

    from usv_salvage.salvage import SalvageController
    ctrl = SalvageController.from_boat("paper-sim")     # or (vessel, MissionSettings(...))
    out = ctrl.update(t_s, nav, bearing_rad, range_m)   # -> ControlOutput (propellers, phase, ...)

Modules: `keypoint` (eqs. 18-19 geometry, the speed-limiting factor; compiled kernels),
`terminal` (stationary three-stage plan and moving-target speed law), `speed` (reference slew
and thrust feed-forward), `estimator` (target position/velocity Kalman filter), `stt` (the
phase machine), `rapid` (rapid-approach planning), `controller` (`SalvageController`),
`params` (`SalvageParams`, `EstimatorParams`), `inputs` (validation of what `update` is given:
navigation, target observation, clock, and the shared entry points), `warmup` (start-up
compilation of either controller). Each module's docstring states its decisions; why, and what
was measured: docs/decisions.md ("The published STT", "Safe capture").
"""

from usv_salvage.salvage.controller import REJECT_CODES
from usv_salvage.salvage.controller import SalvageController as PaperSalvageController
from usv_salvage.salvage.estimator import TargetEstimator
from usv_salvage.salvage.keypoint import (
    body_offset,
    in_starboard_workspace,
    inside_hull,
    moving_aim_point,
    moving_heading,
    moving_keypoint,
    paper_distance_error,
    projected_distance_error,
    speed_limit_factor,
    stationary_heading,
    tangent_point,
)
from usv_salvage.salvage.mission import MissionSettings, PredictiveSalvageController
from usv_salvage.salvage.params import EstimatorParams, SalvageParams, max_thrust_accel_mps2
from usv_salvage.salvage.rapid import RapidApproach, plan_end_pose, predicted_intercept
from usv_salvage.salvage.speed import SpeedSlew, thrust_feedforward_rps
from usv_salvage.salvage.stt import Phase, PhaseInputs, PhaseMachine, Transition
from usv_salvage.salvage.terminal import Stage, TerminalCommand, TerminalGuidance

SalvageController = PredictiveSalvageController

__all__ = [
    "REJECT_CODES",
    "EstimatorParams",
    "MissionSettings",
    "PaperSalvageController",
    "PredictiveSalvageController",
    "Phase",
    "PhaseInputs",
    "PhaseMachine",
    "RapidApproach",
    "SalvageController",
    "SalvageParams",
    "SpeedSlew",
    "Stage",
    "TargetEstimator",
    "TerminalCommand",
    "TerminalGuidance",
    "Transition",
    "body_offset",
    "in_starboard_workspace",
    "inside_hull",
    "max_thrust_accel_mps2",
    "moving_aim_point",
    "moving_heading",
    "moving_keypoint",
    "paper_distance_error",
    "plan_end_pose",
    "predicted_intercept",
    "projected_distance_error",
    "speed_limit_factor",
    "stationary_heading",
    "tangent_point",
    "thrust_feedforward_rps",
]
