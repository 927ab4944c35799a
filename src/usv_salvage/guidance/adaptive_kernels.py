"""plos-adaptive: the paper's predictive LOS carried to every stretch and speed (compiled core).

One mechanism: the desired heading is

    psi_d = gamma_c - atan(y_e / Delta(U)) + beta_ff(U, kappa) + beta

everywhere (straight stretches, curves, the approach from far off the path), and beta is the
drift offset that minimises the cross-track error predicted over the horizon by running the
closed loop -- this formula, ``controller.controller_step``, ``model.actuate_propeller``,
``model.advance_components`` -- from the measured state, in the water the law has estimated.
Everything the paper fixed by hand is read off the boat's own model at the desired speed U, from
a table built once per (vessel, gains) (``guidance.design``):

- Delta(U): the lookahead whose linearised LOS core (beta = 0; ``guidance.linearise``) leaves the
  least integrated squared cross-track error after an offset; the prediction then starts from a
  loop that is stable on its own, so a finite horizon sees its outcome, and the core's
  cost-to-go is the terminal cost of the prediction. Delta alone is read at the speed the boat
  has gathered (its highest surge speed since the start, at most U): from rest it is short, and
  the boat turns towards the path while it is still slow (``lookahead_at``).
- the horizon: a fraction (``horizon_fraction``) of that core's recovery time.
- the drift bound: the sideslip of the tightest steady turn the boat can make at U, widened by
  the crab angle the estimated current needs.
- beta_ff(U, kappa): the steady sideslip of the boat on a circle of the path's curvature at U,
  added as a feed-forward (beta corrects what it misses).
- the change of beta per period: at most what the boat's heading can follow (the yaw rate of
  that tightest turn times the period).

beta is updated by one safeguarded Newton step per period on the predicted cost, warm-started
at the last beta (a real-time iteration: three predictions per period, and beta a smooth
function of the state, so the closed loop can be linearised through it); the first call starts
from the best of a grid over the bound.

The water: the law predicts the last period's velocities from the previous measured state and
propeller speeds with its current estimate; the least-squares current that explains the
velocity residual (through the model's sensitivity to the current, by finite differences) is
low-pass filtered with the boat's sway time constant. The loop's own estimate (ctx current,
e.g. the salvage controller's water velocity) is the starting value.
"""

from __future__ import annotations

import math

from usv_salvage.angles import wrap_angle
from usv_salvage.guidance.kernels import (
    CTX_CUR_X,
    CTX_CUR_Y,
    CTX_N_LEFT,
    CTX_N_RIGHT,
    CTX_U_D,
    GP_WINDOW,
    GS_AUX,
    GS_AUX2,
    GS_BETA,
    GS_LAW0,
    GS_LOOKAHEAD,
    N_GP_COMMON,
    follow_hinted,
    guidance_kernel,
    njit,
    segment_is_curved,
)
from usv_salvage.guidance.plos_kernels import controller_state_from_ctx, predict_step, track_projection
from usv_salvage.model import advance_components
from usv_salvage.params import N_VESSEL_SLOTS
from usv_salvage.paths.kernels import path_length

# --- gparams ---------------------------------------------------------------------------------
GP_PA_TSTEP = N_GP_COMMON       # prediction step [s]
GP_PA_NSUB = GP_PA_TSTEP + 1    # RK4 sub-steps per prediction step
GP_PA_FD_STEP = GP_PA_TSTEP + 2  # finite-difference step of the Newton update on beta [rad]
GP_PA_HORIZON_SCALE = GP_PA_TSTEP + 3  # horizon = scale x the core's slowest time constant
GP_PA_N_SPEEDS = GP_PA_TSTEP + 4  # rows of the design table
GP_PA_P0 = GP_PA_TSTEP + 5      # vessel parameters (N_VESSEL_SLOTS)
GP_PA_G0 = GP_PA_P0 + N_VESSEL_SLOTS  # controller gains (6)
GP_PA_TABLE0 = GP_PA_G0 + 6     # design table, N_PA_COLUMNS x n_speeds, column-major
# Columns of the design table (each n_speeds long, speeds increasing); then N_PA_CURVATURES
# columns of the steady sideslip at curvatures j / (N_PA_CURVATURES - 1) of the tightest turn.
(PA_SPEED, PA_LOOKAHEAD, PA_TIME_CONSTANT, PA_SIDESLIP_MAX, PA_YAW_RATE_MAX, PA_WATER_TAU,
 PA_CURVATURE_MAX, PA_V_YY, PA_V_YC, PA_V_CC) = range(10)
