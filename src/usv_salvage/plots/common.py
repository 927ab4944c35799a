"""Shared figure helpers."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt


def save(fig, path: str | Path, dpi: int = 120) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return path


def new_figure(rows: int, cols: int = 1, height_per_row: float = 2.6, width: float = 8.0):
    fig, axes = plt.subplots(rows, cols, figsize=(width, height_per_row * rows), squeeze=False)
    return fig, axes
