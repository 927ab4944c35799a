"""`usv-salvage bench`: speed and memory figures measured on this machine.

Cold start (`cold_start_latency`), for each salvage controller: a fresh Python process with an
empty NUMBA_CACHE_DIR builds the scenario's controller ("rescue": the predictive default,
`cold_*`; "mission": the paper's STT, `paper_cold_*`; construction compiles every kernel
`update` can reach, see salvage/warmup.py) and flies the 4,000-cycle mission through `update`,
timing every call; then,
in the same process and as the reference measured beside it, a second controller flies the same
mission warm; then a fixed pure-Python loop is timed as often, the machine's own jitter (on a
loaded machine its p99 is far above its median, and so is every latency beside it). Reported:
start-up and construction seconds, max / p99 / median `update` latency cold and warm, the
loop's median / p99 / max. The garbage collector stays on (a boat's loop has it too).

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
    from usv_salvage.salvage import PaperSalvageController as SalvageController
    from usv_salvage.salvage import SalvageParams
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


def _fly_mission(scenario: Any) -> np.ndarray:
    """The scenario's controller through its whole run via `update` (the real-boat API) against
    the scenario's plant; wall time of each update call in ns."""
    from usv_salvage.model import actuate_propeller
    from usv_salvage.scenarios.base import KIND_HANDLERS
    from usv_salvage.scenarios.kinds.target import build_controller
    from usv_salvage.types import VesselState

    ctrl = build_controller(scenario)
    env = KIND_HANDLERS[scenario.kind].environment(scenario)
    rng = np.random.default_rng(0)
    p, dt = scenario.vessel.as_array(), scenario.dt_control_s
    x = scenario.initial_state.as_array()
    n_l = n_r = 0.0
    n = int(round(scenario.duration_s / dt))
    times = np.empty(n, dtype=np.int64)
    for k in range(n):
        t = k * dt
        seen = env.observe_target(t, x[0], x[1], rng)
        b, r = seen if seen is not None else (None, None)
        nav = VesselState.from_array(x)
        t0 = time.perf_counter_ns()
        out = ctrl.update(t, nav, b, r)
        times[k] = time.perf_counter_ns() - t0
        n_l = actuate_propeller(out.propellers.n_left_rps, n_l, p, dt)
        n_r = actuate_propeller(out.propellers.n_right_rps, n_r, p, dt)
        x = scenario.plant.advance(x, n_l, n_r, dt, env, p)
    return times


def _latency(times_ns: np.ndarray) -> dict[str, float]:
    ms = times_ns.astype(float) / 1e6
    return {"max_ms": float(ms.max()), "p99_ms": float(np.percentile(ms, 99)),
            "median_us": float(np.median(ms) * 1e3), "cycles": int(ms.size)}


def _fixed_work_latency(cycles: int = 4000, iterations: int = 6000) -> dict[str, float]:
    """The machine's own jitter: the same pure-Python loop (about the median `update` cost)
    timed `cycles` times. On an idle machine its p99 is close to its median; when it is not,
    the latency figures beside it say more about the machine's load than about the code."""
    times = np.empty(cycles, dtype=np.int64)
    for k in range(cycles):
        t0 = time.perf_counter_ns()
        acc = 0.0
        for i in range(iterations):
            acc += i * 0.5
        times[k] = time.perf_counter_ns() - t0
    return _latency(times)


def cold_start_child(scenario_name: str = "mission") -> dict[str, Any]:
    """What the fresh process of `cold_start_latency` measures (prints one JSON line)."""
    import json
    import sys

    t0 = time.perf_counter()
    from usv_salvage.scenarios import load_scenario
    from usv_salvage.scenarios.kinds.target import build_controller

    scenario = load_scenario(scenario_name)
    t1 = time.perf_counter()
    build_controller(scenario)               # the construction: compiles everything
    t2 = time.perf_counter()
    cold = _latency(_fly_mission(scenario))  # a new controller (warm-up done) flies it cold
    warm = _latency(_fly_mission(scenario))  # the reference, same process
    out = {"import_and_load_s": t1 - t0, "construction_s": t2 - t1, "cold": cold, "warm": warm,
           "fixed_work": _fixed_work_latency(), "scenario": scenario_name}
    sys.stdout.write(json.dumps(out) + "\n")
    return out


def cold_start_latency(scenario_name: str = "mission") -> dict[str, Any]:
    """Run `cold_start_child` in a fresh interpreter with an empty NUMBA_CACHE_DIR."""
    import json
    import os
    import subprocess
    import sys

    with tempfile.TemporaryDirectory(prefix="usv-salvage-cold-") as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        t0 = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-c", "from usv_salvage.bench import cold_start_child; "
             f"cold_start_child({scenario_name!r})"], env=env, capture_output=True, text=True,
            timeout=1800)
        wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"cold-start measurement failed: {proc.stderr[-2000:]}")
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    res["process_wall_s"] = wall
    return res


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


