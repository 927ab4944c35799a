"""`--boat`: a boat configuration (`usv_salvage.boat.load_boat`: a preset name such as
`paper-sim` or `small-boat`, a directory written by `usv-salvage onboard`, or a boat.toml)
-> what the companion needs: the vessel model, its gains, the salvage settings and the
optional `[autopilot]` thrust calibration (`AutopilotConfig`; defaults when the section is
absent). `--autopilot FILE` (a TOML file with an `[autopilot]` table) replaces that section, so
an ESC calibration can live beside a boat identified later. An identification trial comes before
there is a boat model: `trial_boat(n_max_rps, autopilot)` is all it needs. Every bad value is an
error naming the file and the field.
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
    """What the companion runs with. `vessel`, `gains` and `salvage` are None only for a trial
    boat (`trial_boat`), which then gives `trial_n_max_rps`."""

    name: str
    vessel: Vessel | None
    gains: ControllerGains | None
    salvage: SalvageParams | None
    autopilot: AutopilotConfig = field(default_factory=AutopilotConfig)
    source: str = ""
    trial_n_max_rps: float | None = None

    @property
    def n_max_rps(self) -> float:
        return float(self.vessel.n_max_rps if self.vessel is not None else self.trial_n_max_rps)

    @property
    def is_trial_only(self) -> bool:
        return self.vessel is None


def trial_boat(n_max_rps: float, autopilot: AutopilotConfig | None = None) -> CompanionBoat:
    """A boat for an identification trial: the propeller limit and the thrust calibration."""
    import math

    if isinstance(n_max_rps, bool) or not isinstance(n_max_rps, int | float) or not (
        math.isfinite(n_max_rps) and 0.0 < n_max_rps <= 1000.0
    ):
        raise ParameterError("n_max_rps", n_max_rps, "a propeller speed limit in (0, 1000] r/s", "trial")
    return CompanionBoat("trial", None, None, None, autopilot or AutopilotConfig(), "trial",
                         float(n_max_rps))


def read_autopilot_file(path: str | Path) -> AutopilotConfig:
    """`--autopilot FILE`: a TOML file with an `[autopilot]` table (the keys of `AutopilotConfig`)."""
    from usv_salvage.errors import read_toml_file

    data = read_toml_file(path)
    section = data.get("autopilot")
    if not isinstance(section, dict) or set(data) - {"autopilot"}:
        raise ScenarioError(str(path), "autopilot", "expected one [autopilot] table (and nothing else)")
    try:
        return AutopilotConfig.from_mapping(section)
    except ParameterError as exc:
        raise ScenarioError(
            str(path), f"autopilot.{exc.field}", f"{exc.value!r}: expected {exc.expected}"
        ) from None


def with_autopilot(boat: CompanionBoat, autopilot: AutopilotConfig) -> CompanionBoat:
    import dataclasses

    return dataclasses.replace(boat, autopilot=autopilot)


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

