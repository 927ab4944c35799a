"""Kinds "target" (terminal tracking only: Figs. 16-17) and "mission" (the full STT).

    [target]    x_m, y_m, vx_mps = 0, vy_mps = 0, drift_with_current = false, radius_m = 0.3
                (drift_with_current = true: the target moves with the [current], gust included,
                plus a leeway through the water leeway_x_mps, leeway_y_mps = 0 (wind on the
                floating object); vx/vy must then be absent; radius_m: the disc the hull must
                never touch). It must
                start outside the hull (a target at the USV's own position is an error), within
                the position bound, no faster than the vessel's speed bound.
    [sensor]    bearing_std_rad, range_std_m, dropout_probability, max_range_m,
                outlier_probability, fov_rad, fov_centre_rad (all optional;
                a noisy sensor needs `usv-salvage run --seed N`)
    [salvage]   controller = "predictive" (kind mission's default: salvage.mission) or "paper"
                (the published STT, salvage.PaperSalvageController; kind target always uses it).
                "paper": any `SalvageParams` field (workspace_radius_m, approach_speed_mps, ...),
                and a [salvage.estimator] table of `EstimatorParams` fields; its bearing_std_rad /
                range_std_m default to the [sensor]'s (never below the EstimatorParams
                defaults): the filter is configured for the sensor the scenario declares.
                "predictive": any `MissionSettings` field; its perception fields default to the
                [sensor]'s and target_radius_m to [target] radius_m
    [guidance]  law = "plos" (mission: the rapid-approach law); [guidance.plos] etc. override that
                law's parameters, as in path scenarios
    [summary]   capture_window_s = 10.0 (how long the target must stay captured at the end)

The system is `salvage.mission.PredictiveSalvageController` (kind "mission", default) or
`salvage.PaperSalvageController` (rapid approach off for kind "target").

Summary keys: final_distance_m, min_distance_m, workspace_radius_m, captured (the *true* target
is within the workspace radius and on the starboard half at the end and has been for the last
`capture_window_s`), target_on_starboard (at the end), time_to_capture_s (start of the final
uninterrupted captured interval; null if not captured), first_capture_s (start of the first
captured interval of at least `capture_window_s`, null if none), phase_final, final_heading_rad,
hull_overlap (the target centre was ever inside the USV's L x b rectangle),
min_hull_clearance_m (smallest gap between the hull rectangle and the target disc of radius
[target] radius_m, sampled every control period; <= 0 is a contact), hull_contacts (number of
separate contacts: stretches with the gap <= 0), controller, and for mission
cross_track_max_m (max |y_e| during rapid approach; 0.0 without one). Also: approach_start_s
(the stationary plan leaves ALIGN), first_distance_peak_s, transitions ([t, from, to]).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from usv_salvage.angles import wrap_angle
from usv_salvage.errors import ParameterError, ScenarioError
from usv_salvage.limits import POSITION_LIMIT_M, StateLimits
from usv_salvage.salvage import PaperSalvageController, SalvageParams, inside_hull
from usv_salvage.salvage.mission import MissionSettings, PredictiveSalvageController
from usv_salvage.salvage.mission.settings import settings_fields
from usv_salvage.salvage.params import EstimatorParams, check_against_vessel
from usv_salvage.salvage.terminal import Stage
from usv_salvage.scenarios.base import Scenario, register_kind
from usv_salvage.sim import Environment, SensorModel, SimResult, TargetMotion
from usv_salvage.sim.environment import NO_GUST

_SALVAGE_FIELDS = tuple(f for f in SalvageParams.__dataclass_fields__ if not f.startswith("_"))
_MISSION_FIELDS = settings_fields()
CONTROLLERS = ("predictive", "paper")
DEFAULT_TARGET_RADIUS_M = 0.3
_ESTIMATOR_FIELDS = tuple(f for f in EstimatorParams.__dataclass_fields__ if not f.startswith("_"))


def read_target(scenario: Scenario) -> TargetMotion:
    sec = scenario.section("target")
    x = sec.number("x_m", max_abs=POSITION_LIMIT_M, why="a local frame")
    y = sec.number("y_m", max_abs=POSITION_LIMIT_M, why="a local frame")
    drift = sec.boolean("drift_with_current", False)
    if drift:
        for key in ("vx_mps", "vy_mps"):
            if sec.has(key):
                raise sec.error(key, "not allowed with drift_with_current = true (the target moves "
                                     "with the [current])")
        limit = StateLimits.for_vessel(scenario.vessel).speed_mps
        lx = sec.number("leeway_x_mps", 0.0)
        ly = sec.number("leeway_y_mps", 0.0)
        if math.hypot(lx, ly) > limit:
            key = "leeway_x_mps" if abs(lx) >= abs(ly) else "leeway_y_mps"
            raise sec.error(key, f"expected a leeway |(x, y)| <= {limit:.4g} m/s (2 x the "
                            f"top speed of vessel {scenario.vessel.name!r}), got ({lx!r}, {ly!r})")
        env = scenario.environment
        vx, vy = env.current_x_mps + lx, env.current_y_mps + ly
        gust = env.gust
    else:
        for key in ("leeway_x_mps", "leeway_y_mps"):
            if sec.has(key):
                raise sec.error(key, "needs drift_with_current = true (a leeway is a velocity "
                                     "through the water; without it give the target's vx_mps, "
                                     "vy_mps over ground)")
        vx = sec.number("vx_mps", 0.0)
        vy = sec.number("vy_mps", 0.0)
        limit = StateLimits.for_vessel(scenario.vessel).speed_mps
        if math.hypot(vx, vy) > limit:
            raise sec.error("vx_mps", f"expected a target speed |(vx, vy)| <= {limit:.4g} m/s (2 x the "
                            f"top speed of vessel {scenario.vessel.name!r}), got ({vx!r}, {vy!r})")
        gust = NO_GUST
    sec.number("radius_m", DEFAULT_TARGET_RADIUS_M, positive=True, max_value=scenario.vessel.length_m,
               why="a floating target smaller than the hull")
    sec.finish()
    init = scenario.initial_state
    if inside_hull(init.x_m, init.y_m, init.psi_rad, x, y, scenario.vessel.length_m,
                   scenario.vessel.beam_m):
        v = scenario.vessel
        raise sec.error("x_m", f"the target at ({x!r}, {y!r}) starts inside the hull ({v.length_m:g} x "
                        f"{v.beam_m:g} m, centred on the USV's initial position ({init.x_m!r}, "
                        f"{init.y_m!r})): expected a target outside it")
    return TargetMotion(x, y, vx, vy, gust)


def read_target_radius(scenario: Scenario) -> float:
    return scenario.section("target").number("radius_m", DEFAULT_TARGET_RADIUS_M, positive=True)


def read_sensor(scenario: Scenario) -> SensorModel:
    sec = scenario.section("sensor")
    sensor = SensorModel(
        bearing_std_rad=sec.number("bearing_std_rad", 0.0, min_value=0.0, max_value=math.pi,
                                   why="beyond pi the bearing is uniform noise"),
        range_std_m=sec.number("range_std_m", 0.0, min_value=0.0, max_value=POSITION_LIMIT_M),
        dropout_probability=sec.number("dropout_probability", 0.0, min_value=0.0, max_value=1.0),
        max_range_m=(sec.number("max_range_m", positive=True, max_value=2 * POSITION_LIMIT_M)
                     if sec.has("max_range_m") else math.inf),
        outlier_probability=sec.number("outlier_probability", 0.0, min_value=0.0, max_value=1.0),
        fov_rad=sec.number("fov_rad", 2.0 * math.pi, min_value=1e-3, max_value=2.0 * math.pi),
        fov_centre_rad=sec.number("fov_centre_rad", 0.0, min_value=-math.pi, max_value=math.pi),
    )
    sec.finish()
    return sensor


def estimator_noise_from_sensor(sensor: SensorModel, ev: dict[str, Any]) -> dict[str, Any]:
    """The estimator's measurement noise for this scenario's sensor: what [salvage.estimator]
    says, else the sensor's standard deviation, never below the EstimatorParams default (the
    floor that keeps a perfect simulated sensor from making the filter overconfident).

    Why: the [sensor] table is the perception's specification, and the filter is configured with
    it. A filter assuming 0.1 m range noise on a 0.5 m sensor rejects most observations at its
    6-sigma gate, re-initialises every third one and reads the 10 Hz position jitter as velocity
    (measured: a 4.5 m/s "current" estimate for a 0.36 m/s current, Monte Carlo seed 0 run 78)."""
    out = dict(ev)
    defaults = EstimatorParams()
    for key, std in (("bearing_std_rad", sensor.bearing_std_rad), ("range_std_m", sensor.range_std_m)):
        if key not in out:
            out[key] = max(float(getattr(defaults, key)), float(std))
    return out


def read_controller_choice(scenario: Scenario) -> str:
    """Which STT controller runs: kind "target" is the paper's terminal tracking only."""
    sec = scenario.section("salvage")
    default = "predictive" if scenario.kind == "mission" else "paper"
    choice = sec.string("controller", default, choices=CONTROLLERS)
    if scenario.kind == "target" and choice != "paper":
        raise sec.error("controller", "kind 'target' runs the paper's terminal tracking only "
                                      "(use kind 'mission' for the predictive controller)")
    return choice


