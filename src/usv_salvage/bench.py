"""`usv-salvage bench`: speed and memory figures measured on this machine.

Every latency excludes compilation: each measured run is preceded by a warm-up run (which also
loads or fills Numba's on-disk cache) whose wall time is reported separately as `*_warmup_s`.
Control-cycle latency is the wall time of one call of the closed-loop system's `step` (guidance
+ controller, what a boat's computer would run each period), timed with perf_counter_ns over a
whole scenario run; the plant integration is not part of it.
"""

from __future__ import annotations

import gc
import tempfile
import time
import tracemalloc
from pathlib import Path
from typing import Any

import numpy as np

PAPER_CYCLE_US = 8500.0
PAPER_MEMORY_BYTES = 3.13 * 1024 * 1024


class _TimedSystem:
    """Wraps a control system and records the wall time of every step call."""

    def __init__(self, system: Any) -> None:
        self.system = system
        self.times_ns: list[int] = []

    def reset(self) -> None:
        self.system.reset()

    def step(self, obs: Any, dt_s: float) -> Any:
        t0 = time.perf_counter_ns()
        out = self.system.step(obs, dt_s)
        self.times_ns.append(time.perf_counter_ns() - t0)
        return out


def control_cycle_latency(scenario_name: str, law: str | None = None) -> dict[str, Any]:
    """Median / p99 / max step latency (us) of a scenario's control system over one whole run."""
    from usv_salvage.scenarios import load_scenario
    from usv_salvage.scenarios.base import KIND_HANDLERS
    from usv_salvage.sim import simulate

    scenario = load_scenario(scenario_name)
    if law is not None:
        scenario = scenario.with_value("guidance", "law", law)
    handler = KIND_HANDLERS[scenario.kind]

    def one_run() -> tuple[_TimedSystem, float]:
        timed = _TimedSystem(handler.build(scenario))
        t0 = time.perf_counter()
        simulate(timed, scenario.plant, scenario.initial_state, scenario.duration_s,
                 scenario.dt_control_s, environment=handler.environment(scenario))
        return timed, time.perf_counter() - t0

    _, warm_s = one_run()
    gc.collect()
    gc.disable()  # the collector's pauses are Python's, not the algorithm's
    try:
        timed, run_s = one_run()
    finally:
        gc.enable()
    us = np.asarray(timed.times_ns, dtype=float) / 1e3
    return {
        "median_us": float(np.median(us)),
        "p99_us": float(np.percentile(us, 99)),
        "max_us": float(us.max()),
        "cycles": int(us.size),
        "warmup_s": warm_s,
        "run_s": run_s,
    }


def controller_state_bytes() -> dict[str, Any]:
    """Peak Python-heap bytes allocated to build one STT controller and run it for 100 periods
    (tracemalloc), i.e. the memory the algorithm itself needs on a boat's computer."""
    from usv_salvage.params import PAPER_SIM
    from usv_salvage.salvage import SalvageController, SalvageParams
    from usv_salvage.types import VesselState

    def run() -> None:
        ctl = SalvageController(PAPER_SIM, SalvageParams())
        for k in range(100):
            ctl.update(0.1 * k, VesselState(0.0, 0.0, 0.0, 0.0, 0.0, 0.0), 0.8, 300.0)

    run()  # warm-up: compilation and imports are not the controller's state
    gc.collect()
    tracemalloc.start()
    try:
        run()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return {"controller_state_bytes": int(peak)}


def reproduce_wall(out_dir: Path | None = None) -> dict[str, Any]:
    """Wall time of `reproduce` twice: the first may include compilation, the second does not."""
    from usv_salvage.report import reproduce

    with tempfile.TemporaryDirectory() as tmp:
        base = Path(out_dir) if out_dir is not None else Path(tmp)
        t0 = time.perf_counter()
        reproduce(base / "first")
        first = time.perf_counter() - t0
        t0 = time.perf_counter()
        res = reproduce(base / "second")
        second = time.perf_counter() - t0
    return {"reproduce_wall_s": second, "reproduce_first_wall_s": first,
            "reproduce_failed": res["failed_experiments"]}


