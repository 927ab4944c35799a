"""Compiled path representation and the Numba kernels that read it.

Every path compiles to one C-contiguous float64 array ``table`` of shape ``(n_segments, N_COLS)``.
Rows are segments in travel order; columns common to all kinds:

==========  ===================================================================================
column      meaning
==========  ===================================================================================
KIND        ``KIND_LINE`` (0), ``KIND_ARC`` (1) or ``KIND_CUBIC`` (2), stored as a float
S0          arc length at the start of the segment [m]; row 0 has 0, rows are contiguous
LEN         length of the segment [m] (> 0)
==========  ===================================================================================

LINE:   ``LINE_X0, LINE_Y0`` start point [m], ``LINE_HEADING`` [rad], ``LINE_COS, LINE_SIN``.
ARC:    ``ARC_CX, ARC_CY`` centre [m], ``ARC_RADIUS`` [m], ``ARC_DIR`` (+1 counter-clockwise /
        left turn, -1 clockwise), ``ARC_PHI0`` polar angle of the start point seen from the centre
        [rad], ``ARC_HEADING0`` tangent at the start [rad].
CUBIC:  ``x(t) = sum_k table[CUBIC_AX + k] t^k``, ``y(t) = sum_k table[CUBIC_AY + k] t^k`` for
        ``t in [0, 1]``; ``table[CUBIC_LUT + j]`` is the arc length from t = 0 to
        ``t_j = j / (N_LUT - 1)`` (``N_LUT`` samples, composite 8-point Gauss-Legendre), so the
        last LUT entry equals LEN.

Unused columns are zero. The kernels never allocate (except the explicitly vectorised
``path_eval_many``) and visit only the segments that overlap the requested arc-length window.
"""

from __future__ import annotations

import math

import numpy as np

from usv_salvage._jit import njit
from usv_salvage.angles import wrap_angle

KIND_LINE = 0
KIND_ARC = 1
KIND_CUBIC = 2

KIND = 0
S0 = 1
LEN = 2

LINE_X0 = 3
LINE_Y0 = 4
LINE_HEADING = 5
LINE_COS = 6
LINE_SIN = 7

ARC_CX = 3
ARC_CY = 4
ARC_RADIUS = 5
ARC_DIR = 6
ARC_PHI0 = 7
ARC_HEADING0 = 8

CUBIC_AX = 3
CUBIC_AY = 7
CUBIC_LUT = 11
N_LUT = 33

N_COLS = CUBIC_LUT + N_LUT

# 8-point Gauss-Legendre on [-1, 1]: exact for degree 15, so on 1/32 of a cubic's parameter
# range the arc-length integrand sqrt(x'^2 + y'^2) is integrated to ~machine precision.
_GL_X = np.array(
    [
        -0.9602898564975363,
        -0.7966664774136267,
        -0.5255324099163290,
        -0.1834346424956498,
        0.1834346424956498,
        0.5255324099163290,
        0.7966664774136267,
        0.9602898564975363,
    ]
)
_GL_W = np.array(
    [
        0.1012285362903763,
        0.2223810344533745,
        0.3137066458778873,
        0.3626837833783620,
        0.3626837833783620,
        0.3137066458778873,
        0.2223810344533745,
        0.1012285362903763,
    ]
)

# Samples of d(dist^2)/dt per cubic used to bracket local minima of the distance. The squared
# distance to a cubic is a sextic in t, so it has at most three local minima; 16 sub-intervals
# separate them unless two lie within 1/16 of the parameter range of each other.
_N_BRACKET = 16


@njit
def path_length(table: np.ndarray) -> float:
    """Total arc length of the path [m]."""
    n = table.shape[0]
    return table[n - 1, S0] + table[n - 1, LEN]


@njit
def _find_segment(table: np.ndarray, s_m: float) -> int:
    """Index of the last row whose start arc length is <= s (0 if s is before the start)."""
    lo = 0
    hi = table.shape[0] - 1
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if table[mid, S0] <= s_m:
            lo = mid
        else:
            hi = mid - 1
    return lo


