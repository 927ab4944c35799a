"""Scenarios: data files (TOML) that say which vessel, which start, which gains, which world,
and what to command. Built-in ones ship in `scenarios/builtin/`; users copy and edit them.

Common fields (all kinds):
    name, description, kind, duration_s, dt_control_s (0.1), plant_substep_s (0.02),
    seed (0: seeds the random generator of sensor noise; `run --seed` overrides it)
    [vessel]        preset = a vessel preset (usv_salvage.vessels) plus fields to override, or
                    model = "printed" | "general" with all of that model's fields
    [initial_state] x_m, y_m, psi_rad, u_mps, v_mps, r_radps (all default 0)
    [controller]    gains = "boat" (default: the gains of the boat preset the vessel comes from;
                    a custom vessel must give its own), "table1", a table k_vp..k_hd, or
                    gains_file = "tuned.toml"
    [current]       speed_mps, direction_rad (direction the water flows towards; default none)
Kind-specific sections (`command`, `path`, `guidance`, `target`, `sensor`, ...) are read by the
kind's handler (see `KIND_HANDLERS`).

Bounds (`check_common`, on every scenario, also after a Monte Carlo run changed it; the README's
"Inputs and limits" lists them): dt_control_s in [1 ms, 1 s]; at least one and at most
`MAX_CONTROL_STEPS` control periods (a refusal with the estimate of periods, memory and RK4
sub-steps, never a run that cannot finish); at most `MAX_SUBSTEPS_PER_PERIOD` RK4 sub-steps per
period; the initial state within `limits.StateLimits.for_vessel`; the current no faster than the
vessel's top speed through the water.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any, Protocol

from usv_salvage.boat import preset_gains, read_vessel_mapping
from usv_salvage.errors import (
    DivergenceError,
    MeasurementError,
    ParameterError,
    ScenarioError,
    read_toml_file,
)
from usv_salvage.limits import (
    ANGLE_LIMIT_RAD,
    MAX_CONTROL_PERIOD_S,
    MIN_CONTROL_PERIOD_S,
    StateLimits,
    top_speed_mps,
)
from usv_salvage.params import TABLE1_GAINS, ControllerGains
from usv_salvage.scenarios.fields import Section
from usv_salvage.sim import ControlSystem, Environment, SimResult, VesselPlant, simulate
from usv_salvage.sim.simulator import DEFAULT_PLANT_SUBSTEP_S
from usv_salvage.types import VesselState
from usv_salvage.vessels import Vessel

COMMON_KEYS = ("name", "description", "kind", "duration_s", "dt_control_s", "plant_substep_s",
               "seed", "vessel", "initial_state", "controller", "current")
# A run must be able to finish: 2,000,000 periods is 55 h at 10 Hz and about 1 GB of results
# (one row of ~60 float columns per period); 1,000 RK4 sub-steps per period is a 0.1 ms
# sub-step at 10 Hz, far below what the model needs (0.02 s, sim/simulator.py).
MAX_CONTROL_STEPS = 2_000_000
MAX_SUBSTEPS_PER_PERIOD = 1_000
RESULT_BYTES_PER_STEP = 480


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    kind: str
    source: str
    vessel: Vessel
    initial_state: VesselState
    gains: ControllerGains
    duration_s: float
    dt_control_s: float
    plant_substep_s: float
    current_speed_mps: float
    current_direction_rad: float
    sections: dict[str, Any] = field(default_factory=dict)
    base_dir: Path | None = None
    seed: int = 0

    def section(self, key: str) -> Section:
        return Section(self.sections.get(key, {}), self.source, key)

    def with_value(self, section: str, key: str, value: Any) -> Scenario:
        """A copy with one kind-specific field changed (e.g. guidance.law from the CLI)."""
        sections = copy.deepcopy(self.sections)
        sections.setdefault(section, {})[key] = value
        return replace(self, sections=sections)

    def with_gains(self, gains: ControllerGains) -> Scenario:
        return replace(self, gains=gains)

    @property
    def environment(self) -> Environment:
        return Environment.from_current(self.current_speed_mps, self.current_direction_rad)

    @property
    def plant(self) -> VesselPlant:
        return VesselPlant(self.vessel, self.plant_substep_s)


class KindHandler(Protocol):
    """What a scenario kind provides: validation, the system to run, the world, the summary."""

    sections: tuple[str, ...]

    def validate(self, scenario: Scenario) -> None: ...

    def build(self, scenario: Scenario) -> ControlSystem: ...

    def environment(self, scenario: Scenario) -> Environment: ...

    def summarize(self, scenario: Scenario, result: SimResult) -> dict[str, Any]: ...


KIND_HANDLERS: dict[str, KindHandler] = {}


def register_kind(name: str) -> Callable[[type], type]:
    def deco(cls: type) -> type:
        KIND_HANDLERS[name] = cls()
        return cls

    return deco


def _ensure_kinds_loaded() -> None:
    # Kind handlers live in their own modules (which import guidance/salvage layers); import them
    # lazily so that loading the scenario base does not pull every layer in.
    from usv_salvage.scenarios import kinds  # noqa: F401


def load_gains_file(path: str | Path) -> ControllerGains:
    """Read a gains file: TOML with a [gains] table of the six eq. 25 names (what `tune` writes)."""
    path = Path(path)
    source = str(path)
    data = read_toml_file(path)
    sec = Section(data, source)
    gains = sec.section("gains")
    for key in list(data):
        if key != "gains":
            sec.raw(key)  # metadata written by `tune` (objective, seed, ...) is allowed
    return _gains_from_section(gains)


def _gains_from_section(sec: Section) -> ControllerGains:
    values = {name: sec.number(name, min_value=0.0) for name in
              ("k_vp", "k_vi", "k_vd", "k_hp", "k_hi", "k_hd")}
    sec.finish()
    return ControllerGains(**values)


def read_vessel(sec: Section) -> Vessel:
    """[vessel]: `preset` (default "paper-sim") plus fields to override, or `model` ("printed" |
    "general") with all of that model's fields (see usv_salvage.vessels and boat.read_vessel_mapping)."""
    data = dict(sec.data)
    if "model" not in data:
        data.setdefault("preset", "paper-sim")
    for key in sec.data:
        sec.raw(key)
    try:
        return read_vessel_mapping(data)
    except ParameterError as exc:
        if exc.field == "preset":
            raise sec.error("preset", str(exc)) from None
        raise sec.error(exc.field, f"{exc.value!r}: expected {exc.expected}") from None


