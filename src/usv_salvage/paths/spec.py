"""Build any path from a plain dict (as read from a scenario file)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from usv_salvage.errors import PathError
from usv_salvage.paths.base import Path, as_float, as_points, as_pose, as_xy
from usv_salvage.paths.cubic import CubicPath
from usv_salvage.paths.dubins import WORDS, DubinsPath, StraightArcPath
from usv_salvage.paths.lines import LinePath, PolylinePath

# type -> (required fields, optional fields with defaults)
_FIELDS: dict[str, tuple[tuple[str, ...], dict[str, Any]]] = {
    "line": (("start", "end"), {}),
    "polyline": (("waypoints",), {}),
    "cubic": (
        ("waypoints",),
        {"method": "polynomial", "bc_type": "natural", "parameterisation": "auto"},
    ),
    "dubins": (("start", "end", "turning_radius_m"), {"word": None}),
    "straight_arc": (
        ("start_xy", "heading_rad", "straight_length_m", "arc_radius_m", "arc_angle_rad"),
        {},
    ),
}


def _choice(value: Any, field: str, where: str, options: tuple[str | None, ...]) -> Any:
    if value not in options:
        raise PathError(f"{where}: field '{field}' = {value!r}: expected one of {options}")
    return value


def _build_line(f: dict[str, Any], where: str) -> Path:
    return LinePath(
        as_xy(f["start"], "start", where, label="field"), as_xy(f["end"], "end", where, label="field")
    )


def _build_polyline(f: dict[str, Any], where: str) -> Path:
    return PolylinePath(as_points(f["waypoints"], "waypoints", where, label="field"))


def _build_cubic(f: dict[str, Any], where: str) -> Path:
    return CubicPath(
        as_points(f["waypoints"], "waypoints", where, label="field"),
        method=_choice(f["method"], "method", where, ("polynomial", "spline")),
        bc_type=_choice(f["bc_type"], "bc_type", where, ("natural", "not-a-knot")),
        parameterisation=_choice(f["parameterisation"], "parameterisation", where, ("auto", "x", "chord")),
    )


def _build_dubins(f: dict[str, Any], where: str) -> Path:
    start = as_pose(f["start"], "start", where, label="field")
    end = as_pose(f["end"], "end", where, label="field")
    radius = as_float(f["turning_radius_m"], "turning_radius_m", where, label="field", positive=True)
    word = _choice(f["word"], "word", where, (None, *WORDS))
    return DubinsPath(start, end, radius, word)


def _build_straight_arc(f: dict[str, Any], where: str) -> Path:
    return StraightArcPath(
        as_xy(f["start_xy"], "start_xy", where, label="field"),
        as_float(f["heading_rad"], "heading_rad", where, label="field"),
        as_float(f["straight_length_m"], "straight_length_m", where, label="field", nonnegative=True),
        as_float(f["arc_radius_m"], "arc_radius_m", where, label="field", positive=True),
        as_float(f["arc_angle_rad"], "arc_angle_rad", where, label="field", nonzero=True),
    )


_BUILDERS: dict[str, Callable[[dict[str, Any], str], Path]] = {
    "line": _build_line,
    "polyline": _build_polyline,
    "cubic": _build_cubic,
    "dubins": _build_dubins,
    "straight_arc": _build_straight_arc,
}


def path_from_spec(spec: Mapping[str, Any]) -> Path:
    """Build a path from e.g. ``{"type": "cubic", "waypoints": [[0, 200], ...], "method":
    "spline"}``. Types and fields:

    - ``line``: start [x, y], end [x, y]
    - ``polyline``: waypoints [[x, y], ...]
    - ``cubic``: waypoints; method "polynomial" (default) | "spline"; bc_type "natural"
      (default) | "not-a-knot"; parameterisation "auto" (default) | "x" | "chord"
    - ``dubins``: start [x, y, heading_rad], end [...], turning_radius_m; word (optional,
      default the shortest)
    - ``straight_arc``: start_xy, heading_rad, straight_length_m, arc_radius_m, arc_angle_rad

    An unknown type, a missing or unknown field, or an invalid value raises PathError naming
    the field. Unknown fields are errors rather than ignored so a typo cannot pass silently.
    """
    if not isinstance(spec, Mapping):
        raise PathError(f"path spec = {spec!r}: expected a mapping with a 'type' field")
    if "type" not in spec:
        raise PathError(f"path spec {dict(spec)!r}: missing field 'type'")
    kind = spec["type"]
    if kind not in _FIELDS:
        raise PathError(f"path spec: field 'type' = {kind!r}: expected one of {', '.join(_FIELDS)}")
    where = f"path spec (type {kind!r})"
    required, optional = _FIELDS[kind]
    for name in spec:
        if name != "type" and name not in required and name not in optional:
            raise PathError(
                f"{where}: unknown field '{name}'; expected fields: {', '.join((*required, *optional))}"
            )
    fields: dict[str, Any] = dict(optional)
    for name in required:
        if name not in spec:
            raise PathError(f"{where}: missing field '{name}'")
    fields.update({n: v for n, v in spec.items() if n != "type"})
    return _BUILDERS[kind](fields, where)
