"""The one interface every path offers, on top of its compiled table."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, NamedTuple, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from usv_salvage.errors import PathError
from usv_salvage.paths import kernels as k

FloatArray = NDArray[np.float64]
Pose = tuple[float, float, float]

DEFAULT_PROJECTION_WINDOW_M = 50.0
"""Default half-width of the arc-length window searched around a projection hint [m].

At 5 m/s a vessel covers 0.5 m per 0.1 s control period, so 50 m is ample for tracking the
closest point while excluding far branches whose arc length differs by more than 50 m."""


@dataclass(frozen=True, slots=True)
class Projection:
    """Closest point of a path to a position, and the cross-track error there."""

    s_m: float
    x_m: float
    y_m: float
    tangent_rad: float
    curvature_1pm: float
    cross_track_m: float
    """Positive when the position is to the left of the path direction (Fossen's convention)."""
    at_end: bool
    """The closest point is the end of the path (the vessel has reached or passed it)."""


class PathSamples(NamedTuple):
    s_m: FloatArray
    x_m: FloatArray
    y_m: FloatArray
    tangent_rad: FloatArray
    curvature_1pm: FloatArray


class Path(ABC):
    """A planar path parameterised by arc length s in [0, length_m].

    Subclasses only build ``table`` (see :mod:`usv_salvage.paths.kernels` for the layout); every
    query goes through the compiled kernels, so Python and Numba callers see the same numbers.
    """

    __slots__ = ("_table",)

    def __init__(self, table: np.ndarray) -> None:
        self._table = table

    @property
    def table(self) -> np.ndarray:
        """Read-only float64 segment table that guidance kernels take."""
        return self._table

    @property
    def length_m(self) -> float:
        return float(k.path_length(self._table))

    @abstractmethod
    def to_spec(self) -> dict[str, Any]:
        """A plain dict that :func:`usv_salvage.paths.path_from_spec` turns back into this path."""

    # --- evaluation --------------------------------------------------------------------------

    def _eval(self, s_m: ArrayLike) -> tuple[Any, Any, Any, Any]:
        s = np.asarray(s_m, dtype=np.float64)
        if not np.all(np.isfinite(s)):
            # The kernels clamp s to [0, L]; NaN would slip through the clamp and poison results.
            raise PathError(f"argument 's_m' = {s_m!r}: expected finite arc lengths")
        if s.ndim == 0:
            return tuple(float(v) for v in k.path_eval(self._table, float(s)))  # type: ignore[return-value]
        flat = np.ascontiguousarray(s.ravel())
        out = k.path_eval_many(self._table, flat)
        return tuple(a.reshape(s.shape) for a in out)  # type: ignore[return-value]

    @overload
    def point(self, s_m: float) -> tuple[float, float]: ...
    @overload
    def point(self, s_m: np.ndarray) -> tuple[FloatArray, FloatArray]: ...
    def point(self, s_m: ArrayLike) -> tuple[Any, Any]:
        """(x_m, y_m) at arc length s (clamped to [0, length_m]); arrays give arrays."""
        x, y, _, _ = self._eval(s_m)
        return x, y

    def tangent_rad(self, s_m: ArrayLike) -> Any:
        """Tangent (course of the path) in (-pi, pi], counter-clockwise from east."""
        return self._eval(s_m)[2]

    def curvature_1pm(self, s_m: ArrayLike) -> Any:
        """Signed curvature d(gamma)/ds: positive where the path turns left."""
        return self._eval(s_m)[3]

    def second_derivative(self, s_m: ArrayLike) -> Any:
        """y_c'' of eq. 13, (y'' x' - x'' y') / x'^3 = kappa / cos^3(gamma).

        Singular where the path heads north or south (x' = 0): there it is +-inf (0 on a straight
        stretch), never NaN. Guidance should use the sign of the signed curvature instead, which
        equals sign(y_c'') whenever the path heads east (cos gamma > 0).
        """
        _, _, g, kap = self._eval(s_m)
        if np.ndim(g) == 0:
            return float(k.second_derivative_kernel(g, kap))
        f = np.vectorize(k.second_derivative_kernel, otypes=[np.float64])
        return f(g, kap)

    def sample(self, n: int) -> PathSamples:
        """n samples equally spaced in arc length, both ends included."""
        if not isinstance(n, int | np.integer) or n < 2:
            raise PathError(f"sample: argument 'n' = {n!r}: expected an integer >= 2")
        s = np.linspace(0.0, self.length_m, int(n))
        x, y, g, kap = k.path_eval_many(self._table, s)
        return PathSamples(s, x, y, g, kap)

    # --- poses -------------------------------------------------------------------------------

    @property
    def start_pose(self) -> Pose:
        x, y, g, _ = k.path_eval(self._table, 0.0)
        return float(x), float(y), float(g)

    @property
    def end_pose(self) -> Pose:
        x, y, g, _ = k.path_eval(self._table, self.length_m)
        return float(x), float(y), float(g)

    # --- projection --------------------------------------------------------------------------

    def project(
        self,
        x_m: float,
        y_m: float,
        s_hint_m: float | None = None,
        window_m: float = DEFAULT_PROJECTION_WINDOW_M,
    ) -> Projection:
        """Closest point to (x, y); with a hint, only arc lengths within s_hint +- window count.

        The hint keeps the projection on the branch the vessel is following when the path comes
        back near itself. Without a hint the whole path is searched.
        """
        for name, value in (("x_m", x_m), ("y_m", y_m)):
            if not math.isfinite(value):
                raise PathError(f"project: argument '{name}' = {value!r}: expected a finite number")
        if s_hint_m is None:
            hint = -1.0
        else:
            if not math.isfinite(s_hint_m) or s_hint_m < 0.0:
                raise PathError(
                    f"project: argument 's_hint_m' = {s_hint_m!r}: expected a finite arc length >= 0 or None"
                )
            hint = float(s_hint_m)
        if not (window_m >= 0.0):
            raise PathError(f"project: argument 'window_m' = {window_m!r}: expected >= 0")
        return self._projection(k.path_project(self._table, float(x_m), float(y_m), hint, float(window_m)))

    def follow(
        self,
        x_m: float,
        y_m: float,
        previous: Projection | None = None,
        window_m: float = DEFAULT_PROJECTION_WINDOW_M,
    ) -> Projection:
        """The closest point of a path being FOLLOWED (what every guidance law uses): without
        `previous`, the first local minimum of the distance along the path from its start; with
        the previous call's result, the closest point reached continuously from it, never a jump
        to another part of the path (a hairpin's other leg, a figure-eight's other loop, the end
        of a closed loop). See :func:`usv_salvage.paths.kernels.path_follow`."""
        for name, value in (("x_m", x_m), ("y_m", y_m)):
            if not math.isfinite(value):
                raise PathError(f"follow: argument '{name}' = {value!r}: expected a finite number")
        if not (window_m >= 0.0):
            raise PathError(f"follow: argument 'window_m' = {window_m!r}: expected >= 0")
        if previous is None:
            prev = (-1.0, 0.0, 0.0, 0.0)
        else:
            prev = (previous.s_m, previous.x_m, previous.y_m, previous.tangent_rad)
        return self._projection(k.path_follow(self._table, float(x_m), float(y_m), *prev, float(window_m)))

    def _projection(self, result: tuple[float, float, float, float, float, float]) -> Projection:
        s, xc, yc, g, kap, ye = result
        total = self.length_m
        return Projection(
            s_m=float(s),
            x_m=float(xc),
            y_m=float(yc),
            tangent_rad=float(g),
            curvature_1pm=float(kap),
            cross_track_m=float(ye),
            at_end=bool(s >= total - 1e-9 * max(1.0, total)),
        )

    def __repr__(self) -> str:
        return f"{type(self).__name__}(length_m={self.length_m:.6g}, segments={self._table.shape[0]})"


# --- validation helpers shared by the implementations ----------------------------------------


def as_points(value: Any, name: str, where: str, min_points: int = 2, label: str = "argument") -> FloatArray:
    """Validate a waypoint list: shape (n, 2), finite, n >= min_points, no repeated neighbours."""
    try:
        pts = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise PathError(
            f"{where}: {label} '{name}' = {value!r}: expected a sequence of (x, y) pairs"
        ) from exc
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise PathError(f"{where}: {label} '{name}' = {value!r}: expected a sequence of (x, y) pairs")
    if pts.shape[0] < min_points:
        raise PathError(f"{where}: {label} '{name}' = {value!r}: expected at least {min_points} waypoints")
    if not np.all(np.isfinite(pts)):
        raise PathError(f"{where}: {label} '{name}' = {value!r}: expected finite coordinates")
    steps = np.hypot(*np.diff(pts, axis=0).T)
    if np.any(steps == 0.0):
        j = int(np.flatnonzero(steps == 0.0)[0])
        raise PathError(
            f"{where}: {label} '{name}' = {value!r}: waypoints {j} and {j + 1} coincide at "
            f"{tuple(pts[j])}; expected distinct consecutive waypoints"
        )
    return pts


def as_pose(value: Any, name: str, where: str, label: str = "argument") -> Pose:
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise PathError(f"{where}: {label} '{name}' = {value!r}: expected (x_m, y_m, heading_rad)") from exc
    if arr.shape != (3,):
        raise PathError(f"{where}: {label} '{name}' = {value!r}: expected (x_m, y_m, heading_rad)")
    if not np.all(np.isfinite(arr)):
        raise PathError(f"{where}: {label} '{name}' = {value!r}: expected finite values")
    return float(arr[0]), float(arr[1]), float(arr[2])


def as_xy(value: Any, name: str, where: str, label: str = "argument") -> tuple[float, float]:
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise PathError(f"{where}: {label} '{name}' = {value!r}: expected (x_m, y_m)") from exc
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise PathError(f"{where}: {label} '{name}' = {value!r}: expected finite (x_m, y_m)")
    return float(arr[0]), float(arr[1])


def as_float(
    value: Any,
    name: str,
    where: str,
    *,
    positive: bool = False,
    nonnegative: bool = False,
    nonzero: bool = False,
    label: str = "argument",
) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise PathError(f"{where}: {label} '{name}' = {value!r}: expected a number") from exc
    if isinstance(value, bool) or not math.isfinite(v):
        raise PathError(f"{where}: {label} '{name}' = {value!r}: expected a finite number")
    if positive and not v > 0.0:
        raise PathError(f"{where}: {label} '{name}' = {value!r}: expected a value > 0")
    if nonnegative and not v >= 0.0:
        raise PathError(f"{where}: {label} '{name}' = {value!r}: expected a value >= 0")
    if nonzero and v == 0.0:
        raise PathError(f"{where}: {label} '{name}' = {value!r}: expected a non-zero value")
    return v