# --- cubic helpers ---------------------------------------------------------------------------


@njit
def _cubic_xy(table: np.ndarray, i: int, t: float) -> tuple[float, float]:
    ax = CUBIC_AX
    ay = CUBIC_AY
    x = table[i, ax] + t * (table[i, ax + 1] + t * (table[i, ax + 2] + t * table[i, ax + 3]))
    y = table[i, ay] + t * (table[i, ay + 1] + t * (table[i, ay + 2] + t * table[i, ay + 3]))
    return x, y


@njit
def _cubic_d1(table: np.ndarray, i: int, t: float) -> tuple[float, float]:
    ax = CUBIC_AX
    ay = CUBIC_AY
    dx = table[i, ax + 1] + t * (2.0 * table[i, ax + 2] + 3.0 * t * table[i, ax + 3])
    dy = table[i, ay + 1] + t * (2.0 * table[i, ay + 2] + 3.0 * t * table[i, ay + 3])
    return dx, dy


@njit
def _cubic_d2(table: np.ndarray, i: int, t: float) -> tuple[float, float]:
    ax = CUBIC_AX
    ay = CUBIC_AY
    ddx = 2.0 * table[i, ax + 2] + 6.0 * t * table[i, ax + 3]
    ddy = 2.0 * table[i, ay + 2] + 6.0 * t * table[i, ay + 3]
    return ddx, ddy


@njit
def _cubic_speed(table: np.ndarray, i: int, t: float) -> float:
    dx, dy = _cubic_d1(table, i, t)
    return math.sqrt(dx * dx + dy * dy)


@njit
def cubic_arc_length(table: np.ndarray, i: int, t_a: float, t_b: float) -> float:
    """Arc length of cubic row ``i`` between parameters t_a and t_b (8-point Gauss-Legendre).

    Accurate only for short parameter spans (the LUT spacing); used on one LUT interval at a time.
    """
    half = 0.5 * (t_b - t_a)
    mid = 0.5 * (t_b + t_a)
    acc = 0.0
    for k in range(8):
        acc += _GL_W[k] * _cubic_speed(table, i, mid + half * _GL_X[k])
    return acc * half


@njit
def _cubic_s_of_t(table: np.ndarray, i: int, t: float) -> float:
    """Local arc length (from the segment start) at parameter t in [0, 1]."""
    if t <= 0.0:
        return 0.0
    if t >= 1.0:
        return table[i, LEN]
    m = N_LUT - 1
    j = int(t * m)
    if j > m - 1:
        j = m - 1
    t_j = j / m
    return table[i, CUBIC_LUT + j] + cubic_arc_length(table, i, t_j, t)


@njit
def _cubic_t_of_s(table: np.ndarray, i: int, u_m: float) -> float:
    """Parameter t at local arc length u: LUT bracket, linear guess, safeguarded Newton."""
    length = table[i, LEN]
    if u_m <= 0.0:
        return 0.0
    if u_m >= length:
        return 1.0
    m = N_LUT - 1
    # Bracketing LUT interval by bisection (the LUT is strictly increasing).
    lo = 0
    hi = m
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if table[i, CUBIC_LUT + mid] <= u_m:
            lo = mid
        else:
            hi = mid
    s_lo = table[i, CUBIC_LUT + lo]
    s_hi = table[i, CUBIC_LUT + hi]
    t_node = lo / m
    a = t_node
    b = hi / m
    t = a + (b - a) * (u_m - s_lo) / (s_hi - s_lo)
    tol = 1e-12 * max(1.0, length)
    for _ in range(30):
        f = s_lo + cubic_arc_length(table, i, t_node, t) - u_m
        if abs(f) <= tol:
            break
        # Keep a bracket so a vanishing speed (cusp) cannot throw Newton out of the interval.
        if f > 0.0:
            b = t
        else:
            a = t
        sp = _cubic_speed(table, i, t)
        t_new = t - f / sp if sp > 0.0 else 0.5 * (a + b)
        if not (a < t_new < b):
            t_new = 0.5 * (a + b)
        if t_new == t:
            break
        t = t_new
    return t


