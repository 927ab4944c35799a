"""Compiled per-cycle kernels of the predictive mission controller (written once: the real-boat
wrapper's `update` and the compiled mission loop of campaigns both call `mission_step`).

One control period (`mission_step`):
1. target filter: a constant-velocity Kalman filter of the target's global position and
   velocity from bearing/range, with a chi-square gate and re-initialisation after
   `est_reinit` consecutive rejected observations that agree with each other (a run of random
   outliers does not re-start it; the measurement noise mapped from polar to x/y);
2. water observer: the boat's velocity through the water is integrated with the vessel model
   (the model in relative velocities needs no current) from the propeller speeds the controller
   itself reproduces through `model.actuate_propeller`; what the measured over-ground velocity
   has on top of it is the water (low-passed over `obs_water_tau_s`). With an exact model this
   is the current; with an inexact one it also absorbs the model's translational error, which
   keeps the predictions offset-free (predict with the model, close the loop on measurements);
3. phase: WAITING (no estimate: stop, or scan when the sensor's field of view is limited) ->
   RAPID_APPROACH (far: the key-point policy, no planning: no contact is possible) ->
   TERMINAL_TRACKING (within `terminal_distance_m`: the predictive planner) -> HOLDING (the
   target in the starboard workspace for `capture_confirm_s`; the planner keeps running);
   TARGET_LOST after `lost_timeout_s` without a valid observation (stop through the water);
4. command: the chosen policy (below) gives a desired heading and surge speed, the inner law
   turns them into propeller speeds through the model.

Policy (`policy_command`), one parametric feedback law used for everything. GOAL(psi_g, d, a):
go to the pose at which the target sits at (a, -d) in the body frame with heading psi_g, i.e.
the boat on the line through the goal point with direction psi_g: LOS onto that line (lookahead
growing with speed) and a speed relative to the target along the line from the along-track
distance to the goal with a stopping profile min(u_cap, sqrt(2 a_dec e), e / tau_pos) (ahead, or
astern up to `reverse_speed_mps`), the target velocity fed forward, the relative part scaled by
the paper's speed-limiting factor 1 - tanh(|psi~| / scale). With psi_g the eq. 18 tangent
heading of the circle of radius `hold_abeam_m` and a = 0 this IS the paper's stationary
key-point guidance (the key point is the goal point), which is the reference the planner starts
from. HOLD(psi, u): hold a heading at a speed through the water (escapes, stopping).

Inner law (`inner_command`): heading -> yaw rate with a stopping profile (rate cap, yaw
acceleration limit, time constant tau_psi = 4 tau_r: critically damped), yaw rate and surge
errors -> desired accelerations over tau_r and tau_u, and the propeller speeds that produce them
solved from the vessel model: the derivative at zero thrust plus each propeller's effect
(F = k n|n|, the ahead and astern coefficients measured from the model at construction),
a 2 x 2 solve, yaw first when a propeller saturates. No PID gains: every constant is derived
from the boat (`settings.derive`).

Planner (`plan`): every `replan_period_s` in the terminal phases, a few candidate policies (the
previous choice, the key-point reference, its neighbours in psi_g and a, the leeway-aligned
headings; when none keeps the clearance, the escapes: astern, ahead, turning either way) are
each rolled out over `horizon_s` through the same policy, inner law, actuator and vessel model
kernels (the model with the observed water, the target moving at its estimated velocity). Cost:
time outside the starboard workspace, the target's distance from the hold point in the body
frame, relative speed, a soft clearance margin and the cost-to-go at the end, measured from the
boat's rest point (where it comes to rest if it brakes then: surge within the planned stopping
distance, sway coasting out over the model's sway time constant, which the hull cannot take out)
to where the candidate settles (a GOAL policy at its goal pose; an escape at the rest point
itself), then the settled state held; constraint: the
hull rectangle's clearance to the target disc (radius + `uncertainty_sigmas` x the position
standard deviation) never below `clearance_required_m`, checked with a swept bound between
prediction steps, and, after the actuator delay, no surge astern through the water faster than
the model's stable astern speed (`astern_stable_mps`: beyond it the model's own motion diverges,
so does any prediction through it). The feasible candidate of lowest cost wins. While none is
feasible the search widens: the rest of the neighbours (not only this period's two), then
stand-off goals (half a boat length and a boat length farther out), then the escapes; if every
candidate violates the constraint, the one whose minimum clearance after the actuator delay is
largest (what a choice can still change: the present clearance, the same for all, does not
decide). Rollouts stop as soon as their partial cost exceeds the best feasible one so far (the
costs only grow).
"""

from __future__ import annotations

import math

import numpy as np

from usv_salvage._jit import njit
from usv_salvage.angles import wrap_angle
from usv_salvage.model import actuate_propeller, advance_components, vessel_derivative
from usv_salvage.params import P_N_MAX
from usv_salvage.salvage.keypoint import body_offset
from usv_salvage.salvage.mission.layout import (
    CS_CAPT_SINCE,
    CS_HAS_T,
    CS_HOLD_PSI,
    CS_KF_INIT,
    CS_KF_REJ,
    CS_KF_SIG,
    CS_KF_ZAGE,
    CS_KF_ZR00,
    CS_KF_ZR01,
    CS_KF_ZR11,
    CS_KF_ZX,
    CS_KF_ZY,
    CS_KVX,
    CS_KVY,
    CS_KX,
    CS_KY,
    CS_LAST_REPLAN,
    CS_MODE,
    CS_NL,
    CS_NR,
    CS_OBS_INIT,
    CS_OBS_PSI,
    CS_OBS_R,
    CS_OBS_UR,
    CS_OBS_VR,
    CS_OBS_WX,
    CS_OBS_WY,
    CS_P0,
    CS_PHASE,
    CS_PLAN_CMIN,
    CS_PLAN_COST,
    CS_PLAN_FEAS,
    CS_R_REF,
    CS_REL_SINCE,
    CS_REPLANS,
    CS_ROLLOUTS,
    CS_SINCE_SEEN,
    CS_T_PREV,
    CS_TH_A,
    CS_TH_D,
    CS_TH_KIND,
    CS_TH_PSI,
    CS_TH_U,
    KIND_GOAL,
    KIND_HOLD,
    MODE_ESCAPE,
    MODE_PLANNED,
    MODE_SCAN,
    MODE_STOP,
    MODE_TRANSIT,
    OUT_ALONG,
    OUT_CAPTURED,
    OUT_CLEAR_EST,
    OUT_CROSS,
    OUT_GOAL_A,
    OUT_GOAL_PSI,
    OUT_MODE,
    OUT_NL,
    OUT_NR,
    OUT_PHASE,
    OUT_PLAN_CMIN,
    OUT_PLAN_COST,
    OUT_POS_STD,
    OUT_PSI_D,
    OUT_RANGE,
    OUT_REJECT,
    OUT_REPLANS,
    OUT_ROLLOUTS,
    OUT_SAT,
    OUT_SEEN,
    OUT_SINCE_SEEN,
    OUT_TVX,
    OUT_TVY,
    OUT_TX,
    OUT_TY,
    OUT_U_D,
    OUT_WX,
    OUT_WY,
    OUT_XB,
    OUT_YB,
    PH_HOLDING,
    PH_LOST,
    PH_RAPID,
    PH_TERMINAL,
    PH_WAITING,
    Q_A_ACC,
    Q_A_DEC,
    Q_A_MAX,
    Q_ALPHA_MAX,
    Q_ALPHA_R,
    Q_AST_L,
    Q_AST_R,
    Q_B,
    Q_BAND_HI,
    Q_BAND_LO,
    Q_C_COMF,
    Q_C_REQ,
    Q_CAPT_CONFIRM,
    Q_D_RESUME,
    Q_D_TERM,
    Q_DA,
    Q_DELAY,
    Q_DPSI,
    Q_DSTAR,
    Q_EL_R,
    Q_EL_U,
    Q_ER_R,
    Q_ER_U,
    Q_EST_ACC,
    Q_EST_BSTD,
    Q_EST_FLOOR,
    Q_EST_GATE,
    Q_EST_REINIT,
    Q_EST_RSTD,
    Q_EST_V0,
    Q_FOV,
    Q_FOV_CENTRE,
    Q_GO_HEADING,
    Q_HORIZON,
    Q_INV00,
    Q_INV01,
    Q_INV10,
    Q_INV11,
    Q_L,
    Q_LA_MIN,
    Q_LA_TIME,
    Q_LEEWAY_MIN,
    Q_LEEWAY_PRIOR,
    Q_LOST,
    Q_NSTEPS,
    Q_OBS_TAU_W,
    Q_R_CAP,
    Q_REL_CONFIRM,
    Q_REPLAN,
    Q_RT,
    Q_RW,
    Q_SCAN_RATE,
    Q_SENSOR_LIMITED,
    Q_SPEED_BLEND,
    Q_STIFF0,
    Q_STIFF1,
    Q_TAIL,
    Q_TAU_POS,
    Q_TAU_PSI,
    Q_TAU_R,
    Q_TAU_U,
    Q_TAU_V,
    Q_THRUST_APPLIED,
    Q_TILT_SPEED,
    Q_U_APP,
    Q_U_ESC,
    Q_U_REV,
    Q_U_STABLE,
    Q_U_TRANSIT,
    Q_UNC_SIGMAS,
    Q_W_CLEAR,
    Q_W_FOV,
    Q_W_INF,
    Q_W_OUT,
    Q_W_POS,
    Q_W_VEL,
)

