"""Scenario kinds; importing this package registers every kind handler present."""

import importlib

from usv_salvage.scenarios.kinds import controller  # noqa: F401

for _name in ("path", "target"):
    try:
        importlib.import_module(f"usv_salvage.scenarios.kinds.{_name}")
    except ModuleNotFoundError as _exc:  # a layer that is not there yet
        if _exc.name != f"usv_salvage.scenarios.kinds.{_name}":
            raise
