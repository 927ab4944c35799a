"""Campaign statistics: success rate with a Wilson interval, failures by cause, distributions."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

Z_95 = 1.959963984540054  # two-sided 95 % normal quantile


def wilson_interval(successes: int, trials: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (well-behaved at 0 % and 100 %)."""
    if trials <= 0:
        return (0.0, 1.0)
    if not 0 <= successes <= trials:
        raise ValueError(f"successes = {successes}: expected 0..{trials}")
    p = successes / trials
    z2 = z * z
    denom = 1.0 + z2 / trials
    centre = (p + z2 / (2 * trials)) / denom
    half = z * math.sqrt(p * (1 - p) / trials + z2 / (4 * trials * trials)) / denom
    # At 0 % and 100 % the bound is exactly 0 or 1 (avoid 0.9999999999999999 from rounding).
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == trials else min(1.0, centre + half)
    return (lo, hi)


def _stats(values: np.ndarray) -> dict[str, float] | None:
    values = values[np.isfinite(values)]
    if values.size == 0:
        return None
    return {"count": int(values.size), "mean": float(values.mean()),
            "median": float(np.median(values)), "p90": float(np.quantile(values, 0.9)),
            "min": float(values.min()), "max": float(values.max())}


def _numeric(table, column: str) -> np.ndarray:
    import pandas as pd

    if column not in table.columns:
        return np.array([])
    return pd.to_numeric(table[column], errors="coerce").to_numpy(dtype=float)


def summarize(table, success_key: str = "captured") -> dict[str, Any]:
    """Summary of a runs table (one row per run).

    success_rate = successful runs / all runs: a failed run (one that raised) counts as not
    successful. Failures by cause: "error:<ExceptionType>" for failed runs; for mission runs
    that finished without success, "lost_after_capture:<phase_final>" (held for the capture
    window at some point, not at the end) or "never_captured:<phase_final>"; "unsuccessful"
    when the run function has no phase. Safety (mission runs): `hull_contacts` (sum over runs),
    `runs_with_contact`, and the distribution of `min_hull_clearance_m`.
    """
    n = int(len(table))
    if n == 0:
        return {"runs": 0, "captured": 0, "success_rate": 0.0, "success_rate_ci95": [0.0, 1.0],
                "failed_runs": 0, "failures_by_cause": {}, "success_key": success_key}
    ok = (table["status"] == "ok").to_numpy()
    if success_key in table.columns:
        succ_col = table[success_key].map(lambda v: bool(v) if v is not None and v == v else False)
        success = ok & succ_col.to_numpy(dtype=bool)
    else:
        success = ok.copy()
    n_success = int(success.sum())
    causes: dict[str, int] = {}
    for i in np.flatnonzero(~success):
        row = table.iloc[int(i)]
        if row["status"] != "ok":
            key = f"error:{row['error_type']}"
        elif "phase_final" in table.columns and isinstance(row["phase_final"], str):
            history = "phase"
            if "first_capture_s" in table.columns:
                fc = row["first_capture_s"]
                once = fc is not None and fc == fc
                history = "lost_after_capture" if once else "never_captured"
            key = f"{history}:{row['phase_final']}"
        else:
            key = "unsuccessful"
        causes[key] = causes.get(key, 0) + 1
    lo, hi = wilson_interval(n_success, n)
    out: dict[str, Any] = {
        "runs": n,
        "captured": n_success,
        "success_rate": n_success / n,
        "success_rate_ci95": [lo, hi],
        "failed_runs": int((~ok).sum()),
        "failures_by_cause": dict(sorted(causes.items(), key=lambda kv: (-kv[1], kv[0]))),
        "success_key": success_key,
    }
    if "first_capture_s" in table.columns:
        # Captured at some point for the capture window, whether or not still held at the end.
        out["captured_once"] = int(np.isfinite(_numeric(table, "first_capture_s")[ok]).sum())
    if "hull_overlap" in table.columns:
        overlap = table["hull_overlap"][ok].map(lambda v: v is not None and v == v and bool(v))
        out["hull_overlap_runs"] = int(overlap.sum())
    if "hull_contacts" in table.columns:
        contacts = _numeric(table, "hull_contacts")[ok]
        contacts = contacts[np.isfinite(contacts)]
        out["hull_contacts"] = int(contacts.sum())
        out["runs_with_contact"] = int((contacts > 0).sum())
    if "min_hull_clearance_m" in table.columns:
        gap = _numeric(table, "min_hull_clearance_m")[ok]
        gap = gap[np.isfinite(gap)]
        if gap.size:
            out["min_hull_clearance_m"] = {"min": float(gap.min()),
                                           "p01": float(np.quantile(gap, 0.01)),
                                           "median": float(np.median(gap)),
                                           "runs_not_positive": int((gap <= 0.0).sum())}
    for column in ("time_to_capture_s", "first_capture_s", "final_distance_m",
                   "cross_track_max_m"):
        stats = _stats(_numeric(table, column)[ok]) if column in table.columns else None
        if stats is not None:
            out[column] = stats
    run_wall = _numeric(table, "wall_s")
    out["run_wall_s_total"] = float(np.nansum(run_wall)) if run_wall.size else 0.0
    out["run_wall_s_mean"] = float(np.nanmean(run_wall)) if run_wall.size else 0.0
    return out
