"""3-DOF twin-propeller, no-rudder vessel model (section 2.2, eqs. 2-7) and its integrator.

State layout (float64, last axis of length 6): x_m, y_m, psi_rad, u_mps, v_mps, r_radps, with x east,
y north, psi counter-clockwise from east, r > 0 turning the bow to port.

The dynamics are written once, element-wise, in the subset of Python that Numba compiles; the same
function therefore takes scalars (inside compiled loops, allocation-free) or NumPy arrays over a
leading batch axis (vectorised use). The integrator (RK4 with sub-steps) is separate from the
dynamics and from the control period: the printed model is stiff at speed (yaw time constant
~0.05 s at 5 m/s, see PAPER_NOTES), so sub-stepping is what keeps it stable.

Propeller naming: "left" and "right" are the physical port and starboard propellers looking
forward. In this counter-clockwise (z-up) frame a harder-pushing right propeller turns the boat to
port (r > 0), so tau_r = (1 + b_p) d0 (F_right - F_left). This is the paper's
tau_r = (1 + k_h) d0 (F_l - F_r) written in the paper's own clockwise NED frame, where its "left"
propeller turning the boat towards larger psi is exactly that.

Ocean current (an extension; zero reproduces the paper): a constant, irrotational current
(current_x_mps, current_y_mps) acts through the velocity relative to the water. u, v are
over-ground body-frame velocities; damping and Coriolis terms use the relative ones, and the
r*v_c, -r*u_c terms account for the body frame rotating under the current vector, so a boat with
no thrust drifts exactly with the water.
"""

from __future__ import annotations

import numpy as np

from usv_salvage._jit import njit
from usv_salvage.params import (
    P_B_P,
    P_D0,
    P_M_R,
    P_M_U,
    P_M_V,
    P_N_MAX,
    P_N_R,
    P_NDOT_MAX,
    P_T_P,
    P_THRUST,
    P_X_U,
    P_Y_V,
)

S_X, S_Y, S_PSI, S_U, S_V, S_R = range(6)
STATE_NAMES = ("x_m", "y_m", "psi_rad", "u_mps", "v_mps", "r_radps")
N_STATE = 6


@njit
def propeller_thrust_n(n_rps, p):
    """Thrust of one propeller, F = rho n |n| D^4 K_T (eq. 29)."""
    return p[P_THRUST] * n_rps * np.abs(n_rps)


@njit
def vessel_derivative(psi, u, v, r, n_left_rps, n_right_rps, p, current_x_mps, current_y_mps):
    """Time derivative of (x, y, psi, u, v, r); element-wise over scalars or equal-shape arrays.

    Dynamics as printed in eqs. 3 and 7, including the u*r yaw coupling (PAPER_NOTES explains why
    the printed form, not the textbook Munk moment u*v, is the faithful and stable one).
    """
    c = np.cos(psi)
    s = np.sin(psi)
    # Current in the body frame and velocities relative to the water.
    u_c = current_x_mps * c + current_y_mps * s
    v_c = -current_x_mps * s + current_y_mps * c
    u_r = u - u_c
    v_r = v - v_c
    f_left = propeller_thrust_n(n_left_rps, p)
    f_right = propeller_thrust_n(n_right_rps, p)
    m_u = p[P_M_U]
    m_v = p[P_M_V]
    m_r = p[P_M_R]
    dx = u * c - v * s
    dy = u * s + v * c
    dpsi = r
    du = (m_v / m_u) * v_r * r - (p[P_X_U] / m_u) * u_r + (1.0 - p[P_T_P]) * (f_left + f_right) / m_u
    du = du + r * v_c
    dv = -(m_u / m_v) * u_r * r - (p[P_Y_V] / m_v) * v_r - r * u_c
    dr = (
        ((m_u - m_v) / m_r) * u_r * r
        - (p[P_N_R] / m_r) * r
        + (1.0 + p[P_B_P]) * p[P_D0] * (f_right - f_left) / m_r
    )
    return dx, dy, dpsi, du, dv, dr


