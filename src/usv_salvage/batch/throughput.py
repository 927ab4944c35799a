"""Throughput figures of the compiled loops (for `usv-salvage bench`): compilation excluded.

Both functions first run a tiny problem so that compilation (or loading Numba's on-disk cache)
is over, report how long that took as `compile_s`, then time the real problem `repeats` times
and report the best (the least disturbed by other processes on a shared machine) and the median.
"""

from __future__ import annotations

import os
import statistics
import time
from typing import Any

import numpy as np

from usv_salvage.batch.simulate import simulate_batch, simulate_compiled
from usv_salvage.params import GAIN_NAMES, PAPER_SIM, TABLE1_GAINS
from usv_salvage.reference import Signal
from usv_salvage.sim.simulator import DEFAULT_PLANT_SUBSTEP_S


def varied_inputs(n_vessels: int, seed: int = 0) -> dict[str, np.ndarray]:
    """A spread of starts, currents, gains and references, so the batch is not N copies of one."""
    rng = np.random.default_rng(seed)
    x0 = np.zeros((n_vessels, 6))
    x0[:, 0:2] = rng.uniform(-50.0, 50.0, (n_vessels, 2))
    x0[:, 2] = rng.uniform(-np.pi, np.pi, n_vessels)
    x0[:, 3] = rng.uniform(0.0, 1.0, n_vessels)
    speed_mps = rng.uniform(0.0, 0.4, n_vessels)
    direction = rng.uniform(-np.pi, np.pi, n_vessels)
    currents = np.stack([speed_mps * np.cos(direction), speed_mps * np.sin(direction)], axis=1)
    gains = TABLE1_GAINS.as_array()[None, :] * rng.uniform(0.8, 1.2, (n_vessels, len(GAIN_NAMES)))
    heading = [Signal("sine", float(rng.uniform(-1, 1)), float(rng.uniform(0, 1)),
                      float(rng.uniform(0.005, 0.05))) for _ in range(n_vessels)]
    speed = [Signal("step", float(rng.uniform(0.0, 1.0)), step_time_s=float(rng.uniform(0, 30)),
                    step_value=float(rng.uniform(0.5, 3.0))) for _ in range(n_vessels)]
    return {"initial_states": x0, "currents_xy_mps": currents, "gains": gains,
            "heading": heading, "speed": speed}


def measure_batch_throughput(
    n_vessels: int = 1000,
    duration_s: float = 60.0,
    dt_s: float = 0.1,
    substep_s: float = DEFAULT_PLANT_SUBSTEP_S,
    parallel: bool = True,
    record: bool = False,
    repeats: int = 3,
    seed: int = 0,
) -> dict[str, Any]:
    """Vessel-steps per second of `simulate_batch` (one vessel-step = one control period of one
    vessel, i.e. ceil(dt_s / substep_s) RK4 steps of the plant)."""
    inputs = varied_inputs(n_vessels, seed)
    t0 = time.perf_counter()
    small = varied_inputs(2, seed)
    simulate_batch(PAPER_SIM, duration_s=2 * dt_s, dt_s=dt_s, substep_s=substep_s,
                   record=record, parallel=parallel, **small)
    compile_s = time.perf_counter() - t0
    walls = []
    ok = True
    for _ in range(max(1, repeats)):
        res = simulate_batch(PAPER_SIM, duration_s=duration_s, dt_s=dt_s, substep_s=substep_s,
                             record=record, parallel=parallel, **inputs)
        walls.append(res.wall_s)
        ok = ok and bool(res.ok.all())
    steps = n_vessels * res.n_steps
    return {
        "n_vessels": n_vessels,
        "n_steps": res.n_steps,
        "n_substeps": res.n_substeps,
        "dt_s": dt_s,
        "substep_s": substep_s,
        "parallel": parallel,
        "record": record,
        "threads": _threads() if parallel else 1,
        "vessel_steps_per_s": steps / min(walls),
        "vessel_steps_per_s_median": steps / statistics.median(walls),
        "wall_s": min(walls),
        "compile_s": compile_s,
        "all_ok": ok,
    }


def measure_sim_throughput(scenario: str = "controller-1ms", repeats: int = 5) -> dict[str, Any]:
    """Control steps per second of the single-vessel compiled loop (`simulate_compiled`)."""
    from usv_salvage.scenarios import load_scenario

    sc = load_scenario(scenario)
    t0 = time.perf_counter()
    simulate_compiled(_replace_duration(sc, 2 * sc.dt_control_s))
    compile_s = time.perf_counter() - t0
    loop_walls, call_walls = [], []
    for _ in range(max(1, repeats)):
        t = time.perf_counter()
        result = simulate_compiled(sc)
        call_walls.append(time.perf_counter() - t)
        loop_walls.append(result.meta["wall_s"])
    steps = len(result)
    return {
        "scenario": scenario,
        "n_steps": steps,
        "sim_steps_per_s": steps / min(call_walls),  # the whole call: setup, loop, result object
        "sim_steps_per_s_loop": steps / min(loop_walls),
        "wall_s": min(call_walls),
        "compile_s": compile_s,
    }


def _replace_duration(scenario, duration_s: float):
    """The scenario shortened (a compilation run), its metrics window moved inside it."""
    from dataclasses import replace

    return replace(scenario, duration_s=duration_s).with_value("command", "metrics_after_s", 0.0)


def _threads() -> int:
    import numba

    return int(numba.get_num_threads()) if hasattr(numba, "get_num_threads") else os.cpu_count() or 1
