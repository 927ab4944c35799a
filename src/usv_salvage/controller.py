"""PID heading and speed controller with skid-steer mixing (section 3.3.1, eqs. 21-23).

Usable on its own: give it the measured surge speed and heading and the desired ones, it returns
left/right propeller commands. The numeric step is one Numba kernel (`controller_step`) with its
internal state in a small array owned by the caller, so the simulator, the PLOS prediction and the
compiled batch loops all run this very code.

Where the paper is silent (tested in tests/test_controller.py; why and the measurement:
docs/decisions.md, "Integral gains are per-sample gains"):
- Integral gains are per-sample gains of a discrete PID at Table 1's t_step = 0.1 s,
  I_k = k_i * sum(e_j); at another control period the sum is scaled by dt / 0.1 s.
- Anti-windup by clamping: a channel's integral step that would push a saturated propeller
  command further into saturation is not taken.
- Derivative on the (wrapped) error by finite difference, zero on the first step after reset.
- Commands are clamped to +-n_max here; the rate limit is the actuator's (model.actuate_propeller).
"""

from __future__ import annotations

import math

import numpy as np

from usv_salvage._jit import njit
from usv_salvage.angles import wrap_angle
from usv_salvage.errors import ParameterError
from usv_salvage.params import (
    G_KHD,
    G_KHI,
    G_KHP,
    G_KVD,
    G_KVI,
    G_KVP,
    P_N_MAX,
    TABLE1_GAINS,
    ControllerGains,
    VesselParams,
)
from usv_salvage.types import PropellerCommand

C_INT_U, C_INT_PSI, C_PREV_EU, C_PREV_EPSI, C_HAS_PREV = range(5)
N_CONTROLLER_STATE = 5
# Table 1's sampling period; the integral gains are per-sample gains at this period.
INTEGRAL_REFERENCE_PERIOD_S = 0.1


@njit
def _mix_excess(g, e_u, de_u, int_u, e_psi, de_psi, int_psi, n_max):
    n_v = g[G_KVP] * e_u + g[G_KVI] * int_u + g[G_KVD] * de_u
    n_h = g[G_KHP] * e_psi + g[G_KHI] * int_psi + g[G_KHD] * de_psi
    n_left = 0.5 * n_v - n_h
    n_right = 0.5 * n_v + n_h
    return n_left, n_right, max(abs(n_left), abs(n_right)) - n_max


@njit
def controller_step(cs, g, p, u_d_mps, psi_d_rad, u_mps, psi_rad, dt_s):
    """One control period. Mutates the controller state `cs`; returns
    (n_left_cmd_rps, n_right_cmd_rps, speed_error_mps, heading_error_rad, saturated)."""
    e_u = u_d_mps - u_mps
    e_psi = wrap_angle(psi_d_rad - psi_rad)
    if cs[C_HAS_PREV] > 0.0:
        de_u = (e_u - cs[C_PREV_EU]) / dt_s
        de_psi = wrap_angle(e_psi - cs[C_PREV_EPSI]) / dt_s
    else:
        de_u = 0.0
        de_psi = 0.0
    n_max = p[P_N_MAX]
    iu_old = cs[C_INT_U]
    ip_old = cs[C_INT_PSI]
    iu = iu_old + e_u * (dt_s / INTEGRAL_REFERENCE_PERIOD_S)
    ip = ip_old + e_psi * (dt_s / INTEGRAL_REFERENCE_PERIOD_S)
    n_left, n_right, excess = _mix_excess(g, e_u, de_u, iu, e_psi, de_psi, ip, n_max)
    saturated = excess > 0.0
    if saturated:
        # Clamping anti-windup, one channel at a time.
        if _mix_excess(g, e_u, de_u, iu_old, e_psi, de_psi, ip, n_max)[2] < excess:
            iu = iu_old
        excess_u = _mix_excess(g, e_u, de_u, iu, e_psi, de_psi, ip, n_max)[2]
        if _mix_excess(g, e_u, de_u, iu, e_psi, de_psi, ip_old, n_max)[2] < excess_u:
            ip = ip_old
        n_left, n_right, excess = _mix_excess(g, e_u, de_u, iu, e_psi, de_psi, ip, n_max)
    cs[C_INT_U] = iu
    cs[C_INT_PSI] = ip
    cs[C_PREV_EU] = e_u
    cs[C_PREV_EPSI] = e_psi
    cs[C_HAS_PREV] = 1.0
    n_left = min(max(n_left, -n_max), n_max)
    n_right = min(max(n_right, -n_max), n_max)
    return n_left, n_right, e_u, e_psi, saturated


class HeadingSpeedController:
    """PID heading and speed controller; owns its internal state explicitly."""

    def __init__(self, vessel: VesselParams, gains: ControllerGains = TABLE1_GAINS) -> None:
        self.vessel = vessel
        self.gains = gains
        self._p = vessel.as_array()
        self._g = gains.as_array()
        self.state = np.zeros(N_CONTROLLER_STATE)
        self.last_speed_error_mps = 0.0
        self.last_heading_error_rad = 0.0

    def reset(self) -> None:
        self.state[:] = 0.0

    def reset_heading_integral(self) -> None:
        """Forget the heading integral only (e.g. after turning in place, before moving off, so
        the integral built at zero speed does not kick the heading when the propellers spin up)."""
        self.state[C_INT_PSI] = 0.0

    def step(self, u_d_mps: float, psi_d_rad: float, u_mps: float, psi_rad: float, dt_s: float
             ) -> PropellerCommand:
        for name, value in (("u_d_mps", u_d_mps), ("psi_d_rad", psi_d_rad), ("u_mps", u_mps),
                            ("psi_rad", psi_rad)):
            if not math.isfinite(value):
                raise ParameterError(name, value, "a finite number", "controller input")
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise ParameterError("dt_s", dt_s, "a finite number > 0", "controller input")
        n_l, n_r, e_u, e_psi, sat = controller_step(
            self.state, self._g, self._p, float(u_d_mps), float(psi_d_rad), float(u_mps),
            float(psi_rad), float(dt_s)
        )
        self.last_speed_error_mps = e_u
        self.last_heading_error_rad = e_psi
        return PropellerCommand(n_l, n_r, bool(sat))