MAX_CANDIDATES = 24
NEIGHBOURS_PER_PLAN = 2
# Weight of the yaw row against the surge row when the propellers cannot do both this step.
YAW_PRIORITY = 10.0
BIG = 1e18


# --------------------------------------------------------------------------------------------
# Geometry


@njit
def hull_disc_clearance(xb, yb, length_m, beam_m, radius_m):
    """Gap between the L x b hull rectangle (centred on the body origin) and a disc of
    `radius_m` centred at the body-frame point (xb, yb); negative = contact (overlap depth
    bounded by the disc radius inside the rectangle)."""
    dx = max(abs(xb) - 0.5 * length_m, 0.0)
    dy = max(abs(yb) - 0.5 * beam_m, 0.0)
    return math.sqrt(dx * dx + dy * dy) - radius_m


@njit
def in_starboard_workspace(xb, yb, radius_m):
    return xb * xb + yb * yb <= radius_m * radius_m and yb <= 0.0


@njit
def in_field_of_view(x, y, psi, xt, yt, fov_rad, centre_rad):
    """The target's bearing relative to the bow lies within the sensor's field of view."""
    if fov_rad >= 2.0 * math.pi:
        return True
    rel = wrap_angle(math.atan2(yt - y, xt - x) - psi - centre_rad)
    return abs(rel) <= 0.5 * fov_rad


@njit
def tangent_heading(x, y, xt, yt, radius_m):
    """Eq. 18: heading of the tangent from the boat to the circle of `radius_m` around the
    target that leaves the target to starboard (psi_t + pi/2 inside the circle)."""
    dx = xt - x
    dy = yt - y
    l_t = math.sqrt(dx * dx + dy * dy)
    psi_t = math.atan2(dy, dx)
    if l_t <= radius_m:
        return wrap_angle(psi_t + 0.5 * math.pi)
    return wrap_angle(psi_t + math.asin(radius_m / l_t))


# --------------------------------------------------------------------------------------------
# Target filter (constant-velocity Kalman filter, global frame)


@njit
def kf_reset(cs):
    for i in range(4):
        cs[CS_KX + i] = 0.0
    for i in range(16):
        cs[CS_P0 + i] = 0.0
    cs[CS_KF_INIT] = 0.0
    cs[CS_KF_REJ] = 0.0
    cs[CS_KF_SIG] = 0.0


@njit
def _measurement(q, ox, oy, bearing, rng):
    c = math.cos(bearing)
    s = math.sin(bearing)
    zx = ox + rng * c
    zy = oy + rng * s
    sl2 = q[Q_EST_RSTD] ** 2
    sb2 = (rng * q[Q_EST_BSTD]) ** 2
    f2 = q[Q_EST_FLOOR] ** 2
    r00 = c * c * sl2 + s * s * sb2 + f2
    r01 = c * s * (sl2 - sb2)
    r11 = s * s * sl2 + c * c * sb2 + f2
    return zx, zy, r00, r01, r11


@njit
def _kf_init(cs, q, zx, zy, r00, r01, r11, keep_velocity):
    """(Re)start the filter on a measurement; `keep_velocity`: a re-start after consecutive gate
    rejections keeps the velocity estimate and its covariance (the target was found elsewhere,
    it did not change how it drifts)."""
    vx = cs[CS_KVX]
    vy = cs[CS_KVY]
    pvv0 = cs[CS_P0 + 10]
    pvv1 = cs[CS_P0 + 11]
    pvv2 = cs[CS_P0 + 14]
    pvv3 = cs[CS_P0 + 15]
    cs[CS_KX] = zx
    cs[CS_KY] = zy
    for i in range(16):
        cs[CS_P0 + i] = 0.0
    cs[CS_P0 + 0] = r00
    cs[CS_P0 + 1] = r01
    cs[CS_P0 + 4] = r01
    cs[CS_P0 + 5] = r11
    if keep_velocity:
        cs[CS_KVX] = vx
        cs[CS_KVY] = vy
        cs[CS_P0 + 10] = pvv0
        cs[CS_P0 + 11] = pvv1
        cs[CS_P0 + 14] = pvv2
        cs[CS_P0 + 15] = pvv3
    else:
        cs[CS_KVX] = 0.0
        cs[CS_KVY] = 0.0
        v2 = q[Q_EST_V0] ** 2
        cs[CS_P0 + 10] = v2
        cs[CS_P0 + 15] = v2
    cs[CS_KF_INIT] = 1.0
    cs[CS_KF_REJ] = 0.0


