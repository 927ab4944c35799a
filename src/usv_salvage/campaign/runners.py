"""Run functions: how one sampled input set becomes one simulation and one result row.

A run function is any picklable callable `run_fn(sample: dict, seed: int) -> dict` (the seed is
for the simulation's own randomness, e.g. sensor noise). It may also carry:
    input_keys     the sample names it understands (the engine rejects ranges with others)
    outcome_keys   the result names it returns (failed rows get None for each)
    success_key    the boolean outcome that counts as a success (default "captured")
    config()       a JSON-able dict that, with the class, rebuilds it (stored for replay/resume)
    check_ranges(ranges)  raise if the ranges make no sense for it

`MissionRun` (the default) varies the STT mission scenario; `ControllerRun` varies a controller
scenario and runs it through the compiled loop (cheap: used to develop and test the engine, and
a campaign of its own for controller robustness).
"""

from __future__ import annotations

import copy
import math
from dataclasses import replace
from typing import Any

from usv_salvage.errors import ScenarioError

MISSION_INPUT_KEYS = (
    "target_distance_m",      # from the USV's start position
    "target_bearing_rad",     # global bearing of the target from the USV's start (CCW from east)
    "drift_speed_mps",        # target drift (speed, direction it moves towards): over ground, or
    "drift_direction_rad",    # the leeway relative to the water with drift_with_current
    "current_speed_mps",      # water current acting on the USV (direction it flows towards)
    "current_direction_rad",
    "initial_heading_rad",
    "bearing_std_rad",        # perception noise
    "range_std_m",
    "dropout_probability",
    "outlier_probability",    # perception reports something else (see sim.SensorModel)
    "max_range_m",            # detection only within this range ...
    "fov_rad",                # ... and this field of view (full angle) ...
    "fov_centre_rad",         # ... centred on this bearing relative to the bow (CCW)
    "gust_speed_mps",         # time-varying current: amplitude, period, direction, phase
    "gust_period_s",          # (sim.environment.Gust; the target drifts with it too)
    "gust_direction_rad",
    "gust_phase_rad",
)
MISSION_OUTCOME_KEYS = ("captured", "time_to_capture_s", "first_capture_s", "final_distance_m",
                        "min_distance_m", "hull_overlap", "min_hull_clearance_m", "hull_contacts",
                        "cross_track_max_m", "phase_final", "controller")

_SCENARIO_CACHE: dict[tuple[str, float | None], Any] = {}


def _base_scenario(name: str, duration_s: float | None):
    """Load (once per process: a worker keeps it for all its runs) and apply the duration."""
    key = (name, duration_s)
    sc = _SCENARIO_CACHE.get(key)
    if sc is None:
        from usv_salvage.scenarios import load_scenario

        sc = load_scenario(name)
        if duration_s is not None:
            sc = replace(sc, duration_s=float(duration_s))
        _SCENARIO_CACHE[key] = sc
    return sc


def _validate(sc) -> None:
    from usv_salvage.scenarios.base import KIND_HANDLERS

    KIND_HANDLERS[sc.kind].validate(sc)


_GUST_KEYS = {"gust_speed_mps": "speed_mps", "gust_period_s": "period_s",
              "gust_direction_rad": "direction_rad", "gust_phase_rad": "phase_rad"}


def _apply_current_and_heading(sc, sample: dict[str, float]):
    if any(k in sample for k in _GUST_KEYS):
        from usv_salvage.sim.environment import Gust

        values = {f: float(sample.get(k, getattr(sc.gust, f))) for k, f in _GUST_KEYS.items()}
        try:
            sc = replace(sc, gust=Gust(**values))
        except ValueError as exc:
            raise ScenarioError("montecarlo", "inputs.gust_*", str(exc)) from None
    if "current_speed_mps" in sample or "current_direction_rad" in sample:
        speed = sample.get("current_speed_mps", sc.current_speed_mps)
        if speed < 0.0:
            raise ScenarioError("montecarlo", "inputs.current_speed_mps",
                                f"expected a speed >= 0, got {speed!r}")
        sc = replace(sc, current_speed_mps=float(speed),
                     current_direction_rad=float(sample.get("current_direction_rad",
                                                            sc.current_direction_rad)))
    if "initial_heading_rad" in sample:
        sc = replace(sc, initial_state=replace(sc.initial_state,
                                               psi_rad=float(sample["initial_heading_rad"])))
    return sc


