"""Settings of the predictive mission controller: a short list a user decides, the rest derived
from the boat.

What a user must think about (`MissionSettings`): the arm's `workspace_radius_m`, the target's
`target_radius_m` (0.3 m: a person's head and shoulders), the perception's noise
(`bearing_std_rad`, `range_std_m`) and field of view, and optionally speed limits
(`transit_speed_mps`, `approach_speed_mps`) and the required hull clearance. The hull size, the
propeller limits and every dynamic figure come from the vessel model. A setting the boat cannot
do (a transit speed above its top speed) is an error that says so.

Everything else is derived in `derive()` from what the boat can do, computed through the model
kernels (`boat_figures`): top speed ahead/astern, stopping distance and time, spin rate, yaw and
surge accelerations at full thrust, actuator time, the model's stiffness (top speeds and the spin
rate from `vessels.capabilities`). The rules (each a
fraction or multiple of a capability; ETA = `capability_fraction`, 0.5: the controller plans with
half of what the boat can do, the rest is margin for model error and disturbances):

    clearance_required   = clearance_m, or 0.1 b           (hard constraint of the planner)
    clearance_comfort    = 2 x clearance_required         (soft margin)
    band                 = [b/2 + r_t + comfort, R - max(clearance, 0.1 (R - b/2))]
    hold_abeam           = middle of the band              (the hold point: target abeam there)
    transit_speed        = transit_speed_mps, or min(0.9 top speed, the speed whose full-reverse
                           stopping distance is 10 L)      (the paper's 10 L rule turned round)
    approach_speed       = approach_speed_mps, or min(transit, the speed stopped within 1 L)
    reverse_speed        = min(0.5 approach, 0.5 top speed astern, the fastest astern speed at
                           which the model's straight motion is stable)
    decel, delay         = a and T of the stopping distance D(v) = v T + v^2 / (2 a) through the
                           full-reverse runs from the approach speed and half of it: decel =
                           ETA x a, delay = T (the propellers' reversal)
    yaw_rate_cap         = min(ETA x spin rate, 2 approach / L)   (hull ends no faster than
                           the approach speed)
    yaw_accel            = ETA x yaw acceleration at full differential thrust, at rest
    tau_speed            = max(3 dt, 2 delay)           (twice the propellers' reversal time)
    tau_yaw_rate         = max(3 dt, min(delay, yaw time constant m_r / N_r at rest)): no slower
                           than the boat turns by itself (a boat with much yaw authority needs
                           small propeller changes, far below a full reversal)
    tau_heading = 4 tau_yaw_rate, tau_position = 4 tau_speed   (cascades critically damped)
    lookahead            = max(L, speed x 2 (tau_heading + tau_yaw_rate))
    horizon              = horizon_s, or clamp(1.5 (stopping time from approach speed +
                           (pi/2) / yaw_rate_cap), 10 s, 40 s)
    terminal_distance    = hold_abeam + L + approach x horizon / 2 (planner on inside it)
    tilt_speed           = the target's leeway scale (0.1 m/s): the heading law tilts the bow
                           by atan(velocity error across / (tilt_speed + speeds along)), so at
                           rest a drift of that size across the hull turns it 45 degrees (the
                           only way a boat without lateral thrust moves sideways); at speed the
                           crab angle
    tau_sway             = the sway time constant m_v / Y_v at rest (model Jacobian): how far
                           sway the hull cannot control carries it (the planner's rest point)
    stiffness            = lambda(u) = lambda0 + lambda1 |u|, the upper envelope of the model
                           Jacobian's eigenvalue magnitudes over the speed range
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields
from functools import lru_cache
from typing import Any, ClassVar

import numpy as np

from usv_salvage.errors import ParameterError
from usv_salvage.model import actuate_propeller, advance_components, vessel_derivative
from usv_salvage.params import _Validated, check_nonnegative, check_positive, check_range
from usv_salvage.salvage.mission import layout as LY
from usv_salvage.validation import flag
from usv_salvage.vessels import capabilities
from usv_salvage.vessels.layout import P_LAG_S

BEARING_FRAMES = ("global", "body", "body_cw")
# The drift a floating target has through the water (wind on a person: up to about 0.1 m/s):
# the prior scale of the target filter's drift estimate, and the velocity error at rest the
# heading law turns the bow 45 degrees for (`tilt_speed`).
LEEWAY_PRIOR_MPS = 0.1


def _opt_positive(where: str, name: str, value: Any) -> float | None:
    return None if value is None else check_positive(where, name, value)


def _pos(default: float) -> Any:
    return field(default=default, metadata={"check": check_positive})


def _nonneg(default: float) -> Any:
    return field(default=default, metadata={"check": check_nonnegative})


def _opt() -> Any:
    return field(default=None, metadata={"check": _opt_positive})


def _frame(where: str, name: str, value: Any) -> str:
    if not isinstance(value, str) or value not in BEARING_FRAMES:
        raise ParameterError(name, value, f"one of {list(BEARING_FRAMES)}", where)
    return value


@dataclass(frozen=True)
class MissionSettings(_Validated):
    """What the user decides (see the module docstring); None = derived from the boat."""

    _where: ClassVar[str] = "salvage"

    # --- the short list -------------------------------------------------------------------
    workspace_radius_m: float = field(metadata={"check": check_positive})
    target_radius_m: float = _pos(0.3)
    transit_speed_mps: float | None = _opt()
    approach_speed_mps: float | None = _opt()
    clearance_m: float | None = _opt()
    # --- perception ------------------------------------------------------------------------
    bearing_std_rad: float = _nonneg(0.01)
    range_std_m: float = _nonneg(0.1)
    sensor_fov_rad: float = field(default=2.0 * math.pi,
                                  metadata={"check": lambda w, n, v: check_range(w, n, v, 1e-3,
                                                                                 2.0 * math.pi)})
    sensor_fov_centre_rad: float = field(default=0.0,
                                         metadata={"check": lambda w, n, v: check_range(
                                             w, n, v, -math.pi, math.pi)})
    max_range_m: float = _pos(10000.0)
    # --- behaviour (not size-dependent) ----------------------------------------------------
    lost_timeout_s: float = _nonneg(10.0)
    capture_confirm_s: float = _nonneg(3.0)
    release_confirm_s: float = _nonneg(2.0)
    replan_period_s: float = _pos(1.0)
    horizon_s: float | None = _opt()
    uncertainty_sigmas: float = _nonneg(2.0)
    capability_fraction: float = field(default=0.5,
                                       metadata={"check": lambda w, n, v: check_range(w, n, v, 0.05, 1.0)})
    # --- the real-boat interface (the clock of salvage/inputs.py, as SalvageParams) --------
    # `update` accepts a control interval in [min_dt_s, max_dt_s]; 1 ms: a loop faster than
    # 1 kHz is not a boat's, and a smaller step (5e-324 s from two nearly equal stamps) is a
    # repeated stamp.
    nominal_dt_s: float = _pos(0.1)
    min_dt_s: float = field(default=1e-3, metadata={"check": lambda w, n, v: check_range(w, n, v, 1e-6, 1.0)})
    max_dt_s: float = field(default=1.0, metadata={"check": lambda w, n, v: check_range(w, n, v, 1e-6, 10.0)})
    bearing_frame: str = field(default="global", metadata={"check": _frame})
    # False when the propeller commands do not drive the boat (an autopilot's own loops track
    # the desired heading and speed: MAVLink guided output); the water observer, which replays
    # the commands through the model, then has nothing to observe and the water is taken as still
    thrust_applied: bool = flag(True)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.nominal_dt_s > self.max_dt_s:
            raise ParameterError("nominal_dt_s", self.nominal_dt_s, f"<= max_dt_s = {self.max_dt_s}",
                                 self._where)
        if not self.min_dt_s <= self.nominal_dt_s:
            raise ParameterError("min_dt_s", self.min_dt_s, f"<= nominal_dt_s = {self.nominal_dt_s}",
                                 self._where)


# --------------------------------------------------------------------------------------------
# What the boat can do (through the model kernels only)


@dataclass(frozen=True)
class BoatFigures:
    """Capabilities of a vessel model that the derivation needs (calm water)."""

    top_speed_mps: float
    top_speed_astern_mps: float
    spin_rate_radps: float
    yaw_accel_radps2: float          # at rest, full differential thrust
    surge_accel_mps2: float          # at rest, full ahead
    actuator_time_s: float           # propeller lag + a quarter of the range at the rate limit
    yaw_time_constant_s: float       # m_r / N_r at rest: 1 / |d(dr/dt)/dr| of the model
    sway_time_constant_s: float      # m_v / Y_v at rest: 1 / |d(dv/dt)/dv| of the model
    slip_coef_s: float               # steady sway per unit u r: v_ss = -slip_coef u r (sway row)
    stiffness0_1ps: float            # lambda(u) = stiffness0 + stiffness1 |u|
    stiffness1_1pm: float
    effect_left: tuple[float, float]     # (du, dr) per unit n|n| ahead, left propeller
    effect_right: tuple[float, float]
    astern_ratio_left: float
    astern_ratio_right: float
    astern_stable_mps: float         # fastest astern speed with every model mode decaying

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _deriv(p, psi, u, v, r, nl, nr):
    d = vessel_derivative(psi, u, v, r, nl, nr, p, 0.0, 0.0)
    return np.array([float(d[3]), float(d[4]), float(d[5])])


def _steady_surge_rps(p: np.ndarray, speed: float, n_max: float) -> float:
    """Equal propeller speed that holds `speed` ahead (du = 0), by bisection on the model."""
    if speed <= 0.0:
        return 0.0
    lo, hi = 0.0, n_max
    if _deriv(p, 0.0, speed, 0.0, 0.0, hi, hi)[0] < 0.0:
        return n_max
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if _deriv(p, 0.0, speed, 0.0, 0.0, mid, mid)[0] > 0.0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def stopping_run(p: np.ndarray, speed: float, n_max: float, dt: float = 0.05
                 ) -> tuple[float, float]:
    """(distance, time) to stop from a steady `speed` ahead under full reverse (commands -n_max
    through the actuator block); inf if it never stops within 1000 s."""
    n0 = _steady_surge_rps(p, speed, n_max)
    x, y, psi, u, v, r = 0.0, 0.0, 0.0, speed, 0.0, 0.0
    nl = nr = n0
    t = 0.0
    for _ in range(int(1000.0 / dt)):
        nl = actuate_propeller(-n_max, nl, p, dt)
        nr = actuate_propeller(-n_max, nr, p, dt)
        x2, y2, psi2, u2, v2, r2 = advance_components(x, y, psi, u, v, r, nl, nr, p, 0.0, 0.0, dt, 4)
        if u2 <= 0.0:
            frac = u / (u - u2)
            return float(x + frac * (x2 - x)), t + frac * dt
        x, y, psi, u, v, r = x2, y2, psi2, u2, v2, r2
        t += dt
    return math.inf, math.inf


def _velocity_jacobian(p: np.ndarray, u: float, n: float) -> np.ndarray:
    """d(u, v, r)'/d(u, v, r) of the model at (u, 0, 0), propellers at n (central differences)."""
    base = np.array([u, 0.0, 0.0])
    J = np.empty((3, 3))
    for j in range(3):
        h = 1e-6 * max(1.0, abs(base[j]))
        xp = base.copy()
        xm = base.copy()
        xp[j] += h
        xm[j] -= h
        J[:, j] = (_deriv(p, 0.0, *xp, n, n) - _deriv(p, 0.0, *xm, n, n)) / (2.0 * h)
    return J