@njit
def rk4_components(x, y, psi, u, v, r, n_left_rps, n_right_rps, p, cur_x, cur_y, h_s):
    """One classical RK4 step of length h_s, propeller speeds held constant (element-wise)."""
    k1 = vessel_derivative(psi, u, v, r, n_left_rps, n_right_rps, p, cur_x, cur_y)
    hh = 0.5 * h_s
    k2 = vessel_derivative(
        psi + hh * k1[2], u + hh * k1[3], v + hh * k1[4], r + hh * k1[5],
        n_left_rps, n_right_rps, p, cur_x, cur_y,
    )
    k3 = vessel_derivative(
        psi + hh * k2[2], u + hh * k2[3], v + hh * k2[4], r + hh * k2[5],
        n_left_rps, n_right_rps, p, cur_x, cur_y,
    )
    k4 = vessel_derivative(
        psi + h_s * k3[2], u + h_s * k3[3], v + h_s * k3[4], r + h_s * k3[5],
        n_left_rps, n_right_rps, p, cur_x, cur_y,
    )
    w = h_s / 6.0
    return (
        x + w * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
        y + w * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
        psi + w * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
        u + w * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
        v + w * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4]),
        r + w * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5]),
    )


@njit
def advance_components(x, y, psi, u, v, r, n_left_rps, n_right_rps, p, cur_x, cur_y, dt_s, n_sub):
    """Integrate over dt_s with n_sub RK4 sub-steps (element-wise; propellers constant)."""
    h = dt_s / n_sub
    for _ in range(n_sub):
        x, y, psi, u, v, r = rk4_components(
            x, y, psi, u, v, r, n_left_rps, n_right_rps, p, cur_x, cur_y, h
        )
    return x, y, psi, u, v, r


@njit
def advance_state(state, n_left_rps, n_right_rps, p, cur_x, cur_y, dt_s, n_sub, out):
    """advance_components on one state vector of length 6, written into `out` (may alias)."""
    x, y, psi, u, v, r = advance_components(
        state[0], state[1], state[2], state[3], state[4], state[5],
        n_left_rps, n_right_rps, p, cur_x, cur_y, dt_s, n_sub,
    )
    out[0] = x
    out[1] = y
    out[2] = psi
    out[3] = u
    out[4] = v
    out[5] = r


@njit
def actuate_propeller(n_cmd_rps, n_prev_rps, p, dt_s):
    """Saturation |n| <= n_max (eq. 30), then rate limit |dn/dt| <= ndot_max (eq. 31)."""
    n_max = p[P_N_MAX]
    n_sat = min(max(n_cmd_rps, -n_max), n_max)
    dn_max = p[P_NDOT_MAX] * dt_s
    return n_prev_rps + min(max(n_sat - n_prev_rps, -dn_max), dn_max)


def state_derivative_batch(
    states: np.ndarray,
    n_rps: np.ndarray,
    p: np.ndarray,
    current_xy_mps: np.ndarray | tuple[float, float] = (0.0, 0.0),
) -> np.ndarray:
    """Vectorised derivative over a leading batch axis: states (..., 6), n_rps (..., 2)."""
    states = np.asarray(states, dtype=float)
    n_rps = np.asarray(n_rps, dtype=float)
    cur = np.asarray(current_xy_mps, dtype=float)
    d = vessel_derivative.py_func(
        states[..., S_PSI], states[..., S_U], states[..., S_V], states[..., S_R],
        n_rps[..., 0], n_rps[..., 1], p, cur[..., 0], cur[..., 1],
    )
    return np.stack(np.broadcast_arrays(*d), axis=-1)


def advance_batch(
    states: np.ndarray,
    n_rps: np.ndarray,
    p: np.ndarray,
    dt_s: float,
    n_sub: int,
    current_xy_mps: np.ndarray | tuple[float, float] = (0.0, 0.0),
) -> np.ndarray:
    """Vectorised RK4 advance over a leading batch axis (NumPy; the same element-wise kernels)."""
    states = np.asarray(states, dtype=float)
    n_rps = np.asarray(n_rps, dtype=float)
    cur = np.asarray(current_xy_mps, dtype=float)
    out = advance_components.py_func(
        *(states[..., i] for i in range(6)),
        n_rps[..., 0], n_rps[..., 1], p, cur[..., 0], cur[..., 1], float(dt_s), int(n_sub),
    )
    return np.stack(np.broadcast_arrays(*out), axis=-1)