@njit
def kf_predict(cs, q, dt):
    if cs[CS_KF_INIT] < 0.5 or dt <= 0.0:
        return
    cs[CS_KX] += dt * cs[CS_KVX]
    cs[CS_KY] += dt * cs[CS_KVY]
    # P <- F P F^T + Q, F = [[I, dt I], [0, I]] (done in place on the 4x4 blocks).
    P = cs[CS_P0:CS_P0 + 16]
    # P F^T: column j += dt * column j+2 for j in (0, 1)
    for i in range(4):
        P[i * 4 + 0] += dt * P[i * 4 + 2]
        P[i * 4 + 1] += dt * P[i * 4 + 3]
    # F (P F^T): row i += dt * row i+2 for i in (0, 1)
    for j in range(4):
        P[0 * 4 + j] += dt * P[2 * 4 + j]
        P[1 * 4 + j] += dt * P[3 * 4 + j]
    cs[CS_KF_ZAGE] += dt
    qa = q[Q_EST_ACC] ** 2
    dt2 = dt * dt
    for i in range(2):
        P[i * 4 + i] += 0.25 * dt2 * dt2 * qa
        P[i * 4 + i + 2] += 0.5 * dt2 * dt * qa
        P[(i + 2) * 4 + i] += 0.5 * dt2 * dt * qa
        P[(i + 2) * 4 + i + 2] += dt2 * qa


@njit
def _agrees(cs, zx, zy, r00, r01, r11, gate):
    """The observation (zx, zy) with covariance r is within `gate` sigmas of the last rejected
    one carried on at the estimated velocity."""
    age = cs[CS_KF_ZAGE]
    a2 = age * age
    P = cs[CS_P0:CS_P0 + 16]
    e0 = zx - (cs[CS_KF_ZX] + age * cs[CS_KVX])
    e1 = zy - (cs[CS_KF_ZY] + age * cs[CS_KVY])
    s00 = r00 + cs[CS_KF_ZR00] + a2 * P[10]
    s01 = r01 + cs[CS_KF_ZR01] + a2 * P[11]
    s11 = r11 + cs[CS_KF_ZR11] + a2 * P[15]
    det = s00 * s11 - s01 * s01
    if not det > 0.0:
        return False
    d2 = (s11 * e0 * e0 - 2.0 * s01 * e0 * e1 + s00 * e1 * e1) / det
    return d2 <= gate * gate


@njit
def kf_update(cs, q, ox, oy, bearing, rng):
    """Fuse one global bearing/range observation; False if the gate rejected it."""
    zx, zy, r00, r01, r11 = _measurement(q, ox, oy, bearing, rng)
    if cs[CS_KF_INIT] < 0.5:
        _kf_init(cs, q, zx, zy, r00, r01, r11, False)
        return True
    P = cs[CS_P0:CS_P0 + 16]
    iy0 = zx - cs[CS_KX]
    iy1 = zy - cs[CS_KY]
    s00 = P[0] + r00
    s01 = P[1] + r01
    s10 = P[4] + r01
    s11 = P[5] + r11
    det = s00 * s11 - s01 * s10
    if not det > 0.0:
        _kf_init(cs, q, zx, zy, r00, r01, r11, False)
        return True
    i00 = s11 / det
    i01 = -s01 / det
    i10 = -s10 / det
    i11 = s00 / det
    d2 = iy0 * (i00 * iy0 + i01 * iy1) + iy1 * (i10 * iy0 + i11 * iy1)
    sig = math.sqrt(max(d2, 0.0))
    cs[CS_KF_SIG] = sig
    if sig > q[Q_EST_GATE]:
        # The target was found elsewhere only if the rejected observations agree with each
        # other (moved on at the estimated velocity, within both observations' noise and the
        # velocity's uncertainty over the interval): random outliers do not, so a run of them
        # never re-starts the filter.
        if cs[CS_KF_REJ] > 0.5 and _agrees(cs, zx, zy, r00, r01, r11, q[Q_EST_GATE]):
            cs[CS_KF_REJ] += 1.0
        else:
            cs[CS_KF_REJ] = 1.0
        cs[CS_KF_ZX] = zx
        cs[CS_KF_ZY] = zy
        cs[CS_KF_ZR00] = r00
        cs[CS_KF_ZR01] = r01
        cs[CS_KF_ZR11] = r11
        cs[CS_KF_ZAGE] = 0.0
        if cs[CS_KF_REJ] >= q[Q_EST_REINIT] - 0.5:
            _kf_init(cs, q, zx, zy, r00, r01, r11, True)
            return True
        return False
    cs[CS_KF_REJ] = 0.0
    # K = P H^T S^-1 (4 x 2): P's first two columns times S^-1.
    K = np.empty(8)
    for i in range(4):
        a = P[i * 4 + 0]
        b = P[i * 4 + 1]
        K[i * 2 + 0] = a * i00 + b * i10
        K[i * 2 + 1] = a * i01 + b * i11
    for i in range(4):
        cs[CS_KX + i] += K[i * 2 + 0] * iy0 + K[i * 2 + 1] * iy1
    # Joseph form: P = (I - K H) P (I - K H)^T + K R K^T.
    A = np.empty(16)
    for i in range(4):
        for j in range(4):
            a = 1.0 if i == j else 0.0
            if j == 0:
                a -= K[i * 2 + 0]
            elif j == 1:
                a -= K[i * 2 + 1]
            A[i * 4 + j] = a
    T = np.empty(16)
    for i in range(4):
        for j in range(4):
            acc = 0.0
            for k in range(4):
                acc += A[i * 4 + k] * P[k * 4 + j]
            T[i * 4 + j] = acc
    for i in range(4):
        for j in range(4):
            acc = 0.0
            for k in range(4):
                acc += T[i * 4 + k] * A[j * 4 + k]
            ki0 = K[i * 2 + 0]
            ki1 = K[i * 2 + 1]
            kj0 = K[j * 2 + 0]
            kj1 = K[j * 2 + 1]
            acc += ki0 * (r00 * kj0 + r01 * kj1) + ki1 * (r01 * kj0 + r11 * kj1)
            P[i * 4 + j] = acc
    return True


@njit
def kf_position_std(cs):
    return math.sqrt(max(0.5 * (cs[CS_P0 + 0] + cs[CS_P0 + 5]), 0.0))


@njit
def kf_velocity_std(cs):
    return math.sqrt(max(0.5 * (cs[CS_P0 + 10] + cs[CS_P0 + 15]), 0.0))


# --------------------------------------------------------------------------------------------
# Water observer


@njit
def stiffness_substeps(q, speed_mps, h_s):
    """RK4 sub-steps for a step h_s: |lambda h| <= 2 for the model's stiffest mode at this
    speed through the water (lambda = stiffness0 + stiffness1 |u|, fitted from the model's
    Jacobian), inside RK4's stability interval (2.79) with a margin."""
    lam = q[Q_STIFF0] + q[Q_STIFF1] * abs(speed_mps)
    n = int(math.ceil(0.5 * lam * h_s))
    return min(max(n, 1), 20)


