"""Many vessels in one compiled loop, and one vessel's compiled closed loop.

`simulate_batch` runs N independent vessels (each with its own start, current, gains and
heading/speed references) through the controller scenario's loop. Its results equal running the
vessels one by one through `sim.simulate` + `reference.ReferenceTracking` +
`HeadingSpeedController` (tests/test_batch.py: max abs difference <= 1e-9), because the loop calls
the same compiled kernels in the same order; it only skips the per-step Python objects.

`simulate_compiled(scenario)` is the single-vessel form for a controller-kind scenario; it returns
the same `SimResult` that `run_scenario` would.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from usv_salvage.batch.kernels import (
    M_HEADING_ERR_MAX,
    M_HEADING_ERR_SUMSQ,
    M_N_METRIC,
    M_N_SATURATED,
    M_SPEED_ERR_MAX,
    N_METRICS,
    STATUS_OK,
    batch_loop,
    batch_loop_parallel,
)
from usv_salvage.errors import ParameterError
from usv_salvage.params import GAIN_NAMES, TABLE1_GAINS, ControllerGains, VesselParams
from usv_salvage.reference import SIGNAL_WIDTH, Signal
from usv_salvage.sim import SimResult, VesselPlant
from usv_salvage.sim.simulator import DEFAULT_PLANT_SUBSTEP_S

STATUS_NAMES = {0: "ok", 1: "non-finite state", 2: "non-finite command"}


def signal_row(sig: Signal) -> np.ndarray:
    """A reference.Signal packed into the row the compiled loop evaluates."""
    return sig.as_row()


def signal_table(signals: Signal | Sequence[Signal] | np.ndarray, n: int, name: str) -> np.ndarray:
    """(n, SIGNAL_WIDTH) packed signals from one Signal (shared), n Signals, or a packed array."""
    if isinstance(signals, Signal):
        return np.tile(signal_row(signals), (n, 1))
    if isinstance(signals, np.ndarray):
        table = np.asarray(signals, dtype=float)
        if table.shape == (SIGNAL_WIDTH,):
            table = np.tile(table, (n, 1))
        if table.shape != (n, SIGNAL_WIDTH):
            raise ParameterError(name, f"array of shape {table.shape}",
                                 f"shape ({n}, {SIGNAL_WIDTH}) (see batch.signal_row)", "batch")
        if not np.all(np.isfinite(table)) or not np.all(np.isin(table[:, 0], (0.0, 1.0, 2.0))):
            raise ParameterError(name, "packed signal table",
                                 "finite rows with a type code 0, 1 or 2", "batch")
        return np.ascontiguousarray(table)
    signals = list(signals)
    if len(signals) != n or not all(isinstance(s, Signal) for s in signals):
        raise ParameterError(name, f"{len(signals)} items", f"{n} reference.Signal objects", "batch")
    return np.stack([signal_row(s) for s in signals])


def _per_vessel(values: Any, n: int, width: int, name: str) -> np.ndarray:
    a = np.asarray(values, dtype=float)
    if a.shape == (width,):
        a = np.tile(a, (n, 1))
    if a.shape != (n, width):
        raise ParameterError(name, f"array of shape {a.shape}", f"shape ({n}, {width}) or ({width},)",
                             "batch")
    if not np.all(np.isfinite(a)):
        raise ParameterError(name, "an array with non-finite entries", "finite numbers", "batch")
    return np.ascontiguousarray(a)


@dataclass
class BatchResult:
    """Results of N vessels over K control periods (row k: state at t_k, commands of period k).

    Recorded arrays are None when the batch ran with record=False. Rows after a vessel failed
    (non-finite state or command, see `status`) are NaN.
    """

    time_s: np.ndarray                     # (K,)
    final_states: np.ndarray               # (N, 6) state after the last period
    final_n_rps: np.ndarray                # (N, 2) actual propeller speeds of the last period
    heading_error_max_rad: np.ndarray      # (N,) over periods with t >= metrics_after_s
    heading_error_rms_rad: np.ndarray      # (N,)
    speed_error_max_mps: np.ndarray        # (N,)
    saturated_fraction: np.ndarray         # (N,) share of those periods with a saturated command
    status: np.ndarray                     # (N,) int, 0 = ok (see STATUS_NAMES)
    failed_step: np.ndarray                # (N,) int, -1 = none
    wall_s: float
    dt_s: float
    n_substeps: int
    metrics_after_s: float
    states: np.ndarray | None = None       # (N, K, 6)
    n_cmd_rps: np.ndarray | None = None    # (N, K, 2)
    n_act_rps: np.ndarray | None = None    # (N, K, 2)
    psi_d_rad: np.ndarray | None = None    # (N, K)
    u_d_mps: np.ndarray | None = None      # (N, K)
    speed_error_mps: np.ndarray | None = None    # (N, K)
    heading_error_rad: np.ndarray | None = None  # (N, K)
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def n_vessels(self) -> int:
        return int(self.final_states.shape[0])

    @property
    def n_steps(self) -> int:
        return int(self.time_s.shape[0])

    @property
    def ok(self) -> np.ndarray:
        return self.status == STATUS_OK

    @property
    def recorded(self) -> bool:
        return self.states is not None

    @property
    def vessel_steps_per_s(self) -> float:
        return self.n_vessels * self.n_steps / self.wall_s if self.wall_s > 0 else math.inf

    def to_sim_result(self, i: int, meta: dict[str, Any] | None = None) -> SimResult:
        """Vessel i's run as the SimResult that `sim.simulate` gives for the controller scenario."""
        if not self.recorded:
            raise ValueError("this batch ran with record=False: no time series to return")
        if not 0 <= i < self.n_vessels:
            raise IndexError(f"vessel index {i} out of range 0..{self.n_vessels - 1}")
        return SimResult(
            time_s=self.time_s.copy(),
            states=self.states[i].copy(),
            n_cmd_rps=self.n_cmd_rps[i].copy(),
            n_act_rps=self.n_act_rps[i].copy(),
            psi_d_rad=self.psi_d_rad[i].copy(),
            u_d_mps=self.u_d_mps[i].copy(),
            phase=np.full(self.n_steps, "control", dtype=object),
            diagnostics={"heading_error_rad": self.heading_error_rad[i].copy(),
                         "speed_error_mps": self.speed_error_mps[i].copy()},
            meta=dict(meta or {"kind": "controller"}),
        )


