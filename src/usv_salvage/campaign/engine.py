"""The Monte Carlo engine: seeds, chunked execution, resumable part files, replay.

Determinism. Run i of a campaign with seed S uses the generator of
`SeedSequence(S, spawn_key=(i,))` (= `SeedSequence(S).spawn(i + 1)[i]`), stored in its row as
`seed`: the sampler draws the inputs from `default_rng(seed)`, then one more draw from the same
generator gives `sim_seed`, the seed of the simulation's own randomness (sensor noise). So a row
depends only on (S, i, ranges, run function), never on which worker ran it, in which order, or
with which chunking: a local process pool and a Dask cluster give identical rows, and
`replay(out_dir, i)` re-runs one run alone.

Persistence. DIR/campaign.json holds what defines the campaign (seed, ranges, run function). Each
finished chunk of runs is appended as one JSON-lines file in DIR/parts/ (written to a temporary
name, then renamed, so an interruption never leaves half a part). Starting again on the same DIR
skips the run indices already written (a failed run is a finished run: it is recorded, not
retried). At the end the parts are consolidated into DIR/runs.parquet (one row per run, sorted
by run index) and DIR/summary.json.

A run whose run function raises is recorded with status "failed", its error type and message,
and the campaign goes on.

Processes (campaign/pool.py for the local pool). A worker that dies (SIGKILL, a crash) costs only
the run it was doing: that run is not written (`CampaignIncomplete` at the end names it; running
the same command again runs it), the rest complete. Ctrl-C or SIGTERM stops the workers, writes
the finished runs and raises `CampaignInterrupted` ("N runs saved; run the same command to
resume"; the CLI exits 130 / 143 with that one line). Workers exit by themselves when the parent
dies. Finished rows are written in parts of `chunk_size` rows as they arrive.
"""

from __future__ import annotations

import contextlib
import importlib
import json
import math
import os
import signal
import threading
import time
import uuid
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from usv_salvage.campaign.ranges import Ranges, load_ranges
from usv_salvage.campaign.summary import summarize
from usv_salvage.errors import UsvSalvageError

RunFn = Callable[[dict[str, float], int], dict[str, Any]]
BASE_COLUMNS = ("run_index", "seed", "sim_seed")
STATUS_COLUMNS = ("status", "error_type", "error", "wall_s")
_MAX_ERROR_CHARS = 500


class CampaignError(UsvSalvageError):
    """A campaign cannot start or finish as asked (mismatched resume, lost runs, bad options)."""


class CampaignIncomplete(CampaignError):
    """Every run was done except those whose worker died (a crash, SIGKILL, the OOM killer):
    the others are saved and consolidated (`result`); running the same command again runs the
    lost ones. The CLI exits with code 1."""

    exit_code = 1

    def __init__(self, result: CampaignResult, lost: list[tuple[int, str]]) -> None:
        self.result = result
        self.lost = sorted(lost)
        first, reason = self.lost[0]
        more = f" and {len(lost) - 1} more" if len(lost) > 1 else ""
        saved = int(result.summary["runs"])
        Exception.__init__(self, f"{len(lost)} runs lost to workers that died (run {first}: {reason}{more}); "
                           f"{saved} runs saved; run the same command to run the lost ones")


class CampaignInterrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM) during a campaign: the workers are stopped, the finished runs saved.
    A KeyboardInterrupt, so that code catching Exception does not swallow it; the CLI prints its
    one-line message and exits with 130 (SIGINT) or 143 (SIGTERM)."""

    def __init__(self, saved: int, signal_name: str = "SIGINT", out_dir: Any = None) -> None:
        self.saved = int(saved)
        self.signal_name = signal_name
        self.out_dir = out_dir
        self.exit_code = 143 if signal_name == "SIGTERM" else 130
        super().__init__(f"{self.saved} runs saved; run the same command to resume")

    def __reduce__(self):
        return (type(self), (self.saved, self.signal_name, self.out_dir))


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread so that the campaign ends as on Ctrl-C."""


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """While a campaign runs in the main thread, SIGTERM raises _Terminated (the workers are
    stopped and the finished runs saved); the previous handler is restored afterwards."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):  # noqa: ARG001
        raise _Terminated

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


# ---------------------------------------------------------------------------------------------
# Seeds and one run


def run_seed(campaign_seed: int, run_index: int) -> int:
    """The stored seed of run `run_index` (63 bits, so it fits a signed Parquet int64)."""
    if run_index < 0:
        raise CampaignError(f"run index {run_index}: expected >= 0")
    ss = np.random.SeedSequence(int(campaign_seed), spawn_key=(int(run_index),))
    return int(ss.generate_state(1, np.uint64)[0] >> np.uint64(1))


def _scalar(value: Any) -> Any:
    """A JSON/Parquet-friendly scalar (numpy scalars unwrapped, NaN kept, containers as JSON)."""
    if isinstance(value, np.generic):
        value = value.item()
    if value is None or isinstance(value, bool | int | float | str):
        return value
    return json.dumps(value, default=str)


def run_inputs(campaign_seed: int, run_index: int, ranges: Ranges) -> tuple[int, dict[str, Any], int]:
    """(stored seed, sampled inputs, simulation seed) of one run: what `execute_run` hands the
    run function, for tools that re-run a run their own way (scripts/trace_run.py)."""
    seed = run_seed(campaign_seed, run_index)
    rng = np.random.default_rng(seed)
    sample = ranges.sample(rng)
    return seed, sample, int(rng.integers(0, 2**63 - 1))


def execute_run(campaign_seed: int, run_index: int, ranges: Ranges, run_fn: RunFn) -> dict[str, Any]:
    """One run, start to row. Exceptions from the run function are recorded, not raised."""
    seed, sample, sim_seed = run_inputs(campaign_seed, run_index, ranges)
    row: dict[str, Any] = {"run_index": int(run_index), "seed": seed, "sim_seed": sim_seed}
    row.update(sample)
    t0 = time.perf_counter()
    try:
        outcome = run_fn(dict(sample), sim_seed)
        if not isinstance(outcome, dict):
            raise TypeError(f"the run function returned {type(outcome).__name__}, expected a dict")
        clash = sorted(set(outcome) & (set(row) | set(STATUS_COLUMNS)))
        if clash:
            raise ValueError(f"the run function returned reserved column names {clash}")
        row.update({k: _scalar(v) for k, v in outcome.items()})
        row.update(status="ok", error_type="", error="")
    except Exception as exc:  # noqa: BLE001 - any failure of one run is data, not fatal
        for key in getattr(run_fn, "outcome_keys", ()):
            row[key] = None
        message = str(exc)
        row.update(status="failed", error_type=type(exc).__name__,
                   error=message if len(message) <= _MAX_ERROR_CHARS
                   else message[:_MAX_ERROR_CHARS] + "...")
    row["wall_s"] = time.perf_counter() - t0
    return row


def run_chunk(campaign_seed: int, indices: Sequence[int], ranges: Ranges, run_fn: RunFn
              ) -> list[dict[str, Any]]:
    """A task for a worker: several runs, so that per-task overhead is shared."""
    return [execute_run(campaign_seed, int(i), ranges, run_fn) for i in indices]


# ---------------------------------------------------------------------------------------------
# Describing a run function (stored, so replay/resume rebuild the very same one)


def describe_run_fn(run_fn: RunFn) -> dict[str, Any]:
    config = run_fn.config() if hasattr(run_fn, "config") else None
    target = type(run_fn) if config is not None else run_fn
    name = f"{target.__module__}:{target.__qualname__}"
    return {"callable": name, "config": config}


def rebuild_run_fn(description: dict[str, Any]) -> RunFn:
    module_name, _, qualname = description["callable"].partition(":")
    try:
        obj: Any = importlib.import_module(module_name)
        for part in qualname.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError) as exc:
        raise CampaignError(f"cannot rebuild the run function {description['callable']!r}: "
                            f"{exc}") from None
    config = description.get("config")
    return obj(**config) if config is not None else obj


# ---------------------------------------------------------------------------------------------
# The results folder


def _parts_dir(out_dir: Path) -> Path:
    return out_dir / "parts"


def read_parts(out_dir: str | Path) -> dict[int, dict[str, Any]]:
    """Every row written so far, keyed by run index (first occurrence wins)."""
    rows: dict[int, dict[str, Any]] = {}
    parts = _parts_dir(Path(out_dir))
    if not parts.is_dir():
        return rows
    for path in sorted(parts.glob("part-*.jsonl")):
        for line in path.read_text().splitlines():
            if line.strip():
                row = json.loads(line)
                rows.setdefault(int(row["run_index"]), row)
    return rows


def _write_part(out_dir: Path, rows: list[dict[str, Any]]) -> Path:
    parts = _parts_dir(out_dir)
    parts.mkdir(parents=True, exist_ok=True)
    first = min(r["run_index"] for r in rows)
    name = f"part-{first:08d}-{uuid.uuid4().hex[:8]}.jsonl"
    tmp = parts / (name + ".tmp")
    with tmp.open("w") as fh:
        for row in sorted(rows, key=lambda r: r["run_index"]):
            fh.write(json.dumps(row) + "\n")  # repr floats: exact round trip
        fh.flush()
        os.fsync(fh.fileno())
    final = parts / name
    os.replace(tmp, final)
    return final


def rows_to_frame(rows: Iterable[dict[str, Any]]):
    import pandas as pd

    df = pd.DataFrame(list(rows))
    if df.empty:
        return df
    df = df.sort_values("run_index", kind="stable").reset_index(drop=True)
    first = [c for c in BASE_COLUMNS if c in df.columns]
    last = [c for c in STATUS_COLUMNS if c in df.columns]
    middle = [c for c in df.columns if c not in first and c not in last]
    return df[first + middle + last]


def _definition(seed: int, ranges: Ranges, run_fn: RunFn) -> dict[str, Any]:
    return {"seed": int(seed), "ranges": ranges.to_dict(), "run_fn": describe_run_fn(run_fn)}


def _check_or_write_definition(out_dir: Path, definition: dict[str, Any]) -> None:
    path = out_dir / "campaign.json"
    if path.exists():
        stored = json.loads(path.read_text())
        for key in ("seed", "ranges", "run_fn"):
            if stored.get(key) != json.loads(json.dumps(definition[key])):
                raise CampaignError(
                    f"{out_dir}: holds a campaign with a different {key} "
                    f"({stored.get(key)!r}, asked {definition[key]!r}); use another --out "
                    "folder, or remove this one to start afresh")
        return
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(definition, indent=2))
    os.replace(tmp, path)


# ---------------------------------------------------------------------------------------------
# Executors


def _chunks(indices: list[int], size: int) -> list[list[int]]:
    return [indices[i:i + size] for i in range(0, len(indices), size)]


def _submit_local(chunks, workers, seed, ranges, run_fn):
    """Yield ("row", row) / ("lost", (index, reason)) events: in this process (workers = 0: for
    debugging, and for a run function that is not picklable) or on `pool.run_pool`."""
    if workers == 0:
        for chunk in chunks:
            for index in chunk:
                yield "row", execute_run(seed, int(index), ranges, run_fn)
        return
    from usv_salvage.campaign.pool import run_pool

    yield from run_pool(chunks, workers, seed, ranges, run_fn)


def _submit_dask(chunks, workers, scheduler, seed, ranges, run_fn):
    from dask.distributed import Client, LocalCluster
    from dask.distributed import as_completed as dask_as_completed

    cluster = None
    if scheduler == "local":
        cluster = LocalCluster(n_workers=max(1, workers), threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        ranges_f, run_fn_f = client.scatter([ranges, run_fn], broadcast=True)
        futures = {}
        for chunk in chunks:
            fut = client.submit(run_chunk, seed, chunk, ranges_f, run_fn_f, pure=False)
            futures[fut.key] = (fut, chunk)
        try:
            for fut in dask_as_completed([f for f, _ in futures.values()]):
                chunk = futures[fut.key][1]
                try:
                    rows = fut.result()
                except Exception as exc:  # noqa: BLE001 - a lost chunk, not a failed run
                    for index in chunk:
                        yield "lost", (int(index), f"{type(exc).__name__}: {exc}")
                    continue
                for row in rows:
                    yield "row", row
        except BaseException:
            client.cancel([f for f, _ in futures.values()])
            raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


# ---------------------------------------------------------------------------------------------
# The campaign


@dataclass
class CampaignResult:
    out_dir: Path
    table: Any                      # pandas.DataFrame, one row per run
    summary: dict[str, Any]
    executed: list[int] = field(default_factory=list)   # run indices run by this call
    resumed: int = 0                # rows already on disk when this call started

    @property
    def runs_path(self) -> Path:
        return self.out_dir / "runs.parquet"

    @property
    def summary_path(self) -> Path:
        return self.out_dir / "summary.json"


def _default_workers() -> int:
    return max(1, (os.cpu_count() or 1))


def run_campaign(
    n_runs: int,
    seed: int = 0,
    out_dir: str | Path = "out/montecarlo",
    ranges: Ranges | str | Path | None = None,
    run_fn: RunFn | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    chunk_size: int | None = None,
    progress: bool = True,
    boat: str | None = None,
) -> CampaignResult:
    """Run (or resume) a campaign of `n_runs` randomised runs; write parts, table and summary.

    workers: local pool size (default: number of CPUs; 0 = in this process, no pool). With a
        `scheduler` ("local" = a LocalCluster of `workers` processes, or a Dask scheduler
        address like "tcp://127.0.0.1:8786"), runs go to Dask instead.
    run_fn: default `runners.default_run_fn(ranges, boat)` (the mission scenario, on `boat` if
        given: a boat preset name, a DIR written by `onboard`, or a boat.toml).
    """
    from usv_salvage.campaign.runners import default_run_fn
    from usv_salvage.progress import progress_bar

    if isinstance(n_runs, bool) or not isinstance(n_runs, int | np.integer) or n_runs < 1:
        raise CampaignError(f"runs = {n_runs!r}: expected a whole number >= 1")
    if not isinstance(ranges, Ranges):
        ranges = load_ranges(ranges)
    if run_fn is None:
        run_fn = default_run_fn(ranges, boat)
    elif boat is not None:
        raise CampaignError("give either run_fn or boat, not both")
    _check_ranges(ranges, run_fn)
    workers = _default_workers() if workers is None else int(workers)
    if workers < 0:
        raise CampaignError(f"workers = {workers}: expected >= 0")
    if scheduler is not None and workers == 0:
        workers = 1
    out_dir = Path(out_dir)
    _check_or_write_definition(out_dir, _definition(seed, ranges, run_fn))

    t0 = time.perf_counter()
    done = read_parts(out_dir)
    resumed = sum(1 for i in done if i < n_runs)
    todo = [i for i in range(int(n_runs)) if i not in done]
    if chunk_size is None:
        # About 4 chunks per worker (load balance), at most 20 runs each (progress, lost work).
        chunk_size = max(1, min(20, math.ceil(len(todo) / max(1, 4 * max(workers, 1)))))
    if chunk_size < 1:
        raise CampaignError(f"chunk_size = {chunk_size}: expected >= 1")
    chunks = _chunks(todo, chunk_size)

    success_key = getattr(run_fn, "success_key", "captured")
    n_done = resumed
    n_success = sum(1 for i, r in done.items() if i < n_runs and _is_success(r, success_key))
    executed: list[int] = []
    lost: list[tuple[int, str]] = []
    buffer: list[dict[str, Any]] = []

    def flush() -> None:
        if buffer:
            _write_part(out_dir, buffer)
            executed.extend(r["run_index"] for r in buffer)
            buffer.clear()

    if chunks:
        source = (_submit_dask(chunks, workers, scheduler, seed, ranges, run_fn)
                  if scheduler is not None else _submit_local(chunks, workers, seed, ranges, run_fn))
        try:
            with _sigterm_as_interrupt(), progress_bar(int(n_runs), "montecarlo",
                                                       disable=not progress) as bar:
                bar.update(resumed)
                for kind, item in source:
                    if kind == "lost":
                        lost.append(item)
                        continue
                    buffer.append(item)
                    if len(buffer) >= chunk_size:
                        flush()
                    n_done += 1
                    n_success += _is_success(item, success_key)
                    bar.update(1)
                    bar.set_postfix(success=f"{n_success / max(n_done, 1):.1%}")
        except KeyboardInterrupt as exc:
            source.close()        # stop the workers before anything else
            flush()
            saved = resumed + len(executed)
            raise CampaignInterrupted(saved, "SIGTERM" if isinstance(exc, _Terminated) else "SIGINT",
                                      out_dir) from None
        flush()
    if lost:
        wall_s = time.perf_counter() - t0
        result = consolidate(out_dir, n_runs, wall_s=wall_s, success_key=success_key,
                             executed=sorted(executed), resumed=resumed,
                             info={"seed": int(seed), "workers": workers,
                                   "executor": _executor_name(scheduler, workers),
                                   "ranges": ranges.source, "lost_runs": sorted(i for i, _ in lost)})
        raise CampaignIncomplete(result, lost)
    wall_s = time.perf_counter() - t0
    return consolidate(out_dir, n_runs, wall_s=wall_s, success_key=success_key,
                       executed=sorted(executed), resumed=resumed,
                       info={"seed": int(seed), "workers": workers,
                             "executor": _executor_name(scheduler, workers),
                             "ranges": ranges.source,
                             "boat": getattr(run_fn, "boat", None)})


def _executor_name(scheduler: str | None, workers: int) -> str:
    if scheduler == "local":
        return f"dask-localcluster[{workers}]"
    if scheduler is not None:
        return f"dask[{scheduler}]"
    return "in-process" if workers == 0 else f"process-pool[{workers}]"


def _is_success(row: dict[str, Any], success_key: str) -> bool:
    if row.get("status") != "ok":
        return False
    if success_key in row:
        return bool(row[success_key])
    return True


def _check_ranges(ranges: Ranges, run_fn: RunFn) -> None:
    """Unknown inputs, then both ends of every range against the run function's bounds, then
    its own check; every error names the ranges file and the field."""
    from usv_salvage.errors import ScenarioError

    accepted = getattr(run_fn, "input_keys", None)
    if accepted is not None:
        unknown = sorted(set(ranges.inputs) - set(accepted))
        if unknown:
            raise ScenarioError(ranges.source, f"inputs.{unknown[0]}",
                                f"not an input of this campaign's run function; known: "
                                f"{list(accepted)}")
    bounds = run_fn.input_bounds() if hasattr(run_fn, "input_bounds") else {}
    for name in ranges.names:
        if name not in bounds:
            continue
        lo_b, hi_b, lo_open, why = bounds[name]
        for end, value in zip(("low", "high"), ranges.inputs[name], strict=True):
            below = value <= lo_b if lo_open else value < lo_b
            if below or value > hi_b:
                interval = f"{'(' if lo_open else '['}{lo_b:.6g}, {hi_b:.6g}]"
                raise ScenarioError(ranges.source, f"inputs.{name}",
                                    f"{list(ranges.inputs[name])}: the {end} end {value!r} is "
                                    f"outside {interval} ({why})")
    if hasattr(run_fn, "check_ranges"):
        run_fn.check_ranges(ranges)


def consolidate(out_dir: str | Path, n_runs: int, wall_s: float = 0.0, success_key: str = "captured",
                executed: list[int] | None = None, resumed: int = 0,
                info: dict[str, Any] | None = None) -> CampaignResult:
    """Parts -> DIR/runs.parquet (runs 0..n_runs-1) and DIR/summary.json."""
    out_dir = Path(out_dir)
    rows = [r for i, r in read_parts(out_dir).items() if i < n_runs]
    table = rows_to_frame(rows)
    missing = n_runs - len(table)
    summary = summarize(table, success_key=success_key)
    summary["wall_s"] = float(wall_s)
    summary["missing_runs"] = int(missing)
    summary["executed_runs"] = len(executed or [])
    summary["resumed_runs"] = int(resumed)
    summary.update(info or {})
    table.to_parquet(out_dir / "runs.parquet", index=False)
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    return CampaignResult(out_dir, table, summary, executed=list(executed or []), resumed=resumed)


# ---------------------------------------------------------------------------------------------
# Replay


def load_definition(out_dir: str | Path) -> tuple[int, Ranges, RunFn]:
    path = Path(out_dir) / "campaign.json"
    if not path.exists():
        raise CampaignError(f"{out_dir}: no campaign.json (not a campaign results folder)")
    data = json.loads(path.read_text())
    ranges = Ranges.from_dict(data["ranges"], source=str(path))
    return int(data["seed"]), ranges, rebuild_run_fn(data["run_fn"])


def replay(source: str | Path | int, run_index: int, ranges: Ranges | str | Path | None = None,
           run_fn: RunFn | None = None, boat: str | None = None) -> dict[str, Any]:
    """Re-run one run alone, in this process, and return its row.

    source: a campaign results folder (its seed, ranges and run function are used; the returned
    row carries `matches_stored` when that run is on disk), or a campaign seed (then `ranges`
    and `run_fn` as for run_campaign).
    """
    from usv_salvage.campaign.runners import default_run_fn

    stored = None
    if isinstance(source, int | np.integer) and not isinstance(source, bool):
        seed = int(source)
        if not isinstance(ranges, Ranges):
            ranges = load_ranges(ranges)
        if run_fn is None:
            run_fn = default_run_fn(ranges, boat)
    else:
        seed, stored_ranges, stored_fn = load_definition(source)
        ranges = stored_ranges if ranges is None else ranges
        if not isinstance(ranges, Ranges):
            ranges = load_ranges(ranges)
        run_fn = stored_fn if run_fn is None else run_fn
        stored = read_parts(source).get(int(run_index))
    row = execute_run(seed, int(run_index), ranges, run_fn)
    if stored is not None:
        row["matches_stored"] = rows_equal(row, stored)
    return row


def rows_equal(a: dict[str, Any], b: dict[str, Any], ignore: tuple[str, ...] = ("wall_s",)) -> bool:
    """Same keys and values (NaN equals NaN), apart from timing."""
    keys_a = {k for k in a if k not in ignore and k != "matches_stored"}
    keys_b = {k for k in b if k not in ignore and k != "matches_stored"}
    if keys_a != keys_b:
        return False
    for k in keys_a:
        va, vb = a[k], b[k]
        if isinstance(va, float) and isinstance(vb, float) and math.isnan(va) and math.isnan(vb):
            continue
        if va != vb:
            return False
    return True