def parse_scenario(data: dict[str, Any], source: str, base_dir: Path | None = None) -> Scenario:
    _ensure_kinds_loaded()
    root = Section(data, source)
    name = root.string("name")
    description = root.string("description", "")
    kind = root.string("kind", choices=tuple(sorted(KIND_HANDLERS)))
    handler = KIND_HANDLERS[kind]
    duration_s = root.number("duration_s", positive=True)
    dt_s = root.number("dt_control_s", 0.1, positive=True)
    substep_s = root.number("plant_substep_s", DEFAULT_PLANT_SUBSTEP_S, positive=True)
    seed = root.integer("seed", 0, min_value=0)
    vessel = read_vessel(root.section("vessel", {}))

    init = root.section("initial_state", {})
    try:
        initial = VesselState(**{k: init.number(k, 0.0) for k in
                                 ("x_m", "y_m", "psi_rad", "u_mps", "v_mps", "r_radps")})
    except ParameterError as exc:  # pragma: no cover - Section.number already checks
        raise init.error(exc.field, str(exc)) from None
    init.finish()

    ctrl = root.section("controller", {})
    if ctrl.has("gains_file"):
        gfile = Path(ctrl.string("gains_file"))
        if not gfile.is_absolute() and base_dir is not None:
            gfile = base_dir / gfile
        gains = load_gains_file(gfile)
    elif ctrl.has("gains") and isinstance(ctrl.data["gains"], dict):
        gains = _gains_from_section(ctrl.section("gains"))
    elif ctrl.string("gains", "boat", choices=("table1", "boat")) == "table1":
        gains = TABLE1_GAINS
    else:
        # The gains of the boat preset the vessel comes from; a custom vessel must give its own.
        vsec = root.data.get("vessel", {})
        preset = vsec.get("preset", "paper-sim") if "model" not in vsec else None
        try:
            gains = preset_gains(preset if preset is not None else vessel)
        except ParameterError as exc:
            raise ctrl.error("gains", f"{exc.expected}") from None
    ctrl.finish()

    cur = root.section("current", {})
    current_speed = cur.number("speed_mps", 0.0, min_value=0.0)
    current_dir = cur.number("direction_rad", 0.0, max_abs=ANGLE_LIMIT_RAD)
    cur.finish()

    sections: dict[str, Any] = {}
    for key in handler.sections:
        if root.has(key):
            sections[key] = root.raw(key)
    root.finish()
    scenario = Scenario(
        name=name, description=description, kind=kind, source=source, vessel=vessel,
        initial_state=initial, gains=gains, duration_s=duration_s, dt_control_s=dt_s,
        plant_substep_s=substep_s, current_speed_mps=current_speed,
        current_direction_rad=current_dir, sections=sections, base_dir=base_dir, seed=seed,
    )
    validate_scenario(scenario)
    return scenario


