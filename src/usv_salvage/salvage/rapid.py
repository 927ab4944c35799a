"""Rapid approach (section 3.1): plan a path from the USV to the target and follow it at u_max.

- End of the path: the target's predicted position at interception (the estimate propagated
  with its estimated velocity over the path's duration at u_max, by fixed-point iteration), at
  the eq. 18 tangent key point with the tangent heading, so the path runs in on the line the
  terminal stationary logic takes and the hand-over at 10 L needs no large turn.
- The path: `DubinsPath.shortest` with radius `rapid_turning_radius_m` (a straight line if the
  Dubins construction fails), followed by `make_guidance(law, vessel, gains)` (PLOS by default)
  in a `PathFollowingSystem` at u_max, told the water velocity estimate every period (bounded
  by `plos_water_speed_max_mps`).
- Re-plan when the predicted end moves more than `replan_distance_m`, when the follower reaches
  the end, and from the current pose when |y_e| > `replan_cross_track_m` (at most every
  `replan_interval_s`).
- Additions (each can be switched off): PIVOT first (`rapid_pivot`, stage `RapidStage.PIVOT`):
  turn in place, at zero speed through the water, to the end pose's heading with the shaped PID
  of the terminal phase, then plan from the pose reached, so the path is (nearly) straight;
  PIVOT again (after slowing down) when a re-plan is longer than `rapid_loop_ratio` times the
  straight distance to its end, instead of following a looping Dubins path.

Why each of these, and the Monte Carlo measurements: docs/decisions.md, "The published STT".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

from usv_salvage.angles import wrap_angle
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


class RapidStage(Enum):
    PIVOT = "pivot"        # turning in place towards the path's start tangent (an addition)
    FOLLOW = "follow"      # following the planned path at u_max (the paper's rapid approach)

    @property
    def code(self) -> float:
        return float(list(RapidStage).index(self))


@dataclass(frozen=True)
class RapidCommand:
    """What the rapid approach wants this period.

    FOLLOW: `output` is the path follower's (propeller commands included). PIVOT: `output` is None
    and the controller turns the boat to `psi_d_rad` holding `u_d_mps` over ground (the water's
    velocity along the heading: zero speed through the water) with its shaped PID."""

    stage: RapidStage
    output: ControlOutput | None
    psi_d_rad: float
    u_d_mps: float
    diagnostics: dict[str, float] = field(default_factory=dict)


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
        self.reset()

    def reset(self) -> None:
        self.follower: Any = None
        self.path: Any = None
        self.planned_end: tuple[float, float, float] | None = None
        self.plan_time_s = -math.inf
        self.plans = 0
        self.cross_track_replans = 0
        self.repivots = 0
        self.stage = RapidStage.FOLLOW
        self.stage_start_s = 0.0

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
        """(Re-)enter the rapid approach: pivot first if the heading is off, else plan and follow."""
        pr = self.params
        self.follower = None
        self.path = None
        end = plan_end_pose(nav.x_m, nav.y_m, target_xy, target_v, pr.rapid_speed_mps, pr.aux_radius_m)
        if pr.rapid_pivot and not self._aligned(nav, end[2]):
            self.stage = RapidStage.PIVOT
            self.stage_start_s = t_s
            self.planned_end = end
        else:
            self._follow(t_s, nav, target_xy, target_v, water_v, n_left_rps, n_right_rps)

    def _aligned(self, nav: VesselState, heading_rad: float) -> bool:
        pr = self.params
        return (abs(wrap_angle(heading_rad - nav.psi_rad)) < pr.rapid_pivot_tolerance_rad
                and abs(nav.r_radps) < pr.rapid_pivot_yaw_rate_radps)

    def _follow(self, t_s: float, nav: VesselState, target_xy: tuple[float, float],
                target_v: tuple[float, float], water_v: tuple[float, float],
                n_left_rps: float, n_right_rps: float) -> None:
        """Plan from the current pose and build a fresh guidance law and follower."""
        from usv_salvage.guidance import PathFollowingSystem, make_guidance

        self.stage = RapidStage.FOLLOW
        self.stage_start_s = t_s
        self._plan(t_s, nav, target_xy, target_v)
        law = make_guidance(self.law_name, self.vessel, self.gains, **self.law_overrides)
        self.follower = PathFollowingSystem(self.path, law, self.controller, self.params.rapid_speed_mps,
                                            current_estimate_mps=self._plos_water(water_v))
        self.follower.reset()
        # The follower reproduces the actuators from its own commands (for PLOS); it must start
        # from what the propellers are doing now, not from rest.
        self.follower.set_propeller_estimate(n_left_rps, n_right_rps)

    def _needs_loop(self, nav: VesselState) -> bool:
        """The planned path is much longer than the straight line to its end (a Dubins loop)."""
        end = self.planned_end
        straight = math.hypot(end[0] - nav.x_m, end[1] - nav.y_m)  # type: ignore[index]
        return bool(self.path.length_m > self.params.rapid_loop_ratio * straight + 1e-9)

    def _pivot_command(self, nav: VesselState, end: tuple[float, float, float],
                       water_v: tuple[float, float]) -> RapidCommand:
        """Turn in place to the end pose's heading at zero speed through the water."""
        ch, sh = math.cos(nav.psi_rad), math.sin(nav.psi_rad)
        diag = {"rapid_stage_code": self.stage.code, "replans": float(max(self.plans - 1, 0)),
                "repivots": float(self.repivots),
                "planned_end_x_m": end[0], "planned_end_y_m": end[1],
                "pivot_heading_error_rad": wrap_angle(end[2] - nav.psi_rad)}
        return RapidCommand(self.stage, None, end[2], water_v[0] * ch + water_v[1] * sh, diag)

    def _plos_water(self, water_v: tuple[float, float]) -> tuple[float, float]:
        """The water velocity for PLOS's prediction, its magnitude bounded."""
        cap = self.params.plos_water_speed_max_mps
        speed = math.hypot(water_v[0], water_v[1])
        scale = 1.0 if speed <= cap else cap / speed
        return float(water_v[0] * scale), float(water_v[1] * scale)

    def step(self, obs: Any, t_s: float, nav: VesselState, target_xy: tuple[float, float],
             target_v: tuple[float, float], water_v: tuple[float, float],
             n_left_rps: float, n_right_rps: float, dt_s: float) -> RapidCommand:
        pr = self.params
        if self.planned_end is None:
            raise RuntimeError("RapidApproach.step before start()")
        end = plan_end_pose(nav.x_m, nav.y_m, target_xy, target_v, pr.rapid_speed_mps, pr.aux_radius_m)
        if self.stage is RapidStage.PIVOT:
            self.planned_end = end
            if self._aligned(nav, end[2]) or t_s - self.stage_start_s >= pr.rapid_pivot_timeout_s - 1e-9:
                # The pivot's integrals (built turning in place) must not carry into the cruise.
                self.controller.reset()
                self._follow(t_s, nav, target_xy, target_v, water_v, n_left_rps, n_right_rps)
            else:
                return self._pivot_command(nav, end, water_v)
        follower = self.follower
        moved = math.hypot(end[0] - self.planned_end[0], end[1] - self.planned_end[1])
        last = follower.last_guidance
        at_end = last is not None and last.at_end
        due = t_s - self.plan_time_s >= pr.replan_interval_s - 1e-9
        far = last is not None and abs(last.cross_track_m) > pr.replan_cross_track_m
        if at_end or (due and (moved > pr.replan_distance_m or far)):
            if far and not at_end:
                self.cross_track_replans += 1
            self._plan(t_s, nav, target_xy, target_v)
            if pr.rapid_pivot and self._needs_loop(nav):
                # The new path would loop: stop and turn in place instead (see the docstring).
                self.repivots += 1
                self.stage = RapidStage.PIVOT
                self.stage_start_s = t_s
                self.planned_end = end
                return self._pivot_command(nav, end, water_v)
            follower.set_path(self.path)
        follower.current_estimate_mps = self._plos_water(water_v)
        out = follower.step(obs, dt_s)
        diag = dict(out.diagnostics)
        diag["rapid_stage_code"] = self.stage.code
        diag["replans"] = float(max(self.plans - 1, 0))
        diag["cross_track_replans"] = float(self.cross_track_replans)
        diag["repivots"] = float(self.repivots)
        diag["planned_end_x_m"] = self.planned_end[0]
        diag["planned_end_y_m"] = self.planned_end[1]
        output = ControlOutput(out.propellers, out.psi_d_rad, out.u_d_mps, out.phase, diag)
        return RapidCommand(self.stage, output, out.psi_d_rad, out.u_d_mps, diag)
