"""Paper experiments for `usv-salvage reproduce`: each runs scenarios, draws figures, and checks
the paper's claims against this implementation's figures."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


@dataclass(frozen=True)
class Claim:
    """One claim of the paper, the paper's figure, ours, and whether it holds."""

    text: str
    paper: str
    ours: str
    holds: bool


@dataclass
class ExperimentOutcome:
    title: str
    figures: list[Path] = field(default_factory=list)
    claims: list[Claim] = field(default_factory=list)
    tables_md: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    summaries: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Experiment:
    name: str
    title: str
    run: Callable[[Path], ExperimentOutcome]
    cost: float = 1.0  # rough relative run time, to balance `reproduce` over processes


def paper_scenario(name: str) -> Any:
    """A built-in scenario with the pinned guidance parameters of the paper's runs
    (guidance.defaults.paper_defaults_path): what `reproduce` runs, whatever the user defaults."""
    from usv_salvage.guidance.defaults import paper_defaults_path
    from usv_salvage.scenarios import load_scenario

    return load_scenario(name).with_value("guidance", "defaults_file", str(paper_defaults_path()))


# Modules contributing experiments, in report order. Each defines EXPERIMENTS: list[Experiment].
EXPERIMENT_MODULES = (
    "usv_salvage.experiments.controller",
    "usv_salvage.experiments.paths",
    "usv_salvage.experiments.target",
    "usv_salvage.experiments.tuning",
)


def all_experiments() -> list[Experiment]:
    found: list[Experiment] = []
    for name in EXPERIMENT_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:  # that layer is not there yet
                continue
            raise
        found.extend(module.EXPERIMENTS)
    return found
