"""Reference generators: desired heading and speed as functions of time (a block of its own)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from usv_salvage._jit import njit
from usv_salvage.controller import HeadingSpeedController
from usv_salvage.params import check_finite, check_nonnegative
from usv_salvage.types import ControlOutput

# A signal packed into one row of floats, so that compiled loops (batch) evaluate the very same
# arithmetic as Signal.__call__ does.
SIG_TYPE, SIG_VALUE, SIG_AMPLITUDE, SIG_OMEGA, SIG_STEP_TIME, SIG_STEP_VALUE = range(6)
SIGNAL_WIDTH = 6
SIGNAL_CODES = {"constant": 0.0, "sine": 1.0, "step": 2.0}


@njit
def signal_value(sig, t_s):
    """Value of a packed reference signal at t_s."""
    code = sig[SIG_TYPE]
    if code == 1.0:
        return sig[SIG_VALUE] + sig[SIG_AMPLITUDE] * math.sin(sig[SIG_OMEGA] * t_s)
    if code == 2.0:
        return sig[SIG_STEP_VALUE] if t_s >= sig[SIG_STEP_TIME] else sig[SIG_VALUE]
    return sig[SIG_VALUE]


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
        object.__setattr__(self, "_row", np.array(
            [SIGNAL_CODES[self.type], self.value, self.amplitude, self.omega_radps,
             self.step_time_s, self.step_value]))

    def as_row(self) -> np.ndarray:
        """This signal packed for `signal_value` (and the compiled batch loops)."""
        return self._row.copy()

    def __call__(self, t_s: float) -> float:
        return float(signal_value.py_func(self._row, float(t_s)))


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
