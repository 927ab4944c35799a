"""Rapid approach (section 3.1): plan a path from the USV to the target and follow it at u_max.

Decisions:
- End of the path: the target's *predicted* position at interception (the target estimate
  propagated with its estimated velocity over the time the path takes at u_max; three fixed-point
  iterations), and there the eq. 18 tangent key point with the tangent heading: the path runs in
  on the line the terminal stationary logic would take, target to starboard, so the hand-over at
  10 L needs no large turn.
- The path: `DubinsPath.shortest` from the USV's pose to that pose with radius
  `rapid_turning_radius_m` (200 m: the smallest the paper-sim boat follows at 5 m/s), a straight
  line if the Dubins construction fails.
- Re-plan when the predicted end has moved more than `replan_distance_m` from the planned one
  (the velocity estimate changed, the target manoeuvres), at most every `replan_interval_s`, and
  whenever the follower reaches the end of its path.
- Guidance: `make_guidance(law, vessel, gains)` (PLOS by default) in a `PathFollowingSystem` at
  u_max, told the water velocity estimate (PLOS predicts with it).
"""

from __future__ import annotations

import math
from typing import Any

from usv_salvage.controller import HeadingSpeedController
from usv_salvage.errors import PathError
from usv_salvage.params import ControllerGains, VesselParams
from usv_salvage.salvage import keypoint as kp
from usv_salvage.salvage.params import SalvageParams
from usv_salvage.types import ControlOutput, VesselState


def predicted_intercept(x_m: float, y_m: float, target_xy_m: tuple[float, float],
                        target_v_mps: tuple[float, float], speed_mps: float, iterations: int = 3
                        ) -> tuple[float, float, float]:
    """Where the target will be when a USV at `speed_mps` reaches it: (x, y, time_s)."""
    xt, yt = target_xy_m
    vx, vy = target_v_mps
    t = 0.0
    px, py = xt, yt
    for _ in range(iterations):
        t = math.hypot(px - x_m, py - y_m) / speed_mps
        px, py = xt + vx * t, yt + vy * t
    return px, py, t


def plan_end_pose(x_m: float, y_m: float, target_xy_m: tuple[float, float],
                  target_v_mps: tuple[float, float], speed_mps: float, aux_radius_m: float
                  ) -> tuple[float, float, float]:
    """The pose the rapid-approach path ends at (see the module docstring)."""
    px, py, _ = predicted_intercept(x_m, y_m, target_xy_m, target_v_mps, speed_mps)
    dist = math.hypot(px - x_m, py - y_m)
    heading = kp.stationary_heading(math.atan2(py - y_m, px - x_m), dist, aux_radius_m)
    xk, yk = kp.tangent_point(x_m, y_m, px, py, aux_radius_m)
    return xk, yk, heading


def plan_path(start_pose: tuple[float, float, float], end_pose: tuple[float, float, float],
              turning_radius_m: float) -> Any:
    from usv_salvage.paths import DubinsPath, LinePath

    try:
        return DubinsPath.shortest(start_pose, end_pose, turning_radius_m)
    except PathError:
        return LinePath(start_pose[:2], end_pose[:2])


class RapidApproach:
    """Path planning + path following towards the (predicted) target."""

    def __init__(self, vessel: VesselParams, gains: ControllerGains, params: SalvageParams,
                 controller: HeadingSpeedController, law_name: str = "plos",
                 law_overrides: dict[str, Any] | None = None) -> None:
        from usv_salvage.guidance import check_law_name

        self.vessel = vessel
        self.gains = gains
        self.params = params
        self.controller = controller
        self.law_name = check_law_name(law_name, "salvage.guidance")
        self.law_overrides = dict(law_overrides or {})
        self.follower: Any = None
        self.path: Any = None
        self.planned_end: tuple[float, float, float] | None = None
        self.plan_time_s = -math.inf
        self.plans = 0

    def reset(self) -> None:
        self.follower = None
        self.path = None
        self.planned_end = None
        self.plan_time_s = -math.inf
        self.plans = 0

    def _plan(self, t_s: float, nav: VesselState, target_xy: tuple[float, float],
              target_v: tuple[float, float]) -> None:
        pr = self.params
        end = plan_end_pose(nav.x_m, nav.y_m, target_xy, target_v, pr.rapid_speed_mps, pr.aux_radius_m)
        self.path = plan_path((nav.x_m, nav.y_m, nav.psi_rad), end, pr.rapid_turning_radius_m)
        self.planned_end = end
        self.plan_time_s = t_s
        self.plans += 1

    def start(self, t_s: float, nav: VesselState, target_xy: tuple[float, float],
              target_v: tuple[float, float], water_v: tuple[float, float],
              n_left_rps: float, n_right_rps: float) -> None:
        """(Re-)enter the rapid approach: plan and build a fresh guidance law and follower."""
        from usv_salvage.guidance import PathFollowingSystem, make_guidance

        self._plan(t_s, nav, target_xy, target_v)
        law = make_guidance(self.law_name, self.vessel, self.gains, **self.law_overrides)
        self.follower = PathFollowingSystem(self.path, law, self.controller, self.params.rapid_speed_mps,
                                            current_estimate_mps=water_v)
        self.follower.reset()
        # The follower reproduces the actuators from its own commands (for PLOS); on re-entry it
        # must start from what the propellers are doing now, not from rest.
        self.follower.set_propeller_estimate(n_left_rps, n_right_rps)

    def step(self, obs: Any, t_s: float, nav: VesselState, target_xy: tuple[float, float],
             target_v: tuple[float, float], dt_s: float) -> ControlOutput:
        pr = self.params
        if self.follower is None:
            raise RuntimeError("RapidApproach.step before start()")
        end = plan_end_pose(nav.x_m, nav.y_m, target_xy, target_v, pr.rapid_speed_mps, pr.aux_radius_m)
        moved = math.hypot(end[0] - self.planned_end[0], end[1] - self.planned_end[1])  # type: ignore[index]
        at_end = self.follower.last_guidance is not None and self.follower.last_guidance.at_end
        if at_end or (moved > pr.replan_distance_m and t_s - self.plan_time_s >= pr.replan_interval_s - 1e-9):
            self._plan(t_s, nav, target_xy, target_v)
            self.follower.set_path(self.path)
        out = self.follower.step(obs, dt_s)
        diag = dict(out.diagnostics)
        diag["replans"] = float(self.plans - 1)
        diag["planned_end_x_m"] = self.planned_end[0]  # type: ignore[index]
        diag["planned_end_y_m"] = self.planned_end[1]  # type: ignore[index]
        return ControlOutput(out.propellers, out.psi_d_rad, out.u_d_mps, out.phase, diag)