def read_mission_settings(scenario: Scenario) -> MissionSettings:
    """[salvage] of a scenario run by the predictive controller: MissionSettings fields; the
    perception fields default to the [sensor]'s (the filter is configured for the declared
    sensor), target_radius_m to [target] radius_m."""
    sec = scenario.section("salvage")
    values: dict[str, Any] = {}
    for key in list(sec.data):
        if key == "controller":
            sec.raw(key)
        elif key in _MISSION_FIELDS:
            values[key] = sec.raw(key)
    sec.finish()
    sensor = read_sensor(scenario)
    values.setdefault("bearing_std_rad", sensor.bearing_std_rad)
    values.setdefault("range_std_m", sensor.range_std_m)
    values.setdefault("sensor_fov_rad", sensor.fov_rad)
    values.setdefault("sensor_fov_centre_rad", sensor.fov_centre_rad)
    values.setdefault("target_radius_m", read_target_radius(scenario))
    try:
        return MissionSettings(**values)
    except ParameterError as exc:
        raise sec.error(exc.field, f"{exc.value!r}: expected {exc.expected}") from None


def read_salvage(scenario: Scenario) -> SalvageParams:
    sec = scenario.section("salvage")
    values: dict[str, Any] = {}
    ev: dict[str, Any] = {}
    for key in list(sec.data):
        if key == "controller":
            sec.raw(key)
        elif key == "estimator":
            est = sec.section("estimator")
            for ek in list(est.data):
                if ek in _ESTIMATOR_FIELDS:
                    ev[ek] = est.raw(ek)
            est.finish(known=_ESTIMATOR_FIELDS)
        elif key in _SALVAGE_FIELDS:
            values[key] = sec.raw(key)
    sec.finish(known=_SALVAGE_FIELDS)
    try:
        values["estimator"] = EstimatorParams(**estimator_noise_from_sensor(read_sensor(scenario), ev))
    except ParameterError as exc:
        raise scenario.section("salvage").section("estimator", {}).error(
            exc.field, f"{exc.value!r}: expected {exc.expected}") from None
    if scenario.kind == "target":
        if values.get("rapid_approach_enabled", False):
            raise sec.error("rapid_approach_enabled", "kind 'target' is terminal tracking only "
                                                      "(use kind 'mission')")
        values["rapid_approach_enabled"] = False
    try:
        params = SalvageParams(**values)
        check_against_vessel(params, scenario.vessel)
    except ParameterError as exc:
        raise sec.error(exc.field, f"{exc.value!r}: expected {exc.expected}") from None
    dt = scenario.dt_control_s
    if not params.min_dt_s <= dt <= params.max_dt_s:
        raise ScenarioError(scenario.source, "dt_control_s", f"expected a control period in "
                            f"[salvage.min_dt_s, salvage.max_dt_s] = [{params.min_dt_s:g}, "
                            f"{params.max_dt_s:g}] s (what the salvage controller accepts), got {dt!r}")
    return params


