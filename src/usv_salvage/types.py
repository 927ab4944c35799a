"""Typed values passed between layers (navigation state, commands)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from usv_salvage.errors import ParameterError


@dataclass(frozen=True)
class VesselState:
    """Pose and body-frame velocities of the USV (x east, y north, psi CCW from east)."""

    x_m: float = 0.0
    y_m: float = 0.0
    psi_rad: float = 0.0
    u_mps: float = 0.0
    v_mps: float = 0.0
    r_radps: float = 0.0

    def __post_init__(self) -> None:
        for name in ("x_m", "y_m", "psi_rad", "u_mps", "v_mps", "r_radps"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
                raise ParameterError(name, value, "a real number", "state")
            if not math.isfinite(float(value)):
                raise ParameterError(name, value, "a finite number", "state")
            object.__setattr__(self, name, float(value))

    def as_array(self) -> np.ndarray:
        return np.array([self.x_m, self.y_m, self.psi_rad, self.u_mps, self.v_mps, self.r_radps])

    @classmethod
    def from_array(cls, a: np.ndarray) -> VesselState:
        a = np.asarray(a, dtype=float)
        return cls(float(a[0]), float(a[1]), float(a[2]), float(a[3]), float(a[4]), float(a[5]))


@dataclass(frozen=True)
class GuidanceCommand:
    """What guidance asks of the heading and speed controller."""

    psi_d_rad: float
    u_d_mps: float
    diagnostics: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class PropellerCommand:
    """Left (port) and right (starboard) propeller speed commands, r/s."""

    n_left_rps: float
    n_right_rps: float
    saturated: bool = False


@dataclass(frozen=True)
class ControlOutput:
    """One control period's output of whatever runs in the loop (controller, guidance, STT)."""

    propellers: PropellerCommand
    psi_d_rad: float
    u_d_mps: float
    phase: str = ""
    diagnostics: dict[str, float] = field(default_factory=dict)
