"""Straight / curved segmentation of a path (eq. 10 of the paper).

kappa = u |d gamma_c / ds| / r_max, straight where kappa <= threshold (1.05), curved above.

The paper writes the derivative of the tangent angle with respect to the east coordinate,
d gamma / dx. We use d gamma / ds, the signed curvature: u * |d gamma / ds| is the yaw rate
needed to follow the path at speed u, which is what the comparison with a turning rate r_max
means; d gamma / dx = (d gamma / ds) / cos(gamma) agrees with it where the path heads east and
blows up where the path heads north or south (as any arc turning 90 degrees from east does).

r_max (``DEFAULT_SEGMENTATION_R_MAX_RADPS``, 0.003 rad/s) is a segmentation constant, not the
vessel's turning rate (taken literally, nothing on the paper's paths would be curved): a radius
below u / (1.05 r_max) counts as curved. How it was chosen and the splits it gives on the
paper's paths (checked by tests/test_segmentation.py): docs/decisions.md, "The segmentation
constant r_max of eq. 10". Pass ``r_max_radps`` explicitly to use another split.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from usv_salvage._jit import njit
from usv_salvage.errors import ParameterError
from usv_salvage.paths import kernels as k
from usv_salvage.paths.base import Path

DEFAULT_SEGMENTATION_R_MAX_RADPS = 0.003
"""Segmentation constant r_max of eq. 10 [rad/s]; how it was set: docs/decisions.md."""

DEFAULT_SEGMENTATION_THRESHOLD = 1.05
"""kappa above which a stretch of path is curved (section 3.1)."""

STRAIGHT = "straight"
CURVED = "curved"


def _check(speed_mps: float, r_max_radps: float, threshold: float) -> None:
    where = "segmentation"
    if not (math.isfinite(speed_mps) and speed_mps >= 0.0):
        raise ParameterError("speed_mps", speed_mps, "a finite speed >= 0", where)
    if not (math.isfinite(r_max_radps) and r_max_radps > 0.0):
        raise ParameterError("r_max_radps", r_max_radps, "a finite rate > 0", where)
    if not (math.isfinite(threshold) and threshold > 0.0):
        raise ParameterError("threshold", threshold, "a finite value > 0", where)


@njit
def segmentation_factor_kernel(curvature_1pm: float, speed_mps: float, r_max_radps: float) -> float:
    """kappa of eq. 10: the yaw rate the path asks for at this speed, over r_max."""
    return speed_mps * abs(curvature_1pm) / r_max_radps


@njit
def is_curved_kernel(curvature_1pm: float, speed_mps: float, r_max_radps: float, threshold: float) -> bool:
    """True where kappa > threshold (the paper's 'curved path'); kappa == threshold is straight."""
    return speed_mps * abs(curvature_1pm) > threshold * r_max_radps


def segmentation_factor(
    curvature_1pm: ArrayLike,
    speed_mps: float,
    r_max_radps: float = DEFAULT_SEGMENTATION_R_MAX_RADPS,
) -> float | np.ndarray:
    """kappa = u |d gamma / ds| / r_max (eq. 10 with ds in place of dx; see module docstring)."""
    _check(speed_mps, r_max_radps, DEFAULT_SEGMENTATION_THRESHOLD)
    kap = speed_mps * np.abs(np.asarray(curvature_1pm, dtype=np.float64)) / r_max_radps
    return float(kap) if kap.ndim == 0 else kap


def is_curved(
    curvature_1pm: ArrayLike,
    speed_mps: float,
    r_max_radps: float = DEFAULT_SEGMENTATION_R_MAX_RADPS,
    threshold: float = DEFAULT_SEGMENTATION_THRESHOLD,
) -> bool | np.ndarray:
    """kappa > threshold, elementwise for arrays."""
    _check(speed_mps, r_max_radps, threshold)
    c = speed_mps * np.abs(np.asarray(curvature_1pm, dtype=np.float64)) > threshold * r_max_radps
    return bool(c) if c.ndim == 0 else c


def segment_path(
    path: Path,
    speed_mps: float,
    r_max_radps: float = DEFAULT_SEGMENTATION_R_MAX_RADPS,
    threshold: float = DEFAULT_SEGMENTATION_THRESHOLD,
    ds_m: float = 1.0,
) -> list[tuple[float, float, str]]:
    """Split [0, length] into maximal runs of 'straight' / 'curved' (eq. 10).

    The path is classified every ``ds_m`` metres; each change of class is then located by
    bisection to 1e-6 m, so boundaries do not depend on ds_m (a run shorter than ds_m can be
    missed). Returns contiguous ``(s_start_m, s_end_m, label)`` tuples covering the path.
    """
    _check(speed_mps, r_max_radps, threshold)
    if not (math.isfinite(ds_m) and ds_m > 0.0):
        raise ParameterError("ds_m", ds_m, "a finite step > 0", "segment_path")
    table = path.table
    total = path.length_m
    n = max(2, int(math.ceil(total / ds_m)) + 1)
    s = np.linspace(0.0, total, n)
    _, _, _, kap = k.path_eval_many(table, s)
    curved = speed_mps * np.abs(kap) > threshold * r_max_radps

    def curved_at(s_m: float) -> bool:
        return bool(is_curved_kernel(k.path_eval(table, s_m)[3], speed_mps, r_max_radps, threshold))

    out: list[tuple[float, float, str]] = []
    start = 0.0
    for j in np.flatnonzero(curved[1:] != curved[:-1]):
        a, b = float(s[j]), float(s[j + 1])
        left = bool(curved[j])
        while b - a > 1e-6:
            mid = 0.5 * (a + b)
            if curved_at(mid) == left:
                a = mid
            else:
                b = mid
        edge = 0.5 * (a + b)
        out.append((start, edge, CURVED if left else STRAIGHT))
        start = edge
    out.append((start, total, CURVED if bool(curved[-1]) else STRAIGHT))
    return out
