"""Fair baselines: every law's free parameters by ONE procedure with the SAME budget.

    python -m usv_salvage.guidance.fairness --evaluations N --out FILE [--seed S] [--lookahead free|paper]

Procedure (what ships in data/guidance_defaults.toml):
1. Training paths, NOT the two reported ones nor the held-out ones (guidance.heldout), drawn with
   a fixed seed (`training_set`): cubic polynomials y(x) through four random waypoints (x steps
   300-500 m, y in [0, 300] m, tightest radius >= 150 m) with the USV starting at rest up to 80 m
   beside the path start, heading within 45 deg of the path; and straight-plus-arc paths
   (straight 150-400 m, radius 300-800 m, turn 60-110 deg left or right) with the USV starting at
   rest up to 20 m beside the start. Each path is run at every speed of `--speeds` (2 and 5 m/s),
   in still water and in a current drawn for it (0.2-0.5 m/s, any direction; no law is told it).
   Vessel paper-sim, Table 1 gains, 0.1 s control period, plant sub-step 0.02 s.
2. Objective: mean over the training runs of the cross-track RMSE (guidance.metrics: t = 0 until
   the path end is reached); a run that diverges or never reaches the end scores 1000 m.
3. Search: Bayesian optimisation (bayes_opt; Gaussian process, expected improvement, seeded) with
   the same number of evaluations for every law that has free parameters, over the box
   `SEARCH_SPACES` (gains and lookaheads on a log scale). The boxes are wide on purpose: no
   shipped value may sit on a bound unless the law's best lies at a limit it cannot pass (a gain
   of 0, i.e. the law degenerating into plain LOS; see docs/decisions.md). The first third (at
   most 8) are seeded uniform random points. A point suggested twice counts against the budget
   but is not re-simulated (the runs are deterministic).
4. `--lookahead free` (default, shipped): the lookahead Delta is a free parameter of every law
   (the baselines at their best). `--lookahead paper`: Delta = 13 m (Table 1) for LOS, ILOS, ALOS
   and PLOS, AECLOS's lookahead bounds free (LOS then has no free parameter: one evaluation).
plos-adaptive has one free parameter, the length of its horizon in units of its core's recovery
time (guidance.design), tuned by the same procedure and budget; its lookahead is not free (it is
designed from the boat). Paper values that are not free (PLOS's beta bound 15 deg, t_step 0.1 s,
the segmentation of eq. 10) are never tuned. The compiled closed loop (guidance.closed_loop) runs
the training runs on `--workers` threads (the kernels release the GIL).

`data/guidance_defaults_paper.toml` (what `reproduce` uses) is the first version of this
procedure's result: 5 m/s only, still water, narrower boxes, `--lookahead paper`; it is pinned.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import math
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from usv_salvage.guidance.closed_loop import run_closed_loop
from usv_salvage.guidance.laws import LAW_CLASSES, MODEL_LAWS, PAPER_LOOKAHEAD_M, PARAM_CLASSES
from usv_salvage.guidance.metrics import cte_statistics
from usv_salvage.params import PAPER_SIM, TABLE1_GAINS, ControllerGains, VesselParams
from usv_salvage.paths import CubicPath, StraightArcPath
from usv_salvage.paths import Path as GeoPath
from usv_salvage.types import VesselState

LAWS = ("los", "ilos", "aeclos", "alos", "plos", "plos-adaptive")
DIVERGED_PENALTY_M = 1000.0
DEFAULT_SEED = 20250611
DEFAULT_EVALUATIONS = 30
DEFAULT_PATHS = 4
DEFAULT_SPEEDS_MPS = (2.0, 5.0)
DT_S = 0.1


@dataclass(frozen=True)
class Dim:
    """One search dimension: name in the law's parameters, bounds, log10 scale, integer."""

    name: str
    lo: float
    hi: float
    log: bool = False
    integer: bool = False

    def decode(self, z: float) -> float | int:
        v = 10.0 ** z if self.log else z
        return int(round(v)) if self.integer else float(v)

    @property
    def bounds(self) -> tuple[float, float]:
        return (math.log10(self.lo), math.log10(self.hi)) if self.log else (self.lo, self.hi)


