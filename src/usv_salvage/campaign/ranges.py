"""The ranges a Monte Carlo campaign draws its inputs from (a TOML file the user edits).

File layout (the shipped default is `usv_salvage/data/montecarlo.toml`, which documents every
field):

    [campaign]
    scenario = "mission"          # base scenario: built-in name or path to a .toml file
    duration_s = 240.0            # optional: override the scenario's duration

    [target]
    drift_with_current = false    # true: the target drifts with the water (drift_* not sampled)

    [inputs]                      # each: [low, high] (uniform) or one number (fixed)
    target_distance_m = [20.0, 120.0]
    ...

Sampling: the inputs are drawn in sorted-name order, one uniform number per input whether it is
fixed or not. So a run's value of one input does not change when another input's range is edited,
and a run is fully defined by (its seed, this file).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from usv_salvage.errors import ScenarioError, read_toml_file
from usv_salvage.scenarios.fields import Section

SHIPPED_RANGES = {"default": "montecarlo.toml", "hard": "montecarlo-hard.toml"}


def default_ranges_path(name: str = "default") -> Path:
    """A shipped ranges file: "default" (data/montecarlo.toml) or "hard" (montecarlo-hard.toml)."""
    return Path(str(resources.files("usv_salvage") / "data" / SHIPPED_RANGES[name]))


@dataclass(frozen=True)
class Ranges:
    """Input ranges: name -> (low, high); low == high means fixed."""

    inputs: dict[str, tuple[float, float]]
    scenario: str = "mission"
    duration_s: float | None = None
    drift_with_current: bool = False
    source: str = "<ranges>"

    def __post_init__(self) -> None:
        for name, (lo, hi) in self.inputs.items():
            if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
                raise ScenarioError(self.source, f"inputs.{name}",
                                    f"expected [low, high] with finite low <= high, got {[lo, hi]}")
        if self.duration_s is not None and not (math.isfinite(self.duration_s)
                                                and self.duration_s > 0):
            raise ScenarioError(self.source, "campaign.duration_s",
                                f"expected a number > 0, got {self.duration_s!r}")

    @property
    def names(self) -> list[str]:
        return sorted(self.inputs)

    def sample(self, rng: np.random.Generator) -> dict[str, float]:
        """One draw of every input (sorted-name order, one uniform number each)."""
        u = rng.random(len(self.inputs))
        out: dict[str, float] = {}
        for ui, name in zip(u, self.names, strict=True):
            lo, hi = self.inputs[name]
            out[name] = float(lo + (hi - lo) * ui) if hi > lo else float(lo)
        return out

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able form (stored beside the results so a campaign can be resumed/replayed)."""
        return {
            "campaign": {"scenario": self.scenario,
                         **({"duration_s": self.duration_s} if self.duration_s is not None else {})},
            "target": {"drift_with_current": self.drift_with_current},
            "inputs": {k: [self.inputs[k][0], self.inputs[k][1]] for k in self.names},
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "<ranges>") -> Ranges:
        root = Section(data, source)
        camp = root.section("campaign", {})
        scenario = camp.string("scenario", "mission")
        duration = camp.number("duration_s", positive=True) if camp.has("duration_s") else None
        camp.finish()
        tgt = root.section("target", {})
        drift_with_current = tgt.boolean("drift_with_current", False)
        tgt.finish()
        inp = root.section("inputs")
        inputs: dict[str, tuple[float, float]] = {}
        for key in list(inp.data):
            value = inp.raw(key)
            if isinstance(value, int | float) and not isinstance(value, bool):
                lo = hi = inp.number(key)
            else:
                lo, hi = inp.vector(key, 2)
                if lo > hi:
                    raise inp.error(key, f"expected [low, high] with low <= high, got {[lo, hi]}")
            inputs[key] = (lo, hi)
        inp.finish()
        root.finish()
        return cls(inputs=inputs, scenario=scenario, duration_s=duration,
                   drift_with_current=drift_with_current, source=source)


def load_ranges(path: str | Path | None = None) -> Ranges:
    """Read a ranges file (default: the shipped data/montecarlo.toml; "hard": the shipped harder
    ranges, data/montecarlo-hard.toml, unless a file of that name exists)."""
    if path is None:
        path = default_ranges_path()
    elif str(path) in SHIPPED_RANGES and not Path(path).exists():
        path = default_ranges_path(str(path))
    path = Path(path)
    source = str(path)
    data = read_toml_file(path)
    ranges = Ranges.from_dict(data, source)
    scenario = ranges.scenario
    # A relative scenario path is relative to the ranges file, like gains_file in scenarios.
    if scenario.endswith(".toml") and not Path(scenario).is_absolute():
        ranges = Ranges(inputs=ranges.inputs, scenario=str((path.parent / scenario).resolve()),
                        duration_s=ranges.duration_s, drift_with_current=ranges.drift_with_current,
                        source=source)
    return ranges
