"""PLOS, the paper's model-predictive LOS (section 3.1, eqs. 12-17): compiled core.

On a curved stretch (eq. 10) the desired heading is

    psi_d = gamma_c - atan(y_e / Delta) + beta_hat * sign(kappa)

and beta_hat in [-beta_max, beta_max] (15 deg) minimises the cross-track error predicted over
N_p steps of the closed loop. sign(kappa), the sign of the signed curvature, replaces
sign(y_c'') of eq. 13: the two are equal wherever the path heads east (y_c'' = kappa / cos^3
gamma), and kappa is defined where eq. 13 is singular (the path heading north or south). On
straight stretches beta_hat = 0 and PLOS is LOS.

The prediction (eqs. 14-16) runs the very kernels of the simulator -- this guidance formula with
the candidate beta, ``controller.controller_step`` on a copy of the controller's state,
``model.actuate_propeller`` and ``model.advance_components`` -- from the measured state and the
propeller speeds the loop expects (ctx). Each prediction step is integrated with RK4 sub-steps
(GP_PLOS_NSUB), as the plant, not the paper's forward Euler at t_step = 0.1 s, which diverges
at 5 m/s.

The search is Brent's bounded minimiser (golden section + parabolic steps, as
``scipy.optimize.fminbound``) over [-beta_max, beta_max], warm-started at the last beta_hat;
when the warm start is at a bound and the cost rises inwards, the bound is kept after two
evaluations (the bound is active much of the time in the paper's turns). Its accuracy against a
grid and its cost, and N_p, the norm and the sub-steps: docs/decisions.md ("PLOS's drift
search", "PLOS settings the paper leaves open") and ``laws.PlosParams``.
"""

from __future__ import annotations

import math

import numpy as np

from usv_salvage.angles import wrap_angle
from usv_salvage.controller import N_CONTROLLER_STATE, controller_step
from usv_salvage.guidance.kernels import (
    CTX_CS0,
    CTX_CUR_X,
    CTX_CUR_Y,
    CTX_N_LEFT,
    CTX_N_RIGHT,
    CTX_U_D,
    GP_LOOKAHEAD,
    GP_PLOS_BETA_MAX,
    GP_PLOS_EXACT_PROJECTION,
    GP_PLOS_G0,
    GP_PLOS_HORIZON,
    GP_PLOS_MAXEVAL,
    GP_PLOS_NORM,
    GP_PLOS_NSUB,
    GP_PLOS_P0,
    GP_PLOS_TSTEP,
    GP_PLOS_XTOL,
    GP_WINDOW,
    GS_AUX,
    GS_AUX2,
    GS_BETA,
    GS_CS0,
    GS_HINT,
    GS_HINT_GAM,
    GS_HINT_X,
    GS_LOOKAHEAD,
    guidance_kernel,
    held_curvature,
    njit,
    project_hinted,
    segment_is_curved,
)
from usv_salvage.model import actuate_propeller, advance_components
from usv_salvage.params import N_VESSEL_SLOTS
from usv_salvage.paths.kernels import path_eval, path_follow, path_length, path_project

_GOLDEN = 0.5 * (3.0 - math.sqrt(5.0))
_SQRT_EPS = math.sqrt(2.220446049250313e-16)


@njit
def plos_heading(gam, kap, ye, delta, beta, curved):
    """Eq. 12 on curved stretches (beta * sign(kappa)), eq. 11 on straight ones."""
    psi_d = gam - math.atan(ye / delta)
    if curved:
        psi_d += beta if kap > 0.0 else -beta
    return wrap_angle(psi_d)


@njit
def track_projection(table, x, y, s, xc, yc, gam, kap, window, follow):
    """Closest point near the previous one (s, xc, yc, gam, kap): one Newton step of the
    closest-point condition (p - c(s)) . t(s) = 0, then the path evaluated there.

    Within one prediction step the vessel moves ~0.5 m, so one step is accurate to
    O(kappa ds^2) (about 1e-4 m on these paths) and is re-linearised at every step, so errors do
    not accumulate; it costs one path_eval instead of a windowed search (a third of the
    prediction step on cubic paths). Far from the path's centre of curvature only: otherwise,
    or for a large jump, it falls back to a search: the followed one (path_follow) when
    `follow`, else the windowed path_project (PLOS as published)."""
    dx = x - xc
    dy = y - yc
    c = math.cos(gam)
    sn = math.sin(gam)
    along = dx * c + dy * sn
    denom = 1.0 - kap * (-dx * sn + dy * c)
    if denom < 0.5 or abs(along) > 0.25 * window:
        if follow:
            return path_follow(table, x, y, s, xc, yc, gam, window)
        return path_project(table, x, y, s, window)
    total = path_length(table)
    s_new = min(max(s + along / denom, 0.0), total)
    xc, yc, gam, kap = path_eval(table, s_new)
    ye = -(x - xc) * math.sin(gam) + (y - yc) * math.cos(gam)
    return s_new, xc, yc, gam, kap, ye


