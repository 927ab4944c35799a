"""A boat configuration: the vessel model, its controller gains and its salvage settings in one
TOML file (`boat.toml`), which `usv-salvage onboard` writes and everything else reads.

    from usv_salvage.boat import load_boat
    boat = load_boat("small-boat")          # a preset name, a DIR with boat.toml, or the file
    boat.vessel, boat.gains, boat.salvage   # Vessel, ControllerGains, the [salvage] settings

File layout (unknown sections and fields are errors naming them):
    [boat]            name, description
    [vessel]          model = "printed" | "general" and that model's fields (see usv_salvage.vessels),
                      or preset = NAME plus fields to override
    [controller.gains] k_vp, k_vi, k_vd, k_hp, k_hi, k_hd
    [salvage]         the mission controller's settings (workspace_radius_m at least); read and
                      validated by the salvage layer
    optional sections for other layers, kept as given: [autopilot] (the MAVLink companion's
    calibration), [identification], [verification] (what `onboard` measured)
Presets ship in `usv_salvage/data/boats/` (copy one to start a boat.toml by hand).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import tomli_w

from usv_salvage.errors import ParameterError, ScenarioError, read_toml_file
from usv_salvage.params import GAIN_NAMES, ControllerGains
from usv_salvage.vessels import Vessel, vessel_from_mapping, vessel_preset, vessel_to_dict

BOAT_FILE = "boat.toml"
OPTIONAL_SECTIONS = ("autopilot", "identification", "verification")
_SECTIONS = ("boat", "vessel", "controller", "salvage", *OPTIONAL_SECTIONS)


@dataclass(frozen=True)
class BoatConfig:
    """Everything that makes a boat: model, gains, salvage settings (and optional extras)."""

    name: str
    vessel: Vessel
    gains: ControllerGains
    salvage: dict[str, Any]
    description: str = ""
    sections: dict[str, dict[str, Any]] = field(default_factory=dict)
    source: str = ""

    def __post_init__(self) -> None:
        if "workspace_radius_m" not in self.salvage:
            raise ParameterError("salvage.workspace_radius_m", None,
                                 "a value (the arm's reach, m, is part of every boat)", self.source or "boat")
        unknown = sorted(set(self.sections) - set(OPTIONAL_SECTIONS))
        if unknown:
            raise ParameterError(unknown[0], None, f"one of the optional sections {list(OPTIONAL_SECTIONS)}",
                                 self.source or "boat")

    def to_dict(self) -> dict[str, Any]:
        data: dict[str, Any] = {"boat": {"name": self.name, "description": self.description},
                                "vessel": vessel_to_dict(self.vessel),
                                "controller": {"gains": self.gains.to_dict()},
                                "salvage": dict(self.salvage)}
        data.update({k: dict(v) for k, v in self.sections.items()})
        return data

    def write(self, path: str | Path) -> Path:
        """Write boat.toml (path may be a directory: DIR/boat.toml)."""
        path = Path(path)
        if path.is_dir() or path.suffix != ".toml":
            path.mkdir(parents=True, exist_ok=True)
            path = path / BOAT_FILE
        path.write_text(tomli_w.dumps(self.to_dict()))
        return path


def boats_dir() -> Path:
    return Path(str(resources.files("usv_salvage") / "data" / "boats"))


def boat_presets() -> list[str]:
    return sorted(p.stem for p in boats_dir().glob("*.toml"))


def _resolve(spec: str | Path) -> Path:
    text = str(spec)
    if text in boat_presets():
        return boats_dir() / f"{text}.toml"
    path = Path(spec)
    if path.is_dir():
        path = path / BOAT_FILE
    if not path.exists():
        raise ScenarioError(text, "<boat>", f"no such boat: expected a preset ({', '.join(boat_presets())}), "
                            f"a directory holding {BOAT_FILE}, or a {BOAT_FILE} file")
    return path


def parse_boat(data: dict[str, Any], source: str) -> BoatConfig:
    """A BoatConfig from parsed TOML; every problem names the file and the field."""
    unknown = sorted(set(data) - set(_SECTIONS))
    if unknown:
        raise ScenarioError(source, unknown[0], f"unknown section; known: {list(_SECTIONS)}")
    for key in ("vessel", "controller", "salvage"):
        if not isinstance(data.get(key), dict):
            raise ScenarioError(source, key, "missing section (a boat needs [vessel], [controller.gains] "
                                "and [salvage])")
    head = data.get("boat", {})
    if not isinstance(head, dict) or sorted(set(head) - {"name", "description"}):
        raise ScenarioError(source, "boat", "expected a table with name and description only")
    try:
        vessel = read_vessel_mapping(data["vessel"])
    except ParameterError as exc:
        raise ScenarioError(source, f"vessel.{exc.field}",
                            f"{exc.value!r}: expected {exc.expected}") from None
    ctrl = data["controller"]
    if sorted(ctrl) != ["gains"] or not isinstance(ctrl["gains"], dict):
        raise ScenarioError(source, "controller", "expected exactly a [controller.gains] table "
                            f"with {list(GAIN_NAMES)}")
    try:
        gains = ControllerGains.from_mapping(ctrl["gains"])
    except ParameterError as exc:
        raise ScenarioError(source, f"controller.gains.{exc.field}",
                            f"{exc.value!r}: expected {exc.expected}") from None
    name = head.get("name", vessel.name)
    try:
        return BoatConfig(name=str(name), vessel=vessel, gains=gains, salvage=dict(data["salvage"]),
                          description=str(head.get("description", "")),
                          sections={k: dict(data[k]) for k in OPTIONAL_SECTIONS if k in data},
                          source=source)
    except ParameterError as exc:
        raise ScenarioError(source, exc.field, f"expected {exc.expected}") from None


def read_vessel_mapping(data: dict[str, Any]) -> Vessel:
    """[vessel] as a boat file or scenario gives it: `preset` plus overrides, or `model` plus all
    of that model's fields."""
    data = dict(data)
    preset = data.pop("preset", None)
    if preset is None:
        return vessel_from_mapping(data)
    base = vessel_preset(preset)
    kind = data.pop("model", base.kind)
    if kind != base.kind:
        raise ParameterError("model", kind, f"'{base.kind}', the model of preset '{preset}'", "vessel")
    known = set(base.field_names())
    for key in data:
        if key not in known:
            raise ParameterError(key, data[key], f"a field of the {base.kind} model: {sorted(known)}",
                                 "vessel")
    return base.replace(**data) if data else base


def load_boat(spec: str | Path | BoatConfig) -> BoatConfig:
    """A boat from a preset name, a directory written by `onboard` (DIR/boat.toml), or a file."""
    if isinstance(spec, BoatConfig):
        return spec
    path = _resolve(spec)
    source = str(spec) if str(spec) in boat_presets() else str(path)
    return parse_boat(read_toml_file(path, source), source)


def preset_gains(vessel: Vessel | str) -> ControllerGains:
    """The gains of the boat preset for this vessel (a preset vessel, or a preset's name).

    There is no fallback: Table 1's gains are for paper-sim only, and a boat that is not a preset
    needs its own (`usv-salvage tune` / `onboard`, or a boat.toml)."""
    name = vessel if isinstance(vessel, str) else vessel.name
    if name in boat_presets():
        boat = load_boat(name)
        if isinstance(vessel, str) or boat.vessel == vessel:
            return boat.gains
    raise ParameterError("gains", None, f"controller gains for vessel '{name}' (only the boat presets "
                         f"{boat_presets()} come with gains): give them, tune them "
                         "(usv-salvage tune / onboard) or load a boat (load_boat)", "controller")
