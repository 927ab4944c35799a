"""Key-point geometry of the terminal tracking phase (section 3.2, eqs. 18-20).

Pure functions, compiled once (Numba) and usable from Python as they are. Angles counter-clockwise
from east; "starboard" is the body's -y side, so a target is on the starboard side when its
bearing relative to the bow is negative.

- Stationary target (eq. 18): the key point is the tangent point, on the auxiliary circle of
  radius R_s around the target, of the tangent from the USV that is the vector USV->target
  rotated counter-clockwise: psi_d = psi_t + asin(R_s / l_t), which leaves the target to
  starboard; for l_t <= R_s the continuous limit psi_d = psi_t + pi/2 (key point = the USV).
- Moving target (eq. 19): P_k = P_t + R_s R(pi/2) u_t / |u_t| (the USV on the target's left,
  the target on the USV's starboard); `moving_aim_point` is P_k moved `lookahead` ahead along
  the target's course, never behind the USV's along-track position, the lookahead at least the
  USV's cross-track offset (LOS onto the line through P_k, intercepted at 45 deg at most).
- Distance error (eq. 20): `projected_distance_error`, signed along the desired heading (the
  default), and the printed l_t - R_s as `paper_distance_error`.
- Speed-limiting factor: k_barrier = 1 - tanh(|psi~| / scale), the reading of the printed
  "tanh(psi~) + 1".
Why these readings, and what was measured: docs/decisions.md, "The published STT".
"""

from __future__ import annotations

import math

from usv_salvage._jit import njit
from usv_salvage.angles import wrap_angle

HALF_PI = 0.5 * math.pi


@njit
def stationary_heading(bearing_rad, range_m, aux_radius_m):
    """Eq. 18: desired heading towards the starboard-side tangent point of the auxiliary circle."""
    if range_m <= aux_radius_m:
        return wrap_angle(bearing_rad + HALF_PI)
    return wrap_angle(bearing_rad + math.asin(aux_radius_m / range_m))


@njit
def tangent_point(x_m, y_m, xt_m, yt_m, aux_radius_m):
    """The stationary key point (x, y): where the eq. 18 tangent touches the auxiliary circle.

    Inside the circle (no tangent exists) it is the USV's own position."""
    dx = xt_m - x_m
    dy = yt_m - y_m
    l_t = math.sqrt(dx * dx + dy * dy)
    if l_t <= aux_radius_m:
        return x_m, y_m
    psi_d = math.atan2(dy, dx) + math.asin(aux_radius_m / l_t)
    d = math.sqrt(l_t * l_t - aux_radius_m * aux_radius_m)
    return x_m + d * math.cos(psi_d), y_m + d * math.sin(psi_d)


@njit
def moving_keypoint(xt_m, yt_m, course_rad, aux_radius_m):
    """Eq. 19: P_t + R_s R(pi/2) (cos course, sin course)."""
    return xt_m - aux_radius_m * math.sin(course_rad), yt_m + aux_radius_m * math.cos(course_rad)


@njit
def along_track_offset(x_m, y_m, xk_m, yk_m, course_rad):
    """Signed position of the USV along the target's course relative to the key point
    (> 0: the USV is ahead of the key point)."""
    return (x_m - xk_m) * math.cos(course_rad) + (y_m - yk_m) * math.sin(course_rad)


@njit
def moving_aim_point(x_m, y_m, xk_m, yk_m, course_rad, lookahead_m):
    """The point the moving-target heading aims at: ahead of the key point along the course by
    max(lookahead, |cross-track offset|), and never behind the USV's own along-track position
    (no turning back). The max() caps the intercept angle onto the key point's line at 45 deg."""
    c = math.cos(course_rad)
    s = math.sin(course_rad)
    cross = -(x_m - xk_m) * s + (y_m - yk_m) * c
    ahead = max(along_track_offset(x_m, y_m, xk_m, yk_m, course_rad), 0.0) + max(lookahead_m, abs(cross))
    return xk_m + ahead * c, yk_m + ahead * s


@njit
def moving_heading(x_m, y_m, xk_m, yk_m, course_rad, lookahead_m):
    """Desired heading of the moving-target law (eq. 19 with the aim point above)."""
    ax, ay = moving_aim_point(x_m, y_m, xk_m, yk_m, course_rad, lookahead_m)
    if ax == x_m and ay == y_m:
        return wrap_angle(course_rad)
    return math.atan2(ay - y_m, ax - x_m)


@njit
def speed_limit_factor(heading_error_rad, scale_rad):
    """k_barrier = 1 - tanh(|psi~| / scale): 1 at zero error, towards 0 for a large one."""
    return 1.0 - math.tanh(abs(heading_error_rad) / scale_rad)


@njit
def projected_distance_error(x_m, y_m, xk_m, yk_m, psi_d_rad):
    """Signed distance to the key point along the desired heading (the default d~ of eq. 20)."""
    return (xk_m - x_m) * math.cos(psi_d_rad) + (yk_m - y_m) * math.sin(psi_d_rad)


@njit
def paper_distance_error(range_m, aux_radius_m):
    """d~ = l_t - R_s as printed in eq. 20."""
    return range_m - aux_radius_m


@njit
def body_offset(x_m, y_m, psi_rad, xt_m, yt_m):
    """Target position in the body frame (x forward, y to port): (x_b, y_b)."""
    dx = xt_m - x_m
    dy = yt_m - y_m
    c = math.cos(psi_rad)
    s = math.sin(psi_rad)
    return c * dx + s * dy, -s * dx + c * dy


@njit
def in_starboard_workspace(x_m, y_m, psi_rad, xt_m, yt_m, workspace_radius_m):
    """The target centre is within the workspace radius and on the starboard half (y_b <= 0)."""
    xb, yb = body_offset(x_m, y_m, psi_rad, xt_m, yt_m)
    return xb * xb + yb * yb <= workspace_radius_m * workspace_radius_m and yb <= 0.0


@njit
def inside_hull(x_m, y_m, psi_rad, xt_m, yt_m, length_m, beam_m):
    """The target centre lies inside the USV's L x b rectangle (centred on the body origin)."""
    xb, yb = body_offset(x_m, y_m, psi_rad, xt_m, yt_m)
    return abs(xb) <= 0.5 * length_m and abs(yb) <= 0.5 * beam_m


@njit
def hull_clearance(xb_m, yb_m, length_m, beam_m):
    """Distance from a body-frame point to the USV's L x b rectangle (0 inside it)."""
    dx = max(abs(xb_m) - 0.5 * length_m, 0.0)
    dy = max(abs(yb_m) - 0.5 * beam_m, 0.0)
    return math.sqrt(dx * dx + dy * dy)


@njit
def predicted_clearance(xb_m, yb_m, vxb_mps, vyb_mps, length_m, beam_m, horizon_s, n_samples):
    """Smallest hull clearance of a point moving at constant body-frame velocity over the horizon."""
    best = hull_clearance(xb_m, yb_m, length_m, beam_m)
    for i in range(1, n_samples + 1):
        t = horizon_s * i / n_samples
        c = hull_clearance(xb_m + vxb_mps * t, yb_m + vyb_mps * t, length_m, beam_m)
        if c < best:
            best = c
    return best
