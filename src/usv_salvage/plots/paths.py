"""Figs. 14-15: path segmentation, positions, desired heading and cross-track error.

`plot_path` (registered for kind "path") draws one run; `plot_path_comparison` draws the same
scenario under several guidance laws, in the layout of the paper's Figs. 14 and 15.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from usv_salvage.paths import Path, path_from_spec, segment_path
from usv_salvage.plots import register_plotter

STRAIGHT_COLOR = "0.55"
CURVED_COLOR = "C3"
LAW_COLORS = {"los": "C0", "ilos": "C1", "aeclos": "C2", "alos": "C4", "plos": "C3",
              "plos-adaptive": "C5"}
LAW_LABELS = {"los": "LOS", "ilos": "ILOS", "aeclos": "AECLOS (reconstr.)", "alos": "ALOS",
              "plos": "PLOS", "plos-adaptive": "PLOS-adaptive"}


def draw_segmentation(ax, path: Path, speed_mps: float, r_max_radps: float, lw: float = 2.5) -> None:
    """The path coloured by eq. 10: straight grey, curved red."""
    labelled: set[str] = set()
    for s0, s1, label in segment_path(path, speed_mps, r_max_radps):
        s = np.linspace(s0, s1, max(2, int((s1 - s0) / 2.0) + 2))
        x, y = path.point(s)
        color = CURVED_COLOR if label == "curved" else STRAIGHT_COLOR
        ax.plot(x, y, color=color, lw=lw, solid_capstyle="butt",
                label=None if label in labelled else f"{label} segment")
        labelled.add(label)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")


def _path_of(result) -> tuple[Path, float, float]:
    meta = result.meta
    if "path" not in meta:
        raise ValueError("this result has no path in its meta (run it through the 'path' kind)")
    return path_from_spec(meta["path"]), float(meta["speed_mps"]), float(meta["segmentation_r_max_radps"])


def _stats_text(result) -> str:
    s = result.meta.get("summary", {})
    if "cte_rmse_m" not in s:
        return ""
    return (f"mean |y_e| {s['cte_mean_m']:.2f} m, std {s['cte_std_m']:.2f} m, "
            f"RMSE {s['cte_rmse_m']:.2f} m, max {s['cte_max_m']:.2f} m")


@register_plotter("path")
def plot_path(result, title: str | None = None):
    path, speed, r_max = _path_of(result)
    law = result.meta.get("guidance", "")
    fig, axes = plt.subplots(2, 2, figsize=(12, 8))
    ax = axes[0, 0]
    draw_segmentation(ax, path, speed, r_max)
    ax.plot(result.x_m, result.y_m, color=LAW_COLORS.get(law, "k"), lw=1.2, label=f"USV ({law})")
    ax.plot(result.x_m[0], result.y_m[0], "ko", ms=4, label="start")
    ax.legend(fontsize=8, loc="best")
    ax.set_title("(a) path segmentation and position")
    t = result.time_s
    ax = axes[0, 1]
    ax.plot(t, np.unwrap(result.psi_d_rad), "k--", lw=1.0, label="desired heading")
    ax.plot(t, np.unwrap(result.psi_rad), color=LAW_COLORS.get(law, "C0"), lw=1.0, label="heading")
    ax.set_ylabel("heading (rad, unwrapped)")
    ax.set_title("(b) heading")
    ax.legend(fontsize=8)
    ax = axes[1, 0]
    ax.plot(t, result.diagnostics["cross_track_m"], color=LAW_COLORS.get(law, "C0"), lw=1.0)
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_ylabel("cross-track error y_e (m)")
    ax.set_xlabel("time (s)")
    ax.set_title("(c) cross-track error  " + _stats_text(result), fontsize=9)
    ax = axes[1, 1]
    ax.plot(t, np.degrees(result.diagnostics["beta_rad"]), color="C5", lw=1.0, label="beta (deg)")
    ax.plot(t, result.u_mps, color="C2", lw=1.0, label="surge speed u (m/s)")
    ax.fill_between(t, 0, 1, where=result.diagnostics["curved"] > 0.5, color=CURVED_COLOR, alpha=0.1,
                    transform=ax.get_xaxis_transform(), label="on a curved segment")
    ax.set_xlabel("time (s)")
    ax.set_title("(d) drift angle / adaptive estimate, speed")
    ax.legend(fontsize=8)
    for a in axes.ravel()[1:]:
        a.grid(alpha=0.3)
    fig.suptitle(title or result.meta.get("description", result.meta.get("scenario", "")))
    fig.tight_layout()
    return fig


def _window(result) -> slice:
    """Rows up to the end of the statistics window (path end reached), as the tables use."""
    s = result.meta.get("summary", {})
    w = s.get("stats_window_s")
    if w is None or len(result.time_s) < 2:
        return slice(None)
    dt = float(result.time_s[1] - result.time_s[0])
    return slice(0, int(round(w / dt)))


def plot_path_comparison(results: Mapping[str, Any], title: str = "", paper_figure: str = ""):
    """Fig. 14/15 layout for several laws run on the same scenario: (a) segmentation,
    (b) positions, (c) desired heading, (d) cross-track error. `results`: law -> SimResult."""
    if not results:
        raise ValueError("plot_path_comparison: no results")
    first = next(iter(results.values()))
    path, speed, r_max = _path_of(first)
    fig, axes = plt.subplots(2, 2, figsize=(13, 9))
    ax = axes[0, 0]
    draw_segmentation(ax, path, speed, r_max, lw=3.0)
    ax.plot(*path.start_pose[:2], "k>", ms=6, label="path start")
    ax.legend(fontsize=8)
    ax.set_title("(a) path segmentation (eq. 10)")
    ax = axes[0, 1]
    s = np.linspace(0.0, path.length_m, 800)
    ax.plot(*path.point(s), color="k", lw=2.0, ls="--", label="path")
    for law, res in results.items():
        w = _window(res)
        ax.plot(res.x_m[w], res.y_m[w], color=LAW_COLORS.get(law), lw=1.1, label=LAW_LABELS.get(law, law))
    ax.plot(first.x_m[0], first.y_m[0], "ko", ms=4)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    ax.legend(fontsize=8)
    ax.set_title("(b) position")
    ax = axes[1, 0]
    for law, res in results.items():
        w = _window(res)
        ax.plot(res.time_s[w], np.unwrap(res.psi_d_rad[w]), color=LAW_COLORS.get(law), lw=0.9,
                label=LAW_LABELS.get(law, law))
    ax.set_xlabel("time (s)")
    ax.set_ylabel("desired heading (rad, unwrapped)")
    ax.set_title("(c) desired heading")
    ax.legend(fontsize=8)
    ax = axes[1, 1]
    for law, res in results.items():
        w = _window(res)
        ax.plot(res.time_s[w], res.diagnostics["cross_track_m"][w], color=LAW_COLORS.get(law), lw=0.9,
                label=LAW_LABELS.get(law, law))
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("cross-track error y_e (m)")
    ax.set_title("(d) cross-track error")
    ax.legend(fontsize=8)
    for a in axes.ravel()[1:]:
        a.grid(alpha=0.3)
    suffix = f" (cf. {paper_figure})" if paper_figure else ""
    fig.suptitle((title or first.meta.get("description", "")) + suffix)
    fig.tight_layout()
    return fig
