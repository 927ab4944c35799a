"""Figures of a tuning study: convergence of J_c, and responses of gain sets side by side.

They only read a `tuning.TuningResult` (attributes `evaluations`, `j_initial`, `j_table1`, `seed`)
and `sim.SimResult`s; nothing here computes an objective.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from usv_salvage.plots.common import new_figure


def plot_convergence(result: Any, title: str | None = None):
    """J_c of every evaluation (log scale; penalised ones marked x), the best so far, and the
    starting and Table 1 values for reference."""
    evals = result.evaluations
    idx = np.array([e.index for e in evals])
    j = np.array([e.j_c for e in evals])
    pen = np.array([e.objective.penalised for e in evals])
    best = np.minimum.accumulate(j)
    fig, axes = new_figure(1, height_per_row=4.0)
    ax = axes[0, 0]
    ax.semilogy(idx[~pen], j[~pen], "o", color="C0", ms=4, label="evaluation")
    if pen.any():
        ax.semilogy(idx[pen], j[pen], "x", color="C3", ms=5, label="penalised (not reached / held, diverged)")
    ax.step(idx, best, where="post", color="k", lw=1.5, label=f"best so far (J_best = {best[-1]:.2f})")
    ax.axhline(result.j_initial, color="C1", ls="--", lw=1.0,
               label=f"starting gains ({result.j_initial:.2f})")
    ax.axhline(result.j_table1, color="C2", ls=":", lw=1.5, label=f"Table 1 gains ({result.j_table1:.2f})")
    ax.set_xlabel("evaluation")
    ax.set_ylabel("J_c (eq. 24)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="center right")
    ax.set_title(title or f"Bayesian tuning (GP + EI), seed {result.seed}: {len(evals)} evaluations")
    fig.tight_layout()
    return fig


def plot_responses(runs: Mapping[str, Any], title: str = "", t_max_s: float | None = None):
    """Heading, heading error and surge speed of several runs (label -> SimResult) on shared axes."""
    fig, axes = new_figure(3)
    first = next(iter(runs.values()))
    t0 = first.time_s
    axes[0, 0].plot(t0, first.psi_d_rad, "k--", lw=1.0, label="desired")
    axes[2, 0].plot(t0, first.u_d_mps, "k--", lw=1.0, label="desired")
    for i, (label, res) in enumerate(runs.items()):
        c = f"C{i}"
        axes[0, 0].plot(res.time_s, res.psi_rad, c, lw=1.2, label=label)
        axes[1, 0].plot(res.time_s, res.diagnostics["heading_error_rad"], c, lw=1.0, label=label)
        axes[2, 0].plot(res.time_s, res.u_mps, c, lw=1.2, label=label)
    axes[0, 0].set_ylabel("heading (rad)")
    axes[1, 0].set_ylabel("heading error (rad)")
    axes[2, 0].set_ylabel("speed (m/s)")
    axes[2, 0].set_xlabel("time (s)")
    for a in axes[:, 0]:
        a.grid(alpha=0.3)
        a.legend(fontsize=8, loc="best")
        if t_max_s is not None:
            a.set_xlim(0.0, t_max_s)
    fig.suptitle(title)
    fig.tight_layout()
    return fig
