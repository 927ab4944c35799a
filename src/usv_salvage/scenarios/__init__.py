"""Scenario files, their loader and the runner."""

from usv_salvage.scenarios.base import (
    KIND_HANDLERS,
    Scenario,
    ScenarioRun,
    builtin_names,
    load_gains_file,
    load_scenario,
    parse_scenario,
    run_scenario,
)

__all__ = [
    "KIND_HANDLERS",
    "Scenario",
    "ScenarioRun",
    "builtin_names",
    "load_gains_file",
    "load_scenario",
    "parse_scenario",
    "run_scenario",
]
