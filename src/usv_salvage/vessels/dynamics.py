"""The vessel dynamics kernels: one interface for every model kind, and the integrator.

State layout (float64, last axis of length 6): x_m, y_m, psi_rad, u_mps, v_mps, r_radps, with x
east, y north, psi counter-clockwise from east, r > 0 turning the bow to port; u forward, v to
port (body frame). Every kernel takes the packed parameter vector `p` (`vessels.layout`) and
branches on its model kind, so nothing above this module knows which model it runs.

Kinds:
- printed (the paper's eqs. 2-7 as printed, with the u*r yaw coupling; PAPER_NOTES explains why
  the printed form, not the textbook Munk moment u*v, is the faithful and stable one);
- general (Fossen's 3-DOF manoeuvring model M nu_r' + C(nu_r) nu_r + D(nu_r) nu_r = tau with a
  symmetric mass matrix [[m11,0,0],[0,m22,m23],[0,m23,m33]], its Coriolis-centripetal matrix
  (which carries the Munk moment (m11 - m22) u v), linear plus quadratic damping with the linear
  sway and yaw terms growing with speed (hull lift), ahead/astern thrust coefficients, a
  constant body-frame disturbance).

The dynamics are written once, element-wise, in the subset of Python that Numba compiles; the
same function takes scalars (inside compiled loops) or NumPy arrays over a leading batch axis
(`kernel.py_func`). The integrator (RK4 with sub-steps) is separate from the dynamics and from
the control period: the printed model is stiff at speed (yaw time constant ~0.05 s at 5 m/s).

Propeller naming: "left"/"right" are the physical port/starboard propellers. In this
counter-clockwise frame a harder-pushing right propeller turns the boat to port (r > 0):
tau_r = (1 + b_p) d0 (F_right - F_left), the paper's tau_r = (1 + k_h) d0 (F_l - F_r) written in
its own clockwise NED frame.

Current (an extension; zero reproduces the paper): a constant, irrotational current acts through
the velocity relative to the water; u, v are over-ground body-frame velocities and the r*v_c,
-r*u_c terms account for the body frame rotating under the current, so a boat with no thrust and
no disturbance drifts exactly with the water. A current that changes (a gust) is held constant
over a control period and its change applied at the period's end by `carry_with_water`.
"""

from __future__ import annotations

import math

import numpy as np

from usv_salvage._jit import njit
from usv_salvage.vessels.layout import (
    KIND_GENERAL,
    P_B_P,
    P_D0,
    P_K_ASTERN,
    P_KIND,
    P_LAG_S,
    P_M_R,
    P_M_U,
    P_M_V,
    P_M_VR,
    P_N_MAX,
    P_N_R,
    P_N_RR,
    P_N_UR,
    P_N_UV,
    P_N_V,
    P_NDOT_MAX,
    P_T_P,
    P_TAU_N,
    P_TAU_X,
    P_TAU_Y,
    P_THRUST,
    P_X_U,
    P_X_UU,
    P_Y_R,
    P_Y_UV,
    P_Y_V,
    P_Y_VV,
)

S_X, S_Y, S_PSI, S_U, S_V, S_R = range(6)
# RK4 sub-step of 0.02 s: |lambda h| ~ 0.44 for the stiffest mode of the printed model (yaw at
# 5 m/s, ~22 1/s), far inside RK4's stability region (2.78), and within 1e-6 of solve_ivp (tests).
DEFAULT_PLANT_SUBSTEP_S = 0.02
STATE_NAMES = ("x_m", "y_m", "psi_rad", "u_mps", "v_mps", "r_radps")
N_STATE = 6


@njit
def propeller_thrust_n(n_rps, p):
    """Thrust of one propeller, F = k n|n| (eq. 29: k = rho D^4 K_T), k the ahead or the astern
    coefficient by the sign of n (equal in the printed model)."""
    k = p[P_K_ASTERN] + (p[P_THRUST] - p[P_K_ASTERN]) * (n_rps >= 0.0)
    return k * n_rps * np.abs(n_rps)


@njit
def vessel_derivative(psi, u, v, r, n_left_rps, n_right_rps, p, current_x_mps, current_y_mps):
    """Time derivative of (x, y, psi, u, v, r); element-wise over scalars or equal-shape arrays."""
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
    if p[P_KIND] == KIND_GENERAL:
        m_vr = p[P_M_VR]
        tau_u = (1.0 - p[P_T_P]) * (f_left + f_right) + p[P_TAU_X]
        tau_r = (1.0 + p[P_B_P]) * p[P_D0] * (f_right - f_left) + p[P_TAU_N]
        d_u = p[P_X_U] * u_r + p[P_X_UU] * np.abs(u_r) * u_r
        au = np.abs(u_r)
        d_v = (p[P_Y_V] + p[P_Y_UV] * au) * v_r + p[P_Y_R] * r + p[P_Y_VV] * np.abs(v_r) * v_r
        d_r = ((p[P_N_V] + p[P_N_UV] * au) * v_r + (p[P_N_R] + p[P_N_UR] * au) * r
               + p[P_N_RR] * np.abs(r) * r)
        rhs_u = (m_v * v_r + m_vr * r) * r - d_u + tau_u
        rhs_v = -m_u * u_r * r - d_v + p[P_TAU_Y]
        rhs_r = (m_u - m_v) * u_r * v_r - m_vr * u_r * r - d_r + tau_r
        det = m_v * m_r - m_vr * m_vr
        du = rhs_u / m_u + r * v_c
        dv = (m_r * rhs_v - m_vr * rhs_r) / det - r * u_c
        dr = (m_v * rhs_r - m_vr * rhs_v) / det
        return dx, dy, dpsi, du, dv, dr
    # The paper's printed model (eqs. 3 and 7), including the u*r yaw coupling.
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
def surge_force_n(u_water_mps, n_left_rps, n_right_rps, p):
    """Net surge force (thrust minus surge damping, sway and yaw zero) at a speed through the
    water: the surge row of the model, for the STT's stopping and speed predictions."""
    if p[P_KIND] == KIND_GENERAL:
        thrust = (1.0 - p[P_T_P]) * (propeller_thrust_n(n_left_rps, p) + propeller_thrust_n(n_right_rps, p))
        return thrust + p[P_TAU_X] - p[P_X_U] * u_water_mps - p[P_X_UU] * abs(u_water_mps) * u_water_mps
    return (1.0 - p[P_T_P]) * p[P_THRUST] * (n_left_rps * abs(n_left_rps) + n_right_rps * abs(n_right_rps)) \
        - p[P_X_U] * u_water_mps


