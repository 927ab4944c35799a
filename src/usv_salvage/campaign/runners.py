"""Run functions: how one sampled input set becomes one simulation and one result row.

A run function is any picklable callable `run_fn(sample: dict, seed: int) -> dict` (the seed is
for the simulation's own randomness, e.g. sensor noise). It may also carry:
    input_keys     the sample names it understands (the engine rejects ranges with others)
    outcome_keys   the result names it returns (failed rows get None for each)
    success_key    the boolean outcome that counts as a success (default "captured")
    config()       a JSON-able dict that, with the class, rebuilds it (stored for replay/resume)
    input_bounds() name -> (low, high, low_open, why): the interval each input must lie in (the
                   engine checks *both* ends of every range against it and blames the ranges file)
    check_ranges(ranges)  raise if the ranges make no sense for it (here: the base scenario with
                   all low ends, and with all high ends, must validate; errors name the ranges file)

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
from usv_salvage.limits import ANGLE_LIMIT_RAD, POSITION_LIMIT_M, StateLimits, hull_radius_m, top_speed_mps

Bounds = dict[str, tuple[float, float, bool, str]]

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

_SCENARIO_CACHE: dict[tuple[str, float | None, str | None], Any] = {}
_PLANT_CACHE: dict[tuple[str, tuple], Any] = {}


def _base_scenario(name: str, duration_s: float | None, boat: str | None = None):
    """Load (once per process: a worker keeps it for all its runs), apply the duration, and put
    it on `boat` (a preset, an `onboard` directory or a boat.toml) when given."""
    key = (name, duration_s, boat)
    sc = _SCENARIO_CACHE.get(key)
    if sc is None:
        from usv_salvage.scenarios import load_scenario

        sc = load_scenario(name)
        if duration_s is not None:
            sc = replace(sc, duration_s=float(duration_s))
        if boat is not None:
            sc = sc.with_boat(boat)
        _SCENARIO_CACHE[key] = sc
    return sc


def _plant(spec: str | None, args: tuple):
    """The run's plant: None (the scenario's own vessel model) or a user's, built once per process
    from "MODULE:CALLABLE" and its arguments (sim.load_plant) and reset by every run."""
    if spec is None:
        return None
    key = (spec, tuple(args))
    plant = _PLANT_CACHE.get(key)
    if plant is None:
        from usv_salvage.sim import load_plant

        plant = _PLANT_CACHE[key] = load_plant(spec, args)
    return plant


def _validate(sc) -> None:
    from usv_salvage.scenarios.base import validate_scenario

    validate_scenario(sc)


def _angle(why: str = "rad") -> tuple[float, float, bool, str]:
    return (-ANGLE_LIMIT_RAD, ANGLE_LIMIT_RAD, False, why)


def _common_bounds(vessel) -> Bounds:
    top = top_speed_mps(vessel)
    return {
        "current_speed_mps": (0.0, top, False, f"at most the top speed of vessel {vessel.name!r} "
                              "through the water"),
        "current_direction_rad": _angle(),
        "initial_heading_rad": _angle(),
    }


def check_corners(run_fn, ranges) -> None:
    """The base scenario with every low end, and with every high end, must be a valid scenario;
    a ScenarioError is re-raised naming the ranges file (and its field where it is one)."""
    for corner, pick in (("low", 0), ("high", 1)):
        sample = {k: v[pick] for k, v in ranges.inputs.items()}
        try:
            run_fn.variant(sample)
        except ScenarioError as exc:
            field = "inputs"
            if ranges.duration_s is not None and (exc.field == "duration_s"
                                                  or _valid_at_own_duration(run_fn, sample)):
                field = "campaign.duration_s"    # the duration override is what breaks it
            raise ScenarioError(ranges.source, field, f"with the {corner} end of every range the "
                                f"run is invalid: {exc}") from None


def _valid_at_own_duration(run_fn, sample) -> bool:
    """The sample gives a valid scenario when the base scenario keeps its own duration."""
    config = run_fn.config() if hasattr(run_fn, "config") else None
    if config is None or "duration_s" not in config:
        return False
    try:
        type(run_fn)(**{**config, "duration_s": None}).variant(sample)
    except ScenarioError:
        return False
    return True


def base_scenario_for(ranges, boat: str | None = None):
    """The base scenario of a ranges file (on `boat` if given); a bad `campaign.scenario` names
    the ranges file."""
    try:
        return _base_scenario(ranges.scenario, ranges.duration_s, boat)
    except ScenarioError as exc:
        field = ("campaign.duration_s" if exc.field == "duration_s" and ranges.duration_s is not None
                 else "campaign.scenario")
        raise ScenarioError(ranges.source, field, f"{ranges.scenario!r}: {exc}") from None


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


class MissionRun:
    """One randomised run of a target/mission scenario (the default run function), optionally
    on another boat than the scenario's (`boat`, see `Scenario.with_boat`)."""

    input_keys = MISSION_INPUT_KEYS
    outcome_keys = MISSION_OUTCOME_KEYS
    success_key = "captured"

    def __init__(self, scenario: str = "mission", duration_s: float | None = None,
                 drift_with_current: bool = False, boat: str | None = None,
                 plant: str | None = None, plant_args: tuple | list = ()) -> None:
        """boat: run on this boat (`Scenario.with_boat`). plant: "MODULE:CALLABLE" building the
        plant the controller meets (any `sim.Plant`, e.g. a user's own simulator); default the
        scenario's vessel model. Both are strings so the run function can be stored and rebuilt."""
        self.scenario = scenario
        self.duration_s = duration_s
        self.drift_with_current = bool(drift_with_current)
        self.boat = None if boat is None else str(boat)
        self.plant = plant
        self.plant_args = tuple(plant_args)

    def config(self) -> dict[str, Any]:
        out: dict[str, Any] = {"scenario": self.scenario, "duration_s": self.duration_s,
                               "drift_with_current": self.drift_with_current}
        if self.boat is not None:
            out["boat"] = self.boat
        if self.plant is not None:
            out.update(plant=self.plant, plant_args=list(self.plant_args))
        return out

    def input_bounds(self) -> Bounds:
        sc = _base_scenario(self.scenario, self.duration_s, self.boat)
        v = sc.vessel
        top = top_speed_mps(v)
        return {
            "target_distance_m": (hull_radius_m(v), POSITION_LIMIT_M, True,
                                  f"> half the hull diagonal of vessel {v.name!r} (so that no target "
                                  "starts inside the hull) and within the position bound"),
            "target_bearing_rad": _angle(),
            "drift_speed_mps": (0.0, top, False, f"at most the top speed of vessel {v.name!r}"),
            "drift_direction_rad": _angle(),
            **_common_bounds(v),
            "bearing_std_rad": (0.0, math.pi, False, "a standard deviation of a bearing"),
            "range_std_m": (0.0, POSITION_LIMIT_M, False, "a standard deviation of a range"),
            "dropout_probability": (0.0, 1.0, False, "a probability"),
            "outlier_probability": (0.0, 1.0, False, "a probability"),
        }

    def check_ranges(self, ranges) -> None:
        _plant(self.plant, self.plant_args)  # fails early on a bad plant spec
        sc = base_scenario_for(ranges, self.boat)
        if sc.kind not in ("mission", "target"):
            raise ScenarioError(ranges.source, "campaign.scenario", f"MissionRun needs a mission or "
                                f"target scenario, got {sc.source} of kind {sc.kind!r}")
        check_corners(self, ranges)   # fails early if invalid

    def variant(self, sample: dict[str, float]):
        """The base scenario with this run's inputs applied (validated).

        Target drift: with drift_with_current the target moves with the (sampled) current, its
        gust included, plus a leeway given by drift_speed_mps / drift_direction_rad relative to
        the water (wind on the floating object; none when those inputs are absent). Without it, drift_* is the
        target's velocity over ground, independent of the current.
        """
        sc = _apply_current_and_heading(_base_scenario(self.scenario, self.duration_s, self.boat), sample)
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
            if self.drift_with_current:   # carried by the water (gust included) plus the leeway
                target.pop("vx_mps", None)
                target.pop("vy_mps", None)
                target.update(leeway_x_mps=vx, leeway_y_mps=vy, drift_with_current=True)
            else:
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
        plant = _plant(self.plant, self.plant_args)
        if plant is None and read_controller_choice(sc) == "predictive":
            from usv_salvage.batch.mission import run_mission_compiled

            summary = run_mission_compiled(sc, rng_seed=seed).summary
        else:   # the published STT, or a plant of the user's: the Python loop
            summary = run_scenario(sc, rng_seed=seed, plant=plant).summary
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

    def input_bounds(self) -> Bounds:
        v = _base_scenario(self.scenario, self.duration_s).vessel
        speed = StateLimits.for_vessel(v).speed_mps
        return {**_common_bounds(v),
                "speed_command_mps": (-speed, speed, False, f"2 x the top speed of vessel {v.name!r}")}

    def check_ranges(self, ranges) -> None:
        sc = base_scenario_for(ranges)
        if sc.kind != "controller":
            raise ScenarioError(ranges.source, "campaign.scenario", f"ControllerRun needs a "
                                f"controller scenario, got {sc.source} of kind {sc.kind!r}")
        check_corners(self, ranges)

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
    """The run function that fits the ranges' base scenario: mission/target or controller;
    `boat` puts a mission on another boat (`montecarlo --boat`)."""
    sc = base_scenario_for(ranges)
    if sc.kind == "controller":
        if ranges.drift_with_current:
            raise ScenarioError(ranges.source, "target.drift_with_current",
                                "a controller scenario has no target")
        if boat is not None:
            raise ScenarioError(ranges.source, "campaign.scenario",
                                "--boat needs a mission or target scenario")
        return ControllerRun(ranges.scenario, ranges.duration_s)
    return MissionRun(ranges.scenario, ranges.duration_s, ranges.drift_with_current, boat=boat)
