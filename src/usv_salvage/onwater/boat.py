"""`--boat`: a boat configuration (`usv_salvage.boat.load_boat`: a preset name such as
`paper-sim` or `small-boat`, a directory written by `usv-salvage onboard`, or a boat.toml)
-> what the companion needs: the vessel model, its gains, the salvage settings and the
optional `[autopilot]` thrust calibration (`AutopilotConfig`; defaults when the section is
absent). Every bad value is an error naming the file and the field.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from usv_salvage.boat import BoatConfig, load_boat
from usv_salvage.errors import ParameterError, ScenarioError
from usv_salvage.onwater.autopilot import AutopilotConfig
from usv_salvage.params import ControllerGains
from usv_salvage.salvage import SalvageParams
from usv_salvage.vessels import Vessel


@dataclass(frozen=True)
class CompanionBoat:
    name: str
    vessel: Vessel
    gains: ControllerGains
    salvage: SalvageParams
    autopilot: AutopilotConfig = field(default_factory=AutopilotConfig)
    source: str = ""


def companion_boat_from_config(cfg: BoatConfig) -> CompanionBoat:
    """A `BoatConfig` -> `CompanionBoat` ([salvage] and [autopilot] validated here)."""
    source = cfg.source or cfg.name
    try:
        salvage = SalvageParams.from_mapping(cfg.salvage)
    except ParameterError as exc:
        raise ScenarioError(
            source, f"salvage.{exc.field}", f"{exc.value!r}: expected {exc.expected}"
        ) from None
    try:
        autopilot = AutopilotConfig.from_mapping(cfg.sections.get("autopilot"))
    except ParameterError as exc:
        raise ScenarioError(
            source, f"autopilot.{exc.field}", f"{exc.value!r}: expected {exc.expected}"
        ) from None
    return CompanionBoat(cfg.name, cfg.vessel, cfg.gains, salvage, autopilot, source)


def load_companion_boat(spec: str | Path | BoatConfig | CompanionBoat) -> CompanionBoat:
    """Resolve `--boat` (a CompanionBoat passes through)."""
    if isinstance(spec, CompanionBoat):
        return spec
    return companion_boat_from_config(load_boat(spec))

