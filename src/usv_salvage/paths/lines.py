"""Straight-line paths: one segment, or a polyline through waypoints (corners not rounded)."""

from __future__ import annotations

import math
from typing import Any

from usv_salvage.errors import PathError
from usv_salvage.paths.base import Path, as_points, as_xy
from usv_salvage.paths.tables import assemble, line_row


class PolylinePath(Path):
    """Straight lines between consecutive waypoints. Heading jumps at each corner, where the
    curvature is that of the incoming segment (0): the corners are not rounded."""

    def __init__(self, waypoints: Any) -> None:
        pts = as_points(waypoints, "waypoints", type(self).__name__)
        self.waypoints = tuple((float(x), float(y)) for x, y in pts)
        rows = []
        for (x0, y0), (x1, y1) in zip(pts[:-1], pts[1:], strict=True):
            rows.append(line_row(x0, y0, math.atan2(y1 - y0, x1 - x0), math.hypot(x1 - x0, y1 - y0)))
        super().__init__(assemble(rows, type(self).__name__))

    def to_spec(self) -> dict[str, Any]:
        return {"type": "polyline", "waypoints": [list(p) for p in self.waypoints]}


class LinePath(PolylinePath):
    """One straight segment from ``start_xy`` to ``end_xy``."""

    def __init__(self, start_xy: Any, end_xy: Any) -> None:
        a = as_xy(start_xy, "start_xy", "LinePath")
        b = as_xy(end_xy, "end_xy", "LinePath")
        if a == b:
            raise PathError(
                f"LinePath: argument 'end_xy' = {end_xy!r} equals 'start_xy': expected a distinct end point"
            )
        super().__init__([a, b])

    def to_spec(self) -> dict[str, Any]:
        return {"type": "line", "start": list(self.waypoints[0]), "end": list(self.waypoints[1])}