# Search boxes: decades around the usual values of each law, widened until no result sat on a
# bound it could pass (docs/decisions.md, Guidance). Gains and lookaheads on a log scale.
SEARCH_SPACES: dict[str, tuple[Dim, ...]] = {
    "los": (),
    "ilos": (Dim("sigma_mps", 1e-5, 10.0, log=True),),
    "alos": (Dim("adaptation_gain_1pms", 1e-7, 1.0, log=True),),
    "aeclos": (
        Dim("lookahead_min_m", 2.0, 400.0, log=True),
        Dim("lookahead_span_m", 0.0, 1000.0),    # lookahead_max_m = lookahead_min_m + span
        Dim("constraint_m", 0.5, 1000.0, log=True),
        Dim("adaptation_gain_1pm", 1e-7, 1000.0, log=True),
        Dim("beta_max_rad", math.radians(0.5), math.radians(85.0)),
    ),
    # The horizon's upper end is a 60 s prediction (the control-cycle cost grows with it).
    "plos": (Dim("horizon_steps", 10, 600, integer=True, log=True),),
    "plos-adaptive": (Dim("horizon_fraction", 0.03, 3.0, log=True),),
}
FREE_LOOKAHEAD = Dim("lookahead_m", 3.0, 1000.0, log=True)
FREE_LAWS_WITHOUT_LOOKAHEAD = ("aeclos", "plos-adaptive")  # lookahead bounds own / designed


@dataclass(frozen=True)
class TrainingCase:
    name: str
    path: GeoPath
    initial: VesselState
    duration_s: float
    speed_mps: float = 5.0
    current_xy_mps: tuple[float, float] = (0.0, 0.0)


def _min_radius(path: GeoPath) -> float:
    k = np.abs(path.sample(2000).curvature_1pm)
    return float(1.0 / k.max()) if k.max() > 0 else math.inf


def _start_beside(path: GeoPath, offset_m: float, heading_offset_rad: float) -> VesselState:
    x, y, g = path.start_pose
    return VesselState(x - offset_m * math.sin(g), y + offset_m * math.cos(g), g + heading_offset_rad)


def training_set(n_paths: int = DEFAULT_PATHS, seed: int = DEFAULT_SEED,
                 speeds_mps: Sequence[float] = DEFAULT_SPEEDS_MPS, currents: bool = True
                 ) -> list[TrainingCase]:
    """Half cubic polynomials, half straight-plus-arc paths, each at every speed, in still water
    and (`currents`) in a current of its own (see the module docstring). The paths and starts are
    those of the first version of the procedure (same seed, same draws)."""
    rng = np.random.default_rng(seed)
    cur_rng = np.random.default_rng([seed, 1])
    cases: list[TrainingCase] = []
    for i in range(n_paths):
        if i % 2 == 0:
            while True:
                xs = np.concatenate(([0.0], np.cumsum(rng.uniform(300.0, 500.0, 3))))
                ys = rng.uniform(0.0, 300.0, 4)
                path: GeoPath = CubicPath(np.column_stack([xs, ys]), method="polynomial")
                if _min_radius(path) >= 150.0:
                    break
            init = _start_beside(path, rng.uniform(-80.0, 80.0), rng.uniform(-math.pi / 4, math.pi / 4))
            name = f"cubic-{i}"
        else:
            turn = rng.uniform(math.radians(60.0), math.radians(110.0)) * rng.choice([-1.0, 1.0])
            path = StraightArcPath((0.0, 0.0), rng.uniform(-math.pi, math.pi), rng.uniform(150.0, 400.0),
                                   rng.uniform(300.0, 800.0), turn)
            init = _start_beside(path, rng.uniform(-20.0, 20.0), 0.0)
            name = f"arc-{i}"
        speed, direction = cur_rng.uniform(0.2, 0.5), cur_rng.uniform(-math.pi, math.pi)
        waters = [("", (0.0, 0.0))]
        if currents:
            waters.append((" current", (speed * math.cos(direction), speed * math.sin(direction))))
        for u in speeds_mps:
            for label, water in waters:
                cases.append(TrainingCase(f"{name} {u:g}mps{label}", path, init,
                                          path.length_m / u * 1.6 + 150.0, float(u), water))
    return cases