def simulate_batch(
    vessel: VesselParams,
    initial_states: np.ndarray,
    heading: Signal | Sequence[Signal] | np.ndarray,
    speed: Signal | Sequence[Signal] | np.ndarray,
    duration_s: float,
    gains: ControllerGains | np.ndarray = TABLE1_GAINS,
    currents_xy_mps: np.ndarray | tuple[float, float] = (0.0, 0.0),
    dt_s: float = 0.1,
    substep_s: float = DEFAULT_PLANT_SUBSTEP_S,
    record: bool = True,
    metrics_after_s: float = 0.0,
    parallel: bool = False,
) -> BatchResult:
    """Simulate N vessels of one design under the heading/speed controller, in compiled code.

    initial_states: (N, 6) in model.STATE_NAMES order; N is taken from it.
    heading, speed: the references per vessel: one reference.Signal for all, N Signals, or a
        packed (N, 6) table (`signal_table`).
    gains: ControllerGains for all, or an (N, 6) / (6,) array in params.GAIN_NAMES order.
    currents_xy_mps: (N, 2) or (2,), global-frame current components (east, north).
    record: keep the time series (N, K, ...); False keeps only final states and summary metrics,
        so memory does not grow with the duration.
    parallel: spread vessels over Numba's threads (prange); default one thread.
    """
    x0 = np.asarray(initial_states, dtype=float)
    if x0.ndim != 2 or x0.shape[1] != 6 or x0.shape[0] < 1:
        raise ParameterError("initial_states", f"array of shape {x0.shape}", "shape (N, 6), N >= 1",
                             "batch")
    n = x0.shape[0]
    x0 = _per_vessel(x0, n, 6, "initial_states")
    if isinstance(gains, ControllerGains):
        gains = gains.as_array()
    g = _per_vessel(gains, n, len(GAIN_NAMES), "gains")
    if np.any(g < 0.0):
        raise ParameterError("gains", "an array with negative entries", "gains >= 0", "batch")
    cur = _per_vessel(currents_xy_mps, n, 2, "currents_xy_mps")
    heads = signal_table(heading, n, "heading")
    speeds = signal_table(speed, n, "speed")
    for name, value in (("duration_s", duration_s), ("dt_s", dt_s)):
        if not (math.isfinite(value) and value > 0.0):
            raise ParameterError(name, value, "a finite number > 0", "batch")
    if not (math.isfinite(metrics_after_s) and metrics_after_s >= 0.0):
        raise ParameterError("metrics_after_s", metrics_after_s, "a finite number >= 0", "batch")
    plant = VesselPlant(vessel, substep_s)  # validates substep_s
    n_sub = plant.substeps(dt_s)
    n_steps = int(round(duration_s / dt_s))
    if n_steps < 1:
        raise ParameterError("duration_s", duration_s, f"at least one control period ({dt_s} s)",
                             "batch")
    time_s = np.arange(n_steps) * dt_s
    # First period whose t_k >= metrics_after_s (the same rule as SimResult.after).
    k_metrics = int(np.searchsorted(time_s, metrics_after_s - 1e-9, side="left"))

    kr = n_steps if record else 0  # without a record the logs are empty (N, 0, ...) arrays
    rec_states = np.empty((n, kr, 6))
    rec_cmd = np.empty((n, kr, 2))
    rec_act = np.empty((n, kr, 2))
    rec_ref = np.empty((n, kr, 2))
    rec_err = np.empty((n, kr, 2))
    final_states = np.empty((n, 6))
    final_n = np.empty((n, 2))
    metrics = np.zeros((n, N_METRICS))
    status = np.zeros(n, dtype=np.int64)
    failed_step = np.full(n, -1, dtype=np.int64)

    loop = batch_loop_parallel if parallel else batch_loop
    t0 = time.perf_counter()
    loop(x0, g, vessel.as_array(), cur, heads, speeds, n_steps, float(dt_s), n_sub, k_metrics,
         bool(record), rec_states, rec_cmd, rec_act, rec_ref, rec_err, final_states, final_n,
         metrics, status, failed_step)
    wall_s = time.perf_counter() - t0

    count = metrics[:, M_N_METRIC]
    with np.errstate(invalid="ignore", divide="ignore"):
        rms = np.where(count > 0, np.sqrt(metrics[:, M_HEADING_ERR_SUMSQ] / np.maximum(count, 1)),
                       0.0)
        sat = np.where(count > 0, metrics[:, M_N_SATURATED] / np.maximum(count, 1), 0.0)
    result = BatchResult(
        time_s=time_s,
        final_states=final_states,
        final_n_rps=final_n,
        heading_error_max_rad=metrics[:, M_HEADING_ERR_MAX].copy(),
        heading_error_rms_rad=rms,
        speed_error_max_mps=metrics[:, M_SPEED_ERR_MAX].copy(),
        saturated_fraction=sat,
        status=status,
        failed_step=failed_step,
        wall_s=wall_s,
        dt_s=float(dt_s),
        n_substeps=n_sub,
        metrics_after_s=float(metrics_after_s),
        meta={"vessel": vessel.name, "parallel": bool(parallel)},
    )
    if record:
        result.states = rec_states
        result.n_cmd_rps = rec_cmd
        result.n_act_rps = rec_act
        result.psi_d_rad = rec_ref[:, :, 0]
        result.u_d_mps = rec_ref[:, :, 1]
        result.speed_error_mps = rec_err[:, :, 0]
        result.heading_error_rad = rec_err[:, :, 1]
    return result