def run_size(scenario: Scenario) -> dict[str, float]:
    """What a run of the scenario costs: control periods, RK4 sub-steps, result bytes."""
    dt = scenario.dt_control_s
    steps = int(round(min(scenario.duration_s / dt, 1e18)))
    # min(): a 5e-324 s sub-step would otherwise be an infinite count (refused all the same).
    per = max(1, int(math.ceil(min(dt / scenario.plant_substep_s, 1e18) - 1e-9)))
    return {"control_steps": steps, "substeps_per_step": per, "substeps": steps * per,
            "result_bytes": steps * RESULT_BYTES_PER_STEP}


def check_common(scenario: Scenario) -> None:
    """The bounds on the common fields (module docstring); ScenarioError naming file and field."""
    def err(field: str, problem: str) -> ScenarioError:
        return ScenarioError(scenario.source, field, problem)

    dt = scenario.dt_control_s
    if not MIN_CONTROL_PERIOD_S <= dt <= MAX_CONTROL_PERIOD_S:
        raise err("dt_control_s", f"expected a control period in [{MIN_CONTROL_PERIOD_S:g}, "
                  f"{MAX_CONTROL_PERIOD_S:g}] s, got {dt!r}")
    substep = scenario.plant_substep_s
    if substep > dt:
        raise err("plant_substep_s", f"{substep} is longer than dt_control_s = {dt}")
    size = run_size(scenario)
    if size["substeps_per_step"] > MAX_SUBSTEPS_PER_PERIOD:
        raise err("plant_substep_s", f"{substep!r} s gives {size['substeps_per_step']:,} RK4 sub-steps "
                  f"per control period of {dt:g} s ({size['substeps']:,} in the run); at most "
                  f"{MAX_SUBSTEPS_PER_PERIOD:,} (plant_substep_s >= {dt / MAX_SUBSTEPS_PER_PERIOD:g} s; "
                  f"the default {DEFAULT_PLANT_SUBSTEP_S} s is accurate to 1e-6)")
    if size["control_steps"] < 1:
        raise err("duration_s", f"expected at least one control period (>= dt_control_s = {dt:g} s), "
                  f"got {scenario.duration_s!r}")
    if size["control_steps"] > MAX_CONTROL_STEPS:
        raise err("duration_s", f"{scenario.duration_s!r} s is {size['control_steps']:,} control periods "
                  f"of {dt:g} s (about {size['result_bytes'] / 1e9:,.1f} GB of results, "
                  f"{size['substeps']:,} RK4 sub-steps); the limit is {MAX_CONTROL_STEPS:,} periods "
                  f"({MAX_CONTROL_STEPS * dt:,.0f} s at this period): split the run")
    lim = StateLimits.for_vessel(scenario.vessel)
    init = scenario.initial_state
    for name in ("x_m", "y_m", "psi_rad", "u_mps", "v_mps", "r_radps"):
        problem = lim.violation(name, getattr(init, name))
        if problem is not None:
            raise err(f"initial_state.{name}", f"expected {problem} for vessel "
                      f"{scenario.vessel.name!r}, got {getattr(init, name)!r}")
    problem = lim.speed_violation(init.u_mps, init.v_mps)
    if problem is not None:
        raise err("initial_state.u_mps", f"expected {problem}, got (u, v) = ({init.u_mps!r}, "
                  f"{init.v_mps!r})")
    top = top_speed_mps(scenario.vessel)
    if scenario.current_speed_mps > top:
        raise err("current.speed_mps", f"expected a current <= {top:.4g} m/s (the top speed of vessel "
                  f"{scenario.vessel.name!r} through the water: against a faster current it cannot "
                  f"make headway), got {scenario.current_speed_mps!r}")
    if abs(scenario.current_direction_rad) > ANGLE_LIMIT_RAD:
        raise err("current.direction_rad", f"expected |direction_rad| <= {ANGLE_LIMIT_RAD:g}, got "
                  f"{scenario.current_direction_rad!r}")