def law_values(law: str, z: Sequence[float], lookahead: str) -> dict[str, Any]:
    """Search point (in search coordinates) -> the law's parameter values."""
    dims = search_dims(law, lookahead)
    values: dict[str, Any] = {d.name: d.decode(v) for d, v in zip(dims, z, strict=True)}
    if law == "aeclos":
        values["lookahead_max_m"] = values["lookahead_min_m"] + values.pop("lookahead_span_m")
    elif lookahead == "paper" and law not in FREE_LAWS_WITHOUT_LOOKAHEAD:
        values["lookahead_m"] = PAPER_LOOKAHEAD_M
    return values


def search_dims(law: str, lookahead: str) -> tuple[Dim, ...]:
    dims = SEARCH_SPACES[law]
    if lookahead == "free" and law not in FREE_LAWS_WITHOUT_LOOKAHEAD:
        dims = (FREE_LOOKAHEAD, *dims)
    return dims


def build_law(law: str, values: dict[str, Any], vessel: VesselParams, gains: ControllerGains):
    params = PARAM_CLASSES[law](**values)
    if law in MODEL_LAWS:
        return LAW_CLASSES[law](params, vessel, gains)  # type: ignore[call-arg]
    return LAW_CLASSES[law](params)  # type: ignore[call-arg]


def case_rmse(law: str, values: dict[str, Any], case: TrainingCase, vessel: VesselParams = PAPER_SIM,
              gains: ControllerGains = TABLE1_GAINS) -> float:
    run = run_closed_loop(build_law(law, values, vessel, gains), case.path, vessel, gains, case.initial,
                          case.duration_s, case.speed_mps, DT_S, current_xy_mps=case.current_xy_mps,
                          stop_at_end=True)
    if not run.ok:
        return DIVERGED_PENALTY_M
    stats = cte_statistics(run.cross_track_m, run.s_m, case.path.length_m, DT_S)
    if not (stats["finite"] and stats["reached_end"]):
        return DIVERGED_PENALTY_M
    return min(stats["cte_rmse_m"], DIVERGED_PENALTY_M)


def objective(law: str, values: dict[str, Any], cases: Sequence[TrainingCase],
              pool: ThreadPoolExecutor | None = None) -> tuple[float, list[float]]:
    """Mean cross-track RMSE over the training paths (and the per-path values)."""
    if pool is None:
        per = [case_rmse(law, values, c) for c in cases]
    else:
        per = list(pool.map(lambda c: case_rmse(law, values, c), cases))
    return float(np.mean(per)), per


@dataclass
class LawResult:
    law: str
    values: dict[str, Any]
    objective_m: float
    per_path_m: list[float]
    evaluations: int
    seconds: float


