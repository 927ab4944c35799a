"""Figs. 16-17 (and the mission): heading, surge speed, propeller speeds, distance to the target,
positions of the USV and the target with the starboard workspace semicircle drawn."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from matplotlib.patches import Circle, Polygon, Wedge

from usv_salvage.plots import register_plotter
from usv_salvage.plots.common import new_figure

PHASE_COLOURS = {
    "waiting": "0.85",
    "rapid_approach": "C0",
    "braking": "C3",
    "terminal_tracking": "C2",
    "holding": "C4",
    "target_lost": "k",
}


def _hull_outline(x: float, y: float, psi: float, length_m: float, beam_m: float) -> np.ndarray:
    c, s = math.cos(psi), math.sin(psi)
    corners = [(0.5 * length_m, 0.5 * beam_m), (0.5 * length_m, -0.5 * beam_m),
               (-0.5 * length_m, -0.5 * beam_m), (-0.5 * length_m, 0.5 * beam_m)]
    return np.array([(x + c * a - s * b, y + s * a + c * b) for a, b in corners])


def _shade_phases(ax: Any, result: Any) -> None:
    phases = np.asarray(result.phase, dtype=object)
    t = result.time_s
    if len(t) < 2:
        return
    start = 0
    for k in range(1, len(phases) + 1):
        if k == len(phases) or phases[k] != phases[start]:
            colour = PHASE_COLOURS.get(str(phases[start]), "0.9")
            ax.axvspan(t[start], t[min(k, len(t) - 1)], color=colour, alpha=0.08, lw=0)
            start = k


def _positions(ax: Any, result: Any, r_w: float | None, r_s: float | None, length_m: float | None,
               beam_m: float | None, zoom: bool) -> None:
    phases = np.asarray(result.phase, dtype=object)
    for name, colour in PHASE_COLOURS.items():
        mask = np.array([str(p) == name for p in phases])
        if mask.any():
            ax.plot(np.where(mask, result.x_m, np.nan), np.where(mask, result.y_m, np.nan),
                    color=colour, lw=1.4, label=f"USV ({name.replace('_', ' ')})")
    if result.target_xy_m is not None:
        ax.plot(result.target_xy_m[:, 0], result.target_xy_m[:, 1], "k:", lw=1.2, label="target")
        ax.plot(*result.target_xy_m[-1], "ko", ms=5)
    x_end, y_end, psi_end = float(result.x_m[-1]), float(result.y_m[-1]), float(result.psi_rad[-1])
    if r_w is not None:
        ax.add_patch(Wedge((x_end, y_end), r_w, math.degrees(psi_end - math.pi), math.degrees(psi_end),
                           color="C4", alpha=0.2, label="starboard workspace (end)"))
    if r_s is not None and result.target_xy_m is not None:
        ax.add_patch(Circle(tuple(result.target_xy_m[-1]), r_s, fill=False, ls=":", color="0.4",
                            lw=0.8, label="auxiliary circle (end)"))
    if length_m is not None and beam_m is not None:
        ax.add_patch(Polygon(_hull_outline(x_end, y_end, psi_end, length_m, beam_m), closed=True,
                             fill=False, color="C0", lw=1.0))
    if zoom:
        half = 2.5 * max(r_w or 0.0, length_m or 0.0, 1.0)
        ax.set_xlim(x_end - half, x_end + half)
        ax.set_ylim(y_end - half, y_end + half)
        ax.set_title("(f) at the end (zoom)", fontsize=9)
    else:
        ax.plot(result.x_m[0], result.y_m[0], "C0^", ms=6)
        ax.set_title("(e) positions of USV and target", fontsize=9)
        ax.legend(loc="best", fontsize=7)
    ax.set_aspect("equal", adjustable="box" if zoom else "datalim")
    ax.set_xlabel("x, east (m)")
    ax.set_ylabel("y, north (m)")
    ax.grid(alpha=0.3)


def plot_target(result: Any, title: str | None = None, workspace_radius_m: float | None = None,
                aux_radius_m: float | None = None, length_m: float | None = None,
                beam_m: float | None = None, paper: dict[str, float] | None = None):
    """One figure: (a) heading, (b) surge speed, (c) propeller speeds, (d) distance, (e) positions,
    (f) the end of the run enlarged.

    Sizes default to what the scenario summary recorded (`result.meta["summary"]`); the hull is
    drawn when `length_m`/`beam_m` are known (the summary's hull_length_m / hull_beam_m). `paper` adds the
    paper's reference values as text (e.g. {"final distance (m)": 3.20}).
    """
    summary = result.meta.get("summary", {})
    r_w = workspace_radius_m if workspace_radius_m is not None else summary.get("workspace_radius_m")
    r_s = aux_radius_m if aux_radius_m is not None else summary.get("aux_radius_m")
    length_m = length_m if length_m is not None else summary.get("hull_length_m")
    beam_m = beam_m if beam_m is not None else summary.get("hull_beam_m")
    t = result.time_s
    fig, axes = new_figure(3, 2, height_per_row=3.0, width=12.0)
    (ax_h, ax_u), (ax_n, ax_d), (ax_p, ax_x) = axes

    ax_h.plot(t, np.unwrap(result.psi_rad), "C0", lw=1.2, label="heading")
    ax_h.plot(t, np.unwrap(result.psi_d_rad), "k--", lw=0.9, label="desired heading")
    ax_h.set_ylabel("heading (rad)")
    ax_h.set_title("(a) heading", fontsize=9)
    ax_u.plot(t, result.u_mps, "C2", lw=1.2, label="surge speed u")
    ax_u.plot(t, result.u_d_mps, "k--", lw=0.9, label="desired speed")
    ax_u.set_ylabel("speed (m/s)")
    ax_u.set_title("(b) surge speed", fontsize=9)
    ax_n.plot(t, result.n_act_rps[:, 0], "C0", lw=1.0, label="left (port)")
    ax_n.plot(t, result.n_act_rps[:, 1], "C1", lw=1.0, label="right (starboard)")
    ax_n.set_ylabel("propeller speed (r/s)")
    ax_n.set_xlabel("time (s)")
    ax_n.set_title("(c) propeller speeds", fontsize=9)
    if result.target_xy_m is not None:
        dist = np.hypot(result.target_xy_m[:, 0] - result.x_m, result.target_xy_m[:, 1] - result.y_m)
        ax_d.plot(t, dist, "C3", lw=1.2, label="distance to target")
        if r_w is not None:
            ax_d.axhline(r_w, color="C4", ls="--", lw=0.9, label=f"workspace radius {r_w:.2f} m")
        if r_s is not None:
            ax_d.axhline(r_s, color="0.5", ls=":", lw=0.9, label=f"R_s = {r_s:.2f} m")
        top = float(np.percentile(dist, 99)) if len(dist) else 1.0
        ax_d.set_ylim(0.0, max(top * 1.05, (r_w or 0.0) * 2.0))
    ax_d.set_ylabel("distance (m)")
    ax_d.set_xlabel("time (s)")
    ax_d.set_title("(d) distance between USV and target", fontsize=9)
    for ax in (ax_h, ax_u, ax_n, ax_d):
        _shade_phases(ax, result)
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=7)

    # (e) positions, coloured by phase, with the final workspace semicircle and hull; (f) zoom.
    for ax, zoom in ((ax_p, False), (ax_x, True)):
        _positions(ax, result, r_w, r_s, length_m, beam_m, zoom)
    if summary:
        text = (f"final distance {summary.get('final_distance_m', float('nan')):.2f} m, "
                f"captured: {summary.get('captured')}, final heading "
                f"{summary.get('final_heading_rad', float('nan')):.3f} rad")
        if paper:
            text += "\npaper: " + ", ".join(f"{k} {v}" for k, v in paper.items())
        ax_x.text(0.01, 0.02, text, transform=ax_x.transAxes, fontsize=7, va="bottom")
    fig.suptitle(title or result.meta.get("description", result.meta.get("scenario", "")))
    fig.tight_layout()
    return fig


@register_plotter("target")
def plot_target_kind(result: Any, **kw: Any):
    return plot_target(result, **kw)


@register_plotter("mission")
def plot_mission(result: Any, **kw: Any):
    return plot_target(result, **kw)
