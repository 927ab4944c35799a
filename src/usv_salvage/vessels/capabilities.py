"""What a boat can do, computed from its model alone (any model kind, through the kernels).

Every figure is for calm water (no current, and the general model's constant disturbance
removed: a disturbance identified from a trial is the day's wind, not the boat), with the
actuator block (saturation, lag, rate limit) between commands and propellers:
- top speed ahead / astern: thrust equals drag with both propellers at +-n_max;
- cruise: `cruise_speed_mps` (default `DEFAULT_CRUISE_FRACTION` of the top speed) and the
  propeller speed that holds it;
- stopping distance and time from cruise under full reverse (both commanded to -n_max) until
  the surge speed reaches zero;
- spin rate: steady yaw rate turning in place at full differential (left -n_max, right +n_max);
- smallest turning radius at cruise: the tightest steady turn, V / |r|, in which the boat still
  keeps the cruise speed V: the outer (right) propeller at n_max and the inner one as low as the
  cruise speed allows (found by bisection; each step a 300 s steady-turn simulation).
Settings that depend on the boat's size or speed are derived from these (see `boat` and the
salvage parameters), never measured on one boat.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy.optimize import brentq

from usv_salvage.errors import ParameterError
from usv_salvage.vessels.dynamics import DEFAULT_PLANT_SUBSTEP_S, drive_commanded, surge_force_n
from usv_salvage.vessels.models import GeneralVesselParams, Vessel

DEFAULT_CRUISE_FRACTION = 0.8
_DT_S = 0.1


@dataclass(frozen=True)
class Capabilities:
    vessel: str
    top_speed_mps: float
    top_speed_astern_mps: float
    cruise_speed_mps: float
    cruise_propeller_rps: float
    stopping_distance_m: float
    stopping_time_s: float
    spin_rate_radps: float
    min_turn_radius_m: float
    turn_rate_at_cruise_radps: float

    def to_dict(self) -> dict[str, float | str]:
        return asdict(self)


def _calm(vessel: Vessel) -> Vessel:
    return vessel.without_disturbance() if isinstance(vessel, GeneralVesselParams) else vessel


def cruise_propeller_rps(vessel: Vessel, speed_mps: float) -> float:
    """Propeller speed (both) that holds `speed_mps` ahead through calm water."""
    calm = _calm(vessel)
    p = calm.as_array()
    top = calm.steady_speed_mps(calm.n_max_rps)
    if not 0.0 <= speed_mps <= top:
        raise ParameterError("cruise_speed_mps", speed_mps,
                             f"a speed in [0, {top:.3f}] m/s (the top speed of '{vessel.name}')",
                             "capabilities")
    if speed_mps == 0.0:
        return 0.0
    return float(brentq(lambda n: surge_force_n(speed_mps, n, n, p), 0.0, calm.n_max_rps, xtol=1e-10))


def _run(p: np.ndarray, x0: np.ndarray, n0: float, cmd_l: float, cmd_r: float, duration_s: float):
    k = int(round(duration_s / _DT_S))
    cmd = np.empty((k, 2))
    cmd[:, 0] = cmd_l
    cmd[:, 1] = cmd_r
    states = np.empty((k + 1, 6))
    n_out = np.empty((k, 2))
    n_sub = max(1, int(math.ceil(_DT_S / DEFAULT_PLANT_SUBSTEP_S - 1e-9)))
    drive_commanded(p, np.asarray(x0, dtype=float), n0, n0, cmd, _DT_S, n_sub, 0.0, 0.0, states, n_out)
    return states


def _steady_turn(p: np.ndarray, n_inner: float, n_outer: float, speed0: float) -> tuple[float, float]:
    """(speed, yaw rate) of the steady turn with these propeller speeds (mean of the last 30 s)."""
    states = _run(p, np.array([0.0, 0.0, 0.0, speed0, 0.0, 0.0]), 0.5 * (n_inner + n_outer),
                  n_inner, n_outer, 300.0)
    tail = states[-300:]
    return float(np.mean(np.hypot(tail[:, 3], tail[:, 4]))), float(np.mean(tail[:, 5]))


def _tightest_turn(p: np.ndarray, n_max: float, cruise: float) -> tuple[float, float]:
    lo, hi = -n_max, n_max          # inner propeller: lo turns hardest, hi goes straight
    speed, rate = _steady_turn(p, lo, n_max, cruise)
    if speed < cruise:
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            s_mid, r_mid = _steady_turn(p, mid, n_max, cruise)
            if s_mid >= cruise:
                hi, speed, rate = mid, s_mid, r_mid
            else:
                lo = mid
            if hi - lo < 1e-3 * n_max:
                break
        else:
            pass
    if abs(rate) < 1e-9:
        return math.inf, 0.0
    return speed / abs(rate), rate


def capabilities(vessel: Vessel, cruise_speed_mps: float | None = None) -> Capabilities:
    """The figures of the module docstring for `vessel` (simulated through the compiled kernels)."""
    calm = _calm(vessel)
    p = calm.as_array()
    n_max = calm.n_max_rps
    top = calm.steady_speed_mps(n_max)
    astern = -calm.steady_speed_mps(-n_max)
    cruise = DEFAULT_CRUISE_FRACTION * top if cruise_speed_mps is None else float(cruise_speed_mps)
    n_c = cruise_propeller_rps(calm, cruise)
    start = np.array([0.0, 0.0, 0.0, cruise, 0.0, 0.0])

    # Stopping from cruise: run until the surge speed crosses zero.
    states = _run(p, start, n_c, -n_max, -n_max, 600.0)
    u = states[:, 3]
    below = np.nonzero(u <= 0.0)[0]
    if below.size == 0:
        stop_d, stop_t = math.inf, math.inf
    else:
        k = int(below[0])
        frac = u[k - 1] / (u[k - 1] - u[k]) if k > 0 else 0.0
        stop_t = (k - 1 + frac) * _DT_S if k > 0 else 0.0
        xk = states[k - 1, 0] + frac * (states[k, 0] - states[k - 1, 0]) if k > 0 else 0.0
        stop_d = float(xk)

    # Spin in place at full differential, steady rate over the last 10 s of 120 s.
    spin = _run(p, np.zeros(6), 0.0, -n_max, n_max, 120.0)
    spin_rate = float(np.mean(spin[-100:, 5]))

    radius, rate = _tightest_turn(p, n_max, cruise)
    return Capabilities(
        vessel=vessel.name,
        top_speed_mps=float(top),
        top_speed_astern_mps=float(astern),
        cruise_speed_mps=float(cruise),
        cruise_propeller_rps=float(n_c),
        stopping_distance_m=float(stop_d),
        stopping_time_s=float(stop_t),
        spin_rate_radps=spin_rate,
        min_turn_radius_m=float(radius),
        turn_rate_at_cruise_radps=rate,
    )
