"""Compiled numeric cores of the path-following guidance laws (one uniform signature).

Every law is one Numba kernel

    step(gstate, gparams, table, ctx, x, y, psi, u, v, r, dt)
        -> (psi_d_rad, cross_track_m, s_m, tangent_rad, curvature_1pm, curved, beta_rad)

with
- ``gstate`` (float64[N_GSTATE]): the law's own memory (the followed projection, integral term,
  adaptive estimate, warm start, scratch); :func:`initial_gstate` gives the reset value;
- ``gparams`` (float64[...]): the law's parameters, packed by its Python wrapper (slots below);
- ``table``: the path's read-only segment table (``usv_salvage.paths.kernels``);
- ``ctx`` (float64[N_CTX]): what the surrounding loop knows and the law may use: the desired
  speed, the propeller speeds it expects the actuators to have (the follower reproduces them
  with the actuator kernel), the heading/speed controller's internal state, and the current
  the prediction model assumes (zero by default, as the paper's model). Only PLOS reads more
  than the desired speed;
- the measured vessel state and the control period ``dt``.

All five kernels are compiled eagerly with the same explicit signature
(:data:`GUIDANCE_KERNEL_SIG`), so a compiled closed loop takes any of them as a first-class
function of type :data:`GUIDANCE_KERNEL_TYPE` and is itself cached on disk
(see ``usv_salvage.guidance.closed_loop``). The Python ``GuidanceLaw`` classes are thin wrappers.

Every law projects through :func:`project_hinted`, the followed projection of
``paths.kernels.path_follow``: it starts from the path start and then moves continuously along
the path, so a law never jumps to another branch of a path that comes back near itself.

Cross-track error convention (eq. 9, Fossen's LOS): y_e > 0 when the vessel is left of the path
direction, and psi_d = gamma_c - atan(y_e / Delta) steers back. Past the end of the path the
projection clamps to the end point with the end tangent, so every law holds the last tangent
(y_e is then the offset from the tangent line through the end point, and the curvature reported
there is 0: the held tangent is a straight line).
"""

from __future__ import annotations

import math

import numpy as np
from numba import types

from usv_salvage import _jit
from usv_salvage.angles import wrap_angle
from usv_salvage.controller import N_CONTROLLER_STATE
from usv_salvage.paths.kernels import path_follow, path_length
from usv_salvage.paths.segmentation import is_curved_kernel
from usv_salvage.vessels.layout import N_VESSEL_SLOTS

# --- ctx: what the loop tells the law --------------------------------------------------------
CTX_U_D = 0        # desired surge speed [m/s] (segmentation speed of eq. 10, PLOS prediction)
CTX_N_LEFT = 1     # expected actual port propeller speed [r/s] (PLOS prediction start)
CTX_N_RIGHT = 2    # expected actual starboard propeller speed [r/s]
CTX_CUR_X = 3      # current assumed by the prediction model [m/s] (0: the paper's model)
CTX_CUR_Y = 4
CTX_CS0 = 5        # heading/speed controller state (controller.N_CONTROLLER_STATE slots)
N_CTX = 10

# --- gstate: the law's own memory ------------------------------------------------------------
GS_HINT = 0        # arc length of the last projection (-1: search the whole path)
GS_BETA = 1        # ALOS/AECLOS: adaptive estimate; PLOS: last drift angle (warm start)
GS_LOOKAHEAD = 2   # lookahead distance used at the last step [m] (diagnostic)
GS_AUX = 3         # ILOS: integral state y_int [s]; PLOS: predicted cost of the chosen beta
GS_AUX2 = 4        # PLOS: cost evaluations at the last step (0 on straight segments)
GS_CS0 = 5         # PLOS: scratch copy of the controller state for one prediction
GS_HINT_X = GS_CS0 + N_CONTROLLER_STATE  # the last closest point (x, y, tangent): the followed
GS_HINT_Y = GS_HINT_X + 1                # projection checks that it moves continuously
GS_HINT_GAM = GS_HINT_X + 2
GS_LAW0 = GS_HINT_X + 3  # first of the slots a law keeps for itself (plos-adaptive)
N_GS_LAW = 12
N_GSTATE = GS_LAW0 + N_GS_LAW