@njit
def _cubic_pose(table: np.ndarray, i: int, t: float) -> tuple[float, float, float, float]:
    x, y = _cubic_xy(table, i, t)
    dx, dy = _cubic_d1(table, i, t)
    ddx, ddy = _cubic_d2(table, i, t)
    sp2 = dx * dx + dy * dy
    if sp2 > 0.0:
        curv = (dx * ddy - dy * ddx) / (sp2 * math.sqrt(sp2))
    else:
        # A cusp has no defined curvature; 0 keeps downstream arithmetic NaN-free.
        curv = 0.0
    return x, y, math.atan2(dy, dx), curv


@njit
def _cubic_dist2(table: np.ndarray, i: int, t: float, px: float, py: float) -> float:
    x, y = _cubic_xy(table, i, t)
    return (x - px) * (x - px) + (y - py) * (y - py)


@njit
def _cubic_ddist(table: np.ndarray, i: int, t: float, px: float, py: float) -> float:
    """Half the derivative of the squared distance: (r(t) - p) . r'(t)."""
    x, y = _cubic_xy(table, i, t)
    dx, dy = _cubic_d1(table, i, t)
    return (x - px) * dx + (y - py) * dy


@njit
def _cubic_dddist(table: np.ndarray, i: int, t: float, px: float, py: float) -> float:
    x, y = _cubic_xy(table, i, t)
    dx, dy = _cubic_d1(table, i, t)
    ddx, ddy = _cubic_d2(table, i, t)
    return dx * dx + dy * dy + (x - px) * ddx + (y - py) * ddy


@njit
def _cubic_refine_min(table: np.ndarray, i: int, a: float, b: float, px: float, py: float) -> float:
    """Root of g(t) = (r - p).r' in [a, b] given g(a) < 0 <= g(b): Newton kept inside a bisection
    bracket, so it always converges to the local minimum of the distance in the bracket."""
    t = 0.5 * (a + b)
    for _ in range(60):
        g = _cubic_ddist(table, i, t, px, py)
        if g == 0.0:
            return t
        if g < 0.0:
            a = t
        else:
            b = t
        h = _cubic_dddist(table, i, t, px, py)
        t_new = t - g / h if h > 0.0 else 0.5 * (a + b)
        if not (a < t_new < b):
            t_new = 0.5 * (a + b)
        if abs(t_new - t) <= 1e-15 or b - a <= 1e-15:
            return t_new
        t = t_new
    return t


@njit
def _cubic_closest(
    table: np.ndarray, i: int, t_lo: float, t_hi: float, px: float, py: float
) -> tuple[float, float]:
    """(squared distance, t) of the closest point of cubic row i restricted to [t_lo, t_hi]."""
    best_t = t_lo
    best_d2 = _cubic_dist2(table, i, t_lo, px, py)
    d2 = _cubic_dist2(table, i, t_hi, px, py)
    if d2 < best_d2:
        best_d2 = d2
        best_t = t_hi
    if t_hi <= t_lo:
        return best_d2, best_t
    step = (t_hi - t_lo) / _N_BRACKET
    a = t_lo
    ga = _cubic_ddist(table, i, a, px, py)
    for k in range(1, _N_BRACKET + 1):
        b = t_hi if k == _N_BRACKET else t_lo + k * step
        gb = _cubic_ddist(table, i, b, px, py)
        # A sign change from - to + brackets a local minimum of the distance.
        if ga < 0.0 and gb >= 0.0:
            t = _cubic_refine_min(table, i, a, b, px, py)
            d2 = _cubic_dist2(table, i, t, px, py)
            if d2 < best_d2:
                best_d2 = d2
                best_t = t
        a = b
        ga = gb
    return best_d2, best_t


# --- per-segment evaluation ------------------------------------------------------------------