def tune_law(law: str, evaluations: int, cases: Sequence[TrainingCase], seed: int, lookahead: str,
             pool: ThreadPoolExecutor | None, tick: Callable[[str, float], None]) -> LawResult:
    t0 = time.perf_counter()
    dims = search_dims(law, lookahead)
    if not dims:
        values = law_values(law, [], lookahead)
        obj, per = objective(law, values, cases, pool)
        tick(law, obj)
        return LawResult(law, values, obj, per, 1, time.perf_counter() - t0)

    from bayes_opt import BayesianOptimization, acquisition

    keys = [f"z{i}" for i in range(len(dims))]
    opt = BayesianOptimization(
        f=None, pbounds={k: d.bounds for k, d in zip(keys, dims, strict=True)}, random_state=seed,
        verbose=0, allow_duplicate_points=True,
        acquisition_function=acquisition.ExpectedImprovement(xi=0.01),
    )
    n_init = max(2, min(evaluations // 3, 8))
    rng = np.random.default_rng(seed)
    best: tuple[float, dict[str, Any], list[float]] = (math.inf, {}, [])
    cache: dict[tuple, tuple[float, list[float]]] = {}
    for i in range(evaluations):
        if i < n_init:  # seeded space-filling start: uniform random points in the box
            point = {k: float(rng.uniform(*d.bounds)) for k, d in zip(keys, dims, strict=True)}
        else:
            point = opt.suggest()
        values = law_values(law, [point[k] for k in keys], lookahead)
        key = tuple(sorted(values.items()))
        if key not in cache:  # a repeated point counts against the budget but is not re-run
            cache[key] = objective(law, values, cases, pool)
        obj, per = cache[key]
        with contextlib.redirect_stdout(io.StringIO()):  # bayes_opt prints about duplicates
            opt.register(params=point, target=-obj)
        if obj < best[0]:
            best = (obj, values, per)
        tick(law, best[0])
    return LawResult(law, best[1], best[0], best[2], evaluations, time.perf_counter() - t0)


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(float(f"{v:.6g}"))
    if isinstance(v, str):
        return '"' + v.replace('"', '\\"') + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    raise TypeError(type(v))


def write_defaults(path: Path, results: dict[str, LawResult], meta: dict[str, Any],
                   keep: dict[str, Any] | None = None) -> None:
    """Write the defaults file: [procedure] (`meta`), [procedure.runs] (the command each law was
    tuned with), [objective] and one table per law. `keep` (a parsed earlier file) supplies the
    laws this run did not tune, with their objectives and commands."""
    keep = keep or {}
    kept_laws = [law for law in LAWS if law not in results and isinstance(keep.get(law), dict)]
    kept_obj = keep.get("objective", {})
    kept_runs = keep.get("procedure", {}).get("runs", {})
    lines = [
        "# Guidance-law parameters shipped as make_guidance defaults.",
        "# Written by: python -m usv_salvage.guidance.fairness (the command of each law is in",
        "# [procedure.runs]). One procedure, the same budget for every law, training paths that are",
        "# neither the reported nor the held-out ones (see usv_salvage/guidance/fairness.py).",
        "# Do not edit by hand: re-run the procedure.",
        "",
        "[procedure]",
    ]
    for key, value in meta.items():
        lines.append(f"{key} = {_fmt(value)}")
    lines += ["", "[procedure.runs]  # the command each law was tuned with"]
    for law in LAWS:
        if law in results:
            lines.append(f"{law} = {_fmt(meta['command'])}")
        elif law in kept_laws and law in kept_runs:
            lines.append(f"{law} = {_fmt(kept_runs[law])}")
    lines += ["", "[objective]  # mean cross-track RMSE over the training runs (m)"]
    for law in LAWS:
        if law in results:
            lines.append(f"{law} = {_fmt(results[law].objective_m)}")
        elif law in kept_laws and law in kept_obj:
            lines.append(f"{law} = {_fmt(float(kept_obj[law]))}")
    for law in LAWS:
        values = results[law].values if law in results else keep.get(law) if law in kept_laws else None
        if values is None:
            continue
        lines += ["", f"[{law}]"]
        for key, value in values.items():
            lines.append(f"{key} = {_fmt(value)}")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(path)


def run_procedure(evaluations: int = DEFAULT_EVALUATIONS, out: Path | None = None, seed: int = DEFAULT_SEED,
                  n_paths: int = DEFAULT_PATHS, laws: Sequence[str] = LAWS, lookahead: str = "free",
                  workers: int = 2, progress: bool = True,
                  speeds_mps: Sequence[float] = DEFAULT_SPEEDS_MPS, currents: bool = True,
                  update: bool = False) -> dict[str, LawResult]:
    """Tune `laws` (see the module docstring). With `out`, the file is written after every law
    (a long run keeps what it finished); with `update`, the laws of `out` that this run does
    not tune are kept (re-read at every write, so runs for different laws may share one file)."""
    from usv_salvage.guidance.defaults import read_defaults_file
    from usv_salvage.progress import progress_bar

    if evaluations < 1:
        raise ValueError(f"--evaluations = {evaluations}: expected >= 1")
    cases = training_set(n_paths, seed, speeds_mps, currents)
    total = sum(evaluations if search_dims(law, lookahead) else 1 for law in laws)
    results: dict[str, LawResult] = {}
    meta = {
        "command": (f"--evaluations {evaluations} --seed {seed} --paths {n_paths} --lookahead {lookahead}"
                    f" --speeds {','.join(f'{u:g}' for u in speeds_mps)}"
                    + ("" if currents else " --no-currents")),
        "method": "bayes_opt GP + expected improvement (xi = 0.01), seeded random start",
        "evaluations_per_law": evaluations,
        "seed": seed,
        "lookahead": lookahead,
        "objective": "mean over training runs of cross-track RMSE (t = 0 to path end), m",
        "speeds_mps": [float(u) for u in speeds_mps],
        "currents": currents,
        "training_runs": [c.name for c in cases],
    }
    pool = ThreadPoolExecutor(max_workers=workers) if workers > 1 else None
    try:
        with progress_bar(total, "fair tuning", disable=not progress) as bar:
            def tick(law: str, best: float) -> None:
                bar.update(1)
                bar.set_postfix(law=law, best_rmse_m=f"{best:.3f}")

            for law in laws:
                results[law] = tune_law(law, evaluations, cases, seed, lookahead, pool, tick)
                if out is not None:
                    keep = read_defaults_file(out) if update and Path(out).exists() else None
                    write_defaults(Path(out), results, meta, keep)
    finally:
        if pool is not None:
            pool.shutdown()
    return results


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m usv_salvage.guidance.fairness",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--evaluations", type=int, default=DEFAULT_EVALUATIONS,
                    help="objective evaluations per law")
    ap.add_argument("--out", type=Path, default=None, help="defaults file to write (TOML)")
    ap.add_argument("--seed", type=int, default=DEFAULT_SEED)
    ap.add_argument("--paths", type=int, default=DEFAULT_PATHS, help="number of training paths")
    ap.add_argument("--laws", default=",".join(LAWS))
    ap.add_argument("--lookahead", choices=("free", "paper"), default="free")
    ap.add_argument("--speeds", default=",".join(f"{u:g}" for u in DEFAULT_SPEEDS_MPS),
                    help="comma-separated training speeds (m/s)")
    ap.add_argument("--no-currents", action="store_true", help="train in still water only")
    ap.add_argument("--workers", type=int, default=2, help="threads running training paths")
    ap.add_argument("--update", action="store_true",
                    help="keep the laws of --out that this run does not tune")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    laws = [s.strip() for s in args.laws.split(",") if s.strip()]
    for law in laws:
        if law not in LAWS:
            ap.error(f"--laws: {law!r} is not one of {', '.join(LAWS)}")
    try:
        speeds = [float(s) for s in args.speeds.split(",") if s.strip()]
    except ValueError:
        ap.error(f"--speeds = {args.speeds!r}: expected comma-separated speeds in m/s")
    if not speeds or not all(math.isfinite(u) and u > 0.0 for u in speeds):
        ap.error(f"--speeds = {args.speeds!r}: expected speeds > 0 m/s")
    t0 = time.perf_counter()
    results = run_procedure(args.evaluations, args.out, args.seed, args.paths, laws, args.lookahead,
                            args.workers, not args.quiet, speeds, not args.no_currents, args.update)
    for law, r in results.items():
        vals = ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in r.values.items())
        print(f"{law:7s} objective {r.objective_m:8.3f} m  ({r.evaluations} evaluations, "
              f"{r.seconds:5.1f} s)  {vals}")
    print(f"total {time.perf_counter() - t0:.1f} s" + (f"; wrote {args.out}" if args.out else ""))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