# --- gparams: common header ------------------------------------------------------------------
GP_LOOKAHEAD = 0   # Delta [m]
GP_WINDOW = 1      # projection window half-width around the hint [m]
GP_R_MAX = 2       # segmentation constant r_max of eq. 10 [rad/s]
GP_SEG_THRESHOLD = 3  # kappa threshold of eq. 10 (1.05)
N_GP_COMMON = 4
# ILOS
GP_ILOS_SIGMA = 4  # integral gain sigma [m/s]
N_GP_ILOS = 5
# ALOS
GP_ALOS_GAMMA = 4     # adaptation gain gamma [1/(m s)]
GP_ALOS_BETA_MAX = 5  # numerical guard |beta_hat| <= beta_max [rad]
N_GP_ALOS = 6
# AECLOS (reconstruction; see laws.AeclosParams)
GP_AEC_DMIN = 4       # Delta_min [m]
GP_AEC_DMAX = 5       # Delta_max [m]
GP_AEC_KB = 6         # error constraint k_b [m]
GP_AEC_GAMMA = 7      # adaptation gain [1/m]
GP_AEC_BETA_MAX = 8   # projection bound [rad]
GP_AEC_RHO = 9        # barrier saturation: |y_e| is clipped to rho k_b inside the barrier
N_GP_AECLOS = 10
# PLOS
GP_PLOS_BETA_MAX = 4  # |beta_hat| <= beta_max (15 deg)
GP_PLOS_HORIZON = 5   # N_p prediction steps
GP_PLOS_TSTEP = 6     # prediction step t_step [s]
GP_PLOS_NSUB = 7      # RK4 sub-steps per prediction step
GP_PLOS_NORM = 8      # 1: sum |y_e|, 2: sum y_e^2
GP_PLOS_XTOL = 9      # search tolerance on beta [rad]
GP_PLOS_MAXEVAL = 10  # cap on cost evaluations per control step
GP_PLOS_EXACT_PROJECTION = 11  # 1: windowed search at every prediction step; 0: Newton tracking
GP_PLOS_P0 = 12       # vessel parameter vector (N_VESSEL_SLOTS slots)
GP_PLOS_G0 = GP_PLOS_P0 + N_VESSEL_SLOTS   # controller gains (6 slots)
N_GP_PLOS = GP_PLOS_G0 + 6

# Law codes (index into LAW_NAMES order of guidance/__init__).
LAW_LOS, LAW_ILOS, LAW_AECLOS, LAW_ALOS, LAW_PLOS = range(5)

_f8 = types.float64
_vec = types.Array(types.float64, 1, "C")
_table = types.Array(types.float64, 2, "C", readonly=True)
GUIDANCE_OUTPUT_TYPE = types.Tuple((_f8, _f8, _f8, _f8, _f8, types.boolean, _f8))
GUIDANCE_KERNEL_SIG = GUIDANCE_OUTPUT_TYPE(_vec, _vec, _table, _vec, _f8, _f8, _f8, _f8, _f8, _f8, _f8)
GUIDANCE_KERNEL_TYPE = types.FunctionType(GUIDANCE_KERNEL_SIG)

# Same compilation options as usv_salvage._jit.njit, plus the explicit signature that makes the
# kernels interchangeable first-class functions.
guidance_kernel = _jit.njit(GUIDANCE_KERNEL_SIG)
njit = _jit.njit


def initial_gstate() -> np.ndarray:
    """The reset value of every law's state array."""
    g = np.zeros(N_GSTATE)
    g[GS_HINT] = -1.0
    return g


def default_ctx(u_d_mps: float) -> np.ndarray:
    c = np.zeros(N_CTX)
    c[CTX_U_D] = u_d_mps
    return c


@njit
def held_curvature(table, s, kap):
    """Past the end the path is continued by its last tangent, a straight line: curvature 0
    there (so PLOS applies no drift angle beyond the end and eq. 10 calls it straight)."""
    total = path_length(table)
    return 0.0 if s >= total - 1e-9 * max(1.0, total) else kap


@njit
def follow_hinted(gstate, gparams, table, x, y):
    """The followed closest point (paths.kernels.path_follow: from the path start on the first
    call, then continuously along the path); stores it as the next call's hint.
    Returns (s_m, x_m, y_m, tangent_rad, curvature_1pm held at 0 past the end, cross_track_m)."""
    s, xc, yc, gam, kap, ye = path_follow(table, x, y, gstate[GS_HINT], gstate[GS_HINT_X],
                                          gstate[GS_HINT_Y], gstate[GS_HINT_GAM], gparams[GP_WINDOW])
    gstate[GS_HINT] = s
    gstate[GS_HINT_X] = xc
    gstate[GS_HINT_Y] = yc
    gstate[GS_HINT_GAM] = gam
    return s, xc, yc, gam, held_curvature(table, s, kap), ye


@njit
def project_hinted(gstate, gparams, table, x, y):
    """follow_hinted without the closest point: (s_m, tangent_rad, curvature_1pm, cross_track_m)."""
    s, _xc, _yc, gam, kap, ye = follow_hinted(gstate, gparams, table, x, y)
    return s, gam, kap, ye


@njit
def segment_is_curved(gparams, ctx, curvature_1pm):
    """Eq. 10 at the desired speed (the split of Figs. 14a/15a depends on path and speed only)."""
    return is_curved_kernel(curvature_1pm, ctx[CTX_U_D], gparams[GP_R_MAX], gparams[GP_SEG_THRESHOLD])


