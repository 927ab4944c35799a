"""Figure of the held-out comparison (guidance.heldout): every law's RMSE relative to the best
law of each case, and the RMSE of every case."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from usv_salvage.plots.common import new_figure
from usv_salvage.plots.paths import LAW_COLORS, LAW_LABELS


def plot_heldout(rows: Sequence[dict[str, Any]], laws: Sequence[str]):
    cases = list(dict.fromkeys(r["case"] for r in rows))
    rmse = {law: np.full(len(cases), np.nan) for law in laws}
    idx = {c: i for i, c in enumerate(cases)}
    for r in rows:
        if r["law"] in rmse:
            rmse[r["law"]][idx[r["case"]]] = r["cte_rmse_m"] if r["reached_end"] else np.nan
    best = np.nanmin(np.vstack([rmse[law] for law in laws]), axis=0)
    fig, axes = new_figure(2, 1, height_per_row=3.4, width=11.0)
    ax = axes[0, 0]
    x = np.arange(len(cases))
    for law in laws:
        ax.plot(x, rmse[law] / best, "o", ms=3.5, color=LAW_COLORS.get(law, "k"),
                label=LAW_LABELS.get(law, law))
    ax.axhline(1.1, color="0.5", lw=0.8, ls="--")
    ax.set_yscale("log")
    ax.set_ylabel("RMSE / best law's")
    ax.set_title(f"Held-out paths: {len(cases)} cases (sorted as generated)")
    ax.legend(ncol=3, fontsize=8)
    ax = axes[1, 0]
    for law in laws:
        ax.plot(x, rmse[law], "o", ms=3.5, color=LAW_COLORS.get(law, "k"))
    ax.set_yscale("log")
    ax.set_ylabel("cross-track RMSE (m)")
    ax.set_xlabel("case")
    fig.tight_layout()
    return fig
