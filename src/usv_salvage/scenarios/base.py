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
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any, Protocol

from usv_salvage.boat import preset_gains, read_vessel_mapping
from usv_salvage.errors import ParameterError, ScenarioError, read_toml_file
from usv_salvage.params import TABLE1_GAINS, ControllerGains
from usv_salvage.scenarios.fields import Section
from usv_salvage.sim import ControlSystem, Environment, SimResult, VesselPlant, simulate
from usv_salvage.sim.simulator import DEFAULT_PLANT_SUBSTEP_S
from usv_salvage.types import VesselState
from usv_salvage.vessels import Vessel

COMMON_KEYS = ("name", "description", "kind", "duration_s", "dt_control_s", "plant_substep_s",
               "seed", "vessel", "initial_state", "controller", "current")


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
    if substep_s > dt_s:
        raise root.error("plant_substep_s", f"{substep_s} is longer than dt_control_s = {dt_s}")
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
    current_dir = cur.number("direction_rad", 0.0)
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
    handler.validate(scenario)
    return scenario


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

    handler = KIND_HANDLERS[scenario.kind]
    system = handler.build(scenario)
    env = handler.environment(scenario)
    rng = np.random.default_rng(scenario.seed if rng_seed is None else rng_seed)
    result = simulate(
        system, scenario.plant, scenario.initial_state, scenario.duration_s,
        scenario.dt_control_s, environment=env, rng=rng,
        meta={"scenario": scenario.name, "kind": scenario.kind, "vessel": scenario.vessel.name,
              "description": scenario.description},
        progress=progress,
    )
    summary = {"scenario": scenario.name, "kind": scenario.kind}
    summary.update(handler.summarize(scenario, result))
    result.meta["summary"] = summary
    return ScenarioRun(scenario, result, summary)