def run_bench(include_reproduce: bool = True, progress=None, cold_start_only: bool = False
              ) -> dict[str, Any]:
    from usv_salvage.batch.throughput import measure_batch_throughput, measure_sim_throughput

    def say(msg: str) -> None:
        if progress is not None:
            progress(msg)

    out: dict[str, Any] = {}
    for prefix, scenario, who in (("", "rescue", "predictive controller (default)"),
                                  ("paper_", "mission", "paper's STT")):
        say(f"cold start, {who}: fresh process, empty Numba cache, 4,000-cycle {scenario} "
            "mission through update")
        cold = cold_start_latency(scenario)
        figures = dict(
            cold_construction_s=cold["construction_s"],
            cold_startup_s=cold["import_and_load_s"] + cold["construction_s"],
            cold_update_max_ms=cold["cold"]["max_ms"], cold_update_p99_ms=cold["cold"]["p99_ms"],
            cold_update_median_us=cold["cold"]["median_us"], cold_cycles=cold["cold"]["cycles"],
            warm_update_max_ms=cold["warm"]["max_ms"], warm_update_p99_ms=cold["warm"]["p99_ms"],
            warm_update_median_us=cold["warm"]["median_us"],
            fixed_work_median_us=cold["fixed_work"]["median_us"],
            fixed_work_p99_ms=cold["fixed_work"]["p99_ms"], fixed_work_max_ms=cold["fixed_work"]["max_ms"])
        out.update({prefix + k: v for k, v in figures.items()})
    if cold_start_only:
        return out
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
    say("predictive controller cycle (rescue)")
    pred = control_cycle_latency("rescue")
    out.update(predictive_cycle_median_us=pred["median_us"], predictive_cycle_p99_us=pred["p99_us"],
               predictive_cycle_max_us=pred["max_us"])
    say("Monte Carlo missions (compiled mission loop, one core) and the bare plant kernel")
    from usv_salvage.batch.throughput import measure_mission_throughput

    mis = measure_mission_throughput()
    out.update(mission_steps_per_s=mis["mission_steps_per_s"],
               mission_plant_steps_per_s=mis["plant_steps_per_s"],
               mission_cost_plant_periods=mis["mission_cost_plant_periods"],
               mission_est_10000_s=mis["est_10000_missions_s"], mission_workers=mis["workers"])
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

    rows = []
    for prefix, who in (("", "predictive (rescue)"), ("paper_", "paper STT (mission)")):
        def g(key: str, fmt: str = "{:,.1f}", prefix: str = prefix) -> str:
            return f(prefix + key, fmt)

        rows += [
            (f"{who}: start-up, empty Numba cache (imports + construction)", g("cold_startup_s") + " s", ""),
            ("  of which the controller's construction", g("cold_construction_s") + " s", ""),
            (f"{who} update, empty cache: max over 4,000 cycles",
             g("cold_update_max_ms", "{:,.2f}") + " ms", ""),
            (f"{who} update, empty cache: p99", g("cold_update_p99_ms", "{:,.3f}") + " ms", ""),
            (f"{who} update, warm (reference, same run): max",
             g("warm_update_max_ms", "{:,.2f}") + " ms", ""),
            (f"{who} update, warm (reference, same run): p99",
             g("warm_update_p99_ms", "{:,.3f}") + " ms", ""),
            (f"{who} update, median cold / warm", g("cold_update_median_us", "{:,.0f}") + " / "
             + g("warm_update_median_us", "{:,.0f}") + " us", ""),
            ("  machine jitter, same process: fixed Python loop, median",
             g("fixed_work_median_us", "{:,.0f}") + " us", ""),
            ("  machine jitter, same process: fixed Python loop, p99 / max",
             g("fixed_work_p99_ms", "{:,.2f}") + " / " + g("fixed_work_max_ms", "{:,.2f}") + " ms", ""),
        ]
    rows += [
        ("PLOS control cycle, median", f("plos_cycle_median_us") + " us", "8,500 us"),
        ("PLOS control cycle, p99", f("plos_cycle_p99_us") + " us", ""),
        ("plos-adaptive control cycle, median", f("plos_adaptive_cycle_median_us") + " us", ""),
        ("plos-adaptive control cycle, p99", f("plos_adaptive_cycle_p99_us") + " us", ""),
        ("LOS control cycle, median", f("los_cycle_median_us") + " us", ""),
        ("LOS control cycle, p99", f("los_cycle_p99_us") + " us", ""),
        ("STT (mission) control cycle, median", f("stt_cycle_median_us") + " us", ""),
        ("predictive controller (rescue) cycle, median", f("predictive_cycle_median_us") + " us", ""),
        ("predictive controller (rescue) cycle, p99", f("predictive_cycle_p99_us") + " us", ""),
        ("Monte Carlo missions, one core", f("mission_steps_per_s", "{:,.0f}") + " steps/s", ""),
        ("  same run: bare plant kernel", f("mission_plant_steps_per_s", "{:,.0f}") + " steps/s", ""),
        ("  mission step / plant step", f("mission_cost_plant_periods", "{:.1f}") + " x", ""),
        ("  10,000 missions on all cores (est.)", f("mission_est_10000_s", "{:,.0f}") + " s", ""),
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