def read_guidance(scenario: Scenario) -> tuple[str, dict[str, Any]]:
    """The rapid-approach law and its parameters, read exactly as the path kind reads them
    (`law`, optional `defaults_file`, per-law `[guidance.<law>]` override tables)."""
    from usv_salvage.guidance.defaults import law_defaults
    from usv_salvage.scenarios.kinds.path import read_guidance as read_path_guidance

    law, overrides, defaults = read_path_guidance(scenario)
    values = dict(law_defaults(law, defaults)) if defaults is not None else {}
    values.update(overrides.get(law, {}))
    return law, values


def read_summary_settings(scenario: Scenario) -> float:
    sec = scenario.section("summary")
    window = sec.number("capture_window_s", 10.0, min_value=0.0)
    sec.finish()
    return window


def build_controller(scenario: Scenario) -> PaperSalvageController | PredictiveSalvageController:
    if read_controller_choice(scenario) == "predictive":
        return PredictiveSalvageController(scenario.vessel, read_mission_settings(scenario),
                                           scenario.dt_control_s)
    law, overrides = read_guidance(scenario)
    return PaperSalvageController(scenario.vessel, read_salvage(scenario), scenario.gains, law, overrides)


def workspace_radius(scenario: Scenario) -> float:
    if read_controller_choice(scenario) == "predictive":
        return read_mission_settings(scenario).workspace_radius_m
    return read_salvage(scenario).workspace_radius_m