def _jacobian_radius(p: np.ndarray, u: float, n: float) -> float:
    """Largest eigenvalue magnitude of the velocity Jacobian at (u, 0, 0), propellers at n."""
    return float(np.max(np.abs(np.linalg.eigvals(_velocity_jacobian(p, u, n)))))


def _max_growth(p: np.ndarray, u: float) -> float:
    """Largest real part of the eigenvalues of the velocity Jacobian at (u, 0, 0), no thrust."""
    return float(np.max(np.linalg.eigvals(_velocity_jacobian(p, u, 0.0)).real))


def _astern_stable_speed(p: np.ndarray, astern_mps: float) -> float:
    """Fastest astern speed (<= the top astern speed) up to which straight motion through the
    water is stable (every mode of the model decays): astern, many hulls' yaw is unstable (the
    printed model's beyond 0.2 m/s), and a plan through such states is a prediction that
    diverges within a second, whatever the controller does."""
    grid = np.linspace(0.0, astern_mps, 41)[1:]
    lo = 0.0
    for s in grid:
        if _max_growth(p, -float(s)) > 0.0:
            hi = float(s)
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                if _max_growth(p, -mid) > 0.0:
                    hi = mid
                else:
                    lo = mid
            return lo
        lo = float(s)
    return float(astern_mps)


