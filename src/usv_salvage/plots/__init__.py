"""Figures. The only layer that imports matplotlib; it only ever reads results."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

from usv_salvage.plots.common import save  # noqa: E402

# kind -> function(result, **kw) -> Figure
PLOTTERS: dict[str, Callable[..., Any]] = {}


def register_plotter(kind: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    def deco(fn: Callable[..., Any]) -> Callable[..., Any]:
        PLOTTERS[kind] = fn
        return fn

    return deco


def _load() -> None:
    from usv_salvage.plots import controller  # noqa: F401

    try:  # later layers register their plotters when present
        from usv_salvage.plots import paths  # noqa: F401
    except ImportError:
        pass
    try:
        from usv_salvage.plots import target  # noqa: F401
    except ImportError:
        pass


def plot_result(result: Any, path: str | Path | None = None, **kw: Any):
    _load()
    kind = result.meta.get("kind", "controller")
    fig = PLOTTERS[kind](result, **kw)
    if path is not None:
        save(fig, path)
    return fig