@njit
def observer_step(cs, q, p, psi, u, v, r, dt):
    """Advance the through-water velocity with the model under the propeller speeds of the last
    period, then low-pass what the measured velocity has on top of it as the water velocity.
    Without the thrust applied (`thrust_applied` false) there is nothing to replay: still water."""
    if q[Q_THRUST_APPLIED] < 0.5:
        cs[CS_OBS_INIT] = 1.0
        return
    if cs[CS_OBS_INIT] < 0.5:
        cs[CS_OBS_UR] = u
        cs[CS_OBS_VR] = v
        cs[CS_OBS_WX] = 0.0
        cs[CS_OBS_WY] = 0.0
        cs[CS_OBS_PSI] = psi
        cs[CS_OBS_R] = r
        cs[CS_OBS_INIT] = 1.0
        return
    if dt > 0.0:
        n_sub = stiffness_substeps(q, cs[CS_OBS_UR], dt)
        _x, _y, _psi, ur, vr, _r = advance_components(
            0.0, 0.0, cs[CS_OBS_PSI], cs[CS_OBS_UR], cs[CS_OBS_VR], cs[CS_OBS_R],
            cs[CS_NL], cs[CS_NR], p, 0.0, 0.0, dt, n_sub)
        if math.isfinite(ur) and math.isfinite(vr):
            cs[CS_OBS_UR] = ur
            cs[CS_OBS_VR] = vr
        else:
            cs[CS_OBS_UR] = u
            cs[CS_OBS_VR] = v
        c = math.cos(psi)
        s = math.sin(psi)
        eu = u - cs[CS_OBS_UR]
        ev = v - cs[CS_OBS_VR]
        wx = c * eu - s * ev
        wy = s * eu + c * ev
        a = dt / (q[Q_OBS_TAU_W] + dt)
        cs[CS_OBS_WX] += a * (wx - cs[CS_OBS_WX])
        cs[CS_OBS_WY] += a * (wy - cs[CS_OBS_WY])
    cs[CS_OBS_PSI] = psi
    cs[CS_OBS_R] = r


# --------------------------------------------------------------------------------------------
# Policy and inner law


@njit
def _profile(e_m, cap_mps, decel_mps2, delay_s, tau_s):
    """Speed from which the boat can still stop within |e|: e = v T + v^2 / (2 a) (the actuator
    delay T, then the deceleration a), linear near zero (e / tau), capped; signed like e."""
    d = abs(e_m)
    mag = min(cap_mps, decel_mps2 * (math.sqrt(delay_s * delay_s + 2.0 * d / decel_mps2) - delay_s),
              d / tau_s)
    return mag if e_m >= 0.0 else -mag


@njit
def policy_command(kind, th_psi, th_d, th_a, th_u, x, y, psi, u, v, xt, yt, vtx, vty, wx, wy,
                   sig_p, sig_v, q):
    """(psi_d, desired surge acceleration, desired surge speed (report), cross-track error,
    along-track error) of one policy.

    GOAL: a desired velocity relative to the target from the goal geometry (along the goal
    line: the stopping profile of the along-track distance, astern at most reverse_speed;
    across: LOS-like, the along speed times y_e / lookahead, plus a slow creep so that a
    lateral offset is corrected at the goal too), capped at th_u. The boat has no lateral
    thrust, so the velocity is steered with the thrust axis: the heading is the preferred one
    (the desired relative course while moving, the goal heading when slow) tilted towards the
    velocity error across it, by atan(error / (tilt_speed + |error along| + |desired speed|)),
    tilt_speed the target's leeway scale: a crab-angle correction at speed, a turn into a
    sideways slide at rest (a drift across the hull of the size the target has turns the bow
    45 degrees); the surge acceleration is the desired acceleration projected on the actual
    heading."""
    c = math.cos(psi)
    s = math.sin(psi)
    tau = q[Q_TAU_U]
    u_w = wx * c + wy * s                     # water velocity along the heading
    if kind == KIND_HOLD:
        a_u = (u_w + th_u - u) / tau
        a_u = max(a_u, (u_w - q[Q_U_REV] - u) / tau)
        return th_psi, a_u, u_w + th_u, 0.0, 0.0
    cg = math.cos(th_psi)
    sg = math.sin(th_psi)
    gx = xt - (th_a * cg + th_d * sg)
    gy = yt - (th_a * sg - th_d * cg)
    ex = gx - x
    ey = gy - y
    e_a = ex * cg + ey * sg               # > 0: the goal is ahead along the line
    y_e = ex * sg - ey * cg               # > 0: the boat is left of the line
    u_a = max(_profile(e_a, th_u, q[Q_A_DEC], q[Q_DELAY], q[Q_TAU_POS]), -q[Q_U_REV])
    # boat velocity over ground and relative to the target
    ux = u * c - v * s
    uy = u * s + v * c
    rel = math.sqrt((ux - vtx) ** 2 + (uy - vty) ** 2)
    delta = max(q[Q_LA_MIN], rel * q[Q_LA_TIME])
    u_l = -abs(u_a) * y_e / delta + _profile(-y_e, q[Q_U_REV], q[Q_A_DEC], q[Q_DELAY],
                                              q[Q_TAU_POS])
    mag = math.sqrt(u_a * u_a + u_l * u_l)
    if mag > th_u:
        u_a *= th_u / mag
        u_l *= th_u / mag
        mag = th_u
    # desired velocity over ground
    vdx = vtx + u_a * cg - u_l * sg
    vdy = vty + u_a * sg + u_l * cg
    # preferred heading: the course of the desired relative motion (bow first when going ahead,
    # stern first when backing), the goal heading when slow
    if u_a >= 0.0:
        chi = math.atan2(u_l, u_a)
    else:
        chi = math.atan2(-u_l, -u_a)
    wgt = min(mag / q[Q_SPEED_BLEND], 1.0)
    psi_pref = wrap_angle(th_psi + wgt * chi)
    cp = math.cos(psi_pref)
    sp = math.sin(psi_pref)
    dvx = vdx - ux
    dvy = vdy - uy
    par = dvx * cp + dvy * sp
    perp = -dvx * sp + dvy * cp
    sgn = 1.0 if par >= 0.0 else -1.0
    tilt = math.atan2(sgn * perp, q[Q_TILT_SPEED] + abs(par) + mag)
    psi_d = wrap_angle(psi_pref + tilt)
    a_u = (dvx * c + dvy * s) / tau
    a_u = max(a_u, (u_w - q[Q_U_REV] - u) / tau)      # never astern faster than reverse_speed
    return psi_d, a_u, vdx * c + vdy * s, y_e, e_a