def _thrust_effects(p: np.ndarray, vessel: Any
                    ) -> tuple[tuple[float, float], tuple[float, float], float, float]:
    """Per-propeller effect on (du, dr) per unit n|n|, and astern/ahead ratios, checked to have
    the structure the inner law inverts: k n|n| along a fixed direction, independent of the
    state."""
    def eff(state, nl, nr):
        return _deriv(p, *state, nl, nr) - _deriv(p, *state, 0.0, 0.0)

    out = []
    for side in (0, 1):
        one = (1.0, 0.0) if side == 0 else (0.0, 1.0)
        e1 = eff((0.0, 0.0, 0.0, 0.0), *one)
        e2 = eff((0.0, 0.0, 0.0, 0.0), *(2.0 * c for c in one))
        em = eff((0.0, 0.0, 0.0, 0.0), *(-c for c in one))
        e_moving = eff((0.3, 0.7, 0.1, 0.05), *one)
        scale = float(np.max(np.abs(e1)))
        if scale <= 0.0:
            raise ParameterError("vessel", vessel.name, "propellers that produce thrust", "salvage")
        ok = (np.allclose(e2, 4.0 * e1, rtol=1e-6, atol=1e-12 * scale)
              and np.allclose(e_moving, e1, rtol=1e-6, atol=1e-12 * scale))
        ratio = float(np.dot(-em, e1) / np.dot(e1, e1))
        if not ok or ratio <= 0.0 or not np.allclose(-em, ratio * e1, rtol=1e-6, atol=1e-12 * scale):
            raise ParameterError("vessel", vessel.name,
                                 "a model whose thrust is k n|n| per propeller (ahead and astern "
                                 "coefficients), independent of the boat's speed: the predictive "
                                 "controller inverts that structure", "salvage")
        out.append((e1, ratio))
    (el, al), (er, ar) = out
    return (float(el[0]), float(el[2])), (float(er[0]), float(er[2])), al, ar