PA_FF0 = 10
N_PA_CURVATURES = 9
N_PA_COLUMNS = PA_FF0 + N_PA_CURVATURES
N_FIRST_GRID = 17  # betas tried on the first call, evenly over [-bound, bound] (0 among them)

# --- gstate (the law's own slots) ------------------------------------------------------------
GS_PA_CUR_X = GS_LAW0          # estimated water velocity, east / north [m/s]
GS_PA_CUR_Y = GS_LAW0 + 1
GS_PA_PREV_PSI = GS_LAW0 + 2   # the previous measured state (psi, u, v, r) ...
GS_PA_PREV_U = GS_LAW0 + 3
GS_PA_PREV_V = GS_LAW0 + 4
GS_PA_PREV_R = GS_LAW0 + 5
GS_PA_PREV_VALID = GS_LAW0 + 6  # ... once there is one (0 after reset)
GS_PA_HORIZON = GS_LAW0 + 7    # horizon used at the last step [steps] (diagnostic)
GS_PA_BETA_MAX = GS_LAW0 + 8   # drift bound used at the last step [rad] (diagnostic)
GS_PA_WAY = GS_LAW0 + 9        # the highest surge speed since the reset [m/s] (the lookahead's)


def gparams_length(n_speeds: int) -> int:
    return GP_PA_TABLE0 + N_PA_COLUMNS * n_speeds


@njit
def design_value(gparams, column, speed):
    """Column `column` of the design table at `speed`, linearly interpolated (held beyond)."""
    n = int(gparams[GP_PA_N_SPEEDS])
    base = GP_PA_TABLE0 + column * n
    sp = GP_PA_TABLE0 + PA_SPEED * n
    if speed <= gparams[sp]:
        return gparams[base]
    if speed >= gparams[sp + n - 1]:
        return gparams[base + n - 1]
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if gparams[sp + mid] <= speed:
            lo = mid
        else:
            hi = mid
    w = (speed - gparams[sp + lo]) / (gparams[sp + hi] - gparams[sp + lo])
    return (1.0 - w) * gparams[base + lo] + w * gparams[base + hi]


@njit
def curve_sideslip(gparams, speed, kap):
    """The steady drift angle of the design table at this speed and signed curvature
    (bilinear; held beyond the tightest turn)."""
    k_max = design_value(gparams, PA_CURVATURE_MAX, speed)
    if k_max <= 0.0:
        return 0.0
    q = min(abs(kap) / k_max, 1.0) * (N_PA_CURVATURES - 1)
    j = min(int(q), N_PA_CURVATURES - 2)
    w = q - j
    b = ((1.0 - w) * design_value(gparams, PA_FF0 + j, speed)
         + w * design_value(gparams, PA_FF0 + j + 1, speed))
    return b if kap >= 0.0 else -b


@njit
def lookahead_at(gparams, way, u_d):
    """Delta for the speed the boat has gathered since the start (`way`, its highest surge
    speed), up to the desired speed: short while it is still slow, so it turns towards the path
    before it gathers way. The highest, not the present, speed: a turn that slows the boat does
    not shorten Delta and sharpen the turn further."""
    return design_value(gparams, PA_LOOKAHEAD, max(min(way, u_d), 0.0))


@njit
def adaptive_heading(gparams, speed, gam, kap, ye, delta, beta):
    """psi_d = gamma - atan(y_e / Delta) + (the model's drift angle for this curvature) + beta."""
    return wrap_angle(gam - math.atan(ye / delta) + curve_sideslip(gparams, speed, kap) + beta)


