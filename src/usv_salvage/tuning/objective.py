"""The tuning objective J_c (eq. 24) and the tuning manoeuvre it is measured on.

    J_c = int_{t0}^{T_c + T_w} (w1 |u~| + w2 |psi~|) dt + w3 tau_cu + w4 tau_ch   (+ penalty)

Definitions (the paper leaves them open; decided here, set in the tuning file):
- Progress of a signal = 1 - e(t) / e(0): the fraction of the step done (e = desired - actual; the
  heading error is wrapped to (-pi, pi]). Both signals start from rest, so e(0) is the step.
- Rise time tau = time from first reaching rise_fractions[0] of the step to first reaching
  rise_fractions[1] (default 10 % -> 90 %, the usual step-response rise time). A signal that never
  reaches the upper fraction has tau = the duration cap.
- "Reached its desired value" = first entry into the band |e| <= reach_band_fraction * |step|
  (default 2 %). T_c = the later of the two signals' first entries.
- Window: [0, T_c + T_w] (integral_from = "start", the issue's reading) or [T_c, T_c + T_w]
  (integral_from = "reach", the literal limits printed in the paper); T_w = settle_window_s = 5 s.
  Crossings and window ends are interpolated linearly between control samples, and the integral is
  the trapezoid rule, so J_c varies smoothly with the gains (which the GP surrogate likes).

Penalties (finite, never NaN, never an exception that stops the study):
- "not_reached": a signal never enters its band, or T_c + T_w lies past the end of the trace. The
  integral then runs over the whole trace, unreached rise times are the cap, and `penalty` is added.
- "not_held": a signal is farther than hold_band_fraction * |step| (default 10 %) from its desired
  value somewhere in the last hold_window_s (default 10 s) of the trace; `penalty` is added. Eq. 24
  looks only T_w = 5 s past the first arrival, so without this check a speed loop that overshoots
  through the band and then limit-cycles for ever scores better than Table 1 (docs/decisions.md,
  "The tuning objective also asks that the step is held").
- "saturated": a propeller command is at +-n_max at every control step (bang-bang the whole run);
  `penalty` is added.
- "diverged": the simulation failed (non-finite state or command). J_c = penalty + J_rest, where
  J_rest = (w1 |u_step| + w2 |psi_step| + w3 + w4) * cap is J_c of a vessel that never moved.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from usv_salvage.controller import HeadingSpeedController
from usv_salvage.errors import ParameterError
from usv_salvage.params import ControllerGains, Vessel
from usv_salvage.reference import ReferenceTracking, Signal
from usv_salvage.sim import Plant, SimResult, VesselPlant, simulate
from usv_salvage.tuning.config import Manoeuvre, ObjectiveSettings, TuningConfig
from usv_salvage.types import VesselState

PENALTY_REASONS = ("", "not_reached", "not_held", "saturated", "diverged")


@dataclass(frozen=True)
class ObjectiveBreakdown:
    """J_c and its parts for one run; `penalty_reason` is "" for a clean run."""

    j_c: float
    speed_error_integral_m: float
    heading_error_integral_rad_s: float
    rise_time_speed_s: float
    rise_time_heading_s: float
    t_reach_s: float
    window_start_s: float
    window_end_s: float
    penalty_reason: str = ""

    @property
    def penalised(self) -> bool:
        return self.penalty_reason != ""

    def to_dict(self) -> dict[str, float | str | bool]:
        d: dict[str, float | str | bool] = asdict(self)
        d["penalised"] = self.penalised
        return d


def _first_crossing(t: np.ndarray, y: np.ndarray, level: float) -> float | None:
    """First time y(t) >= level, linearly interpolated between samples; None if never."""
    hit = np.flatnonzero(y >= level)
    if hit.size == 0:
        return None
    k = int(hit[0])
    if k == 0:
        return float(t[0])
    y0, y1 = float(y[k - 1]), float(y[k])
    frac = (level - y0) / (y1 - y0) if y1 != y0 else 1.0
    return float(t[k - 1] + frac * (t[k] - t[k - 1]))


def _integrate(t: np.ndarray, y: np.ndarray, a: float, b: float) -> float:
    """Trapezoid integral of y over [a, b] (inside [t0, t_end]), ends interpolated."""
    if b <= a:
        return 0.0
    inside = (t > a) & (t < b)
    ts = np.concatenate(([a], t[inside], [b]))
    ys = np.concatenate(([np.interp(a, t, y)], y[inside], [np.interp(b, t, y)]))
    return float(np.sum(0.5 * (ys[1:] + ys[:-1]) * np.diff(ts)))


def rest_objective(settings: ObjectiveSettings, speed_step: float, heading_step: float,
                   cap_s: float) -> float:
    """J_c of a vessel that never moves over the whole cap (the base of the "diverged" penalty)."""
    return (settings.w1_s_per_m * abs(speed_step) + settings.w2_per_rad * abs(heading_step)
            + settings.w3 + settings.w4) * cap_s


def diverged_breakdown(settings: ObjectiveSettings, speed_step: float, heading_step: float,
                       cap_s: float) -> ObjectiveBreakdown:
    return ObjectiveBreakdown(
        j_c=settings.penalty + rest_objective(settings, speed_step, heading_step, cap_s),
        speed_error_integral_m=abs(speed_step) * cap_s,
        heading_error_integral_rad_s=abs(heading_step) * cap_s,
        rise_time_speed_s=cap_s, rise_time_heading_s=cap_s, t_reach_s=cap_s,
        window_start_s=0.0, window_end_s=cap_s, penalty_reason="diverged",
    )


def objective_from_trace(time_s: np.ndarray, speed_error_mps: np.ndarray, heading_error_rad: np.ndarray,
                         speed_step_mps: float, heading_step_rad: float, settings: ObjectiveSettings,
                         cap_s: float, saturated_throughout: bool = False) -> ObjectiveBreakdown:
    """J_c (eq. 24) of one step-response trace; see the module docstring for every definition.

    `speed_error_mps` / `heading_error_rad` are desired - actual at each control sample (heading
    wrapped); the steps are the commanded changes from rest; `cap_s` is the duration cap (the
    rise time of a signal that never rises).
    """
    t = np.asarray(time_s, dtype=float)
    e_u = np.asarray(speed_error_mps, dtype=float)
    e_h = np.asarray(heading_error_rad, dtype=float)
    if not (t.ndim == 1 and t.shape == e_u.shape == e_h.shape and t.size >= 2):
        raise ParameterError("trace", (t.shape, e_u.shape, e_h.shape), "three 1-D arrays of one length >= 2",
                             "objective")
    if speed_step_mps == 0.0 or heading_step_rad == 0.0:
        raise ParameterError("step", (speed_step_mps, heading_step_rad), "non-zero steps", "objective")
    if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0.0)):
        raise ParameterError("time_s", "...", "finite, strictly increasing times", "objective")
    if not (np.all(np.isfinite(e_u)) and np.all(np.isfinite(e_h))):
        return diverged_breakdown(settings, speed_step_mps, heading_step_rad, cap_s)

    lo, hi = settings.rise_fractions
    taus = []
    reaches = []
    for e, step in ((e_u, speed_step_mps), (e_h, heading_step_rad)):
        progress = 1.0 - e / step
        t_lo = _first_crossing(t, progress, lo)
        t_hi = _first_crossing(t, progress, hi)
        taus.append(t_hi - t_lo if (t_lo is not None and t_hi is not None) else cap_s)
        # First entry into the band: -|e| >= -band |step|.
        reaches.append(_first_crossing(t, -np.abs(e), -settings.reach_band_fraction * abs(step)))

    t_end = float(t[-1])
    reason = ""
    if any(r is None for r in reaches):
        t_reach = cap_s
        reason = "not_reached"
    else:
        t_reach = max(reaches)  # type: ignore[type-var]
        if t_reach + settings.settle_window_s > t_end + 1e-9:
            reason = "not_reached"
    if reason:
        a, b = float(t[0]), t_end
    else:
        a = float(t[0]) if settings.integral_from == "start" else t_reach
        b = t_reach + settings.settle_window_s
    int_u = _integrate(t, np.abs(e_u), a, b)
    int_h = _integrate(t, np.abs(e_h), a, b)
    j = (settings.w1_s_per_m * int_u + settings.w2_per_rad * int_h
         + settings.w3 * taus[0] + settings.w4 * taus[1])
    if not reason:
        tail = t >= t_end - settings.hold_window_s - 1e-9
        band = settings.hold_band_fraction
        if (np.max(np.abs(e_u[tail])) > band * abs(speed_step_mps)
                or np.max(np.abs(e_h[tail])) > band * abs(heading_step_rad)):
            reason = "not_held"
    if saturated_throughout and not reason:
        reason = "saturated"
    if reason:
        j += settings.penalty
    if not math.isfinite(j):  # cannot happen with finite inputs; kept so a NaN never escapes
        return diverged_breakdown(settings, speed_step_mps, heading_step_rad, cap_s)
    return ObjectiveBreakdown(
        j_c=float(j), speed_error_integral_m=int_u, heading_error_integral_rad_s=int_h,
        rise_time_speed_s=float(taus[0]), rise_time_heading_s=float(taus[1]), t_reach_s=float(t_reach),
        window_start_s=a, window_end_s=b, penalty_reason=reason,
    )


def simulate_manoeuvre(vessel: Vessel, manoeuvre: Manoeuvre, gains: ControllerGains,
                       plant: Plant | None = None) -> SimResult:
    """The tuning manoeuvre run through the project's simulator, controller and reference blocks.

    The controller is built for `vessel` (its propeller limit); it drives `plant` (any
    `sim.Plant`; default the vessel model itself)."""
    psi0 = manoeuvre.initial_heading_rad
    system = ReferenceTracking(
        HeadingSpeedController(vessel, gains),
        heading=Signal("step", value=psi0, step_time_s=0.0, step_value=psi0 + manoeuvre.heading_step_rad),
        speed=Signal("step", value=0.0, step_time_s=0.0, step_value=manoeuvre.speed_step_mps),
    )
    return simulate(
        system, VesselPlant(vessel, manoeuvre.plant_substep_s) if plant is None else plant,
        VesselState(psi_rad=psi0),
        manoeuvre.duration_cap_s, manoeuvre.dt_control_s,
        meta={"kind": "controller", "scenario": "tuning-manoeuvre",
              "description": f"tuning manoeuvre: speed step {manoeuvre.speed_step_mps} m/s, "
                             f"heading step {manoeuvre.heading_step_rad} rad"},
    )


def objective_of_result(result: SimResult, vessel: Vessel, manoeuvre: Manoeuvre,
                        settings: ObjectiveSettings) -> ObjectiveBreakdown:
    n_max = vessel.n_max_rps
    saturated = np.max(np.abs(result.n_cmd_rps), axis=1) >= n_max * (1.0 - 1e-9)
    return objective_from_trace(
        result.time_s, result.diagnostics["speed_error_mps"], result.diagnostics["heading_error_rad"],
        manoeuvre.speed_step_mps, manoeuvre.heading_step_rad, settings, manoeuvre.duration_cap_s,
        saturated_throughout=bool(np.all(saturated)),
    )


def evaluate_gains(config: TuningConfig, gains: ControllerGains) -> ObjectiveBreakdown:
    """J_c of `gains` on the study's manoeuvre. A run that fails numerically gets the documented
    "diverged" penalty instead of raising (programming errors still raise)."""
    m = config.manoeuvre
    try:
        result = simulate_manoeuvre(config.vessel, m, gains, config.plant)
    except (FloatingPointError, OverflowError, ZeroDivisionError):
        return diverged_breakdown(config.objective, m.speed_step_mps, m.heading_step_rad, m.duration_cap_s)
    return objective_of_result(result, config.vessel, m, config.objective)