def _figures(vessel: Any) -> BoatFigures:
    p = vessel.as_array()
    n_max = float(vessel.n_max_rps)
    ndot = float(vessel.ndot_max_rps2)
    caps = capabilities(vessel)
    top = caps.top_speed_mps
    astern = caps.top_speed_astern_mps
    spin = abs(caps.spin_rate_radps)
    yaw_acc = abs(float(_deriv(p, 0.0, 0.0, 0.0, 0.0, -n_max, n_max)[2]))
    surge_acc = float(_deriv(p, 0.0, 0.0, 0.0, 0.0, n_max, n_max)[0])
    actuator = float(p[P_LAG_S]) + 0.25 * n_max / ndot
    h = 1e-6
    yaw_tc = 2.0 * h / abs(_deriv(p, 0.0, 0.0, 0.0, h, 0.0, 0.0)[2]
                           - _deriv(p, 0.0, 0.0, 0.0, -h, 0.0, 0.0)[2])
    sway_tc = 2.0 * h / abs(_deriv(p, 0.0, 0.0, h, 0.0, 0.0, 0.0)[1]
                            - _deriv(p, 0.0, 0.0, -h, 0.0, 0.0, 0.0)[1])
    # steady sway per unit (u r) from the sway row: 0 = dv/dv v + dv/dr r at speed u0
    u0 = max(0.25 * top, 0.1)
    hv = 1e-6
    dv_dv = (_deriv(p, 0.0, u0, hv, 0.0, 0.0, 0.0)[1]
             - _deriv(p, 0.0, u0, -hv, 0.0, 0.0, 0.0)[1]) / (2 * hv)
    dv_dr = (_deriv(p, 0.0, u0, 0.0, hv, 0.0, 0.0)[1]
             - _deriv(p, 0.0, u0, 0.0, -hv, 0.0, 0.0)[1]) / (2 * hv)
    slip = abs(dv_dr / dv_dv) / u0 if dv_dv != 0.0 else 0.0
    # stiffness envelope over the speed range
    speeds = [-astern, -0.5 * astern, 0.0] + [f * top for f in (0.1, 0.25, 0.5, 0.75, 1.0)]
    lam0 = _jacobian_radius(p, 0.0, 0.0)
    lam1 = 0.0
    for s in speeds:
        if s == 0.0:
            continue
        n = _steady_surge_rps(p, s, n_max) if s > 0 else -_steady_surge_rps(p, -s, n_max)
        lam = max(_jacobian_radius(p, s, n), _jacobian_radius(p, s, 0.0))
        lam0 = max(lam0, 0.0)
        lam1 = max(lam1, (lam - lam0) / abs(s))
    el, er, al, ar = _thrust_effects(p, vessel)
    return BoatFigures(top_speed_mps=float(top), top_speed_astern_mps=float(astern),
                       spin_rate_radps=spin, yaw_accel_radps2=yaw_acc, surge_accel_mps2=surge_acc,
                       actuator_time_s=actuator, yaw_time_constant_s=float(yaw_tc),
                       sway_time_constant_s=float(sway_tc),
                       slip_coef_s=float(slip),
                       stiffness0_1ps=lam0, stiffness1_1pm=lam1,
                       effect_left=el, effect_right=er, astern_ratio_left=al,
                       astern_ratio_right=ar,
                       astern_stable_mps=_astern_stable_speed(p, float(astern)))