@njit
def adaptive_predict_cost(beta, gstate, gparams, table, ctx, x, y, psi, u, v, r,
                          s0, xc0, yc0, gam0, kap0, ye0, n_p, cur_x, cur_y):
    """Mean predicted y_e^2 over n_p steps of the closed loop holding `beta`; +inf if the
    prediction leaves the finite numbers."""
    h = gparams[GP_PA_TSTEP]
    n_sub = int(gparams[GP_PA_NSUB])
    window = gparams[GP_WINDOW]
    p = gparams[GP_PA_P0:GP_PA_P0 + N_VESSEL_SLOTS]
    g = gparams[GP_PA_G0:GP_PA_G0 + 6]
    cs = controller_state_from_ctx(gstate, ctx)
    n_l = ctx[CTX_N_LEFT]
    n_r = ctx[CTX_N_RIGHT]
    u_d = ctx[CTX_U_D]
    total = path_length(table)
    way = gstate[GS_PA_WAY]
    s_i = s0
    xc = xc0
    yc = yc0
    gam = gam0
    kap = kap0
    ye = ye0
    cost = 0.0
    for _ in range(n_p):
        if s_i >= total:
            break  # the cost is the error along the path: nothing counts beyond its end
        way = max(way, u)
        psi_d = adaptive_heading(gparams, u_d, gam, kap, ye, lookahead_at(gparams, way, u_d), beta)
        x, y, psi, u, v, r, n_l, n_r = predict_step(cs, g, p, u_d, psi_d, x, y, psi, u, v, r, n_l, n_r,
                                                    cur_x, cur_y, h, n_sub)
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(psi)):
            return math.inf
        s_i, xc, yc, gam, kap, ye = track_projection(table, x, y, s_i, xc, yc, gam, kap, window, True)
        if s_i >= total:
            kap = 0.0
        cost += ye * ye
    if s_i < total:
        # What the horizon leaves: the LOS core's cost-to-go from the final cross-track and
        # course errors (guidance.design: terminal cost).
        e_c = wrap_angle(psi + math.atan2(v, u) - gam) if u > 0.0 else wrap_angle(psi - gam)
        cost += (design_value(gparams, PA_V_YY, u_d) * ye * ye
                 + 2.0 * design_value(gparams, PA_V_YC, u_d) * ye * e_c
                 + design_value(gparams, PA_V_CC, u_d) * e_c * e_c)
    return cost / n_p


@njit
def _predicted_velocities(gstate, p, n_l, n_r, cur_x, cur_y, dt, n_sub):
    """(u, v) one period after the stored previous state with these propellers and water."""
    _x, _y, _psi, u, v, _r = advance_components(
        0.0, 0.0, gstate[GS_PA_PREV_PSI], gstate[GS_PA_PREV_U], gstate[GS_PA_PREV_V],
        gstate[GS_PA_PREV_R], n_l, n_r, p, cur_x, cur_y, dt, n_sub)
    return u, v


@njit
def update_water_estimate(gstate, gparams, ctx, psi, u, v, r, dt, u_d):
    """One step of the water-velocity observer (see the module docstring)."""
    if gstate[GS_PA_PREV_VALID] < 0.5:
        gstate[GS_PA_CUR_X] = ctx[CTX_CUR_X]
        gstate[GS_PA_CUR_Y] = ctx[CTX_CUR_Y]
        return
    p = gparams[GP_PA_P0:GP_PA_P0 + N_VESSEL_SLOTS]
    n_sub = max(1, int(math.ceil(dt * gparams[GP_PA_NSUB] / gparams[GP_PA_TSTEP] - 1e-9)))
    n_l = ctx[CTX_N_LEFT]
    n_r = ctx[CTX_N_RIGHT]
    cx = gstate[GS_PA_CUR_X]
    cy = gstate[GS_PA_CUR_Y]
    eps = 0.01  # m/s: the velocities are affine in the current to round-off over one period
    u0, v0 = _predicted_velocities(gstate, p, n_l, n_r, cx, cy, dt, n_sub)
    u1, v1 = _predicted_velocities(gstate, p, n_l, n_r, cx + eps, cy, dt, n_sub)
    u2, v2 = _predicted_velocities(gstate, p, n_l, n_r, cx, cy + eps, dt, n_sub)
    a11 = (u1 - u0) / eps
    a21 = (v1 - v0) / eps
    a12 = (u2 - u0) / eps
    a22 = (v2 - v0) / eps
    det = a11 * a22 - a12 * a21
    if not (abs(det) > 1e-300 and math.isfinite(det)):
        return
    eu = u - u0
    ev = v - v0
    dcx = (a22 * eu - a12 * ev) / det
    dcy = (-a21 * eu + a11 * ev) / det
    tau = design_value(gparams, PA_WATER_TAU, u_d)
    k = dt / (tau + dt)
    ncx = cx + k * dcx
    ncy = cy + k * dcy
    if math.isfinite(ncx) and math.isfinite(ncy):
        gstate[GS_PA_CUR_X] = ncx
        gstate[GS_PA_CUR_Y] = ncy