def with_boat(sc, boat: str | None):
    """The scenario run on another boat (`boat.load_boat`: a preset name, a DIR written by
    `onboard`, or a boat.toml): its vessel, its gains and its [salvage] settings (the arm's
    workspace radius at least) replace the scenario's.

    Mission definition for another boat: the same transit-time budget. The time limit is the
    scenario's multiplied by (transit speed of the scenario's boat / transit speed of this
    boat), never shortened (transit speeds as the predictive controller derives them, see
    `salvage.mission.settings`): a 300 m target is as far for a 6 m boat at 5 m/s in 400 s as
    for one at 1.7 m/s in 1190 s. Single runs (`run --boat`) use the same rule."""
    if boat is None:
        return sc
    from usv_salvage.boat import load_boat
    from usv_salvage.scenarios.kinds.target import read_controller_choice, read_mission_settings

    cfg = load_boat(boat)
    sections = copy.deepcopy(sc.sections)
    salvage = dict(sections.get("salvage", {}))
    salvage.update(cfg.salvage)
    sections["salvage"] = salvage
    out = replace(sc, vessel=cfg.vessel, gains=cfg.gains, sections=sections)
    if sc.kind == "mission" and read_controller_choice(sc) == "predictive":
        from usv_salvage.salvage.mission.settings import derive

        base = derive(sc.vessel, read_mission_settings(sc), sc.dt_control_s)["transit_speed_mps"]
        new = derive(out.vessel, read_mission_settings(out), out.dt_control_s)["transit_speed_mps"]
        if new < base:
            duration = round(sc.duration_s * base / new / sc.dt_control_s) * sc.dt_control_s
            out = replace(out, duration_s=float(round(duration, 6)))
    return out


class MissionRun:
    """One randomised run of a target/mission scenario (the default run function), optionally
    on another boat than the scenario's (`boat`, see `with_boat`)."""

    input_keys = MISSION_INPUT_KEYS
    outcome_keys = MISSION_OUTCOME_KEYS
    success_key = "captured"

    def __init__(self, scenario: str = "mission", duration_s: float | None = None,
                 drift_with_current: bool = False, boat: str | None = None) -> None:
        self.scenario = scenario
        self.duration_s = duration_s
        self.drift_with_current = bool(drift_with_current)
        self.boat = None if boat is None else str(boat)
        self._boat_scenario = None

    def config(self) -> dict[str, Any]:
        out: dict[str, Any] = {"scenario": self.scenario, "duration_s": self.duration_s,
                               "drift_with_current": self.drift_with_current}
        if self.boat is not None:
            out["boat"] = self.boat
        return out

    def _base(self):
        if self._boat_scenario is None:
            self._boat_scenario = with_boat(_base_scenario(self.scenario, self.duration_s), self.boat)
        return self._boat_scenario

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state["_boat_scenario"] = None     # rebuilt in the worker
        return state

    def check_ranges(self, ranges) -> None:
        sc = _base_scenario(self.scenario, self.duration_s)
        if sc.kind not in ("mission", "target"):
            raise ScenarioError(sc.source, "kind", f"MissionRun needs a mission or target scenario, "
                                f"got kind {sc.kind!r}")
        self.variant({k: lo for k, (lo, _hi) in ranges.inputs.items()})  # fails early if invalid

    def variant(self, sample: dict[str, float]):
        """The base scenario with this run's inputs applied (validated).

        Target drift: with drift_with_current the target moves with the (sampled) current plus
        a leeway given by drift_speed_mps / drift_direction_rad relative to the water (wind on
        the floating object; none when those inputs are absent). Without it, drift_* is the
        target's velocity over ground, independent of the current.
        """
        sc = _apply_current_and_heading(self._base(), sample)
        x0, y0 = sc.initial_state.x_m, sc.initial_state.y_m
        target = dict(sc.sections.get("target", {}))
        if "target_distance_m" in sample or "target_bearing_rad" in sample:
            tx, ty = float(target.get("x_m", x0)), float(target.get("y_m", y0))
            dist = sample.get("target_distance_m", math.hypot(tx - x0, ty - y0))
            bearing = sample.get("target_bearing_rad", math.atan2(ty - y0, tx - x0))
            target["x_m"] = x0 + dist * math.cos(bearing)
            target["y_m"] = y0 + dist * math.sin(bearing)
        has_drift = "drift_speed_mps" in sample or "drift_direction_rad" in sample
        if self.drift_with_current and not has_drift:
            target.pop("vx_mps", None)
            target.pop("vy_mps", None)
            target["drift_with_current"] = True
        elif has_drift:
            speed = float(sample.get("drift_speed_mps", 0.0))
            direction = float(sample.get("drift_direction_rad", 0.0))
            if speed < 0.0:
                raise ScenarioError("montecarlo", "inputs.drift_speed_mps",
                                    f"expected a speed >= 0, got {speed!r}")
            vx, vy = speed * math.cos(direction), speed * math.sin(direction)
            if self.drift_with_current:
                env = sc.environment
                vx, vy = vx + env.current_x_mps, vy + env.current_y_mps
            target.update(vx_mps=vx, vy_mps=vy, drift_with_current=False)
        sections = copy.deepcopy(sc.sections)
        sections["target"] = target
        sensor = dict(sections.get("sensor", {}))
        for key in ("bearing_std_rad", "range_std_m", "dropout_probability", "outlier_probability",
                    "max_range_m", "fov_rad", "fov_centre_rad"):
            if key in sample:
                sensor[key] = float(sample[key])
        if sensor:
            sections["sensor"] = sensor
        sc = replace(sc, sections=sections)
        _validate(sc)
        return sc

    def __call__(self, sample: dict[str, float], seed: int) -> dict[str, Any]:
        """One mission: the compiled mission loop for the predictive controller (identical to
        the Python loop, tests/test_mission_compiled.py), the Python loop for the paper's."""
        from usv_salvage.scenarios import run_scenario
        from usv_salvage.scenarios.kinds.target import read_controller_choice

        sc = self.variant(sample)
        if read_controller_choice(sc) == "predictive":
            from usv_salvage.batch.mission import run_mission_compiled

            summary = run_mission_compiled(sc, rng_seed=seed).summary
        else:
            summary = run_scenario(sc, rng_seed=seed).summary
        out = {key: summary.get(key) for key in self.outcome_keys}
        out["captured"] = bool(out["captured"])
        out["hull_overlap"] = bool(out["hull_overlap"])
        return out


