"""Files an identification writes: VESSEL.toml with the fitted general model ([vessel], which a
boat.toml or a scenario's [vessel] reads as it is) and what the fit measured ([identification])."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import tomli_w

from usv_salvage.errors import ParameterError
from usv_salvage.identify.fit import FIT_PARAMETERS, IdentificationResult
from usv_salvage.vessels import vessel_to_dict


def vessel_file_data(result: IdentificationResult) -> dict[str, Any]:
    return {"vessel": vessel_to_dict(result.vessel), "identification": result.summary()}


def write_vessel_file(result: IdentificationResult, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    head = ("# The general vessel model identified by `usv-salvage identify` (usv_salvage.identify).\n"
            "# [vessel] can be pasted into a boat.toml or a scenario; [identification] is what the fit\n"
            "# measured (held-out NRMSE, standard errors, the scale it fixed).\n")
    path.write_text(head + tomli_w.dumps(vessel_file_data(result)))
    return path


def parse_fix(items: list[str] | None) -> dict[str, float]:
    """--fix NAME=VALUE options -> {name: value}; errors name the option."""
    out: dict[str, float] = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or name not in FIT_PARAMETERS:
            raise ParameterError("fix", item, f"NAME=VALUE with NAME one of {sorted(FIT_PARAMETERS)}",
                                 "identify")
        try:
            out[name] = float(value)
        except ValueError:
            raise ParameterError("fix", item, "NAME=VALUE with a number as VALUE", "identify") from None
    return out
