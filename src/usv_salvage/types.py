"""Typed values passed between layers (navigation state, commands)."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from usv_salvage.errors import StateError


def real_value(value: Any) -> float | None:
    """`float(value)` for a real number (int, float, numpy integer or floating, a 0-d numeric
    array, Fraction, any `numbers.Real`; not bool), else None. NaN and infinities come back as
    floats (the caller decides about them); an int too large for a float is None."""
    if type(value) is float:      # the common case first: this runs several times per period
        return value
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "fiu":
        value = value.item()      # a 0-d array, e.g. the result of arithmetic on arrays
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real | np.floating | np.integer):
        return None
    try:
        return float(value)
    except (OverflowError, TypeError, ValueError):
        return None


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
        # StateError is both a MeasurementError (what a boat's loop catches around
        # `SalvageController.update(t, VesselState.from_array(nav), ...)`) and a ParameterError.
        for name in ("x_m", "y_m", "psi_rad", "u_mps", "v_mps", "r_radps"):
            value = getattr(self, name)
            real = real_value(value)
            if real is None:
                raise StateError(name, value, "a real number")
            if not math.isfinite(real):
                raise StateError(name, value, "a finite number")
            object.__setattr__(self, name, real)

    def as_array(self) -> np.ndarray:
        return np.array([self.x_m, self.y_m, self.psi_rad, self.u_mps, self.v_mps, self.r_radps])

    @classmethod
    def from_array(cls, a: Any) -> VesselState:
        """From (x, y, psi, u, v, r); anything else than six finite real numbers is a StateError."""
        try:
            a = np.asarray(a, dtype=float)
        except (TypeError, ValueError, OverflowError):
            raise StateError("state", a, "six real numbers (x, y, psi, u, v, r)") from None
        if a.shape != (6,):
            raise StateError("state", a.tolist() if a.size <= 16 else f"an array of shape {a.shape}",
                             "six numbers (x, y, psi, u, v, r)")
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
