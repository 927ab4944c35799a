"""What plos-adaptive reads off the boat's own model, per speed (its design table).

For a grid of speeds up to the boat's top speed, from the packed vessel parameters and the
controller gains only (every model call goes through ``model.vessel_derivative`` and the
compiled closed loop, so any vessel model kind works):

- lookahead_m: the LOS lookahead whose linearised closed loop (``guidance.linearise``) leaves
  the least integrated squared cross-track error after an offset (the H2 norm from an initial
  offset; only stable loops have one), found by a log-grid search refined by golden sections;
- terminal_*: that loop's cost-to-go from a cross-track and a course error (the discrete
  Lyapunov equation of its Jacobian), the law's terminal cost;
- time_constant_s: the integral time of the squared error, sum_k y_k^2 dt after a 1 m offset
  (= p_yy dt): the time scale of the core's recovery, which the horizon is measured in;
- sideslip_max_rad, yaw_rate_max_radps, curvature_max_1pm: the sideslip angle, yaw rate and
  curvature of the tightest steady turn at that speed (one propeller at n_max, the other
  holding the speed);
- sideslip_rad[:, j]: the steady sideslip (heading minus course) on a circle of curvature
  j / (N_CURVATURES - 1) times the tightest one, at that speed: the drift angle the boat's
  model predicts for a curve, which the law adds to its heading (a left turn needs a positive
  offset: the bow points into the turn while the boat drifts outwards);
- water_time_constant_s: the sway time constant, 1 / (-d v' / d v) at straight motion: the time
  over which a current shows in the boat's velocities (the water estimate's filter).

The table is computed once per (vessel, gains, period) and cached: a few hundred milliseconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from usv_salvage.errors import ParameterError
from usv_salvage.guidance.adaptive_kernels import N_PA_CURVATURES as N_CURVATURES
from usv_salvage.model import vessel_derivative
from usv_salvage.params import P_N_MAX, ControllerGains
from usv_salvage.vessels import cruise_propeller_rps

N_DESIGN_SPEEDS = 12
DESIGN_SPEED_FRACTIONS = (0.02, 0.9)  # of the top speed, geometrically spaced
LOOKAHEAD_SEARCH_LENGTHS = (0.2, 500.0)  # the lookahead is searched in this range of boat lengths,
# extended by decades when the best lies at its lower end (a small, agile boat at low speed)


@dataclass(frozen=True)
class AdaptiveDesign:
    speeds_mps: np.ndarray
    lookahead_m: np.ndarray
    time_constant_s: np.ndarray
    sideslip_max_rad: np.ndarray
    yaw_rate_max_radps: np.ndarray
    water_time_constant_s: np.ndarray
    curvature_max_1pm: np.ndarray  # of the tightest steady turn
    terminal_yy: np.ndarray       # the LOS core's cost-to-go (terminal_cost)
    terminal_yc: np.ndarray
    terminal_cc: np.ndarray
    sideslip_rad: np.ndarray      # (speeds, N_CURVATURES)

    def columns(self) -> list[np.ndarray]:
        """Columns as the kernel's table stores them (guidance.adaptive_kernels)."""
        return [self.speeds_mps, self.lookahead_m, self.time_constant_s, self.sideslip_max_rad,
                self.yaw_rate_max_radps, self.water_time_constant_s, self.curvature_max_1pm,
                self.terminal_yy, self.terminal_yc, self.terminal_cc,
                *(self.sideslip_rad[:, j] for j in range(self.sideslip_rad.shape[1]))]

    def at(self, speed_mps: float) -> dict[str, float]:
        """The table interpolated at one speed (as the kernel does)."""
        s = self.speeds_mps
        return {name: float(np.interp(speed_mps, s, col)) for name, col in zip(
            ("lookahead_m", "time_constant_s", "sideslip_max_rad", "yaw_rate_max_radps",
             "water_time_constant_s"), self.columns()[1:6], strict=True)}


def steady_turn(p: np.ndarray, speed_mps: float, n0: float) -> tuple[float, float, float]:
    """(sideslip_rad, yaw_rate_radps, curvature_1pm) of the tightest steady turn at surge speed
    `speed_mps`: the outer propeller at n_max and the inner one, the sway and the yaw rate such
    that u, v, r are steady; where holding the speed would need the inner one beyond -n_max (a
    slow, powerful boat), the inner one at -n_max and the outer one free. Curvature = yaw rate /
    ground speed. Both turn directions are solved; the larger magnitudes are returned (zeros
    where no steady turn exists)."""
    from scipy.optimize import fsolve

    n_max = float(p[P_N_MAX])
    best = (0.0, 0.0, 0.0)
    for side in (1, -1):
        for fixed in (n_max, -n_max):  # the outer propeller at +n_max, else the inner at -n_max
            def f(z: np.ndarray, side: int = side, fixed: float = fixed) -> list[float]:
                free, v, r = z
                outer, inner = (fixed, free) if fixed > 0.0 else (free, fixed)
                nl, nr = (inner, outer) if side > 0 else (outer, inner)
                d = vessel_derivative(0.0, speed_mps, v, r, nl, nr, p, 0.0, 0.0)
                return [float(d[3]), float(d[4]), float(d[5])]

            sol, _info, ier, _msg = fsolve(f, [n0, 0.0, 0.0], full_output=True, xtol=1e-12)
            free, v, r = (float(c) for c in sol)
            if ier == 1 and np.all(np.isfinite(sol)) and abs(free) <= n_max * (1.0 + 1e-9):
                best = (max(best[0], abs(math.atan2(v, speed_mps))), max(best[1], abs(r)),
                        max(best[2], abs(r) / math.hypot(speed_mps, v)))
                break
    return best