@njit
def drift_bound(gparams, gstate, u_d):
    """Sideslip of the tightest steady turn at u_d plus the crab angle the estimated current
    needs (at most pi/2)."""
    b = design_value(gparams, PA_SIDESLIP_MAX, u_d)
    w = math.hypot(gstate[GS_PA_CUR_X], gstate[GS_PA_CUR_Y])
    if u_d > 0.0:
        b += math.asin(min(w / u_d, 1.0))
    return min(b, 0.5 * math.pi)


@guidance_kernel
def plos_adaptive_step(gstate, gparams, table, ctx, x, y, psi, u, v, r, dt):
    """plos-adaptive (see the module docstring). The reported beta is the drift offset."""
    u_d = ctx[CTX_U_D]
    first = gstate[GS_PA_PREV_VALID] < 0.5
    update_water_estimate(gstate, gparams, ctx, psi, u, v, r, dt, u_d)
    gstate[GS_PA_PREV_PSI] = psi
    gstate[GS_PA_PREV_U] = u
    gstate[GS_PA_PREV_V] = v
    gstate[GS_PA_PREV_R] = r
    gstate[GS_PA_PREV_VALID] = 1.0
    s, xc, yc, gam, kap, ye = follow_hinted(gstate, gparams, table, x, y)
    gstate[GS_PA_WAY] = max(gstate[GS_PA_WAY], u)
    delta = lookahead_at(gparams, gstate[GS_PA_WAY], u_d)
    t_h = gparams[GP_PA_HORIZON_SCALE] * design_value(gparams, PA_TIME_CONSTANT, u_d)
    if u_d > 0.0:
        t_h += abs(ye) / u_d  # far off the path: long enough to see the approach through
    n_p = max(1, int(t_h / gparams[GP_PA_TSTEP] + 0.5))
    b_max = drift_bound(gparams, gstate, u_d)
    rate = design_value(gparams, PA_YAW_RATE_MAX, u_d) * dt
    cur_x = gstate[GS_PA_CUR_X]
    cur_y = gstate[GS_PA_CUR_Y]
    beta0 = min(max(gstate[GS_BETA], -b_max), b_max)
    if first:
        # No last beta to start from: the best of a coarse grid over the bound.
        best = math.inf
        for j in range(N_FIRST_GRID):
            b = b_max * (2.0 * j / (N_FIRST_GRID - 1) - 1.0)
            c = adaptive_predict_cost(b, gstate, gparams, table, ctx, x, y, psi, u, v, r,
                                      s, xc, yc, gam, kap, ye, n_p, cur_x, cur_y)
            if c < best:
                best = c
                beta0 = b
    hb = gparams[GP_PA_FD_STEP]
    c0 = adaptive_predict_cost(beta0, gstate, gparams, table, ctx, x, y, psi, u, v, r,
                               s, xc, yc, gam, kap, ye, n_p, cur_x, cur_y)
    cp = adaptive_predict_cost(beta0 + hb, gstate, gparams, table, ctx, x, y, psi, u, v, r,
                               s, xc, yc, gam, kap, ye, n_p, cur_x, cur_y)
    cm = adaptive_predict_cost(beta0 - hb, gstate, gparams, table, ctx, x, y, psi, u, v, r,
                               s, xc, yc, gam, kap, ye, n_p, cur_x, cur_y)
    grad = (cp - cm) / (2.0 * hb)
    curv = (cp - 2.0 * c0 + cm) / (hb * hb)
    if math.isfinite(grad) and math.isfinite(curv) and curv > 0.0:
        step = -grad / curv
    elif math.isfinite(cp) and math.isfinite(cm) and cp != cm:
        step = rate if cp < cm else -rate  # not convex here: downhill by the largest step
    else:
        step = 0.0
    step = min(max(step, -rate), rate)
    beta = min(max(beta0 + step, -b_max), b_max)
    gstate[GS_BETA] = beta
    gstate[GS_AUX] = c0
    gstate[GS_AUX2] = 3.0
    gstate[GS_LOOKAHEAD] = delta
    gstate[GS_PA_HORIZON] = n_p
    gstate[GS_PA_BETA_MAX] = b_max
    return (adaptive_heading(gparams, u_d, gam, kap, ye, delta, beta), ye, s, gam, kap,
            segment_is_curved(gparams, ctx, kap), beta)