@njit
def controller_state_from_ctx(gstate, ctx):
    """The controller's state at the start of a prediction: the loop's (ctx), copied into the
    law's scratch slots (the prediction must not touch the real controller)."""
    cs = gstate[GS_CS0:GS_CS0 + N_CONTROLLER_STATE]
    for j in range(N_CONTROLLER_STATE):
        cs[j] = ctx[CTX_CS0 + j]
    return cs


@njit
def predict_step(cs, g, p, u_d, psi_d, x, y, psi, u, v, r, n_l, n_r, cur_x, cur_y, h, n_sub):
    """One step h of the predicted closed loop: controller, both actuators, vessel (the
    simulator's kernels). Returns (x, y, psi, u, v, r, n_l, n_r)."""
    cmd_l, cmd_r, _e_u, _e_psi, _sat = controller_step(cs, g, p, u_d, psi_d, u, psi, h)
    n_l = actuate_propeller(cmd_l, n_l, p, h)
    n_r = actuate_propeller(cmd_r, n_r, p, h)
    x, y, psi, u, v, r = advance_components(x, y, psi, u, v, r, n_l, n_r, p, cur_x, cur_y, h, n_sub)
    return x, y, psi, u, v, r, n_l, n_r


@njit
def plos_predict_cost(beta, gstate, gparams, table, ctx, x, y, psi, u, v, r, s0, gam0, kap0, ye0):
    """Predicted cross-track cost of holding drift angle `beta` for N_p steps (eq. 17).

    (s0, gam0, kap0, ye0) is the projection of the current position. Returns the mean over the
    horizon of |y_e| (norm 1) or y_e^2 (norm 2) at the predicted states x_N(k + i), i = 1..N_p;
    +inf if the prediction leaves the finite numbers."""
    delta = gparams[GP_LOOKAHEAD]
    n_p = int(gparams[GP_PLOS_HORIZON])
    h = gparams[GP_PLOS_TSTEP]
    n_sub = int(gparams[GP_PLOS_NSUB])
    squared = gparams[GP_PLOS_NORM] > 1.5
    window = gparams[GP_WINDOW]
    exact = gparams[GP_PLOS_EXACT_PROJECTION] > 0.5
    p = gparams[GP_PLOS_P0:GP_PLOS_P0 + N_VESSEL_SLOTS]
    g = gparams[GP_PLOS_G0:GP_PLOS_G0 + 6]
    cs = controller_state_from_ctx(gstate, ctx)
    n_l = ctx[CTX_N_LEFT]
    n_r = ctx[CTX_N_RIGHT]
    u_d = ctx[CTX_U_D]
    cur_x = ctx[CTX_CUR_X]
    cur_y = ctx[CTX_CUR_Y]
    s_i = s0
    gam = gam0
    kap = kap0
    ye = ye0
    xc = x + ye0 * math.sin(gam0)  # the closest point, from the current projection
    yc = y - ye0 * math.cos(gam0)
    cost = 0.0
    for _ in range(n_p):
        psi_d = plos_heading(gam, kap, ye, delta, beta, segment_is_curved(gparams, ctx, kap))
        x, y, psi, u, v, r, n_l, n_r = predict_step(cs, g, p, u_d, psi_d, x, y, psi, u, v, r, n_l, n_r,
                                                    cur_x, cur_y, h, n_sub)
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(psi)):
            return math.inf
        if exact:
            s_i, xc, yc, gam, kap, ye = path_project(table, x, y, s_i, window)
        else:
            s_i, xc, yc, gam, kap, ye = track_projection(table, x, y, s_i, xc, yc, gam, kap, window, False)
        kap = held_curvature(table, s_i, kap)
        cost += ye * ye if squared else abs(ye)
    return cost / n_p