@njit
def inner_command(psi_d, a_u, psi, u, v, r, n_l_now, n_r_now, r_ref, dt, full, wx, wy, q, p):
    """Propeller speeds that make the model turn to psi_d with surge acceleration a_u (see the
    module docstring), and the new yaw-rate reference. `r_ref` is the previous one: the
    reference is slewed at the planned yaw acceleration (a reference the boat can follow) and
    fed forward; `full`: use the boat's whole capability (escapes), else the planned fraction."""
    e = wrap_angle(psi_d - psi)
    alpha = q[Q_ALPHA_MAX] if full else q[Q_ALPHA_R]
    r_d = _profile(e, q[Q_R_CAP], q[Q_ALPHA_R], q[Q_DELAY], q[Q_TAU_PSI])
    r_new = r_d
    a_r = (r_d - r) / q[Q_TAU_R]
    a_r = min(max(a_r, -alpha), alpha)
    # Surge: at most the planned fraction of what the thrust can do (headroom for yaw); no
    # acceleration away from rest along a heading still far from the desired one (turn first,
    # then go: at speed a turn of this hull swings its velocity into sideslip).
    k_go = max(0.0, 1.0 - abs(e) / q[Q_GO_HEADING])
    if (a_u > 0.0 and u >= 0.0) or (a_u < 0.0 and u <= 0.0):
        a_u *= k_go
    a_max = q[Q_A_MAX] if full else q[Q_A_ACC]
    a_u = min(max(a_u, -a_max), a_max)
    f = vessel_derivative(psi, u, v, r, 0.0, 0.0, p, wx, wy)
    bu = a_u - f[3]
    br = a_r - f[5]
    # Effect of g = n|n| (ahead units) of each propeller on (du, dr): columns el, er.
    gl = q[Q_INV00] * bu + q[Q_INV01] * br
    gr = q[Q_INV10] * bu + q[Q_INV11] * br
    # A propeller astern is weaker by its astern ratio: re-solve with the right columns.
    al = 1.0 if gl >= 0.0 else q[Q_AST_L]
    ar = 1.0 if gr >= 0.0 else q[Q_AST_R]
    if al != 1.0 or ar != 1.0:
        m00 = q[Q_EL_U] * al
        m01 = q[Q_ER_U] * ar
        m10 = q[Q_EL_R] * al
        m11 = q[Q_ER_R] * ar
        det = m00 * m11 - m01 * m10
        if det != 0.0:
            xl = (m11 * bu - m01 * br) / det
            xr = (-m10 * bu + m00 * br) / det
            if (xl >= 0.0) == (gl >= 0.0) and (xr >= 0.0) == (gr >= 0.0):
                gl = xl * al
                gr = xr * ar
    # What the propellers can reach within this step (saturation, lag, rate limit: the actuator
    # kernel itself), as a box in g: yaw first, then surge, inside that box.
    lo_nl = actuate_propeller(-p[P_N_MAX], n_l_now, p, dt)
    hi_nl = actuate_propeller(p[P_N_MAX], n_l_now, p, dt)
    lo_nr = actuate_propeller(-p[P_N_MAX], n_r_now, p, dt)
    hi_nr = actuate_propeller(p[P_N_MAX], n_r_now, p, dt)
    lo_l = _g_of(lo_nl, q[Q_AST_L])
    hi_l = _g_of(hi_nl, q[Q_AST_L])
    lo_r = _g_of(lo_nr, q[Q_AST_R])
    hi_r = _g_of(hi_nr, q[Q_AST_R])
    sat = False
    if gl > hi_l or gl < lo_l or gr > hi_r or gr < lo_r:
        sat = True
        gl, gr = _allocate(bu, br, lo_l, hi_l, lo_r, hi_r, a_max, alpha, q)
    n_l = _n_of(gl, q[Q_AST_L])
    n_r = _n_of(gr, q[Q_AST_R])
    return (_command_for(n_l, n_l_now, p, dt), _command_for(n_r, n_r_now, p, dt), sat, r_new)


@njit
def _edge(fixed, b0, b1, c00, c01, c10, c11, w0, w1, lo, hi):
    """Best free coordinate on one edge of the box: minimise
    w0 (c00 fixed + c01 z - b0)^2 + w1 (c10 fixed + c11 z - b1)^2 over z in [lo, hi]."""
    den = w0 * c01 * c01 + w1 * c11 * c11
    if den <= 0.0:
        return lo
    z = (w0 * c01 * (b0 - c00 * fixed) + w1 * c11 * (b1 - c10 * fixed)) / den
    return min(max(z, lo), hi)


@njit
def _allocate(bu, br, lo_l, hi_l, lo_r, hi_r, a_max, alpha, q):
    """The reachable (g_l, g_r) closest to the demand (bu, br) in the weighted sense
    (du / a_max)^2 + YAW_PRIORITY (dr / alpha)^2: a box-constrained least-squares problem in
    two variables (the optimum is on an edge when the unconstrained one is outside the box)."""
    wu = 1.0 / (a_max * a_max)
    wr = YAW_PRIORITY / (alpha * alpha)
    eu_l = q[Q_EL_U]
    eu_r = q[Q_ER_U]
    er_l = q[Q_EL_R]
    er_r = q[Q_ER_R]
    best = BIG
    bl = lo_l
    bgr = lo_r
    for k in range(4):
        if k < 2:
            gl = lo_l if k == 0 else hi_l
            gr = _edge(gl, bu, br, eu_l, eu_r, er_l, er_r, wu, wr, lo_r, hi_r)
        else:
            gr = lo_r if k == 2 else hi_r
            gl = _edge(gr, bu, br, eu_r, eu_l, er_r, er_l, wu, wr, lo_l, hi_l)
        du = eu_l * gl + eu_r * gr - bu
        dr = er_l * gl + er_r * gr - br
        j = wu * du * du + wr * dr * dr
        if j < best:
            best = j
            bl = gl
            bgr = gr
    return bl, bgr


@njit
def _g_of(n, astern_ratio):
    """Thrust in ahead units of n|n| (astern weaker by its ratio): monotone in n."""
    return n * n if n >= 0.0 else -astern_ratio * n * n


@njit
def _n_of(g, astern_ratio):
    return math.sqrt(g) if g >= 0.0 else -math.sqrt(-g / astern_ratio)


@njit
def _command_for(n_target, n_now, p, dt):
    """The command whose actuator response after dt is n_target (within the reachable range):
    the actuator is linear in the command there (a first-order lag, or none), so one probe of
    the kernel gives its gain."""
    n_max = p[P_N_MAX]
    eps = 1e-3 * n_max
    probe = actuate_propeller(n_now + eps, n_now, p, dt) - n_now
    gain = probe / eps
    if gain >= 1.0 - 1e-9 or gain <= 1e-6:
        cmd = n_target
    else:
        cmd = n_now + (n_target - n_now) / gain
    return min(max(cmd, -n_max), n_max)


# --------------------------------------------------------------------------------------------
# Planner


@njit
def _running_cost(xb, yb, rel_speed, c, q):
    """Cost rate (per second) of one predicted state."""
    half = 0.5 * (q[Q_BAND_HI] - q[Q_BAND_LO])
    ex = xb / half
    ey = (-yb - q[Q_DSTAR]) / half
    cost = q[Q_W_POS] * (ex * ex + ey * ey)
    if not in_starboard_workspace(xb, yb, q[Q_RW]):
        cost += q[Q_W_OUT]
    sv = rel_speed / q[Q_U_APP]
    cost += q[Q_W_VEL] * sv * sv
    span = q[Q_C_COMF] - q[Q_C_REQ]
    if c < q[Q_C_COMF] and span > 0.0:
        z = (q[Q_C_COMF] - c) / span
        cost += q[Q_W_CLEAR] * z * z
    if q[Q_SENSOR_LIMITED] > 0.5:
        rel = wrap_angle(math.atan2(yb, xb) - q[Q_FOV_CENTRE])
        if abs(rel) > 0.5 * q[Q_FOV]:
            cost += q[Q_W_FOV]
    return cost


