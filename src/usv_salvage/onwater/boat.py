"""`--boat`: a preset name or a boat directory -> what the companion needs (vessel, gains,
salvage settings, the optional `[autopilot]` calibration).

Uses `usv_salvage.boat.load_boat` when the package has it (boat directories written by
`usv-salvage onboard`); until then, preset names only: `paper-sim` (Table 1 gains, the
mission's 6.25 m workspace) and `paper-experiment` (the experiment scenario's gains and 2.13 m
workspace), both with the target-drift water model.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from usv_salvage.errors import ParameterError
from usv_salvage.onwater.autopilot import AutopilotConfig
from usv_salvage.params import TABLE1_GAINS, ControllerGains, VesselParams, vessel_preset
from usv_salvage.salvage import SalvageParams


@dataclass(frozen=True)
class CompanionBoat:
    name: str
    vessel: VesselParams
    gains: ControllerGains
    salvage: SalvageParams
    autopilot: AutopilotConfig = field(default_factory=AutopilotConfig)


def _preset(name: str) -> CompanionBoat:
    if name == "paper-sim":
        return CompanionBoat(
            name,
            vessel_preset(name),
            TABLE1_GAINS,
            SalvageParams(workspace_radius_m=6.25, water_velocity_model="target_drift"),
        )
    if name == "paper-experiment":
        from usv_salvage.scenarios import load_scenario

        return CompanionBoat(
            name,
            vessel_preset(name),
            load_scenario("experiment").gains,
            SalvageParams(workspace_radius_m=2.13, water_velocity_model="target_drift"),
        )
    raise ParameterError("boat", name, "a preset (paper-sim, paper-experiment) or a boat directory")


def load_companion_boat(spec: Any) -> CompanionBoat:
    """Resolve `--boat` (a CompanionBoat passes through)."""
    if isinstance(spec, CompanionBoat):
        return spec
    try:
        from usv_salvage.boat import load_boat  # type: ignore[import-not-found]
    except ImportError:
        return _preset(str(spec))
    cfg = load_boat(spec)  # pragma: no cover -- once the boat configuration lands on main
    sections = getattr(cfg, "sections", {}) or {}
    return CompanionBoat(
        cfg.name, cfg.vessel, cfg.gains, cfg.salvage, AutopilotConfig.from_mapping(sections.get("autopilot"))
    )