@njit
def plos_search(gstate, gparams, table, ctx, x, y, psi, u, v, r, s0, gam0, kap0, ye0, beta_start):
    """Brent's bounded minimisation of plos_predict_cost over [-beta_max, beta_max], started at
    beta_start (warm start). Returns (beta, cost, n_evaluations)."""
    b_max = gparams[GP_PLOS_BETA_MAX]
    xatol = gparams[GP_PLOS_XTOL]
    max_eval = int(gparams[GP_PLOS_MAXEVAL])
    a = -b_max
    b = b_max
    xf = min(max(beta_start, a), b)
    at_bound = abs(xf) >= b_max - xatol
    if at_bound:
        xf = b_max if xf > 0.0 else -b_max
    fx = plos_predict_cost(xf, gstate, gparams, table, ctx, x, y, psi, u, v, r, s0, gam0, kap0, ye0)
    n_eval = 1
    # Warm start at a bound (the bound is often active: the crab angle in a turn at 5 m/s exceeds
    # 15 deg): if the cost rises moving inwards by 2 xtol, the bound is the local minimiser.
    if at_bound:
        inner = xf - 2.0 * xatol if xf > 0.0 else xf + 2.0 * xatol
        f_in = plos_predict_cost(inner, gstate, gparams, table, ctx, x, y, psi, u, v, r, s0, gam0, kap0, ye0)
        n_eval = 2
        if fx <= f_in:
            return xf, fx, n_eval
    nfc = xf
    fulc = xf
    fnfc = fx
    ffulc = fx
    rat = 0.0
    e = 0.0
    xm = 0.5 * (a + b)
    tol1 = _SQRT_EPS * abs(xf) + xatol / 3.0
    tol2 = 2.0 * tol1
    while abs(xf - xm) > (tol2 - 0.5 * (b - a)) and n_eval < max_eval:
        golden = True
        if abs(e) > tol1:
            # Parabola through the three best points.
            golden = False
            rr = (xf - nfc) * (fx - ffulc)
            qq = (xf - fulc) * (fx - fnfc)
            pp = (xf - fulc) * qq - (xf - nfc) * rr
            qq = 2.0 * (qq - rr)
            if qq > 0.0:
                pp = -pp
            qq = abs(qq)
            rr = e
            e = rat
            if abs(pp) < abs(0.5 * qq * rr) and pp > qq * (a - xf) and pp < qq * (b - xf):
                rat = pp / qq
                xt = xf + rat
                if (xt - a) < tol2 or (b - xt) < tol2:
                    rat = tol1 if xm >= xf else -tol1
            else:
                golden = True
        if golden:
            e = (a - xf) if xf >= xm else (b - xf)
            rat = _GOLDEN * e
        step = max(abs(rat), tol1)
        xt = xf + (step if rat >= 0.0 else -step)
        xt = min(max(xt, a), b)
        fu = plos_predict_cost(xt, gstate, gparams, table, ctx, x, y, psi, u, v, r, s0, gam0, kap0, ye0)
        n_eval += 1
        if fu <= fx:
            if xt >= xf:
                a = xf
            else:
                b = xf
            fulc, ffulc = nfc, fnfc
            nfc, fnfc = xf, fx
            xf, fx = xt, fu
        else:
            if xt < xf:
                a = xt
            else:
                b = xt
            if fu <= fnfc or nfc == xf:
                fulc, ffulc = nfc, fnfc
                nfc, fnfc = xt, fu
            elif fu <= ffulc or fulc == xf or fulc == nfc:
                fulc, ffulc = xt, fu
        xm = 0.5 * (a + b)
        tol1 = _SQRT_EPS * abs(xf) + xatol / 3.0
        tol2 = 2.0 * tol1
    return xf, fx, n_eval


@njit
def plos_cost_grid(gstate, gparams, table, ctx, x, y, psi, u, v, r, betas, out):
    """Cost of every candidate in `betas` (reference for tests and figures); writes `out`.
    Leaves gstate's hint untouched (projects once from it)."""
    saved = gstate[GS_HINT:GS_HINT + 1].copy()
    saved_point = gstate[GS_HINT_X:GS_HINT_GAM + 1].copy()
    s0, gam0, kap0, ye0 = project_hinted(gstate, gparams, table, x, y)
    gstate[GS_HINT] = saved[0]
    gstate[GS_HINT_X:GS_HINT_GAM + 1] = saved_point
    for j in range(betas.shape[0]):
        out[j] = plos_predict_cost(betas[j], gstate, gparams, table, ctx, x, y, psi, u, v, r,
                                   s0, gam0, kap0, ye0)


@guidance_kernel
def plos_step(gstate, gparams, table, ctx, x, y, psi, u, v, r, dt):
    """PLOS (eqs. 10-17). beta = 0 on straight stretches; on curved ones the predicted-error
    minimiser, warm-started from the last one."""
    s, gam, kap, ye = project_hinted(gstate, gparams, table, x, y)
    delta = gparams[GP_LOOKAHEAD]
    gstate[GS_LOOKAHEAD] = delta
    curved = segment_is_curved(gparams, ctx, kap)
    if curved:
        beta, cost, n_eval = plos_search(gstate, gparams, table, ctx, x, y, psi, u, v, r,
                                         s, gam, kap, ye, gstate[GS_BETA])
        gstate[GS_AUX] = cost
        gstate[GS_AUX2] = n_eval
    else:
        beta = 0.0
        gstate[GS_AUX] = 0.0
        gstate[GS_AUX2] = 0.0
    gstate[GS_BETA] = beta
    return plos_heading(gam, kap, ye, delta, beta, curved), ye, s, gam, kap, curved, beta


def grid_betas(beta_max_rad: float, n: int = 301) -> np.ndarray:
    return np.linspace(-beta_max_rad, beta_max_rad, n)
