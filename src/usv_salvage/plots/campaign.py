"""Monte Carlo campaign figures: histograms of final distance and time to capture."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from usv_salvage.plots.common import new_figure, save


def _column(table, name: str) -> np.ndarray:
    import pandas as pd

    if name not in table.columns:
        return np.array([])
    return pd.to_numeric(table[name], errors="coerce").to_numpy(dtype=float)


def campaign_histograms(table, summary: dict[str, Any] | None = None, bins: int = 30,
                        fallback_columns: Sequence[str] = ()):
    """Two panels: final distance (captured vs not) and time to capture of the captured runs.

    For a campaign without those columns (e.g. a controller campaign) the panels show the first
    two numeric columns of `fallback_columns` (its outcome columns) instead.
    """
    fig, axes = new_figure(1, 2, height_per_row=3.4, width=10.0)
    ax_d, ax_t = axes[0]
    ok = (table["status"] == "ok").to_numpy() if "status" in table.columns else np.ones(len(table),
                                                                                        bool)
    title = ""
    if summary is not None:
        lo, hi = summary.get("success_rate_ci95", (np.nan, np.nan))
        title = (f"{summary.get('runs', len(table))} runs: success {summary.get('success_rate', 0):.1%}"
                 f" (95% CI {lo:.1%}-{hi:.1%}), {summary.get('failed_runs', 0)} failed")
    if "final_distance_m" in table.columns:
        dist = _column(table, "final_distance_m")
        captured = table["captured"].map(lambda v: bool(v) if v is not None and v == v else False)
        captured = captured.to_numpy(dtype=bool) & ok
        finite = np.isfinite(dist)
        edges = np.histogram_bin_edges(dist[finite], bins=bins) if finite.any() else bins
        positive = dist[finite & (dist > 0)]
        log_x = positive.size > 1 and positive.max() / positive.min() > 100.0
        if log_x:  # captured runs end within metres, lost ones hundreds of metres away
            edges = np.geomspace(positive.min(), positive.max(), bins + 1)
        ax_d.hist(dist[finite & captured], bins=edges, color="tab:green", alpha=0.75,
                  label="captured")
        ax_d.hist(dist[finite & ~captured & ok], bins=edges, color="tab:red", alpha=0.6,
                  label="not captured")
        ax_d.set_xlabel("final distance to target (m)" + (", log scale" if log_x else ""))
        if log_x:
            ax_d.set_xscale("log")
        ax_d.legend()
        ttc = _column(table, "time_to_capture_s")
        ttc = ttc[np.isfinite(ttc)]
        if ttc.size:
            ax_t.hist(ttc, bins=bins, color="tab:blue", alpha=0.8)
            ax_t.axvline(float(np.median(ttc)), color="k", ls="--", lw=1,
                         label=f"median {np.median(ttc):.0f} s")
            ax_t.legend()
        else:
            ax_t.text(0.5, 0.5, "no run captured the target", ha="center", va="center",
                      transform=ax_t.transAxes)
        ax_t.set_xlabel("time to capture (s)")
    else:
        numeric = [c for c in fallback_columns if c in table.columns
                   and table[c].dtype.kind == "f" and np.isfinite(_column(table, c)).any()]
        for ax, col in zip((ax_d, ax_t), numeric[:2], strict=False):
            values = _column(table, col)
            ax.hist(values[np.isfinite(values)], bins=bins, color="tab:blue", alpha=0.8)
            ax.set_xlabel(col)
    for ax in (ax_d, ax_t):
        ax.set_ylabel("runs")
        ax.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def save_campaign_histograms(table, path: str | Path, summary: dict[str, Any] | None = None,
                             fallback_columns: Sequence[str] = ()) -> Path:
    return save(campaign_histograms(table, summary, fallback_columns=fallback_columns), path)