def simulate_compiled(scenario) -> SimResult:
    """A controller-kind scenario run by the compiled loop; equals run_scenario(...).result.

    Raises FloatingPointError where `sim.simulate` would (non-finite state or command).
    """
    from usv_salvage.scenarios.kinds.controller import controller_summary, read_command

    if scenario.kind != "controller":
        raise ParameterError("kind", scenario.kind, "a 'controller' scenario", "simulate_compiled")
    speed, heading, after_s = read_command(scenario)
    env = scenario.environment
    batch = simulate_batch(
        scenario.vessel, scenario.initial_state.as_array()[None, :], heading, speed,
        scenario.duration_s, gains=scenario.gains,
        currents_xy_mps=(env.current_x_mps, env.current_y_mps), dt_s=scenario.dt_control_s,
        substep_s=scenario.plant_substep_s, record=True,
    )
    if batch.status[0] != STATUS_OK:
        k = int(batch.failed_step[0])
        raise FloatingPointError(f"t = {(k + 1) * batch.dt_s:.2f} s: {STATUS_NAMES[int(batch.status[0])]} "
                                 f"in the compiled loop of scenario {scenario.name!r}")
    meta = {"scenario": scenario.name, "kind": scenario.kind, "vessel": scenario.vessel.name,
            "description": scenario.description, "compiled": True, "wall_s": batch.wall_s}
    result = batch.to_sim_result(0, meta=meta)
    summary = {"scenario": scenario.name, "kind": scenario.kind}
    summary.update(controller_summary(result, after_s))
    result.meta["summary"] = summary
    return result