@lru_cache(maxsize=64)
def boat_figures(vessel: Any) -> BoatFigures:
    """The capabilities of `vessel` (cached: a campaign worker computes them once per boat)."""
    return _figures(vessel)


def _speed_for_stop(p: np.ndarray, n_max: float, top: float, distance_m: float) -> float:
    """Largest speed (<= top) whose full-reverse stopping distance is <= distance_m."""
    if stopping_run(p, top, n_max)[0] <= distance_m:
        return top
    lo, hi = 0.0, top
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if stopping_run(p, mid, n_max)[0] <= distance_m:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-3 * top:
            break
    return lo


@lru_cache(maxsize=256)
def _speed_for_stop_cached(key: tuple[float, ...], n_max: float, top: float, distance_m: float) -> float:
    return _speed_for_stop(np.array(key), n_max, top, distance_m)


# --------------------------------------------------------------------------------------------
# The derivation


@dataclass(frozen=True)
class DerivedSettings:
    """Every value the kernels use (names = `layout.Q_NAMES`), and the boat figures behind it."""

    values: dict[str, float]
    figures: BoatFigures
    settings: MissionSettings

    def as_array(self) -> np.ndarray:
        q = np.empty(LY.N_Q)
        for i, name in enumerate(LY.Q_NAMES):
            q[i] = self.values[name]
        return q

    def __getitem__(self, name: str) -> float:
        return self.values[name]

    def to_dict(self) -> dict[str, Any]:
        return {"derived": dict(self.values), "boat": self.figures.to_dict()}


def derive(vessel: Any, settings: MissionSettings, dt_s: float = 0.1) -> DerivedSettings:
    """The controller's settings for this boat (rules in the module docstring); cached per
    (vessel, settings, dt): a campaign worker derives once per boat."""
    if not isinstance(settings, MissionSettings):
        raise ParameterError("settings", settings, "a MissionSettings", "salvage")
    return _derive_cached(vessel, settings, float(dt_s))


