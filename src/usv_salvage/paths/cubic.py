"""Cubic paths through waypoints: the paper's interpolated path (section 4.1).

``method="polynomial"`` is the literal reading of "cubic polynomial interpolation through the
waypoints": the single cubic y(x) through exactly four waypoints with strictly increasing x.

``method="spline"`` is a C2 cubic spline (scipy ``CubicSpline``), one CUBIC row per interval:
y(x) when x is strictly increasing, otherwise a parametric chord-length spline x(u), y(u).
The default end condition is ``"natural"`` (zero second derivative, so the path ends straight).
``"not-a-knot"`` is available but note that through four points it reproduces the single
polynomial exactly (third derivative continuous at both interior knots = one cubic).
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from scipy.interpolate import CubicSpline

from usv_salvage.errors import PathError
from usv_salvage.paths.base import Path, as_points
from usv_salvage.paths.tables import assemble, cubic_row

Method = Literal["polynomial", "spline"]
BoundaryCondition = Literal["natural", "not-a-knot"]
Parameterisation = Literal["auto", "x", "chord"]

PAPER_WAYPOINTS: tuple[tuple[float, float], ...] = (
    (0.0, 200.0),
    (400.0, 100.0),
    (800.0, 400.0),
    (1300.0, 300.0),
)
"""Waypoints of the paper's interpolated path (section 4.1, Fig. 14)."""


def _shift_poly(c: np.ndarray, h: float) -> np.ndarray:
    """Coefficients (ascending) in t of p(h t), given p's ascending coefficients c in (x - x_i)."""
    return c * h ** np.arange(c.size)


class CubicPath(Path):
    """A path made of parametric cubic segments through ``waypoints``."""

    def __init__(
        self,
        waypoints: Any,
        method: Method = "polynomial",
        bc_type: BoundaryCondition = "natural",
        parameterisation: Parameterisation = "auto",
    ) -> None:
        where = "CubicPath"
        pts = as_points(waypoints, "waypoints", where)
        if method not in ("polynomial", "spline"):
            raise PathError(f"{where}: argument 'method' = {method!r}: expected 'polynomial' or 'spline'")
        if bc_type not in ("natural", "not-a-knot"):
            raise PathError(f"{where}: argument 'bc_type' = {bc_type!r}: expected 'natural' or 'not-a-knot'")
        if parameterisation not in ("auto", "x", "chord"):
            raise PathError(
                f"{where}: argument 'parameterisation' = {parameterisation!r}: expected 'auto', "
                "'x' or 'chord'"
            )
        self.waypoints = tuple((float(x), float(y)) for x, y in pts)
        self.method: Method = method
        self.bc_type: BoundaryCondition = bc_type
        x_increasing = bool(np.all(np.diff(pts[:, 0]) > 0.0))

        if method == "polynomial":
            if pts.shape[0] != 4:
                raise PathError(
                    f"{where}: argument 'waypoints' has {pts.shape[0]} points: method "
                    "'polynomial' is the single cubic y(x) through exactly 4 waypoints; use "
                    "method='spline' for other counts"
                )
            if not x_increasing:
                raise PathError(
                    f"{where}: argument 'waypoints' = {self.waypoints!r}: method 'polynomial' "
                    "needs strictly increasing x (the path is y(x)); use method='spline'"
                )
            self.parameterisation: Parameterisation = "x"
            x0, x3 = pts[0, 0], pts[-1, 0]
            # Solve in the normalised abscissa t = (x - x0) / (x3 - x0) for conditioning.
            t = (pts[:, 0] - x0) / (x3 - x0)
            ay = np.linalg.solve(np.vander(t, 4, increasing=True), pts[:, 1])
            rows = [cubic_row([x0, x3 - x0, 0.0, 0.0], ay)]
        else:
            if parameterisation == "x" and not x_increasing:
                raise PathError(
                    f"{where}: argument 'parameterisation' = 'x' needs strictly increasing x "
                    f"in 'waypoints' = {self.waypoints!r}; use 'chord' or 'auto'"
                )
            use_x = parameterisation == "x" or (parameterisation == "auto" and x_increasing)
            self.parameterisation = "x" if use_x else "chord"
            rows = []
            if use_x:
                cs = CubicSpline(pts[:, 0], pts[:, 1], bc_type=bc_type)
                for j in range(pts.shape[0] - 1):
                    h = pts[j + 1, 0] - pts[j, 0]
                    ay = _shift_poly(cs.c[::-1, j], h)
                    rows.append(cubic_row([pts[j, 0], h, 0.0, 0.0], ay))
            else:
                u = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))))
                cs = CubicSpline(u, pts, bc_type=bc_type, axis=0)
                for j in range(pts.shape[0] - 1):
                    h = u[j + 1] - u[j]
                    rows.append(cubic_row(_shift_poly(cs.c[::-1, j, 0], h), _shift_poly(cs.c[::-1, j, 1], h)))
        super().__init__(assemble(rows, where))

    def to_spec(self) -> dict[str, Any]:
        spec: dict[str, Any] = {
            "type": "cubic",
            "waypoints": [list(p) for p in self.waypoints],
            "method": self.method,
        }
        if self.method == "spline":
            spec["bc_type"] = self.bc_type
            spec["parameterisation"] = self.parameterisation
        return spec