@njit
def surge_drag_n(u_water_mps, p):
    """Force the propellers must supply to hold a steady speed through the water (damping minus
    the steady disturbance)."""
    if p[P_KIND] == KIND_GENERAL:
        return p[P_X_U] * u_water_mps + p[P_X_UU] * abs(u_water_mps) * u_water_mps - p[P_TAU_X]
    return p[P_X_U] * u_water_mps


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
def carry_with_water(state, dcx_mps, dcy_mps):
    """A change (dcx, dcy) of the water's velocity over ground carries a floating hull with it:
    the pressure gradient that accelerates the water accelerates the mass it displaces, which is
    the hull's own (Froude-Krylov), so the velocity through the water is unchanged and the
    over-ground body velocities take the change. In place on a state of length 6."""
    if dcx_mps != 0.0 or dcy_mps != 0.0:
        c = math.cos(state[2])
        s = math.sin(state[2])
        state[3] += c * dcx_mps + s * dcy_mps
        state[4] += -s * dcx_mps + c * dcy_mps


@njit
def actuate_propeller(n_cmd_rps, n_prev_rps, p, dt_s):
    """Saturation |n| <= n_max (eq. 30), an optional first-order lag (time constant P_LAG_S, the
    exact discrete step over dt_s), then the rate limit |dn/dt| <= ndot_max (eq. 31)."""
    n_max = p[P_N_MAX]
    n_sat = min(max(n_cmd_rps, -n_max), n_max)
    dn_max = p[P_NDOT_MAX] * dt_s
    step = n_sat - n_prev_rps
    if p[P_LAG_S] > 0.0:
        step = step * (1.0 - math.exp(-dt_s / p[P_LAG_S]))
    return n_prev_rps + min(max(step, -dn_max), dn_max)


@njit
def drive_open_loop(p, x0, n_applied, dt_s, n_sub, cur_x, cur_y, out):
    """Free-run simulation driven by applied propeller speeds: row k of n_applied (K, 2) is held
    over [t_k, t_k + dt_s[k]]; out (K + 1, 6) receives the states (out[0] = x0). Returns the
    number of rows written before a non-finite state (K + 1 when all are finite)."""
    for c in range(6):
        out[0, c] = x0[c]
    x, y, psi, u, v, r = x0[0], x0[1], x0[2], x0[3], x0[4], x0[5]
    for k in range(n_applied.shape[0]):
        x, y, psi, u, v, r = advance_components(x, y, psi, u, v, r, n_applied[k, 0], n_applied[k, 1],
                                                p, cur_x, cur_y, dt_s[k], n_sub[k])
        out[k + 1, 0] = x
        out[k + 1, 1] = y
        out[k + 1, 2] = psi
        out[k + 1, 3] = u
        out[k + 1, 4] = v
        out[k + 1, 5] = r
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(psi) and math.isfinite(u)
                and math.isfinite(v) and math.isfinite(r)):
            return k + 2
    return n_applied.shape[0] + 1


@njit
def drive_commanded(p, x0, n0_left, n0_right, n_cmd, dt_s, n_sub, cur_x, cur_y, out_states, out_n):
    """Like drive_open_loop, but row k of n_cmd (K, 2) is a command through the actuator block
    (saturation, lag, rate limit) from the previous actual speeds; out_n (K, 2) receives them."""
    for c in range(6):
        out_states[0, c] = x0[c]
    x, y, psi, u, v, r = x0[0], x0[1], x0[2], x0[3], x0[4], x0[5]
    n_l = n0_left
    n_r = n0_right
    for k in range(n_cmd.shape[0]):
        n_l = actuate_propeller(n_cmd[k, 0], n_l, p, dt_s)
        n_r = actuate_propeller(n_cmd[k, 1], n_r, p, dt_s)
        out_n[k, 0] = n_l
        out_n[k, 1] = n_r
        x, y, psi, u, v, r = advance_components(x, y, psi, u, v, r, n_l, n_r, p, cur_x, cur_y, dt_s, n_sub)
        out_states[k + 1, 0] = x
        out_states[k + 1, 1] = y
        out_states[k + 1, 2] = psi
        out_states[k + 1, 3] = u
        out_states[k + 1, 4] = v
        out_states[k + 1, 5] = r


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
