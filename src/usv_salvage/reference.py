"""Reference generators: desired heading and speed as functions of time (a block of its own)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from usv_salvage.controller import HeadingSpeedController
from usv_salvage.params import check_finite, check_nonnegative
from usv_salvage.types import ControlOutput


@dataclass(frozen=True)
class Signal:
    """offset + amplitude * sin(omega t) (type "sine"), a constant, or a step at step_time_s."""

    type: str = "constant"
    value: float = 0.0
    amplitude: float = 0.0
    omega_radps: float = 0.0
    step_time_s: float = 0.0
    step_value: float = 0.0

    def __post_init__(self) -> None:
        if self.type not in ("constant", "sine", "step"):
            raise ValueError(f"signal: field 'type' = {self.type!r}: expected constant, sine, step")
        for name in ("value", "amplitude", "omega_radps", "step_value"):
            check_finite("signal", name, getattr(self, name))
        check_nonnegative("signal", "step_time_s", self.step_time_s)

    def __call__(self, t_s: float) -> float:
        if self.type == "sine":
            return self.value + self.amplitude * math.sin(self.omega_radps * t_s)
        if self.type == "step":
            return self.step_value if t_s >= self.step_time_s else self.value
        return self.value


class ReferenceTracking:
    """Controller scenario system: a heading/speed reference fed straight to the controller."""

    def __init__(self, controller: HeadingSpeedController, heading: Signal, speed: Signal) -> None:
        self.controller = controller
        self.heading = heading
        self.speed = speed

    def reset(self) -> None:
        self.controller.reset()

    def step(self, obs, dt_s: float) -> ControlOutput:
        psi_d = self.heading(obs.t_s)
        u_d = self.speed(obs.t_s)
        cmd = self.controller.step(u_d, psi_d, obs.vessel.u_mps, obs.vessel.psi_rad, dt_s)
        return ControlOutput(
            cmd, psi_d, u_d, phase="control",
            diagnostics={"heading_error_rad": self.controller.last_heading_error_rad,
                         "speed_error_mps": self.controller.last_speed_error_mps},
        )