def turn_sideslip(p: np.ndarray, speed_mps: float, n0: float, curvature_1pm: np.ndarray) -> np.ndarray:
    """Steady sideslip (heading minus course) on left circles of the given curvatures at surge
    speed `speed_mps`: propeller speeds, sway and yaw rate steady with r = kappa * ground
    speed (solved by continuation from the straight run). NaN where no steady turn exists."""
    from scipy.optimize import fsolve

    n_max = float(p[P_N_MAX])
    out = np.full(curvature_1pm.shape, np.nan)
    z = np.array([n0, n0, 0.0, 0.0])
    for j, kap in enumerate(curvature_1pm):
        def f(w: np.ndarray, kap: float = float(kap)) -> list[float]:
            nl, nr, v, r = w
            d = vessel_derivative(0.0, speed_mps, v, r, nl, nr, p, 0.0, 0.0)
            return [float(d[3]), float(d[4]), float(d[5]), r - kap * math.hypot(speed_mps, v)]

        guess = z.copy()
        guess[3] = kap * speed_mps
        sol, _info, ier, _msg = fsolve(f, guess, full_output=True, xtol=1e-12)
        if ier != 1 or not np.all(np.isfinite(sol)) or max(abs(sol[0]), abs(sol[1])) > n_max * (1 + 1e-6):
            break
        z = sol
        out[j] = -math.atan2(sol[2], speed_mps)
    return out


def sway_time_constant_s(p: np.ndarray, speed_mps: float, n0: float) -> float:
    h = 1e-4
    a = vessel_derivative(0.0, speed_mps, h, 0.0, n0, n0, p, 0.0, 0.0)[4]
    b = vessel_derivative(0.0, speed_mps, -h, 0.0, n0, n0, p, 0.0, 0.0)[4]
    rate = -(float(a) - float(b)) / (2.0 * h)
    return 1.0 / rate if rate > 0.0 else math.inf


@dataclass(frozen=True)
class CoreDesign:
    """The LOS core (beta = 0) at one speed: its lookahead and what the law reads off it."""

    lookahead_m: float
    cost_to_go: np.ndarray        # P of sum_k y_k^2 (per period), in the coordinates of z

    def terminal(self, speed_mps: float) -> tuple[float, float, float]:
        """(p_yy, p_yc, p_cc): the cost-to-go V = p_yy y^2 + 2 p_yc y c + p_cc c^2 from a
        cross-track error y and a course error c = psi + v / U with the boat's other states at
        their steady values (P taken in the coordinates (y, course, the rest), restricted)."""
        from usv_salvage.guidance.linearise import Z_PSI, Z_V, Z_Y

        n = self.cost_to_go.shape[0]
        t = np.eye(n)
        t[Z_PSI, Z_V] = -1.0 / speed_mps  # psi = course - v / U
        pw = t.T @ self.cost_to_go @ t
        return float(pw[Z_Y, Z_Y]), float(pw[Z_Y, Z_PSI]), float(pw[Z_PSI, Z_PSI])


def core_cost_to_go(eq, lookahead_m: float, dt_s: float) -> np.ndarray | None:
    """P of the LOS core with this lookahead at the straight equilibrium `eq`: P solves the
    discrete Lyapunov equation P = J^T P J + e_y e_y^T of its linearised loop J
    (``guidance.linearise``), so z^T P z is the sum of y_k^2 over the periods after a
    deviation z; None if the loop is unstable."""
    from scipy.linalg import solve_discrete_lyapunov

    from usv_salvage.guidance.laws import LosLaw, LosParams
    from usv_salvage.guidance.linearise import Z_Y, closed_loop_jacobian_at

    jac, _z, _res = closed_loop_jacobian_at(LosLaw(LosParams(lookahead_m=lookahead_m)), eq, dt_s,
                                            settle_periods=1)
    if np.max(np.abs(np.linalg.eigvals(jac))) >= 1.0:
        return None
    q = np.zeros_like(jac)
    q[Z_Y, Z_Y] = 1.0
    return solve_discrete_lyapunov(jac.T, q)


