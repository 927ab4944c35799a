"""Figs. 12-13: heading and heading error; propeller speeds; surge speed."""

from __future__ import annotations

from usv_salvage.plots import register_plotter
from usv_salvage.plots.common import new_figure


@register_plotter("controller")
def plot_controller(result, title: str | None = None):
    t = result.time_s
    fig, axes = new_figure(3)
    ax = axes[0, 0]
    ax.plot(t, result.psi_d_rad, "k--", lw=1.0, label="desired heading")
    ax.plot(t, result.psi_rad, "C0", lw=1.2, label="actual heading")
    ax.plot(t, result.diagnostics["heading_error_rad"], "C3", lw=1.0, label="heading error")
    ax.set_ylabel("heading (rad)")
    ax.legend(loc="upper right", fontsize=8)
    ax = axes[1, 0]
    ax.plot(t, result.n_act_rps[:, 0], "C0", label="left (port) propeller")
    ax.plot(t, result.n_act_rps[:, 1], "C1", label="right (starboard) propeller")
    ax.set_ylabel("propeller speed (r/s)")
    ax.legend(loc="upper right", fontsize=8)
    ax = axes[2, 0]
    ax.plot(t, result.u_d_mps, "k--", lw=1.0, label="desired")
    ax.plot(t, result.u_mps, "C2", label="surge speed u")
    ax.set_ylabel("speed (m/s)")
    ax.set_xlabel("time (s)")
    ax.legend(loc="lower right", fontsize=8)
    for a in axes[:, 0]:
        a.grid(alpha=0.3)
    fig.suptitle(title or result.meta.get("description", result.meta.get("scenario", "")))
    fig.tight_layout()
    return fig
