"""Figures of an identification: measured against simulated u, v, r (and the propeller speeds).

They only read an `identify.IdentificationResult` (its free-run traces over the fitted part and
the held-out part) and the log; nothing here simulates.
"""

from __future__ import annotations

from typing import Any

from usv_salvage.plots.common import new_figure

_LABELS = (("u_mps", "u [m/s]"), ("v_mps", "v [m/s]"), ("r_radps", "r [rad/s]"))


def plot_identification(result: Any, log: Any = None, title: str | None = None):
    """Four rows: u, v, r measured (grey) and free-run simulated from the first logged state of
    each part (fitted part blue, held-out part red, NRMSE in the legend), then the propellers."""
    fig, axes = new_figure(4 if log is not None else 3, height_per_row=2.3, width=11.0)
    parts = [("fitted part (free run)", result.fit_trace, "C0"),
             ("held out (free run)", result.validation, "C3")]
    for j, (key, label) in enumerate(_LABELS):
        ax = axes[j, 0]
        for name, trace, colour in parts:
            if trace is None:
                continue
            ax.plot(trace.time_s, trace.measured[:, j], color="0.55", lw=0.6,
                    label="measured" if name.startswith("fitted") else None)
            ax.plot(trace.time_s, trace.simulated[:, j], color=colour, lw=0.9,
                    label=f"{name}, NRMSE {trace.nrmse[key]:.3f}")
        ax.axvline(result.validation.start_s, color="k", ls=":", lw=0.8)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    if log is not None:
        ax = axes[3, 0]
        ax.plot(log.time_s, log.n_left_rps, lw=0.7, label="left (port)")
        ax.plot(log.time_s, log.n_right_rps, lw=0.7, label="right (starboard)")
        ax.axvline(result.validation.start_s, color="k", ls=":", lw=0.8)
        ax.set_ylabel("n applied [r/s]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel("time [s]")
    axes[0, 0].set_title(title or f"Identification of '{result.vessel.name}': measured and simulated "
                         f"(held-out NRMSE max {result.validation.nrmse_max:.3f})")
    fig.tight_layout()
    return fig