def run_bench(include_reproduce: bool = True, progress=None) -> dict[str, Any]:
    from usv_salvage.batch.throughput import measure_batch_throughput, measure_sim_throughput

    def say(msg: str) -> None:
        if progress is not None:
            progress(msg)

    out: dict[str, Any] = {}
    say("PLOS control cycle (path-dubins)")
    plos = control_cycle_latency("path-dubins", "plos")
    out.update(plos_cycle_median_us=plos["median_us"], plos_cycle_p99_us=plos["p99_us"],
               plos_cycle_max_us=plos["max_us"], plos_warmup_s=plos["warmup_s"])
    say("plos-adaptive control cycle (path-dubins)")
    ada = control_cycle_latency("path-dubins", "plos-adaptive")
    out.update(plos_adaptive_cycle_median_us=ada["median_us"], plos_adaptive_cycle_p99_us=ada["p99_us"],
               plos_adaptive_cycle_max_us=ada["max_us"], plos_adaptive_warmup_s=ada["warmup_s"])
    say("LOS control cycle (path-dubins)")
    los = control_cycle_latency("path-dubins", "los")
    out.update(los_cycle_median_us=los["median_us"], los_cycle_p99_us=los["p99_us"],
               los_warmup_s=los["warmup_s"])
    say("STT control cycle (mission)")
    stt = control_cycle_latency("mission")
    out.update(stt_cycle_median_us=stt["median_us"], stt_cycle_p99_us=stt["p99_us"])
    say("closed-loop simulation throughput (one vessel)")
    sim = measure_sim_throughput()
    out.update(sim_steps_per_s=sim["sim_steps_per_s"], sim_compile_s=sim.get("compile_s"))
    say("batch throughput (1,000 vessels)")
    batch = measure_batch_throughput(n_vessels=1000)
    out.update(batch_vessel_steps_per_s=batch["vessel_steps_per_s"],
               batch_threads=batch["threads"], batch_compile_s=batch["compile_s"])
    say("STT controller memory (tracemalloc)")
    out.update(controller_state_bytes())
    if include_reproduce:
        say("reproduce (twice: with and without compilation)")
        out.update(reproduce_wall())
    out["paper_cycle_us"] = PAPER_CYCLE_US
    out["paper_memory_bytes"] = PAPER_MEMORY_BYTES
    return out


def format_table(res: dict[str, Any]) -> str:
    def f(key: str, fmt: str = "{:,.1f}") -> str:
        v = res.get(key)
        return "n/a" if v is None else fmt.format(v)

    rows = [
        ("PLOS control cycle, median", f("plos_cycle_median_us") + " us", "8,500 us"),
        ("PLOS control cycle, p99", f("plos_cycle_p99_us") + " us", ""),
        ("plos-adaptive control cycle, median", f("plos_adaptive_cycle_median_us") + " us", ""),
        ("plos-adaptive control cycle, p99", f("plos_adaptive_cycle_p99_us") + " us", ""),
        ("LOS control cycle, median", f("los_cycle_median_us") + " us", ""),
        ("LOS control cycle, p99", f("los_cycle_p99_us") + " us", ""),
        ("STT (mission) control cycle, median", f("stt_cycle_median_us") + " us", ""),
        ("closed-loop sim, one vessel", f("sim_steps_per_s", "{:,.0f}") + " steps/s", ""),
        ("batch, 1,000 vessels", f("batch_vessel_steps_per_s", "{:,.0f}") + " vessel-steps/s", ""),
        ("reproduce wall time (warm)", f("reproduce_wall_s") + " s", ""),
        ("reproduce wall time (first run)", f("reproduce_first_wall_s") + " s", ""),
        ("STT controller memory (peak)", f("controller_state_bytes", "{:,.0f}") + " bytes",
         "3.13 MB"),
        ("compilation / cache load (PLOS warm-up run)", f("plos_warmup_s", "{:.2f}") + " s", ""),
    ]
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    lines = [f"{'measure':<{w0}}  {'this machine':>{w1}}  paper", "-" * (w0 + w1 + 12)]
    lines += [f"{a:<{w0}}  {b:>{w1}}  {c}" for a, b, c in rows]
    return "\n".join(lines)
