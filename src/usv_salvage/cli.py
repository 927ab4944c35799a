"""The `usv-salvage` command line."""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from pathlib import Path
from typing import Any

from usv_salvage.errors import UsvSalvageError

# Sub-command modules; each defines register(subparsers). Later layers add theirs here.
COMMAND_MODULES = (
    "usv_salvage.cli_commands.core",
    "usv_salvage.cli_commands.compare",
    "usv_salvage.cli_commands.tune",
    "usv_salvage.cli_commands.bench",
    "usv_salvage.cli_commands.montecarlo",
    "usv_salvage.cli_commands.heldout",
)


def print_json(obj: Any) -> None:
    sys.stdout.write(json.dumps(obj, default=_json_default) + "\n")


def _json_default(o: Any) -> Any:
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="usv-salvage",
        description="Salvage target tracking for twin-propeller, no-rudder USVs "
        "(Liu et al., JMSE 2025, 13(6), 1158).",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                continue
            raise
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except UsvSalvageError as exc:
        sys.stderr.write(f"usv-salvage: error: {exc}\n")
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