def hull_clearance_series(x: np.ndarray, y: np.ndarray, psi: np.ndarray, xt: np.ndarray,
                          yt: np.ndarray, length_m: float, beam_m: float, radius_m: float
                          ) -> tuple[np.ndarray, np.ndarray]:
    """Gap between the hull rectangle and the target disc at every sample, and whether the
    target centre is inside the rectangle (vectorised `mission.kernels.hull_disc_clearance`)."""
    dx, dy = xt - x, yt - y
    c, s = np.cos(psi), np.sin(psi)
    xb = c * dx + s * dy
    yb = -s * dx + c * dy
    ex = np.maximum(np.abs(xb) - 0.5 * length_m, 0.0)
    ey = np.maximum(np.abs(yb) - 0.5 * beam_m, 0.0)
    inside = (np.abs(xb) <= 0.5 * length_m) & (np.abs(yb) <= 0.5 * beam_m)
    return np.sqrt(ex * ex + ey * ey) - radius_m, inside


def _phase_transitions(result: SimResult) -> list[list[Any]]:
    out: list[list[Any]] = [[0.0, "start", str(result.phase[0])]] if len(result.phase) else []
    phases = np.asarray(result.phase, dtype=object)
    for k in np.flatnonzero(phases[1:] != phases[:-1]) + 1:
        out.append([round(float(result.time_s[k]), 3), str(phases[k - 1]), str(phases[k])])
    return out


def first_capture_s(t_s: np.ndarray, in_workspace: np.ndarray, window_s: float) -> float | None:
    """Start of the first stretch of at least `window_s` with the target in the workspace (None if
    there is none): a mission captured once and lost later has a first capture but is not
    `captured` at the end."""
    # The same rule as `captured` (t_end - t_capture >= window), applied to every stretch:
    # stretch starts and ends from the edges of the boolean series, the first long enough wins.
    inside = np.asarray(in_workspace, dtype=bool)
    if not inside.any():
        return None
    edges = np.diff(np.concatenate(([False], inside, [False])).astype(np.int8))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1) - 1
    t = np.asarray(t_s, dtype=float)
    long_enough = t[ends] - t[starts] >= window_s - 1e-9
    if not long_enough.any():
        return None
    return float(t[starts[int(np.argmax(long_enough))]])


