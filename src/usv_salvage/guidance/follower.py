"""Path following as a closed-loop system: guidance law + heading/speed controller.

Each control period: the law turns the path and the measured state into a desired heading; the
controller turns (u_d, psi_d) into propeller commands. The follower also tells a kernel law what
PLOS's prediction needs (``KernelGuidanceLaw.set_context``): the desired speed, the controller's
internal state before this period's step, and the propeller speeds the actuators have. The
latter are not measured: the follower reproduces them by running its own commands through the
actuator kernel (``model.actuate_propeller``), which is exactly what the simulated actuators do
(and what a real implementation would do with its command history).
"""

from __future__ import annotations

import math
from typing import Any

from usv_salvage.controller import HeadingSpeedController
from usv_salvage.errors import ParameterError
from usv_salvage.guidance.base import GuidanceLaw, GuidanceOutput
from usv_salvage.guidance.laws import KernelGuidanceLaw
from usv_salvage.model import actuate_propeller
from usv_salvage.types import ControlOutput


class PathFollowingSystem:
    """A ControlSystem (reset/step) that follows `path` at `speed_mps` with `law`.

    `current_estimate_mps` is the current the PLOS prediction model assumes (default none, as the
    paper's model); it never affects the other laws.
    """

    def __init__(self, path: Any, law: GuidanceLaw, controller: HeadingSpeedController,
                 speed_mps: float, current_estimate_mps: tuple[float, float] = (0.0, 0.0)) -> None:
        if not (isinstance(speed_mps, int | float) and math.isfinite(speed_mps) and speed_mps >= 0.0):
            raise ParameterError("speed_mps", speed_mps, "a finite speed >= 0", "path following")
        self.path = path
        self.law = law
        self.controller = controller
        self.speed_mps = float(speed_mps)
        self.current_estimate_mps = (float(current_estimate_mps[0]), float(current_estimate_mps[1]))
        self._p = controller.vessel.as_array()
        self._n_left = 0.0
        self._n_right = 0.0
        self.last_guidance: GuidanceOutput | None = None

    def set_path(self, path: Any) -> None:
        """Re-plan: follow `path` from now on (the law searches the new path once, then locally)."""
        self.path = path

    def set_propeller_estimate(self, n_left_rps: float, n_right_rps: float) -> None:
        """Start the actuator reproduction from known propeller speeds (e.g. when path following
        takes over from another phase with the propellers already turning)."""
        self._n_left = float(n_left_rps)
        self._n_right = float(n_right_rps)

    def reset(self) -> None:
        self.law.reset()
        self.controller.reset()
        self._n_left = 0.0
        self._n_right = 0.0
        self.last_guidance = None

    def step(self, obs: Any, dt_s: float) -> ControlOutput:
        st = obs.vessel
        if isinstance(self.law, KernelGuidanceLaw):
            self.law.set_context(self.speed_mps, self._n_left, self._n_right, self.controller.state,
                                 self.current_estimate_mps)
        g = self.law.update(self.path, st, dt_s)
        cmd = self.controller.step(self.speed_mps, g.psi_d_rad, st.u_mps, st.psi_rad, dt_s)
        self._n_left = actuate_propeller(cmd.n_left_rps, self._n_left, self._p, dt_s)
        self._n_right = actuate_propeller(cmd.n_right_rps, self._n_right, self._p, dt_s)
        self.last_guidance = g
        diagnostics = {
            "cross_track_m": g.cross_track_m,
            "beta_rad": g.diagnostics.get("beta_rad", 0.0),
            "curved": 1.0 if g.curved else 0.0,
            "s_m": g.s_m,
            "at_end": 1.0 if g.at_end else 0.0,
            "tangent_rad": g.tangent_rad,
            "curvature_1pm": g.curvature_1pm,
            "heading_error_rad": self.controller.last_heading_error_rad,
            "speed_error_mps": self.controller.last_speed_error_mps,
        }
        for key, value in g.diagnostics.items():
            diagnostics.setdefault(key, value)
        return ControlOutput(cmd, g.psi_d_rad, self.speed_mps, phase="path", diagnostics=diagnostics)
