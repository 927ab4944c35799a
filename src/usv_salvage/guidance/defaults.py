"""The shipped parameters of every law: `data/guidance_defaults.toml`, written by
``python -m usv_salvage.guidance.fairness`` (one procedure, the same budget for every law, on
training paths that are not the paper's). Nothing here is tuned by hand.

`data/guidance_defaults_paper.toml` is the first tuning's result, pinned: `reproduce` names it
explicitly (``paper_defaults_path``) so that re-tuning the user defaults never changes the
paper's tables and figures."""

from __future__ import annotations

from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

from usv_salvage.errors import ParameterError, ScenarioError, read_toml_file

DEFAULTS_RESOURCE = "guidance_defaults.toml"
PAPER_DEFAULTS_RESOURCE = "guidance_defaults_paper.toml"
_META_TABLES = ("procedure", "objective")


def defaults_path() -> Path:
    return Path(str(resources.files("usv_salvage") / "data" / DEFAULTS_RESOURCE))


def paper_defaults_path() -> Path:
    """The pinned parameters `reproduce` uses (see the module docstring)."""
    return Path(str(resources.files("usv_salvage") / "data" / PAPER_DEFAULTS_RESOURCE))


def read_defaults_file(path: str | Path) -> dict[str, Any]:
    """Parse a defaults file: one table per law name, plus [procedure] / [objective] metadata."""
    path = Path(path)
    if not path.exists():
        raise ParameterError("defaults_file", str(path), "an existing guidance defaults file "
                             "(re-create it: python -m usv_salvage.guidance.fairness)",
                             "guidance")
    try:
        return read_toml_file(path)
    except ScenarioError as exc:   # unreadable, binary, not UTF-8, not TOML
        raise ParameterError("defaults_file", str(path), f"a readable TOML file ({exc.problem})",
                             "guidance") from None


@lru_cache(maxsize=1)
def shipped_defaults() -> dict[str, Any]:
    return read_defaults_file(defaults_path())


def law_defaults(name: str, data: dict[str, Any] | None = None) -> dict[str, Any]:
    """The parameter table of one law (a copy). A law whose every parameter has a default
    (plos-adaptive: designed from the boat, nothing tuned) may be absent from the file."""
    from usv_salvage.guidance.laws import PARAM_CLASSES

    data = shipped_defaults() if data is None else data
    table = data.get(name)
    if table is None and name in PARAM_CLASSES and not PARAM_CLASSES[name].has_required_fields():
        return {}
    if not isinstance(table, dict):
        raise ParameterError(name, None, f"a [{name}] table in {defaults_path()}", "guidance defaults")
    return dict(table)