def validate_scenario(scenario: Scenario) -> None:
    """Every check a scenario gets: the common bounds, then its kind's own (all ScenarioError)."""
    check_common(scenario)
    KIND_HANDLERS[scenario.kind].validate(scenario)


def builtin_dir() -> Path:
    return Path(str(resources.files("usv_salvage.scenarios") / "builtin"))


def builtin_names() -> list[str]:
    return sorted(p.stem for p in builtin_dir().glob("*.toml"))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a built-in scenario by name, or a scenario file by path."""
    candidate = Path(name_or_path)
    if candidate.suffix == ".toml" or candidate.exists():
        path = candidate
        source = str(path)
    else:
        path = builtin_dir() / f"{name_or_path}.toml"
        source = f"builtin:{name_or_path}"
        if not path.exists():
            raise ScenarioError(str(name_or_path), "<name>", "no such built-in scenario or file; "
                                f"built-in: {', '.join(builtin_names())}")
    data = read_toml_file(path, source)
    return parse_scenario(data, source, base_dir=path.parent)


@dataclass
class ScenarioRun:
    scenario: Scenario
    result: SimResult
    summary: dict[str, Any]


def run_scenario(scenario: Scenario, progress: Callable[[int, int], None] | None = None,
                 rng_seed: int | None = None) -> ScenarioRun:
    """Build the scenario's system and world, simulate, summarise.

    Randomness (sensor noise) comes from one generator seeded by `rng_seed`, or by the
    scenario's own `seed` field when not given, so every run can be replayed exactly."""
    import numpy as np

    if rng_seed is not None and (isinstance(rng_seed, bool) or not isinstance(rng_seed, int | np.integer)
                                 or rng_seed < 0):
        raise ParameterError("seed", rng_seed, "a whole number >= 0", "run")
    handler = KIND_HANDLERS[scenario.kind]
    system = handler.build(scenario)
    env = handler.environment(scenario)
    rng = np.random.default_rng(scenario.seed if rng_seed is None else int(rng_seed))
    try:
        result = simulate(
            system, scenario.plant, scenario.initial_state, scenario.duration_s,
            scenario.dt_control_s, environment=env, rng=rng,
            meta={"scenario": scenario.name, "kind": scenario.kind, "vessel": scenario.vessel.name,
                  "description": scenario.description},
            progress=progress,
        )
    except DivergenceError as exc:
        raise ScenarioError(scenario.source, "<run>", f"the simulation diverged ({exc}): the vessel "
                            "model cannot be integrated at these speeds and this plant_substep_s; "
                            "check the initial state, the current and the commands") from None
    except MeasurementError as exc:   # the simulated boat left the states the controller accepts
        raise ScenarioError(scenario.source, "<run>", f"the simulated vessel left its plausible "
                            f"states ({exc}); check the initial state, the current and the "
                            "commands") from None
    summary = {"scenario": scenario.name, "kind": scenario.kind}
    summary.update(handler.summarize(scenario, result))
    result.meta["summary"] = summary
    return ScenarioRun(scenario, result, summary)