def best_lookahead(vessel, gains: ControllerGains, speed_mps: float, dt_s: float,
                   bounds_m: tuple[float, float], grid_points: int = 12, refinements: int = 14
                   ) -> CoreDesign:
    """The lookahead of least integrated squared cross-track error after an offset (smallest
    P_yy of core_cost_to_go; an unstable loop has none): a log-grid search refined by golden
    sections."""
    from usv_salvage.guidance.linearise import Z_Y, straight_equilibrium

    eq = straight_equilibrium(vessel, gains, speed_mps)
    cache: dict[float, np.ndarray | None] = {}

    def cost(log_d: float) -> float:
        if log_d not in cache:
            cache[log_d] = core_cost_to_go(eq, float(math.exp(log_d)), dt_s)
        p = cache[log_d]
        return math.inf if p is None else float(p[Z_Y, Z_Y])

    lo, hi = math.log(bounds_m[0]), math.log(bounds_m[1])
    grid = np.linspace(lo, hi, grid_points)
    vals = [cost(g) for g in grid]
    i = int(np.argmin(vals))
    for _ in range(3):  # the best at the lower end: look a decade further down
        if i != 0 or not math.isfinite(vals[0]):
            break
        step = grid[1] - grid[0]
        lower = np.arange(grid[0] - math.log(10.0), grid[0] - 0.5 * step, step)
        grid = np.concatenate([lower, grid])
        vals = [cost(g) for g in lower] + vals
        i = int(np.argmin(vals))
    if not math.isfinite(vals[i]):
        raise ParameterError("speed_mps", speed_mps, "a speed at which some LOS lookahead in "
                             f"[{bounds_m[0]:.3g}, {bounds_m[1]:.3g}] m gives a stable loop",
                             "plos-adaptive design")
    a = grid[max(i - 1, 0)]
    b = grid[min(i + 1, grid.size - 1)]
    gr = (math.sqrt(5.0) - 1.0) / 2.0
    c = b - gr * (b - a)
    d = a + gr * (b - a)
    fc, fd = cost(c), cost(d)
    for _ in range(refinements):
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - gr * (b - a)
            fc = cost(c)
        else:
            a, c, fc = c, d, fd
            d = a + gr * (b - a)
            fd = cost(d)
    x = min((k for k, p in cache.items() if p is not None), key=cost)  # the best point evaluated
    return CoreDesign(float(math.exp(x)), cache[x])  # type: ignore[arg-type]


@lru_cache(maxsize=32)
def _core_design_cached(vessel, gains: ControllerGains, dt_s: float) -> AdaptiveDesign:
    from usv_salvage.guidance.linearise import calm

    vessel = calm(vessel)
    p = np.ascontiguousarray(vessel.as_array(), dtype=np.float64)
    length_m = float(vessel.length_m)
    top = vessel.steady_speed_mps(vessel.n_max_rps)
    speeds = top * np.geomspace(DESIGN_SPEED_FRACTIONS[0], DESIGN_SPEED_FRACTIONS[1], N_DESIGN_SPEEDS)
    bounds = (LOOKAHEAD_SEARCH_LENGTHS[0] * length_m, LOOKAHEAD_SEARCH_LENGTHS[1] * length_m)
    cols: dict[str, list] = {k: [] for k in ("d", "t", "b", "r", "w", "k", "vyy", "vyc", "vcc", "f")}
    for u in speeds:
        n0 = cruise_propeller_rps(vessel, float(u))
        core = best_lookahead(vessel, gains, float(u), dt_s, bounds)
        d = core.lookahead_m
        terminal = core.terminal(float(u))
        beta, r, k_max = steady_turn(p, float(u), n0)
        cols["d"].append(d)
        cols["t"].append(terminal[0] * dt_s)
        cols["b"].append(beta)
        cols["r"].append(r)
        cols["w"].append(sway_time_constant_s(p, float(u), n0))
        cols["k"].append(k_max)
        for key, val in zip(("vyy", "vyc", "vcc"), terminal, strict=True):
            cols[key].append(val)
        kaps = k_max * np.linspace(0.0, 1.0, N_CURVATURES)
        ff = turn_sideslip(p, float(u), n0, kaps)
        # Beyond the last solvable curvature (at most the tightest turn) the drift angle is held.
        last = np.flatnonzero(np.isfinite(ff))
        ff[last[-1] + 1:] = ff[last[-1]] if last.size else 0.0
        cols["f"].append(ff)
    return AdaptiveDesign(speeds, *(np.asarray(cols[k]) for k in
                                    ("d", "t", "b", "r", "w", "k", "vyy", "vyc", "vcc", "f")))


def core_design(vessel, gains: ControllerGains, dt_s: float = 0.1) -> AdaptiveDesign:
    """The design table with the LOS core's terminal cost (cached)."""
    return _core_design_cached(vessel, gains, float(dt_s))


def adaptive_design(vessel, gains: ControllerGains, params) -> AdaptiveDesign:
    """The design table of plos-adaptive with parameters `params` (PlosAdaptiveParams: its
    prediction step is the period the loop is linearised at) for this vessel and controller."""
    return core_design(vessel, gains, params.step_s)
