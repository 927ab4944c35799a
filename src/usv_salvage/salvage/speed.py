"""Shaping of the speed channel in terminal tracking: reference slew limit and thrust feed-forward.

Why: the Table 1 speed loop is slow and lightly damped on the paper's hull, fine for the
constant cruise of path following but not for modulating the speed within a few metres
(figures: docs/decisions.md, "Shaping the PID in terminal tracking"). So, in terminal tracking
only:
- the desired speed is slew-limited to `speed_slew_fraction` x the full-thrust acceleration, a
  reference the boat can actually follow;
- a feed-forward propeller speed that makes thrust equal drag plus m_u times the reference's
  acceleration is added to both propellers, F = X_u (u_d - u_water) + m_u du_d/dt,
  n = sign(F) sqrt(|F| / (2 (1 - t_p) k)); the deceleration part only while the boat is faster
  than the reference, and no feed-forward at all while the desired speed through the water is
  below `feedforward_min_speed_mps` (turning in place, holding). The PID then only corrects what
  the model misses; u_water is the current along the heading (drag acts on the speed through
  the water).
"""

from __future__ import annotations

import math

from usv_salvage._jit import njit
from usv_salvage.model import surge_drag_n, surge_force_n
from usv_salvage.params import P_K_ASTERN, P_M_U, P_N_MAX, P_NDOT_MAX, P_T_P, P_THRUST


@njit
def thrust_feedforward_rps(u_water_d_mps, accel_d_mps2, p):
    """Propeller speed (both propellers) whose thrust balances drag at the desired speed through
    the water plus the desired acceleration; clamped to +-n_max."""
    force = surge_drag_n(u_water_d_mps, p) + p[P_M_U] * accel_d_mps2
    k = p[P_THRUST] if force >= 0.0 else p[P_K_ASTERN]
    per_prop = abs(force) / (2.0 * (1.0 - p[P_T_P]) * k)
    n = math.sqrt(per_prop)
    if force < 0.0:
        n = -n
    return min(max(n, -p[P_N_MAX]), p[P_N_MAX])


class SpeedSlew:
    """Rate limiter of the desired speed; remembers the last output and its derivative."""

    def __init__(self, accel_mps2: float, decel_mps2: float) -> None:
        self.accel_mps2 = float(accel_mps2)
        self.decel_mps2 = float(decel_mps2)
        self.value_mps: float | None = None
        self.rate_mps2 = 0.0

    def reset(self, value_mps: float | None = None) -> None:
        self.value_mps = value_mps
        self.rate_mps2 = 0.0

    def step(self, target_mps: float, dt_s: float) -> float:
        if self.value_mps is None:
            self.value_mps = float(target_mps)
            self.rate_mps2 = 0.0
            return self.value_mps
        lo = self.value_mps - self.decel_mps2 * dt_s
        hi = self.value_mps + self.accel_mps2 * dt_s
        new = min(max(float(target_mps), lo), hi)
        self.rate_mps2 = (new - self.value_mps) / dt_s
        self.value_mps = new
        return new


@njit
def stopping_distance_m(u_water_mps, n_left_rps, n_right_rps, p, step_s):
    """Distance run through the water until the surge speed reaches zero under full reverse:
    both propellers ramp from their present speeds to -n_max at the rate limit (eqs. 30-31),
    surge dynamics of eq. 7 with sway and yaw neglected. 0 if not moving ahead."""
    u = u_water_mps
    if u <= 0.0:
        return 0.0
    n_max = p[P_N_MAX]
    dn = p[P_NDOT_MAX] * step_s
    nl = n_left_rps
    nr = n_right_rps
    dist = 0.0
    for _ in range(100000):
        nl = max(nl - dn, -n_max)
        nr = max(nr - dn, -n_max)
        force = surge_force_n(u, nl, nr, p)
        u_new = u + step_s * force / p[P_M_U]
        if u_new <= 0.0:
            # Linear interpolation of the last partial step.
            dist += 0.5 * u * step_s * u / (u - u_new)
            return dist
        dist += 0.5 * (u + u_new) * step_s
        u = u_new
    return dist


@njit
def speed_after_release_mps(u_water_mps, n_left_rps, n_right_rps, p, step_s):
    """Surge speed through the water once the propellers, released now, have spun back to zero
    at the rate limit (sway and yaw neglected). Ending a full-reverse brake when this reaches
    zero stops the boat instead of leaving it backing at ~0.24 m/s (paper-sim, measured)."""
    u = u_water_mps
    dn = p[P_NDOT_MAX] * step_s
    nl = n_left_rps
    nr = n_right_rps
    for _ in range(100000):
        if nl == 0.0 and nr == 0.0:
            break
        nl = max(nl - dn, 0.0) if nl > 0.0 else min(nl + dn, 0.0)
        nr = max(nr - dn, 0.0) if nr > 0.0 else min(nr + dn, 0.0)
        force = surge_force_n(u, nl, nr, p)
        u = u + step_s * force / p[P_M_U]
    return u