@guidance_kernel
def los_step(gstate, gparams, table, ctx, x, y, psi, u, v, r, dt):
    """LOS, eq. 11: psi_d = gamma_c - atan(y_e / Delta)."""
    s, gam, kap, ye = project_hinted(gstate, gparams, table, x, y)
    delta = gparams[GP_LOOKAHEAD]
    gstate[GS_LOOKAHEAD] = delta
    psi_d = wrap_angle(gam - math.atan(ye / delta))
    return psi_d, ye, s, gam, kap, segment_is_curved(gparams, ctx, kap), 0.0


@guidance_kernel
def ilos_step(gstate, gparams, table, ctx, x, y, psi, u, v, r, dt):
    """ILOS (Borhaug, Pavlov & Pettersen 2008):
    psi_d = gamma - atan((y_e + sigma y_int) / Delta),
    y_int' = Delta y_e / (Delta^2 + (y_e + sigma y_int)^2)  (forward Euler over dt).

    The reported beta is the heading offset the integral adds to plain LOS."""
    s, gam, kap, ye = project_hinted(gstate, gparams, table, x, y)
    delta = gparams[GP_LOOKAHEAD]
    sigma = gparams[GP_ILOS_SIGMA]
    y_int = gstate[GS_AUX]
    e = ye + sigma * y_int
    los = math.atan(ye / delta)
    ilos = math.atan(e / delta)
    psi_d = wrap_angle(gam - ilos)
    # The denominator grows with the integral itself: Borhaug's form limits wind-up.
    gstate[GS_AUX] = y_int + dt * delta * ye / (delta * delta + e * e)
    gstate[GS_LOOKAHEAD] = delta
    return psi_d, ye, s, gam, kap, segment_is_curved(gparams, ctx, kap), los - ilos


@guidance_kernel
def alos_step(gstate, gparams, table, ctx, x, y, psi, u, v, r, dt):
    """ALOS (Fossen 2023): psi_d = gamma - beta_hat - atan(y_e / Delta),
    beta_hat' = gamma_ad Delta y_e / sqrt(Delta^2 + y_e^2), beta_hat kept in [-beta_max, beta_max]
    (a numerical guard only)."""
    s, gam, kap, ye = project_hinted(gstate, gparams, table, x, y)
    delta = gparams[GP_LOOKAHEAD]
    beta = gstate[GS_BETA]
    psi_d = wrap_angle(gam - beta - math.atan(ye / delta))
    b_max = gparams[GP_ALOS_BETA_MAX]
    beta = beta + dt * gparams[GP_ALOS_GAMMA] * delta * ye / math.sqrt(delta * delta + ye * ye)
    gstate[GS_BETA] = min(max(beta, -b_max), b_max)
    gstate[GS_LOOKAHEAD] = delta
    return psi_d, ye, s, gam, kap, segment_is_curved(gparams, ctx, kap), gstate[GS_BETA]


@guidance_kernel
def aeclos_step(gstate, gparams, table, ctx, x, y, psi, u, v, r, dt):
    """AECLOS, a RECONSTRUCTION (the paper cites it without equations; see laws.AeclosParams):
    ALOS with an error-dependent lookahead and a barrier-Lyapunov error constraint |y_e| < k_b,

        Delta(y_e) = Delta_min + (Delta_max - Delta_min) (1 - min((y_e / k_b)^2, 1))
        psi_d      = gamma - beta_hat - atan(y_e / Delta(y_e))
        beta_hat'  = gamma_ad U Delta y_e / ((k_b^2 - e^2) sqrt(Delta^2 + y_e^2)),
                     e = y_e clipped to [-rho k_b, rho k_b]   (the barrier never divides by 0)

    with U = sqrt(u^2 + v^2) and beta_hat projected onto [-beta_max, beta_max]."""
    s, gam, kap, ye = project_hinted(gstate, gparams, table, x, y)
    d_min = gparams[GP_AEC_DMIN]
    d_max = gparams[GP_AEC_DMAX]
    kb = gparams[GP_AEC_KB]
    q = (ye / kb) * (ye / kb)
    if q > 1.0:
        q = 1.0
    delta = d_min + (d_max - d_min) * (1.0 - q)
    beta = gstate[GS_BETA]
    psi_d = wrap_angle(gam - beta - math.atan(ye / delta))
    lim = gparams[GP_AEC_RHO] * kb
    e = min(max(ye, -lim), lim)
    speed = math.sqrt(u * u + v * v)
    rate = (gparams[GP_AEC_GAMMA] * speed * delta * ye
            / ((kb * kb - e * e) * math.sqrt(delta * delta + ye * ye)))
    b_max = gparams[GP_AEC_BETA_MAX]
    gstate[GS_BETA] = min(max(beta + dt * rate, -b_max), b_max)
    gstate[GS_LOOKAHEAD] = delta
    return psi_d, ye, s, gam, kap, segment_is_curved(gparams, ctx, kap), gstate[GS_BETA]
