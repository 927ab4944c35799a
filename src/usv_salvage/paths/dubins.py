"""Dubins paths (shortest curvature-bounded paths between two poses) and the straight-plus-arc
path of the paper's Fig. 15 scenario.

The six candidate words follow Dubins (1957) in the normalised form of Shkel & Lumelsky (2001),
"Classification of the Dubins set", Robotics and Autonomous Systems 34: rotate and scale so the
start is at the origin, the goal at (d, 0), the radius 1, and the headings alpha, beta relative to
the start-goal line; each word then has closed-form segment lengths (t, p, q) (angles for turns,
distance / radius for the straight). For CCC words the middle arc is the longer (> pi) of the two
circle-triangle solutions, the only one that can be optimal.
"""

from __future__ import annotations

import math
from typing import Any

from usv_salvage.errors import PathError
from usv_salvage.paths.base import Path, Pose, as_float, as_pose, as_xy
from usv_salvage.paths.tables import arc_end, arc_row, assemble, line_end, line_row

WORDS: tuple[str, ...] = ("LSL", "RSR", "LSR", "RSL", "RLR", "LRL")
_TWO_PI = 2.0 * math.pi
# Normalised lengths below this are round-off (a 1e-10 rad arc or 1e-10 radius of straight).
_EPS = 1e-10


def _mod2pi(a: float) -> float:
    r = a % _TWO_PI
    # Snap 2*pi - tiny to 0: round-off must not turn "no turn" into a full loop.
    return 0.0 if r > _TWO_PI - _EPS else r


def _word_params(word: str, alpha: float, beta: float, d: float) -> tuple[float, float, float] | None:
    """Normalised (t, p, q) of one word, or None when the word is infeasible."""
    sa, ca = math.sin(alpha), math.cos(alpha)
    sb, cb = math.sin(beta), math.cos(beta)
    cab = math.cos(alpha - beta)
    if word == "LSL":
        p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb)
        if p2 < -_EPS:
            return None
        # Direction of the straight = direction between the two left-circle centres.
        phi = math.atan2(cb - ca, d + sa - sb)
        return _mod2pi(phi - alpha), math.sqrt(max(p2, 0.0)), _mod2pi(beta - phi)
    if word == "RSR":
        p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa)
        if p2 < -_EPS:
            return None
        phi = math.atan2(ca - cb, d - sa + sb)
        return _mod2pi(alpha - phi), math.sqrt(max(p2, 0.0)), _mod2pi(phi - beta)
    if word == "LSR":
        p2 = -2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb)
        if p2 < -_EPS:
            return None
        p = math.sqrt(max(p2, 0.0))
        phi = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        return _mod2pi(phi - alpha), p, _mod2pi(phi - beta)
    if word == "RSL":
        p2 = -2.0 + d * d + 2.0 * cab - 2.0 * d * (sa + sb)
        if p2 < -_EPS:
            return None
        p = math.sqrt(max(p2, 0.0))
        phi = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        return _mod2pi(alpha - phi), p, _mod2pi(beta - phi)
    if word == "RLR":
        # Cosine of the angle at the middle circle's centre in the triangle of the three centres.
        c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0
        if abs(c) > 1.0 + _EPS:
            return None
        p = _mod2pi(_TWO_PI - math.acos(min(max(c, -1.0), 1.0)))
        phi = math.atan2(ca - cb, d - sa + sb)
        t = _mod2pi(alpha - phi + 0.5 * p)
        return t, p, _mod2pi(alpha - beta - t + p)
    if word == "LRL":
        c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0
        if abs(c) > 1.0 + _EPS:
            return None
        p = _mod2pi(_TWO_PI - math.acos(min(max(c, -1.0), 1.0)))
        phi = math.atan2(ca - cb, d + sa - sb)
        t = _mod2pi(-alpha - phi + 0.5 * p)
        return t, p, _mod2pi(beta - alpha - t + p)
    raise PathError(f"DubinsPath: argument 'word' = {word!r}: expected one of {', '.join(WORDS)}")


def _normalise(start: Pose, end: Pose, radius_m: float) -> tuple[float, float, float]:
    dx, dy = end[0] - start[0], end[1] - start[1]
    dist = math.hypot(dx, dy)
    theta = math.atan2(dy, dx) if dist > 0.0 else 0.0
    return _mod2pi(start[2] - theta), _mod2pi(end[2] - theta), dist / radius_m


def _check(start_pose: Any, end_pose: Any, turning_radius_m: Any) -> tuple[Pose, Pose, float]:
    where = "DubinsPath"
    start = as_pose(start_pose, "start_pose", where)
    end = as_pose(end_pose, "end_pose", where)
    r = as_float(turning_radius_m, "turning_radius_m", where, positive=True)
    same_place = math.hypot(end[0] - start[0], end[1] - start[1]) <= 1e-12 * max(1.0, r)
    dh = abs(math.remainder(end[2] - start[2], _TWO_PI))
    if same_place and dh <= 1e-12:
        raise PathError(
            f"{where}: argument 'end_pose' = {end_pose!r} equals 'start_pose': expected a "
            "different pose (a Dubins path of zero length has no segments)"
        )
    return start, end, r