@njit
def rollout(kind, th_psi, th_d, th_a, th_u, x, y, psi, u, v, r, n_l, n_r, r_ref, xt, yt, vtx, vty,
            wx, wy, radius_m, sig_p, sig_v, q, p, bound, cost0):
    """Predicted (objective, minimum clearance, minimum clearance after the actuator delay,
    completed, stable) of one candidate policy; cost0: the cost it starts with (the switching
    cost of leaving the previous choice). The second minimum leaves out what no choice can
    change any more (the propellers take `actuator_delay_s` to answer): the fallback's measure.
    `stable`: after that delay the surge through the water never goes astern faster than
    `astern_stable_mps`."""
    n_steps = int(q[Q_NSTEPS])
    h = q[Q_HORIZON] / n_steps
    L = q[Q_L]
    B = q[Q_B]
    half_diag = 0.5 * math.sqrt(L * L + B * B)
    c_req = q[Q_C_REQ]
    xb, yb = body_offset(x, y, psi, xt, yt)
    c_prev = hull_disc_clearance(xb, yb, L, B, radius_m)
    cmin = c_prev
    cmin_ctrl = BIG
    cost = cost0
    pen = q[Q_W_INF] * max(0.0, c_req - cmin)
    stable = True
    for _k in range(n_steps):
        psi_d, a_u, _ud, _ye, _ea = policy_command(kind, th_psi, th_d, th_a, th_u, x, y, psi, u, v,
                                                   xt, yt, vtx, vty, wx, wy, sig_p, sig_v, q)
        cmd_l, cmd_r, _sat, r_ref = inner_command(psi_d, a_u, psi, u, v, r, n_l, n_r, r_ref, h,
                                                  kind == KIND_HOLD, wx, wy, q, p)
        n_l = actuate_propeller(cmd_l, n_l, p, h)
        n_r = actuate_propeller(cmd_r, n_r, p, h)
        n_sub = stiffness_substeps(q, u - (wx * math.cos(psi) + wy * math.sin(psi)), h)
        x, y, psi, u, v, r = advance_components(x, y, psi, u, v, r, n_l, n_r, p, wx, wy, h, n_sub)
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(psi) and math.isfinite(u)
                and math.isfinite(v) and math.isfinite(r)):
            return BIG, -BIG, -BIG, False, False
        if (_k + 1) * h > q[Q_DELAY] and u - (wx * math.cos(psi) + wy * math.sin(psi)) < -q[Q_U_STABLE]:
            stable = False
        xt += vtx * h
        yt += vty * h
        xb, yb = body_offset(x, y, psi, xt, yt)
        c = hull_disc_clearance(xb, yb, L, B, radius_m)
        # Swept bound between the two samples: no hull point moves faster relative to the
        # target than |v_boat - v_target| + |r| x half-diagonal.
        cs_ = math.cos(psi)
        sn_ = math.sin(psi)
        rvx = u * cs_ - v * sn_ - vtx
        rvy = u * sn_ + v * cs_ - vty
        rel = math.sqrt(rvx * rvx + rvy * rvy)
        c_lb = min(c, c_prev) - 0.5 * h * (rel + abs(r) * half_diag)
        if c_lb < cmin:
            cmin = c_lb
            pen = q[Q_W_INF] * max(0.0, c_req - cmin)
        if (_k + 1) * h > q[Q_DELAY] and c_lb < cmin_ctrl:
            cmin_ctrl = c_lb
        c_prev = c
        cost += h * _running_cost(xb, yb, rel, c, q)
        if cost + pen >= bound:
            return cost + pen, cmin, cmin_ctrl, False, stable
    # Cost-to-go, from where the boat comes to rest if it brakes now (the rest point: its surge
    # stopped within the planned stopping distance, its sway coasting out over the sway time
    # constant, both through the water) to where the candidate settles (GOAL: its goal pose;
    # HOLD: the rest point itself): the time to get there at the approach speed, then the
    # settled state held for tail_s.
    cs_ = math.cos(psi)
    sn_ = math.sin(psi)
    u_r = u - (wx * cs_ + wy * sn_)
    v_r = v - (-wx * sn_ + wy * cs_)
    d_u = abs(u_r) * q[Q_DELAY] + 0.5 * u_r * u_r / q[Q_A_DEC]
    if u_r < 0.0:
        d_u = -d_u
    d_v = v_r * q[Q_TAU_V]
    xr = x + d_u * cs_ - d_v * sn_
    yr = y + d_u * sn_ + d_v * cs_
    if kind == KIND_GOAL:
        cg = math.cos(th_psi)
        sg = math.sin(th_psi)
        gx = xt - (th_a * cg + th_d * sg)
        gy = yt - (th_a * sg - th_d * cg)
        ttg = math.sqrt((gx - xr) ** 2 + (gy - yr) ** 2) / q[Q_U_APP]
        xs = th_a
        ys = -th_d
    else:
        xs, ys = body_offset(xr, yr, psi, xt, yt)
        ttg = abs(math.sqrt(xs * xs + ys * ys) - q[Q_DSTAR]) / q[Q_U_APP]
        if ys > 0.0:
            ttg += math.pi * q[Q_DSTAR] / q[Q_U_APP]
    c_s = hull_disc_clearance(xs, ys, L, B, radius_m)
    cost += q[Q_TAIL] * _running_cost(xs, ys, 0.0, c_s, q) + q[Q_W_OUT] * ttg
    return cost + pen, cmin, cmin_ctrl, True, stable


@njit
def _nominal_heading(x, y, xt, yt, q):
    """The paper's key-point reference (eq. 18): the tangent heading of the hold circle."""
    return tangent_heading(x, y, xt, yt, q[Q_DSTAR])


@njit
def _add_neighbours(cand, n, nb, m, first, j0, j1, u_cap):
    """Append neighbours j0..j1-1 of the m in `nb` (goal heading, distance, along offset), taken
    in the rotation that starts at `first`, as GOAL candidates; returns the new count."""
    for j in range(j0, j1):
        i = (first + j) % m
        cand[n, 0] = KIND_GOAL
        cand[n, 1] = nb[i, 0]
        cand[n, 2] = nb[i, 1]
        cand[n, 3] = nb[i, 2]
        cand[n, 4] = u_cap
        n += 1
    return n


