"""Cross-track statistics of a path-following run (Tables 3-4), one definition for every caller.

Window: from t = 0 (the vessel at rest at its initial position, so the initial approach to the
path counts, as in the paper's Figs. 14d/15d) up to and including the first period at which the
closest point reaches the end of the path; the whole run if it never does. Over that window,
with e_k the signed cross-track error of eq. 9:

- cte_mean_m: mean of |e_k|;
- cte_std_m: population standard deviation (ddof = 0) of |e_k|, so that
  cte_rmse_m^2 = cte_mean_m^2 + cte_std_m^2 exactly;
- cte_rmse_m: sqrt(mean(e_k^2));
- cte_max_m: max |e_k|.
(The paper's Tables 3-4 do not satisfy any such identity; see PAPER_NOTES.)
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

AT_END_TOLERANCE = 1e-9


def end_index(s_m: np.ndarray, path_length_m: float) -> int | None:
    """First period whose closest point is the end of the path (None if never)."""
    reached = np.flatnonzero(np.asarray(s_m) >= path_length_m - AT_END_TOLERANCE * max(1.0, path_length_m))
    return int(reached[0]) if reached.size else None


def cte_statistics(cross_track_m: np.ndarray, s_m: np.ndarray, path_length_m: float, dt_s: float
                   ) -> dict[str, Any]:
    e = np.asarray(cross_track_m, dtype=float)
    k_end = end_index(s_m, path_length_m)
    n = (k_end + 1) if k_end is not None else e.size
    w = e[:n]
    finite = bool(np.all(np.isfinite(w))) and n > 0
    if not finite:
        nan = math.nan
        return {"cte_mean_m": nan, "cte_std_m": nan, "cte_rmse_m": nan, "cte_max_m": nan,
                "reached_end": False, "time_to_end_s": None, "stats_window_s": n * dt_s,
                "finite": False}
    a = np.abs(w)
    return {
        "cte_mean_m": float(a.mean()),
        "cte_std_m": float(a.std()),
        "cte_rmse_m": float(np.sqrt(np.mean(w * w))),
        "cte_max_m": float(a.max()),
        "reached_end": k_end is not None,
        "time_to_end_s": None if k_end is None else float(k_end * dt_s),
        "stats_window_s": float(n * dt_s),
        "finite": True,
    }


CTE_KEYS = ("cte_mean_m", "cte_std_m", "cte_rmse_m", "cte_max_m")
