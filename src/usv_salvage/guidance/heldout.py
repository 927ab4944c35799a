"""Held-out comparison of the guidance laws on paths none of them was tuned or designed on.

    usv-salvage heldout --out DIR [--paths N] [--seed S] [--defaults FILE] [--workers W]
    make heldout

Cases (`heldout_cases`, seeded; the fair tuning's training paths are cubic polynomials through
four points and straight+arc paths at 5 m/s, from another seed): for each of N paths of each
family --

- spline: a natural cubic spline through 5 random waypoints (x steps 250-450 m, y in
  [-250, 250] m, tightest radius >= 150 m);
- dubins: the shortest Dubins path between the origin and a random pose 600-1200 m away, radius
  150-600 m;
- arc: a straight (100-500 m) and an arc (radius 150-600 m, 45-245 deg, left or right) --

at 2 and 5 m/s, starting at rest on the path start or 30 m beside it (heading along the path),
in still water and in a current (0.2-0.5 m/s, any direction, acting on the vessel; no law is
told it). Vessel paper-sim, Table 1 gains, 0.1 s control period, plant sub-step 0.02 s, the
compiled closed loop (guidance.closed_loop). Each law runs with the shipped defaults (or
`--defaults FILE`). Statistics as everywhere (guidance.metrics): t = 0 until the closest point
reaches the path end.

The command (cli_commands.heldout) writes DIR/heldout.csv (one row per case and law),
DIR/summary.json (wins, ratios, per-group means), DIR/table.md (the README's table) and
DIR/heldout.png (unless --no-plot).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from usv_salvage.guidance.closed_loop import run_closed_loop
from usv_salvage.guidance.metrics import cte_statistics
from usv_salvage.params import PAPER_SIM, TABLE1_GAINS, ControllerGains
from usv_salvage.paths import CubicPath, DubinsPath, StraightArcPath
from usv_salvage.paths import Path as GeoPath
from usv_salvage.types import VesselState

DEFAULT_SEED = 20260501  # the reported campaign (development used another seed: docs/decisions.md)
DEFAULT_PATHS_PER_FAMILY = 4
FAMILIES = ("spline", "dubins", "arc")
SPEEDS_MPS = (2.0, 5.0)
OFFSETS_M = (0.0, 30.0)
OURS = "plos-adaptive"
DT_S = 0.1


@dataclass(frozen=True)
class HeldOutCase:
    name: str           # e.g. "spline-2 5mps off30 current"
    family: str
    path_name: str
    path: GeoPath
    speed_mps: float
    offset_m: float
    current_xy_mps: tuple[float, float]
    initial: VesselState
    duration_s: float

    @property
    def current_mps(self) -> float:
        return math.hypot(*self.current_xy_mps)


def _min_radius(path: GeoPath) -> float:
    k = np.abs(path.sample(4000).curvature_1pm)
    return float(1.0 / k.max()) if k.max() > 0 else math.inf


def _spline(rng: np.random.Generator) -> GeoPath:
    while True:
        xs = np.concatenate(([0.0], np.cumsum(rng.uniform(250.0, 450.0, 4))))
        ys = np.concatenate(([0.0], rng.uniform(-250.0, 250.0, 4)))
        path = CubicPath(np.column_stack([xs, ys]), method="spline")
        if _min_radius(path) >= 150.0:
            return path


def _dubins(rng: np.random.Generator) -> GeoPath:
    dist = rng.uniform(600.0, 1200.0)
    bearing = rng.uniform(-math.pi, math.pi)
    return DubinsPath((0.0, 0.0, rng.uniform(-math.pi, math.pi)),
                      (dist * math.cos(bearing), dist * math.sin(bearing), rng.uniform(-math.pi, math.pi)),
                      rng.uniform(150.0, 600.0))


def _arc(rng: np.random.Generator) -> GeoPath:
    turn = math.radians(rng.uniform(45.0, 245.0)) * rng.choice([-1.0, 1.0])
    return StraightArcPath((0.0, 0.0), rng.uniform(-math.pi, math.pi), rng.uniform(100.0, 500.0),
                           rng.uniform(150.0, 600.0), turn)


def heldout_paths(n_per_family: int = DEFAULT_PATHS_PER_FAMILY, seed: int = DEFAULT_SEED
                  ) -> list[tuple[str, str, GeoPath, int, tuple[float, float]]]:
    """(family, name, path, side of the offset start, current) per path, seeded."""
    rng = np.random.default_rng(seed)
    makers = {"spline": _spline, "dubins": _dubins, "arc": _arc}
    out = []
    for family in FAMILIES:
        for i in range(n_per_family):
            path = makers[family](rng)
            side = int(rng.choice([-1, 1]))
            speed = rng.uniform(0.2, 0.5)
            direction = rng.uniform(-math.pi, math.pi)
            out.append((family, f"{family}-{i}", path, side,
                        (speed * math.cos(direction), speed * math.sin(direction))))
    return out


def heldout_cases(n_per_family: int = DEFAULT_PATHS_PER_FAMILY, seed: int = DEFAULT_SEED
                  ) -> list[HeldOutCase]:
    cases = []
    for family, name, path, side, current in heldout_paths(n_per_family, seed):
        x0, y0, g0 = path.start_pose
        for speed in SPEEDS_MPS:
            for offset in OFFSETS_M:
                for cur in ((0.0, 0.0), current):
                    d = side * offset
                    init = VesselState(x0 - d * math.sin(g0), y0 + d * math.cos(g0), g0)
                    label = (f"{name} {speed:g}mps {'on-path' if offset == 0 else f'off{offset:g}'} "
                             f"{'current' if cur != (0.0, 0.0) else 'still'}")
                    cases.append(HeldOutCase(label, family, name, path, speed, offset, cur, init,
                                             path.length_m / speed * 1.6 + 150.0))
    return cases


def run_case(case: HeldOutCase, law_name: str, defaults: dict[str, Any] | None = None,
             vessel: Any = PAPER_SIM, gains: ControllerGains = TABLE1_GAINS) -> dict[str, Any]:
    """One law on one case: a CSV row."""
    from usv_salvage.guidance import make_guidance

    law = make_guidance(law_name, vessel, gains, defaults=defaults)
    t0 = time.perf_counter()
    run = run_closed_loop(law, case.path, vessel, gains, case.initial, case.duration_s, case.speed_mps,
                          DT_S, current_xy_mps=case.current_xy_mps, stop_at_end=True)
    wall = time.perf_counter() - t0
    stats = cte_statistics(run.cross_track_m, run.s_m, case.path.length_m, DT_S)
    return {
        "case": case.name, "family": case.family, "path": case.path_name,
        "path_length_m": case.path.length_m, "speed_mps": case.speed_mps, "offset_m": case.offset_m,
        "current_mps": case.current_mps, "law": law_name, "ok": run.ok,
        "cte_rmse_m": stats["cte_rmse_m"], "cte_mean_m": stats["cte_mean_m"],
        "cte_max_m": stats["cte_max_m"], "reached_end": bool(stats["reached_end"]),
        "time_to_end_s": stats["time_to_end_s"], "wall_s": wall,
    }


def summarise(rows: Sequence[dict[str, Any]], laws: Sequence[str], ours: str = OURS) -> dict[str, Any]:
    """Wins and ratios of `ours` against the best other law per case, and per-group means."""
    by_case: dict[str, dict[str, dict[str, Any]]] = {}
    for r in rows:
        by_case.setdefault(r["case"], {})[r["law"]] = r
    others = [law for law in laws if law != ours]
    per_case = []
    for case, res in by_case.items():
        rm = {law: (res[law]["cte_rmse_m"]
                    if res[law]["reached_end"] and math.isfinite(res[law]["cte_rmse_m"]) else math.inf)
              for law in laws if law in res}
        entry: dict[str, Any] = {"case": case, "best": min(rm, key=rm.get)}  # type: ignore[arg-type]
        present = [law for law in others if law in rm]
        if not present:  # only `ours` was run: nothing to compare with
            per_case.append(entry)
            continue
        best_other = min(present, key=lambda law: rm[law])
        entry.update(best_other=best_other, best_other_rmse_m=rm[best_other])
        if ours in rm:
            entry["ours_rmse_m"] = rm[ours]
            entry["ratio_to_best_other"] = rm[ours] / rm[best_other] if rm[best_other] > 0 else math.inf
        per_case.append(entry)
    n = len(per_case)
    wins = {law: sum(1 for c in per_case if c["best"] == law) for law in laws}
    ratios = [c["ratio_to_best_other"] for c in per_case if "ratio_to_best_other" in c]
    groups: dict[str, dict[str, list[float]]] = {}
    for r in rows:
        key = f"{r['family']} {r['speed_mps']:g} m/s {'on path' if r['offset_m'] == 0 else '30 m off'}"
        groups.setdefault(key, {}).setdefault(r["law"], []).append(r["cte_rmse_m"])
    return {
        "cases": n,
        "wins": wins,
        "ours": ours,
        "ours_lowest_fraction": wins.get(ours, 0) / n if n else math.nan,
        "ours_ratio_max": max(ratios) if ratios else math.nan,
        "ours_ratio_median": float(np.median(ratios)) if ratios else math.nan,
        "all_reached_end": all(r["reached_end"] for r in rows),
        "not_reaching_end": sorted(f"{r['case']} / {r['law']}" for r in rows if not r["reached_end"]),
        "group_mean_rmse_m": {g: {law: float(np.mean(v)) for law, v in d.items()} for g, d in groups.items()},
        "per_case": per_case,
    }


def run_heldout(laws: Sequence[str], cases: Sequence[HeldOutCase], defaults: dict[str, Any] | None = None,
                workers: int = 2, progress: Callable[[int, int], None] | None = None
                ) -> list[dict[str, Any]]:
    jobs = [(c, law) for c in cases for law in laws]
    # The costly law first, so the pool is not left with one long job at the end.
    jobs.sort(key=lambda j: (j[1] != OURS, -j[0].duration_s))
    rows: list[dict[str, Any]] = []
    done = 0
    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        for row in pool.map(lambda j: run_case(j[0], j[1], defaults), jobs):
            rows.append(row)
            done += 1
            if progress is not None:
                progress(done, len(jobs))
    order = {c.name: i for i, c in enumerate(cases)}
    rows.sort(key=lambda r: (order[r["case"]], list(laws).index(r["law"])))
    return rows


def write_csv(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    import csv

    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def format_table(summary: dict[str, Any], laws: Sequence[str]) -> str:
    """Mean RMSE per group and law, then the wins (plain text, Markdown-compatible)."""
    from usv_salvage.guidance import LAW_LABELS

    head = "| cases | " + " | ".join(LAW_LABELS.get(law, law) for law in laws) + " |"
    lines = [head, "|---|" + "---|" * len(laws)]
    for group, means in summary["group_mean_rmse_m"].items():
        best = min(means.values())
        cells = [(f"**{means[law]:.2f}**" if means[law] == best else f"{means[law]:.2f}") for law in laws]
        lines.append(f"| {group} | " + " | ".join(cells) + " |")
    lines.append("| lowest RMSE (cases) | " + " | ".join(str(summary["wins"][law]) for law in laws) + " |")
    return "\n".join(lines)
