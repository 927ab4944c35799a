"""`--boat`: a boat configuration (`usv_salvage.boat.load_boat`: a preset name such as
`paper-sim` or `small-boat`, a directory written by `usv-salvage onboard`, or a boat.toml)
-> what the companion needs: the vessel model, its gains, the salvage controller and its
settings, and the optional `[autopilot]` thrust calibration (`AutopilotConfig`; defaults when
the section is absent). The controller is chosen as everywhere else in the package
(`SalvageController.from_boat`): the predictive one (`MissionSettings`) unless `[salvage]`
says `controller = "paper"` (the published STT: `SalvageParams` and the gains); `--controller`
overrides the file. `--autopilot FILE` (a TOML file with an `[autopilot]` table) replaces that section, so
an ESC calibration can live beside a boat identified later. An identification trial comes before
there is a boat model: `trial_boat(n_max_rps, autopilot)` is all it needs. Every bad value is an
error naming the file and the field.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from usv_salvage.boat import BoatConfig, load_boat
from usv_salvage.errors import ParameterError, ScenarioError
from usv_salvage.onwater.autopilot import AutopilotConfig
from usv_salvage.params import ControllerGains
from usv_salvage.salvage import MissionSettings, SalvageParams
from usv_salvage.vessels import Vessel

# the salvage controllers the companion flies, and the settings class each takes
CONTROLLERS = {"predictive": MissionSettings, "paper": SalvageParams}


@dataclass(frozen=True)
class CompanionBoat:
    """What the companion runs with. `controller` names the salvage controller and `salvage`
    holds its settings: `MissionSettings` for "predictive" (the default), `SalvageParams` for
    "paper" (which also flies with `gains`). `vessel`, `gains` and `salvage` are None only for
    a trial boat (`trial_boat`), which then gives `trial_n_max_rps`."""

    name: str
    vessel: Vessel | None
    gains: ControllerGains | None
    salvage: MissionSettings | SalvageParams | None
    autopilot: AutopilotConfig = field(default_factory=AutopilotConfig)
    source: str = ""
    trial_n_max_rps: float | None = None
    controller: str = "predictive"

    def __post_init__(self) -> None:
        where = self.source or self.name or "companion"
        if self.controller not in CONTROLLERS:
            raise ParameterError("controller", self.controller, f"one of {list(CONTROLLERS)}", where)
        expected = CONTROLLERS[self.controller]
        if self.salvage is not None and not isinstance(self.salvage, expected):
            raise ParameterError("salvage", type(self.salvage).__name__,
                                 f"a {expected.__name__} (the settings of controller "
                                 f"'{self.controller}')", where)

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


def settings_hint(controller: Any, key: str) -> str:
    """When `key` is not a field of `controller`'s settings but of the other controller's, the
    likely mistake named (' (it is a SalvageParams field: controller = "paper" takes it)'),
    else ''."""
    chosen = CONTROLLERS.get(controller) if isinstance(controller, str) else None
    if chosen is None or key in chosen.field_names():
        return ""
    for choice, cls in CONTROLLERS.items():
        if key in cls.field_names():
            return f" (it is a {cls.__name__} field: controller = \"{choice}\" takes it)"
    return ""


def _salvage_settings(cfg: BoatConfig, source: str) -> tuple[str, MissionSettings | SalvageParams]:
    """The boat's controller and its settings, through the package's own loader
    (`SalvageController.from_boat`, built without compiling): the same choice, the same checks
    against the vessel, the same errors as a simulated mission on this boat."""
    from usv_salvage.salvage import PredictiveSalvageController

    try:
        ctrl = PredictiveSalvageController.from_boat(cfg, warm_up=False)
    except ParameterError as exc:
        name = exc.field if exc.field.startswith("salvage.") else f"salvage.{exc.field}"
        expected = exc.expected + settings_hint(cfg.salvage.get("controller", "predictive"),
                                                name.removeprefix("salvage."))
        raise ScenarioError(source, name, f"{exc.value!r}: expected {expected}") from None
    if isinstance(ctrl, PredictiveSalvageController):
        return "predictive", ctrl.settings
    return "paper", ctrl.params


def default_controller(cfg: BoatConfig, output: str | None) -> str | None:
    """The controller when neither `--controller` nor the file's `[salvage] controller` names
    one: the published STT for output `guided` (its desired heading and speed are what
    ArduPilot's own loops track; the predictive controller plans over propeller commands that
    guided output never sends: docs/decisions.md, "Guided output flies the published STT"),
    else the boat's (None: predictive)."""
    if output == "guided" and "controller" not in cfg.salvage:
        return "paper"
    return None


def companion_boat_from_config(
    cfg: BoatConfig, controller: str | None = None, output: str | None = None
) -> CompanionBoat:
    """A `BoatConfig` -> `CompanionBoat` ([salvage] and [autopilot] validated here). `controller`
    ("predictive" or "paper", e.g. from `--controller`) replaces the file's `[salvage] controller`;
    without either, `output` chooses (`default_controller`)."""
    import dataclasses

    source = cfg.source or cfg.name
    if controller is None:
        controller = default_controller(cfg, output)
    if controller is not None:
        if controller not in CONTROLLERS:
            raise ParameterError("controller", controller, f"one of {list(CONTROLLERS)}", "companion")
        cfg = dataclasses.replace(cfg, salvage={**cfg.salvage, "controller": controller})
    choice, salvage = _salvage_settings(cfg, source)
    try:
        autopilot = AutopilotConfig.from_mapping(cfg.sections.get("autopilot"))
    except ParameterError as exc:
        raise ScenarioError(
            source, f"autopilot.{exc.field}", f"{exc.value!r}: expected {exc.expected}"
        ) from None
    return CompanionBoat(cfg.name, cfg.vessel, cfg.gains, salvage, autopilot, source, controller=choice)


def load_companion_boat(
    spec: str | Path | BoatConfig | CompanionBoat, controller: str | None = None,
    output: str | None = None,
) -> CompanionBoat:
    """Resolve `--boat` (a CompanionBoat passes through, unless `controller` asks for another).
    `output` ("guided" or "thrust") chooses the controller when nothing names one."""
    if isinstance(spec, CompanionBoat):
        if controller is None or controller == spec.controller:
            return spec
        raise ParameterError("controller", controller, f"'{spec.controller}', the controller this "
                             "CompanionBoat was built for (load the boat configuration again)", "companion")
    return companion_boat_from_config(load_boat(spec), controller, output)

