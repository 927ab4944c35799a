"""The `usv-salvage` command line."""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from collections.abc import Callable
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
    "usv_salvage.cli_commands.identify",
    "usv_salvage.cli_commands.onwater",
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


def run_guarded(func: Callable[[], Any]) -> int:
    """Run a command the way the CLI does. Exit codes: 0 done, 1 done but something did not
    hold (a failed experiment, a replay that differs, runs lost to a dead worker), 2 a bad input
    (file, field, option; one line on stderr naming it), 130 interrupted (Ctrl-C), 143
    terminated (SIGTERM)."""
    try:
        return int(func() or 0)
    except UsvSalvageError as exc:
        code = int(getattr(exc, "exit_code", 2))
        sys.stderr.write(f"usv-salvage: {'error: ' if code == 2 else ''}{exc}\n")
        return code
    except OSError as exc:  # an output folder that cannot be written, a full disk
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        sys.stderr.write(f"usv-salvage: error: {where}{exc.strerror or exc}\n")
        return 2
    except KeyboardInterrupt as exc:
        # A campaign says how many runs it saved (campaign.engine.CampaignInterrupted).
        sys.stderr.write(f"\rusv-salvage: {exc or 'interrupted'}\n")
        return int(getattr(exc, "exit_code", 130))


def main(argv: list[str] | None = None) -> int:
    """The CLI (see `run_guarded` for the exit codes)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:   # --help, or a bad option (argparse printed it, naming the option)
        return int(exc.code or 0) if not isinstance(exc.code, str) else 2
    return run_guarded(lambda: args.func(args))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