def target_summary(scenario: Scenario, result: SimResult, workspace_radius_m: float, window_s: float,
                   aux_radius_m: float | None = None) -> dict[str, Any]:
    if result.target_xy_m is None:
        raise ValueError("a target scenario's result has no target track")
    x, y, psi = result.x_m, result.y_m, result.psi_rad
    xt, yt = result.target_xy_m[:, 0], result.target_xy_m[:, 1]
    dx, dy = xt - x, yt - y
    dist = np.hypot(dx, dy)
    yb = -np.sin(psi) * dx + np.cos(psi) * dy
    r_w = float(workspace_radius_m)
    in_ws = (dist <= r_w) & (yb <= 0.0)
    t = result.time_s
    if len(t) == 0:
        raise ValueError("a target scenario's result has no rows")
    dt = float(t[1] - t[0]) if len(t) > 1 else scenario.dt_control_s
    t_end = float(t[-1])
    captured_now = bool(in_ws[-1])
    # Start of the final uninterrupted captured interval.
    t_capture = None
    if captured_now:
        k = len(in_ws) - 1
        while k > 0 and in_ws[k - 1]:
            k -= 1
        t_capture = float(t[k])
    captured = bool(captured_now and t_capture is not None and t_end - t_capture >= window_s - 1e-9)
    t_first = first_capture_s(t, in_ws, window_s)
    gap, inside = hull_clearance_series(x, y, psi, xt, yt, scenario.vessel.length_m,
                                        scenario.vessel.beam_m, read_target_radius(scenario))
    hull = bool(inside.any())
    touching = gap <= 0.0
    contacts = int(touching[0]) + int(np.count_nonzero(touching[1:] & ~touching[:-1])) if len(t) else 0
    stage = result.diagnostics.get("stage_code")
    approach_start = None
    if stage is not None:
        hits = np.flatnonzero(stage == Stage.APPROACH.code)
        approach_start = float(t[hits[0]]) if hits.size else None
    rising = np.flatnonzero(np.diff(dist) < 0.0)
    first_peak = float(t[rising[0]]) if rising.size and rising[0] > 0 else None
    summary: dict[str, Any] = {
        "final_distance_m": float(dist[-1]),
        "min_distance_m": float(dist.min()),
        "workspace_radius_m": r_w,
        "aux_radius_m": aux_radius_m,
        "hull_length_m": scenario.vessel.length_m,
        "hull_beam_m": scenario.vessel.beam_m,
        "captured": captured,
        "target_on_starboard": bool(yb[-1] <= 0.0),
        "time_to_capture_s": t_capture if captured else None,
        "first_capture_s": t_first,
        "phase_final": str(result.phase[-1]),
        "final_heading_rad": float(wrap_angle(float(psi[-1]))),
        "hull_overlap": hull,
        "min_hull_clearance_m": float(gap.min()) if len(t) else None,
        "hull_contacts": contacts,
        "target_radius_m": read_target_radius(scenario),
        "controller": read_controller_choice(scenario),
        "approach_start_s": approach_start,
        "first_distance_peak_s": first_peak,
        "final_speed_mps": float(result.u_mps[-1]),
        "capture_window_s": window_s,
        "duration_s": t_end + dt,
        "transitions": _phase_transitions(result),
    }
    if scenario.kind == "mission":
        ye = result.diagnostics.get("cross_track_m")
        rapid = np.asarray(result.phase, dtype=object) == "rapid_approach"
        if ye is not None and rapid.any():
            vals = np.abs(ye[rapid])
            vals = vals[np.isfinite(vals)]
            summary["cross_track_max_m"] = float(vals.max()) if vals.size else 0.0
        else:
            summary["cross_track_max_m"] = 0.0
        summary["rapid_approach_s"] = float(rapid.sum() * dt)
    return summary


class _TargetKindBase:
    sections = ("target", "sensor", "salvage", "guidance", "summary")

    def validate(self, scenario: Scenario) -> None:
        read_target(scenario)
        read_sensor(scenario)
        if read_controller_choice(scenario) == "predictive":
            read_mission_settings(scenario)
        else:
            read_salvage(scenario)
            read_guidance(scenario)
        read_summary_settings(scenario)

    def build(self, scenario: Scenario) -> PaperSalvageController | PredictiveSalvageController:
        return build_controller(scenario)

    def environment(self, scenario: Scenario) -> Environment:
        env = scenario.environment
        return Environment(env.current_x_mps, env.current_y_mps, target=read_target(scenario),
                           sensor=read_sensor(scenario), gust=env.gust)

    def summarize(self, scenario: Scenario, result: SimResult) -> dict[str, Any]:
        aux = None
        if read_controller_choice(scenario) == "paper":
            aux = read_salvage(scenario).aux_radius_m
        return target_summary(scenario, result, workspace_radius(scenario),
                              read_summary_settings(scenario), aux)


@register_kind("target")
class TargetKind(_TargetKindBase):
    """Terminal tracking of a stationary or moving target (rapid approach disabled)."""


@register_kind("mission")
class MissionKind(_TargetKindBase):
    """The full STT mission: rapid approach, braking, terminal tracking, holding."""