@njit
def plan(cs, q, p, t, x, y, psi, u, v, r, xt, yt, vtx, vty, wx, wy, radius_m, sig_p, sig_v):
    """Choose the policy for the next period(s): see the module docstring."""
    cand = np.empty((MAX_CANDIDATES, 5))
    n = 0
    d_star = q[Q_DSTAR]
    u_cap = q[Q_U_APP]
    # 1. the previous choice (warm start), if it was a goal policy
    if cs[CS_TH_KIND] == KIND_GOAL and cs[CS_REPLANS] > 0.0:
        cand[n, 0] = KIND_GOAL
        cand[n, 1] = cs[CS_TH_PSI]
        cand[n, 2] = cs[CS_TH_D]
        cand[n, 3] = cs[CS_TH_A]
        cand[n, 4] = u_cap
        n += 1
    # 2. the key-point reference (unless the warm start is it, to a small fraction of a step)
    psi_kp = _nominal_heading(x, y, xt, yt, q)
    same = (n == 1 and cand[0, 2] == d_star and cand[0, 3] == 0.0
            and abs(wrap_angle(cand[0, 1] - psi_kp)) < 0.1 * q[Q_DPSI])
    if not same:
        cand[n, 0] = KIND_GOAL
        cand[n, 1] = psi_kp
        cand[n, 2] = d_star
        cand[n, 3] = 0.0
        cand[n, 4] = u_cap
        n += 1
    # 3. neighbours of the warm start (or of the reference): two per re-plan, in turn
    base = 0
    nb = np.empty((8, 4))
    m = 0
    for sgn in (-1.0, 1.0):
        nb[m, 0] = wrap_angle(cand[base, 1] + sgn * q[Q_DPSI])
        nb[m, 1] = cand[base, 2]
        nb[m, 2] = cand[base, 3]
        m += 1
        nb[m, 0] = cand[base, 1]
        nb[m, 1] = cand[base, 2]
        nb[m, 2] = cand[base, 3] + sgn * q[Q_DA]
        m += 1
    # 4. leeway-aligned hold headings: the target's drift through the water along the hull
    lx = vtx - wx
    ly = vty - wy
    if math.sqrt(lx * lx + ly * ly) > q[Q_LEEWAY_MIN]:
        course = math.atan2(ly, lx)
        for off in (0.0, math.pi):
            nb[m, 0] = wrap_angle(course + off)
            nb[m, 1] = d_star
            nb[m, 2] = 0.0
            m += 1
    # the warm start re-centred (a = 0, d = hold_abeam) when it is offset or stands off
    if cand[base, 3] != 0.0 or cand[base, 2] != d_star:
        nb[m, 0] = cand[base, 1]
        nb[m, 1] = d_star
        nb[m, 2] = 0.0
        m += 1
    first = int(cs[CS_REPLANS]) * NEIGHBOURS_PER_PLAN
    n_first = min(NEIGHBOURS_PER_PLAN, m)
    n = _add_neighbours(cand, n, nb, m, first, 0, n_first, u_cap)
    # Choice: the feasible candidate of lowest cost; rollouts are cut against the best feasible
    # one only. Stages, each only while nothing is feasible: the goal candidates of this cycle,
    # the rest of the neighbours, the stand-off goals, the escapes; then the fallback: the
    # candidate whose clearance after the actuator delay (what a choice can still change) is
    # largest.
    best = BIG
    best_i = -1
    best_cmin = -BIG
    best_feas = False
    safest_i = -1
    safest_c = -BIG
    safest_cmin = -BIG
    rollouts = 0
    c_req = q[Q_C_REQ]
    lo = 0
    for stage in range(4):
        if stage == 1:
            n = _add_neighbours(cand, n, nb, m, first, n_first, m, u_cap)
        elif stage == 2:
            # Stand-off goals: the warm start's heading and two turned from it, half a boat
            # length and a boat length farther out (back off, then come in again).
            for dd in (0.5 * q[Q_L], q[Q_L]):
                for off in (0.0, -2.0 * q[Q_DPSI], 2.0 * q[Q_DPSI]):
                    cand[n, 0] = KIND_GOAL
                    cand[n, 1] = wrap_angle(cand[base, 1] + off)
                    cand[n, 2] = cand[base, 2] + dd
                    cand[n, 3] = 0.0
                    cand[n, 4] = u_cap
                    n += 1
        elif stage == 3:
            # Escapes: astern, ahead, turning in place either way (from the present heading).
            for k in range(4):
                cand[n, 0] = KIND_HOLD
                cand[n, 2] = 0.0
                cand[n, 3] = 0.0
                if k == 0:
                    cand[n, 1] = psi
                    cand[n, 4] = -q[Q_U_REV]
                elif k == 1:
                    cand[n, 1] = psi
                    cand[n, 4] = q[Q_U_ESC]
                else:
                    cand[n, 1] = wrap_angle(psi + (0.5 * math.pi if k == 2 else -0.5 * math.pi))
                    cand[n, 4] = 0.0
                n += 1
        for i in range(lo, n):
            obj, cmin, c_ctrl, done, stable = rollout(cand[i, 0], cand[i, 1], cand[i, 2], cand[i, 3],
                                              cand[i, 4], x, y, psi, u, v, r, cs[CS_NL], cs[CS_NR],
                                              cs[CS_R_REF], xt, yt, vtx, vty, wx, wy, radius_m,
                                              sig_p, sig_v, q, p, best, 0.0)
            rollouts += 1
            if not done:
                continue
            if cmin >= c_req and stable and obj < best:
                best = obj
                best_i = i
                best_cmin = cmin
                best_feas = True
            if c_ctrl >= BIG:
                c_ctrl = cmin
            if c_ctrl > safest_c:
                safest_c = c_ctrl
                safest_i = i
                safest_cmin = cmin
        lo = n
        if best_feas:
            break
    if not best_feas:
        best_i = safest_i
        best_cmin = safest_cmin
    if best_i < 0:
        best_i = 0
    cs[CS_TH_KIND] = cand[best_i, 0]
    cs[CS_TH_PSI] = cand[best_i, 1]
    cs[CS_TH_D] = cand[best_i, 2]
    cs[CS_TH_A] = cand[best_i, 3]
    cs[CS_TH_U] = cand[best_i, 4]
    cs[CS_LAST_REPLAN] = t
    cs[CS_REPLANS] += 1.0
    cs[CS_ROLLOUTS] += rollouts
    cs[CS_PLAN_COST] = best if best < BIG else -1.0
    cs[CS_PLAN_CMIN] = best_cmin
    cs[CS_PLAN_FEAS] = 1.0 if best_feas else 0.0
    cs[CS_MODE] = MODE_ESCAPE if cand[best_i, 0] == KIND_HOLD else MODE_PLANNED


# --------------------------------------------------------------------------------------------
# One control period


@njit
def _set_phase(cs, phase):
    if cs[CS_PHASE] != phase:
        cs[CS_PHASE] = phase
        cs[CS_CAPT_SINCE] = -1.0
        cs[CS_REL_SINCE] = -1.0
        return True
    return False