@lru_cache(maxsize=64)
def _derive_cached(vessel: Any, settings: MissionSettings, dt_s: float) -> DerivedSettings:
    fig = boat_figures(vessel)
    p = vessel.as_array()
    key = tuple(float(x) for x in p)
    n_max = float(vessel.n_max_rps)
    L, b = float(vessel.length_m), float(vessel.beam_m)
    eta = settings.capability_fraction
    R, r_t = settings.workspace_radius_m, settings.target_radius_m
    top = fig.top_speed_mps
    c_req = settings.clearance_m if settings.clearance_m is not None else 0.1 * b
    c_comf = 2.0 * c_req
    lo = 0.5 * b + r_t + c_comf
    hi = R - max(c_req, 0.1 * (R - 0.5 * b))
    if not hi > lo:
        raise ParameterError("workspace_radius_m", R,
                             f"room between the hull side and the reach for the target: > "
                             f"b/2 + target radius + 2 clearance + margin "
                             f"(about {lo + max(c_req, 0.1 * (R - 0.5 * b)):.3f} m for this hull)",
                             "salvage")
    d_star = 0.5 * (lo + hi)
    if settings.transit_speed_mps is not None:
        if settings.transit_speed_mps > top:
            raise ParameterError("transit_speed_mps", settings.transit_speed_mps,
                                 f"<= the top speed of '{vessel.name}', {top:.3f} m/s", "salvage")
        u_tr = settings.transit_speed_mps
    else:
        u_tr = min(0.9 * top, _speed_for_stop_cached(key, n_max, top, 10.0 * L))
    if settings.approach_speed_mps is not None:
        if settings.approach_speed_mps > u_tr:
            raise ParameterError("approach_speed_mps", settings.approach_speed_mps,
                                 f"<= the transit speed, {u_tr:.3f} m/s", "salvage")
        u_app = settings.approach_speed_mps
    else:
        u_app = min(u_tr, _speed_for_stop_cached(key, n_max, top, 1.0 * L))
    if not u_app > 0.0:
        raise ParameterError("approach_speed_mps", u_app, "> 0 (the boat cannot stop within a "
                             "boat length from any speed)", "salvage")
    d_stop, t_stop = stopping_run(p, u_app, n_max)
    d_half, _ = stopping_run(p, 0.5 * u_app, n_max)
    # Stopping distance D(v) = v T + v^2 / (2 a) through the two runs: the actuator delay T
    # (propellers reversing) and the deceleration a after it.
    a_fit = u_app * u_app / (4.0 * max(d_stop - 2.0 * d_half, 1e-9))
    delay = max((d_stop - u_app * u_app / (2.0 * a_fit)) / u_app, 0.0)
    u_rev = min(0.5 * u_app, 0.5 * fig.top_speed_astern_mps, fig.astern_stable_mps)
    decel = eta * a_fit
    r_cap = min(eta * fig.spin_rate_radps, 2.0 * u_app / L)
    alpha = eta * fig.yaw_accel_radps2
    tau_r = max(3.0 * dt_s, min(fig.yaw_time_constant_s, delay))
    tau_u = max(3.0 * dt_s, 2.0 * delay)
    tau_psi = 4.0 * tau_r
    horizon = (settings.horizon_s if settings.horizon_s is not None
               else min(max(1.5 * (t_stop + 0.5 * math.pi / r_cap), 10.0), 40.0))
    d_term = d_star + L + 0.5 * u_app * horizon
    bstd = max(settings.bearing_std_rad, 0.01)
    rstd = max(settings.range_std_m, 0.1)
    m = np.array([[fig.effect_left[0], fig.effect_right[0]],
                  [fig.effect_left[1], fig.effect_right[1]]])
    inv = np.linalg.inv(m)
    values = {
        "length_m": L, "beam_m": b, "target_radius_m": r_t, "workspace_radius_m": R,
        "hold_abeam_m": d_star, "band_lo_m": lo, "band_hi_m": hi,
        "clearance_required_m": c_req, "clearance_comfort_m": c_comf,
        "transit_speed_mps": u_tr, "approach_speed_mps": u_app, "reverse_speed_mps": u_rev,
        "escape_speed_mps": u_app,
        "decel_mps2": decel, "accel_mps2": fig.surge_accel_mps2, "tau_position_s": 4.0 * tau_u,
        "yaw_rate_cap_radps": r_cap, "yaw_accel_radps2": alpha, "tau_yaw_rate_s": tau_r,
        "tau_heading_s": tau_psi, "tau_speed_s": tau_u,
        "lookahead_min_m": L, "lookahead_time_s": 2.0 * (tau_psi + tau_r),
        "heading_speed_scale_rad": 1.0,
        "terminal_distance_m": d_term, "resume_distance_m": d_term + 2.0 * L,
        "horizon_s": horizon, "horizon_steps": 40.0, "stiffness0_1ps": fig.stiffness0_1ps,
        "stiffness1_1pm": fig.stiffness1_1pm, "replan_period_s": settings.replan_period_s,
        "cand_heading_step_rad": 0.25, "cand_along_step_m": 0.25 * L,
        "w_outside": 1.0, "w_position": 0.2, "w_velocity": 0.1, "w_clearance": 2.0,
        "w_infeasible": 1000.0, "tail_s": 0.5 * horizon,
        "est_bearing_std_rad": bstd, "est_range_std_m": rstd, "est_floor_m": 0.05,
        "est_accel_std_mps2": 0.02, "est_speed0_std_mps": 1.0, "est_gate_sigma": 6.0,
        "est_reinit": 3.0,
        "obs_water_tau_s": 10.0, "thrust_applied": 1.0 if settings.thrust_applied else 0.0,
        "lost_timeout_s": settings.lost_timeout_s,
        "capture_confirm_s": settings.capture_confirm_s,
        "release_confirm_s": settings.release_confirm_s,
        "scan_rate_radps": 0.5 * r_cap,
        "sensor_limited": 1.0 if settings.sensor_fov_rad < 2.0 * math.pi - 1e-9 else 0.0,
        "sensor_fov_rad": settings.sensor_fov_rad, "sensor_fov_centre_rad": settings.sensor_fov_centre_rad,
        "sensor_max_range_m": settings.max_range_m, "uncertainty_sigmas": settings.uncertainty_sigmas,
        "effect_left_u": fig.effect_left[0], "effect_left_r": fig.effect_left[1],
        "effect_right_u": fig.effect_right[0], "effect_right_r": fig.effect_right[1],
        "astern_ratio_left": fig.astern_ratio_left, "astern_ratio_right": fig.astern_ratio_right,
        "inv00": float(inv[0, 0]), "inv01": float(inv[0, 1]), "inv10": float(inv[1, 0]),
        "inv11": float(inv[1, 1]),
        "leeway_min_mps": 0.02, "speed_blend_mps": max(u_rev, 1e-3), "go_heading_error_rad": 0.3,
        "w_fov": 0.5, "actuator_delay_s": delay,
        "tilt_speed_mps": LEEWAY_PRIOR_MPS, "leeway_prior_mps": LEEWAY_PRIOR_MPS,
        "yaw_accel_max_radps2": fig.yaw_accel_radps2, "accel_max_mps2": fig.surge_accel_mps2,
        "tau_sway_s": fig.sway_time_constant_s, "astern_stable_mps": fig.astern_stable_mps,

    }
    missing = set(LY.Q_NAMES) - set(values)
    if missing:  # pragma: no cover - a programming error
        raise RuntimeError(f"derive: no value for {sorted(missing)}")
    for name, value in values.items():
        if not math.isfinite(value):
            raise ParameterError(name, value, "a finite derived value (the vessel model cannot "
                                 "support this setting)", "salvage")
    return DerivedSettings(values, fig, settings)


def settings_fields() -> tuple[str, ...]:
    return tuple(f.name for f in fields(MissionSettings) if not f.name.startswith("_"))