class ControllerRun:
    """One randomised run of a controller scenario through the compiled loop.

    Success ("tracked"): heading error after the scenario's metrics_after_s stays below
    `tolerance_rad`.
    """

    input_keys = ("current_speed_mps", "current_direction_rad", "initial_heading_rad",
                  "speed_command_mps")
    outcome_keys = ("tracked", "heading_error_max_rad", "heading_error_rms_rad", "speed_final_mps")
    success_key = "tracked"

    def __init__(self, scenario: str = "controller-1ms", duration_s: float | None = None,
                 tolerance_rad: float = 0.1) -> None:
        self.scenario = scenario
        self.duration_s = duration_s
        self.tolerance_rad = float(tolerance_rad)

    def config(self) -> dict[str, Any]:
        return {"scenario": self.scenario, "duration_s": self.duration_s,
                "tolerance_rad": self.tolerance_rad}

    def check_ranges(self, ranges) -> None:
        sc = _base_scenario(self.scenario, self.duration_s)
        if sc.kind != "controller":
            raise ScenarioError(sc.source, "kind", f"ControllerRun needs a controller scenario, "
                                f"got kind {sc.kind!r}")
        self.variant({k: lo for k, (lo, _hi) in ranges.inputs.items()})

    def variant(self, sample: dict[str, float]):
        sc = _apply_current_and_heading(_base_scenario(self.scenario, self.duration_s), sample)
        if "speed_command_mps" in sample:
            sc = sc.with_value("command", "speed",
                               {"type": "constant", "value": float(sample["speed_command_mps"])})
        _validate(sc)
        return sc

    def __call__(self, sample: dict[str, float], seed: int) -> dict[str, Any]:
        from usv_salvage.batch import simulate_compiled

        summary = simulate_compiled(self.variant(sample)).meta["summary"]
        return {
            "tracked": bool(summary["heading_error_max_rad"] <= self.tolerance_rad),
            "heading_error_max_rad": summary["heading_error_max_rad"],
            "heading_error_rms_rad": summary["heading_error_rms_rad"],
            "speed_final_mps": summary["speed_final_mps"],
        }


def default_run_fn(ranges, boat: str | None = None):
    """The run function that fits the ranges' base scenario: mission/target or controller."""
    sc = _base_scenario(ranges.scenario, ranges.duration_s)
    if sc.kind == "controller":
        if ranges.drift_with_current:
            raise ScenarioError(ranges.source, "target.drift_with_current",
                                "a controller scenario has no target")
        if boat is not None:
            raise ScenarioError(ranges.source, "campaign.scenario",
                                "--boat needs a mission or target scenario")
        return ControllerRun(ranges.scenario, ranges.duration_s)
    return MissionRun(ranges.scenario, ranges.duration_s, ranges.drift_with_current, boat)
