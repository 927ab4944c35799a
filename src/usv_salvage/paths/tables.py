"""Builders for the rows of a path table (layout documented in :mod:`usv_salvage.paths.kernels`).

Rows are built with a zero start arc length; :func:`assemble` stacks them and fills in ``S0``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from usv_salvage.angles import wrap_angle
from usv_salvage.errors import PathError
from usv_salvage.paths import kernels as k

Pose = tuple[float, float, float]


def line_row(x0_m: float, y0_m: float, heading_rad: float, length_m: float) -> np.ndarray:
    row = np.zeros(k.N_COLS)
    row[k.KIND] = k.KIND_LINE
    row[k.LEN] = length_m
    row[k.LINE_X0] = x0_m
    row[k.LINE_Y0] = y0_m
    row[k.LINE_HEADING] = wrap_angle(heading_rad)
    row[k.LINE_COS] = math.cos(heading_rad)
    row[k.LINE_SIN] = math.sin(heading_rad)
    return row


def line_end(x0_m: float, y0_m: float, heading_rad: float, length_m: float) -> Pose:
    return (
        x0_m + length_m * math.cos(heading_rad),
        y0_m + length_m * math.sin(heading_rad),
        heading_rad,
    )


def arc_row(
    x0_m: float, y0_m: float, heading_rad: float, radius_m: float, direction: int, length_m: float
) -> np.ndarray:
    """Arc leaving (x0, y0) with the given heading; direction +1 turns left, -1 right."""
    row = np.zeros(k.N_COLS)
    row[k.KIND] = k.KIND_ARC
    row[k.LEN] = length_m
    # The centre lies on the side the vessel turns towards, one radius from the start.
    row[k.ARC_CX] = x0_m - direction * radius_m * math.sin(heading_rad)
    row[k.ARC_CY] = y0_m + direction * radius_m * math.cos(heading_rad)
    row[k.ARC_RADIUS] = radius_m
    row[k.ARC_DIR] = float(direction)
    row[k.ARC_PHI0] = heading_rad - direction * 0.5 * math.pi
    row[k.ARC_HEADING0] = wrap_angle(heading_rad)
    return row


def arc_end(
    x0_m: float, y0_m: float, heading_rad: float, radius_m: float, direction: int, length_m: float
) -> Pose:
    h1 = heading_rad + direction * length_m / radius_m
    cx = x0_m - direction * radius_m * math.sin(heading_rad)
    cy = y0_m + direction * radius_m * math.cos(heading_rad)
    return cx + direction * radius_m * math.sin(h1), cy - direction * radius_m * math.cos(h1), h1


def cubic_row(ax: Sequence[float], ay: Sequence[float]) -> np.ndarray:
    """Parametric cubic x(t) = sum ax[j] t^j, y(t) = sum ay[j] t^j on t in [0, 1], with its
    arc-length lookup (composite Gauss-Legendre, one 8-point rule per LUT interval)."""
    row = np.zeros(k.N_COLS)
    row[k.KIND] = k.KIND_CUBIC
    row[k.CUBIC_AX : k.CUBIC_AX + 4] = ax
    row[k.CUBIC_AY : k.CUBIC_AY + 4] = ay
    one = row.reshape(1, -1)
    m = k.N_LUT - 1
    acc = 0.0
    row[k.CUBIC_LUT] = 0.0
    for j in range(m):
        acc += k.cubic_arc_length(one, 0, j / m, (j + 1) / m)
        row[k.CUBIC_LUT + j + 1] = acc
    row[k.LEN] = acc
    return row


def assemble(rows: Sequence[np.ndarray], where: str) -> np.ndarray:
    """Stack rows into a table, set S0, and reject an empty path."""
    if len(rows) == 0:
        raise PathError(f"{where}: the path has zero length (every segment is empty)")
    table = np.ascontiguousarray(np.vstack(rows), dtype=np.float64)
    table[:, k.S0] = np.concatenate(([0.0], np.cumsum(table[:-1, k.LEN])))
    if not np.all(np.isfinite(table)):
        raise PathError(f"{where}: the path table contains non-finite values")
    # Read-only: a path is a value shared by guidance, simulation and plots.
    table.flags.writeable = False
    return table