@njit
def _segment_pose(table: np.ndarray, i: int, u_m: float) -> tuple[float, float, float, float]:
    """Point, tangent and signed curvature of row i at local arc length u (already clamped)."""
    kind = int(table[i, KIND])
    if kind == KIND_LINE:
        return (
            table[i, LINE_X0] + u_m * table[i, LINE_COS],
            table[i, LINE_Y0] + u_m * table[i, LINE_SIN],
            table[i, LINE_HEADING],
            0.0,
        )
    if kind == KIND_ARC:
        r = table[i, ARC_RADIUS]
        d = table[i, ARC_DIR]
        dphi = d * u_m / r
        phi = table[i, ARC_PHI0] + dphi
        return (
            table[i, ARC_CX] + r * math.cos(phi),
            table[i, ARC_CY] + r * math.sin(phi),
            wrap_angle(table[i, ARC_HEADING0] + dphi),
            d / r,
        )
    t = _cubic_t_of_s(table, i, u_m)
    return _cubic_pose(table, i, t)


@njit
def path_eval(table: np.ndarray, s_m: float) -> tuple[float, float, float, float]:
    """(x_m, y_m, tangent_rad, curvature_1pm) at arc length s, clamped to [0, L].

    Curvature is signed: positive where the path turns left (counter-clockwise).
    """
    total = path_length(table)
    if s_m < 0.0:
        s_m = 0.0
    elif s_m > total:
        s_m = total
    i = _find_segment(table, s_m)
    u = s_m - table[i, S0]
    length = table[i, LEN]
    if u < 0.0:
        u = 0.0
    elif u > length:
        u = length
    return _segment_pose(table, i, u)