@njit
def mission_step(cs, q, p, t, x, y, psi, u, v, r, has_meas, bearing_g, range_m, dt, out):
    """One control period (see the module docstring). `has_meas`: a valid observation (global
    bearing, range from the body origin) came this period; the caller has validated it."""
    # 1. target filter
    kf_predict(cs, q, dt)
    seen = False
    reject = 0.0
    if has_meas:
        if cs[CS_SINCE_SEEN] > q[Q_LOST]:
            kf_reset(cs)
        if kf_update(cs, q, x, y, bearing_g, range_m):
            seen = True
        else:
            reject = 5.0
    cs[CS_SINCE_SEEN] = 0.0 if seen else cs[CS_SINCE_SEEN] + dt
    has_est = cs[CS_KF_INIT] > 0.5 and cs[CS_SINCE_SEEN] <= q[Q_LOST] + 1e-9
    # 2. water observer
    observer_step(cs, q, p, psi, u, v, r, dt)
    wx = cs[CS_OBS_WX]
    wy = cs[CS_OBS_WY]
    xt = cs[CS_KX]
    yt = cs[CS_KY]
    # A floating target drifts with the water (section 2.1): the velocity the policy and the
    # planner use is the water's plus the estimated drift through it, shrunk by how uncertain
    # the estimate is against a prior leeway scale (a just-started filter says "moves with the
    # water", a settled one says what it measured).
    sv2 = 0.5 * (cs[CS_P0 + 10] + cs[CS_P0 + 15])
    k_v = q[Q_LEEWAY_PRIOR] ** 2 / (q[Q_LEEWAY_PRIOR] ** 2 + sv2)
    vtx = wx + k_v * (cs[CS_KVX] - wx)
    vty = wy + k_v * (cs[CS_KVY] - wy)
    dist = math.sqrt((xt - x) ** 2 + (yt - y) ** 2)
    xb, yb = body_offset(x, y, psi, xt, yt)
    captured = has_est and in_starboard_workspace(xb, yb, q[Q_RW])
    sig = kf_position_std(cs)
    sig_v = kf_velocity_std(cs)
    radius = q[Q_RT] + q[Q_UNC_SIGMAS] * sig
    # 3. phase
    ph = cs[CS_PHASE]
    if not has_est:
        if ph != PH_WAITING and ph != PH_LOST:
            _set_phase(cs, PH_LOST)
            cs[CS_HOLD_PSI] = psi
    elif ph == PH_WAITING or ph == PH_LOST:
        if dist > q[Q_D_TERM]:
            _set_phase(cs, PH_RAPID)
        else:
            _set_phase(cs, PH_TERMINAL)
            cs[CS_LAST_REPLAN] = -BIG
            cs[CS_REPLANS] = 0.0
    elif ph == PH_RAPID:
        if dist <= q[Q_D_TERM]:
            _set_phase(cs, PH_TERMINAL)
            cs[CS_LAST_REPLAN] = -BIG
            cs[CS_REPLANS] = 0.0
    else:
        if dist > q[Q_D_RESUME]:
            _set_phase(cs, PH_RAPID)
        elif ph == PH_TERMINAL:
            if captured:
                if cs[CS_CAPT_SINCE] < 0.0:
                    cs[CS_CAPT_SINCE] = t
                if t - cs[CS_CAPT_SINCE] >= q[Q_CAPT_CONFIRM] - 1e-9:
                    _set_phase(cs, PH_HOLDING)
            else:
                cs[CS_CAPT_SINCE] = -1.0
        elif ph == PH_HOLDING:
            if not captured:
                if cs[CS_REL_SINCE] < 0.0:
                    cs[CS_REL_SINCE] = t
                if t - cs[CS_REL_SINCE] >= q[Q_REL_CONFIRM] - 1e-9:
                    _set_phase(cs, PH_TERMINAL)
            else:
                cs[CS_REL_SINCE] = -1.0
    ph = cs[CS_PHASE]
    # 4. command
    cross = 0.0
    along = 0.0
    sat = False
    if ph == PH_WAITING:
        if q[Q_SENSOR_LIMITED] > 0.5:
            # Turn in place at the scan rate to sweep the field of view over the water.
            cs[CS_MODE] = MODE_SCAN
            psi_d = wrap_angle(psi + q[Q_SCAN_RATE] * q[Q_TAU_PSI])
            u_w = wx * math.cos(psi) + wy * math.sin(psi)
            u_d = u_w
            cmd_l, cmd_r, sat, cs[CS_R_REF] = inner_command(psi_d, (u_w - u) / q[Q_TAU_U], psi, u, v,
                                                            r, cs[CS_NL], cs[CS_NR], cs[CS_R_REF],
                                                            dt, False, wx, wy, q, p)
        else:
            cs[CS_MODE] = MODE_STOP
            psi_d = psi
            u_d = 0.0
            cmd_l = 0.0
            cmd_r = 0.0
            cs[CS_R_REF] = r
    elif ph == PH_LOST:
        cs[CS_MODE] = MODE_STOP
        psi_hold = cs[CS_HOLD_PSI]
        half_diag = 0.5 * math.sqrt(q[Q_L] ** 2 + q[Q_B] ** 2)
        if q[Q_SENSOR_LIMITED] > 0.5 and dist > half_diag + radius + q[Q_C_COMF]:
            # Look for it: turn in place (clear of the estimate) to bring the estimated bearing
            # to the middle of the field of view.
            cs[CS_MODE] = MODE_SCAN
            psi_hold = wrap_angle(math.atan2(yt - y, xt - x) - q[Q_FOV_CENTRE])
        psi_d, a_u, u_d, _c, _a = policy_command(KIND_HOLD, psi_hold, 0.0, 0.0, 0.0, x, y, psi,
                                                 u, v, xt, yt, vtx, vty, wx, wy, sig, sig_v, q)
        full = True
        cmd_l, cmd_r, sat, cs[CS_R_REF] = inner_command(psi_d, a_u, psi, u, v, r, cs[CS_NL],
                                                        cs[CS_NR], cs[CS_R_REF], dt, full, wx, wy,
                                                        q, p)
    else:
        if ph == PH_RAPID:
            cs[CS_MODE] = MODE_TRANSIT
            cs[CS_TH_KIND] = KIND_GOAL
            cs[CS_TH_PSI] = _nominal_heading(x, y, xt, yt, q)
            cs[CS_TH_D] = q[Q_DSTAR]
            cs[CS_TH_A] = 0.0
            cs[CS_TH_U] = q[Q_U_TRANSIT]
        elif t - cs[CS_LAST_REPLAN] >= q[Q_REPLAN] - 1e-9:
            plan(cs, q, p, t, x, y, psi, u, v, r, xt, yt, vtx, vty, wx, wy, radius, sig, sig_v)
        psi_d, a_u, u_d, cross, along = policy_command(cs[CS_TH_KIND], cs[CS_TH_PSI], cs[CS_TH_D],
                                                       cs[CS_TH_A], cs[CS_TH_U], x, y, psi, u, v,
                                                       xt, yt, vtx, vty, wx, wy, sig, sig_v, q)
        full = cs[CS_TH_KIND] == KIND_HOLD
        cmd_l, cmd_r, sat, cs[CS_R_REF] = inner_command(psi_d, a_u, psi, u, v, r, cs[CS_NL],
                                                        cs[CS_NR], cs[CS_R_REF], dt, full, wx, wy,
                                                        q, p)
    # 5. the propellers as the actuators will have them (for the observer and the planner)
    cs[CS_NL] = actuate_propeller(cmd_l, cs[CS_NL], p, dt)
    cs[CS_NR] = actuate_propeller(cmd_r, cs[CS_NR], p, dt)
    out[OUT_NL] = cmd_l
    out[OUT_NR] = cmd_r
    out[OUT_SAT] = 1.0 if sat else 0.0
    out[OUT_PSI_D] = psi_d
    out[OUT_U_D] = u_d
    out[OUT_PHASE] = ph
    out[OUT_SEEN] = 1.0 if seen else 0.0
    out[OUT_REJECT] = reject
    out[OUT_SINCE_SEEN] = min(cs[CS_SINCE_SEEN], 1e9)
    out[OUT_TX] = xt
    out[OUT_TY] = yt
    out[OUT_TVX] = vtx
    out[OUT_TVY] = vty
    out[OUT_RANGE] = dist
    out[OUT_XB] = xb
    out[OUT_YB] = yb
    out[OUT_CAPTURED] = 1.0 if captured else 0.0
    out[OUT_WX] = wx
    out[OUT_WY] = wy
    out[OUT_CROSS] = cross
    out[OUT_ALONG] = along
    out[OUT_MODE] = cs[CS_MODE]
    out[OUT_PLAN_CMIN] = min(cs[CS_PLAN_CMIN], 1e9)
    out[OUT_PLAN_COST] = cs[CS_PLAN_COST]
    out[OUT_REPLANS] = cs[CS_REPLANS]
    out[OUT_ROLLOUTS] = cs[CS_ROLLOUTS]
    out[OUT_CLEAR_EST] = hull_disc_clearance(xb, yb, q[Q_L], q[Q_B], q[Q_RT]) if has_est else 1e9
    out[OUT_POS_STD] = sig
    out[OUT_GOAL_PSI] = cs[CS_TH_PSI]
    out[OUT_GOAL_A] = cs[CS_TH_A]
    cs[CS_T_PREV] = t
    cs[CS_HAS_T] = 1.0
