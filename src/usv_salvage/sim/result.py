"""The result object of a simulation: time series, export, and the plot entry point."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from usv_salvage.model import STATE_NAMES


@dataclass
class SimResult:
    """Time series of one closed-loop run (row k: state at t_k and the commands of period k).

    Diagnostics that do not apply in a phase (e.g. cross-track error during terminal tracking)
    are NaN in their column: NaN there means "not applicable", never a failed computation.
    """

    time_s: np.ndarray
    states: np.ndarray
    n_cmd_rps: np.ndarray
    n_act_rps: np.ndarray
    psi_d_rad: np.ndarray
    u_d_mps: np.ndarray
    phase: np.ndarray
    diagnostics: dict[str, np.ndarray] = field(default_factory=dict)
    target_xy_m: np.ndarray | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.time_s)

    def state(self, name: str) -> np.ndarray:
        return self.states[:, STATE_NAMES.index(name)]

    @property
    def x_m(self) -> np.ndarray:
        return self.states[:, 0]

    @property
    def y_m(self) -> np.ndarray:
        return self.states[:, 1]

    @property
    def psi_rad(self) -> np.ndarray:
        return self.states[:, 2]

    @property
    def u_mps(self) -> np.ndarray:
        return self.states[:, 3]

    def columns(self) -> dict[str, np.ndarray]:
        cols: dict[str, np.ndarray] = {"time_s": self.time_s}
        for i, name in enumerate(STATE_NAMES):
            cols[name] = self.states[:, i]
        cols["psi_d_rad"] = self.psi_d_rad
        cols["u_d_mps"] = self.u_d_mps
        cols["n_left_cmd_rps"] = self.n_cmd_rps[:, 0]
        cols["n_right_cmd_rps"] = self.n_cmd_rps[:, 1]
        cols["n_left_rps"] = self.n_act_rps[:, 0]
        cols["n_right_rps"] = self.n_act_rps[:, 1]
        if self.target_xy_m is not None:
            cols["target_x_m"] = self.target_xy_m[:, 0]
            cols["target_y_m"] = self.target_xy_m[:, 1]
        cols["phase"] = self.phase
        for key in sorted(self.diagnostics):
            cols[key] = self.diagnostics[key]
        return cols

    def to_pandas(self):
        import pandas as pd

        return pd.DataFrame(self.columns())

    def to_csv(self, path: str | Path) -> Path:
        path = Path(path)
        self.to_pandas().to_csv(path, index=False, float_format="%.6g")
        return path

    def to_parquet(self, path: str | Path) -> Path:
        path = Path(path)
        df = self.to_pandas()
        df["phase"] = df["phase"].astype(str)
        df.to_parquet(path, index=False)
        return path

    def plot(self, path: str | Path | None = None, **kw: Any):
        """Draw the figure that fits this run's kind (the plotting layer only reads results)."""
        from usv_salvage.plots import plot_result

        return plot_result(self, path, **kw)

    def after(self, t_s: float) -> np.ndarray:
        """Boolean mask of rows with time >= t_s."""
        return self.time_s >= t_s - 1e-9