def _all_params(start: Pose, end: Pose, r: float) -> dict[str, tuple[float, float, float]]:
    alpha, beta, d = _normalise(start, end, r)
    out: dict[str, tuple[float, float, float]] = {}
    for w in WORDS:
        prm = _word_params(w, alpha, beta, d)
        if prm is not None:
            out[w] = prm
    return out


class DubinsPath(Path):
    """A Dubins path: three segments from the word (L = left arc, R = right arc, S = straight),
    zero-length segments omitted. Build it with :meth:`shortest` or :meth:`from_word`."""

    def __init__(
        self, start_pose: Any, end_pose: Any, turning_radius_m: Any, word: str | None = None
    ) -> None:
        start, end, r = _check(start_pose, end_pose, turning_radius_m)
        candidates = _all_params(start, end, r)
        if word is None:
            # Dubins' theorem: the optimum is one of the six words; ties keep WORDS order.
            word = min(candidates, key=lambda w: sum(candidates[w]))
        elif word not in WORDS:
            raise PathError(f"DubinsPath: argument 'word' = {word!r}: expected one of {', '.join(WORDS)}")
        elif word not in candidates:
            raise PathError(
                f"DubinsPath: argument 'word' = {word!r} is infeasible from {start} to {end} "
                f"with turning_radius_m = {r}; feasible words: {', '.join(candidates)}"
            )
        self.word: str = word
        self.turning_radius_m: float = r
        self.requested_start_pose: Pose = start
        self.requested_end_pose: Pose = end
        params = candidates[word]
        self.segment_lengths_m: tuple[float, float, float] = (
            params[0] * r,
            params[1] * r,
            params[2] * r,
        )
        rows = []
        x, y, h = start
        for letter, prm in zip(word, params, strict=True):
            if prm <= _EPS:
                continue
            length = prm * r
            if letter == "S":
                rows.append(line_row(x, y, h, length))
                x, y, h = line_end(x, y, h, length)
            else:
                direction = 1 if letter == "L" else -1
                rows.append(arc_row(x, y, h, r, direction, length))
                x, y, h = arc_end(x, y, h, r, direction, length)
        super().__init__(assemble(rows, "DubinsPath"))

    @classmethod
    def shortest(cls, start_pose: Any, end_pose: Any, turning_radius_m: float) -> DubinsPath:
        """The shortest of the six Dubins words."""
        return cls(start_pose, end_pose, turning_radius_m)

    @classmethod
    def from_word(cls, start_pose: Any, end_pose: Any, turning_radius_m: float, word: str) -> DubinsPath:
        """The path of one given word; PathError if that word is infeasible for these poses."""
        return cls(start_pose, end_pose, turning_radius_m, word)

    @staticmethod
    def all_words(start_pose: Any, end_pose: Any, turning_radius_m: float) -> dict[str, float]:
        """Every feasible word and its length [m], in the order of :data:`WORDS`."""
        start, end, r = _check(start_pose, end_pose, turning_radius_m)
        return {w: sum(p) * r for w, p in _all_params(start, end, r).items()}

    def to_spec(self) -> dict[str, Any]:
        return {
            "type": "dubins",
            "start": list(self.requested_start_pose),
            "end": list(self.requested_end_pose),
            "turning_radius_m": self.turning_radius_m,
            "word": self.word,
        }


class StraightArcPath(Path):
    """A straight line followed by a circular arc: "a Dubins path of a straight line and an arc"
    (the paper's Fig. 15 scenario, whose geometry the paper does not give).

    ``arc_angle_rad`` is signed: positive turns left (counter-clockwise), negative right; its
    magnitude is at most 2*pi. ``straight_length_m`` may be 0 (the path is then just the arc).
    """

    def __init__(
        self,
        start_xy: Any,
        heading_rad: float,
        straight_length_m: float,
        arc_radius_m: float,
        arc_angle_rad: float,
    ) -> None:
        where = "StraightArcPath"
        x, y = as_xy(start_xy, "start_xy", where)
        h = as_float(heading_rad, "heading_rad", where)
        ls = as_float(straight_length_m, "straight_length_m", where, nonnegative=True)
        r = as_float(arc_radius_m, "arc_radius_m", where, positive=True)
        ang = as_float(arc_angle_rad, "arc_angle_rad", where, nonzero=True)
        if abs(ang) > _TWO_PI:
            raise PathError(
                f"{where}: argument 'arc_angle_rad' = {arc_angle_rad!r}: expected |angle| <= 2*pi"
            )
        self.start_xy = (x, y)
        self.heading_rad = h
        self.straight_length_m = ls
        self.arc_radius_m = r
        self.arc_angle_rad = ang
        rows = []
        if ls > 0.0:
            rows.append(line_row(x, y, h, ls))
            x, y, h = line_end(x, y, h, ls)
        direction = 1 if ang > 0.0 else -1
        rows.append(arc_row(x, y, h, r, direction, abs(ang) * r))
        super().__init__(assemble(rows, where))

    @property
    def arc_start_s_m(self) -> float:
        """Arc length at which the straight ends and the arc begins."""
        return self.straight_length_m

    def to_spec(self) -> dict[str, Any]:
        return {
            "type": "straight_arc",
            "start_xy": list(self.start_xy),
            "heading_rad": self.heading_rad,
            "straight_length_m": self.straight_length_m,
            "arc_radius_m": self.arc_radius_m,
            "arc_angle_rad": self.arc_angle_rad,
        }