@njit
def path_eval_many(
    table: np.ndarray, s_m: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Vectorised :func:`path_eval` over a 1-D array of arc lengths (allocates the outputs)."""
    n = s_m.shape[0]
    xs = np.empty(n)
    ys = np.empty(n)
    gs = np.empty(n)
    ks = np.empty(n)
    for j in range(n):
        x, y, g, k = path_eval(table, s_m[j])
        xs[j] = x
        ys[j] = y
        gs[j] = g
        ks[j] = k
    return xs, ys, gs, ks


@njit
def path_project(
    table: np.ndarray, x_m: float, y_m: float, s_hint_m: float, window_m: float
) -> tuple[float, float, float, float, float, float]:
    """Closest point of the path to (x, y) among arc lengths in [s_hint - window, s_hint + window].

    A negative ``s_hint_m`` searches the whole path. Returns
    ``(s_m, xc_m, yc_m, tangent_rad, curvature_1pm, cross_track_m)`` with
    ``cross_track = -(x - xc) sin(gamma) + (y - yc) cos(gamma)`` (positive: vessel left of the
    path direction). Past either end the closest point is the end point itself, with that end's
    tangent. Lines and arcs are solved in closed form; cubics by bracketed Newton on
    d(dist^2)/dt. Ties keep the earliest arc length.
    """
    total = path_length(table)
    if s_hint_m < 0.0:
        lo = 0.0
        hi = total
    else:
        w = window_m if window_m > 0.0 else 0.0
        lo = min(max(s_hint_m - w, 0.0), total)
        hi = min(max(s_hint_m + w, 0.0), total)
    n = table.shape[0]
    i = _find_segment(table, lo)
    best_d2 = math.inf
    best_i = i
    best_u = 0.0  # local arc length (lines, arcs) ...
    best_t = 0.0  # ... or cubic parameter
    while i < n and table[i, S0] <= hi:
        s0 = table[i, S0]
        length = table[i, LEN]
        # lo lies in this segment or before it; clamped to the segment, so that a window that
        # ends at the path's end (lo = total, a rounding past s0 + length) still evaluates it
        u_lo = min(max(lo - s0, 0.0), length)
        u_hi = min(hi - s0, length)
        if u_hi < u_lo:
            i += 1
            continue
        kind = int(table[i, KIND])
        if kind == KIND_LINE:
            u = (x_m - table[i, LINE_X0]) * table[i, LINE_COS] + (y_m - table[i, LINE_Y0]) * table[
                i, LINE_SIN
            ]
            u = min(max(u, u_lo), u_hi)
            ex = table[i, LINE_X0] + u * table[i, LINE_COS] - x_m
            ey = table[i, LINE_Y0] + u * table[i, LINE_SIN] - y_m
            d2 = ex * ex + ey * ey
            if d2 < best_d2:
                best_d2, best_i, best_u = d2, i, u
        elif kind == KIND_ARC:
            r = table[i, ARC_RADIUS]
            d = table[i, ARC_DIR]
            cx = table[i, ARC_CX]
            cy = table[i, ARC_CY]
            phi0 = table[i, ARC_PHI0]
            th_lo = u_lo / r
            th_hi = u_hi / r
            # Swept angle (in the direction of travel) at which the full circle is closest.
            th = (d * (math.atan2(y_m - cy, x_m - cx) - phi0)) % (2.0 * math.pi)
            while th < th_lo:
                th += 2.0 * math.pi
            if th <= th_hi:
                cand_u = th * r
                rho = math.hypot(x_m - cx, y_m - cy)
                d2 = (rho - r) * (rho - r)
                if d2 < best_d2:
                    best_d2, best_i, best_u = d2, i, cand_u
            else:
                # Outside the sweep: the distance grows monotonically away from th, so the
                # answer is one of the two ends of the allowed range.
                for cand_th in (th_lo, th_hi):
                    phi = phi0 + d * cand_th
                    ex = cx + r * math.cos(phi) - x_m
                    ey = cy + r * math.sin(phi) - y_m
                    d2 = ex * ex + ey * ey
                    if d2 < best_d2:
                        best_d2, best_i, best_u = d2, i, cand_th * r
        else:
            t_lo = _cubic_t_of_s(table, i, u_lo) if u_lo > 0.0 else 0.0
            t_hi = _cubic_t_of_s(table, i, u_hi) if u_hi < length else 1.0
            d2, t = _cubic_closest(table, i, t_lo, t_hi, x_m, y_m)
            if d2 < best_d2:
                best_d2, best_i, best_t = d2, i, t
        i += 1

    if int(table[best_i, KIND]) == KIND_CUBIC:
        xc, yc, gamma, curv = _cubic_pose(table, best_i, best_t)
        if best_t >= 1.0:
            s = table[best_i, S0] + table[best_i, LEN]
        else:
            s = table[best_i, S0] + _cubic_s_of_t(table, best_i, best_t)
    else:
        xc, yc, gamma, curv = _segment_pose(table, best_i, best_u)
        s = table[best_i, S0] + best_u
    s = min(max(s, 0.0), total)
    y_e = -(x_m - xc) * math.sin(gamma) + (y_m - yc) * math.cos(gamma)
    return s, xc, yc, gamma, curv, y_e


# Resolution of the walk that keeps a followed projection on its branch (path_follow): two local
# minima of the distance to a path lie at least about pi times the local radius of curvature
# apart, so a 1 m walk separates them on any path a boat can follow.
FOLLOW_STEP_M = 1.0
# A projection may move against the sign of the along-track offset by this much (round-off).
_ALONG_TOL_M = 1e-6


@njit
def _along(table: np.ndarray, x_m: float, y_m: float, s_m: float) -> float:
    """(p - c(s)) . t(s): > 0 where the distance to the path decreases with s."""
    xc, yc, g, _k = path_eval(table, s_m)
    return (x_m - xc) * math.cos(g) + (y_m - yc) * math.sin(g)


@njit
def _descends(table: np.ndarray, x_m: float, y_m: float, s_a: float, s_b: float) -> bool:
    """The distance decreases monotonically from s_a to s_b (checked every FOLLOW_STEP_M)."""
    direction = 1.0 if s_b >= s_a else -1.0
    n = int(abs(s_b - s_a) / FOLLOW_STEP_M)
    for k in range(n):
        if direction * _along(table, x_m, y_m, s_a + direction * k * FOLLOW_STEP_M) < -_ALONG_TOL_M:
            return False
    return True


@njit
def _descend(table: np.ndarray, x_m: float, y_m: float, s_start: float, along_start: float):
    """The local minimum of the distance reached by walking downhill along the path from s_start
    (steps of FOLLOW_STEP_M, then the exact closest point inside the last step)."""
    total = path_length(table)
    if along_start == 0.0:
        return path_project(table, x_m, y_m, s_start, 0.0)
    direction = 1.0 if along_start > 0.0 else -1.0
    s = s_start
    while True:
        s_next = min(max(s + direction * FOLLOW_STEP_M, 0.0), total)
        if s_next == s or direction * _along(table, x_m, y_m, s_next) <= 0.0:
            break
        s = s_next
    return path_project(table, x_m, y_m, 0.5 * (s + s_next), 0.5 * abs(s_next - s))


@njit
def path_follow(
    table: np.ndarray, x_m: float, y_m: float, s_prev_m: float, xc_prev_m: float, yc_prev_m: float,
    tangent_prev_rad: float, window_m: float,
) -> tuple[float, float, float, float, float, float]:
    """The closest point of a path that a vessel FOLLOWS: it never jumps to another part of the path.

    First call (``s_prev_m < 0``): the first local minimum of the distance along the path from its
    start, i.e. where the vessel ends up walking downhill from s = 0 (the closest point of the
    whole path when the distance decreases all the way to it, as for a vessel starting beside
    the path's start). Afterwards, with the previous closest point (s, point, tangent): the
    closest point within +-window of it, kept only if the distance decreases monotonically from
    the previous point to it; otherwise the local minimum reached downhill from the previous
    point. So the projection moves continuously along the path: it cannot jump across a hairpin,
    to the other branch of a figure-eight, or to the end of a closed loop, and it reaches the end
    only by following the path there.

    Returns what :func:`path_project` returns. Where the windowed result is kept (every step of
    an ordinary run) it is that function's result, bit for bit.
    """
    if s_prev_m < 0.0:
        res = path_project(table, x_m, y_m, -1.0, window_m)
        if _descends(table, x_m, y_m, 0.0, res[0]):
            return res
        return _descend(table, x_m, y_m, 0.0, _along(table, x_m, y_m, 0.0))
    res = path_project(table, x_m, y_m, s_prev_m, window_m)
    ds = res[0] - s_prev_m
    along = (x_m - xc_prev_m) * math.cos(tangent_prev_rad) + (y_m - yc_prev_m) * math.sin(tangent_prev_rad)
    if ds == 0.0:
        return res
    if (along if ds > 0.0 else -along) >= -_ALONG_TOL_M and (
        abs(ds) <= FOLLOW_STEP_M or _descends(table, x_m, y_m, s_prev_m, res[0])
    ):
        return res
    return _descend(table, x_m, y_m, s_prev_m, along)


@njit
def second_derivative_kernel(tangent_rad: float, curvature_1pm: float) -> float:
    """d^2y/dx^2 of the path seen as y(x) (eq. 13): (y'' x' - x'' y') / x'^3.

    In arc-length parameterisation x' = cos(gamma), y' = sin(gamma) and the numerator is the
    signed curvature, so y_c'' = kappa / cos^3(gamma). It is singular where the path heads due
    north or south (x' = 0): there this returns +-inf with the sign of the curvature, or 0 on a
    straight stretch, never NaN. Its sign equals sign(kappa) whenever the path heads east.
    """
    c = math.cos(tangent_rad)
    c3 = c * c * c
    if curvature_1pm == 0.0:
        return 0.0
    if abs(c3) < 1e-300:
        return math.copysign(math.inf, curvature_1pm) * (1.0 if c >= 0.0 else -1.0)
    return curvature_1pm / c3
