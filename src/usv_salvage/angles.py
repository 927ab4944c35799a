"""Angle helpers (radians, counter-clockwise from east)."""

from __future__ import annotations

import math

from usv_salvage._jit import njit


@njit
def wrap_angle(angle_rad: float) -> float:
    """Wrap an angle to the half-open interval (-pi, pi]."""
    # Python's float modulo is non-negative for a positive divisor (also in Numba), so this maps
    # pi to pi and -pi to pi: the interval is half-open at -pi.
    return math.pi - ((math.pi - angle_rad) % (2.0 * math.pi))
