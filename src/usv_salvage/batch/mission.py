"""A whole mission in one compiled loop: plant, sensor and the predictive controller's kernel.

`mission_loop` is `sim.simulate` running `PredictiveSalvageController` on a scenario, step for
step, with the very kernels both use, in the same order and with the same random generator:
`environment.observe_kernel` (the sensor), `mission.kernels.mission_step` (the controller, on
the same state arrays the wrapper owns), `model.actuate_propeller` and `model.advance_state`
(the plant, the current of `environment.current_at`), the wrapper's range check included. So
`run_mission_compiled(scenario, seed)` returns the SimResult (and summary) that
`run_scenario(scenario, rng_seed=seed)` returns, bit for bit (tests/test_mission_compiled.py),
only without the per-period Python: it is what campaigns run.

Per period k (t_k = k dt): log the state and the target's true position; observe; the
controller's step; actuators; plant over [t_k, t_k + dt] in n_sub RK4 sub-steps.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from usv_salvage._jit import njit
from usv_salvage.angles import wrap_angle
from usv_salvage.model import actuate_propeller, advance_state, carry_with_water
from usv_salvage.salvage.mission import layout as LY
from usv_salvage.salvage.mission.controller import PHASE_NAMES, PredictiveSalvageController
from usv_salvage.salvage.mission.kernels import mission_step
from usv_salvage.sim import SimResult
from usv_salvage.sim.environment import current_at, observe_kernel, target_position

STATUS_OK = 0
STATUS_NONFINITE = 1


@njit
def mission_loop(cs, q, p_ctrl, p_plant, x0, n_steps, dt, n_sub, cur, tgt, sen, rng,
                 states, target_xy, n_cmd, n_act, outs, reject):
    """Run n_steps control periods from state x0 (propellers at rest); fills the logs.
    Returns (status, periods completed)."""
    x = np.empty(6)
    for i in range(6):
        x[i] = x0[i]
    n_l = 0.0
    n_r = 0.0
    out = np.zeros(LY.N_OUT)
    perfect = sen[7] > 0.5
    for k in range(n_steps):
        t = k * dt
        for i in range(6):
            states[k, i] = x[i]
        xt, yt = target_position(t, tgt[0], tgt[1], tgt[2], tgt[3], tgt[4], tgt[5], tgt[6], tgt[7])
        seen, bearing, rng_m = observe_kernel(rng, xt, yt, x[0], x[1], x[2], sen[0], sen[1],
                                              sen[2], sen[3], sen[4], sen[5], sen[6], perfect)
        target_xy[k, 0] = xt
        target_xy[k, 1] = yt
        # The wrapper's checks (PredictiveSalvageController._observation): a sensor reports
        # finite numbers, so only the range bound can reject.
        wrapper_code = 0
        has = False
        b = 0.0
        rg = 0.0
        if seen:
            if 0.0 <= rng_m <= q[LY.Q_MAX_RANGE]:
                has = True
                b = wrap_angle(bearing)
                rg = rng_m
            else:
                wrapper_code = 4
        mission_step(cs, q, p_ctrl, t, x[0], x[1], x[2], x[3], x[4], x[5], has, b, rg, dt, out)
        for i in range(LY.N_OUT):
            outs[k, i] = out[i]
        reject[k] = wrapper_code if wrapper_code != 0 else out[LY.OUT_REJECT]
        cmd_l = out[LY.OUT_NL]
        cmd_r = out[LY.OUT_NR]
        n_l = actuate_propeller(cmd_l, n_l, p_plant, dt)
        n_r = actuate_propeller(cmd_r, n_r, p_plant, dt)
        n_cmd[k, 0] = cmd_l
        n_cmd[k, 1] = cmd_r
        n_act[k, 0] = n_l
        n_act[k, 1] = n_r
        cx, cy = current_at(t, cur[0], cur[1], cur[2], cur[3], cur[4], cur[5])
        advance_state(x, n_l, n_r, p_plant, cx, cy, dt, n_sub, x)
        nx, ny = current_at(t + dt, cur[0], cur[1], cur[2], cur[3], cur[4], cur[5])
        carry_with_water(x, nx - cx, ny - cy)
        ok = True
        for i in range(6):
            if not math.isfinite(x[i]):
                ok = False
        if not ok:
            return STATUS_NONFINITE, k + 1
    return STATUS_OK, n_steps


def result_from_logs(time_s: np.ndarray, states: np.ndarray, target_xy: np.ndarray, n_cmd: np.ndarray,
                     n_act: np.ndarray, outs: np.ndarray, reject: np.ndarray, meta: dict[str, Any]
                     ) -> SimResult:
    """The SimResult the Python loop builds from the wrapper's ControlOutputs."""
    codes = outs[:, LY.OUT_PHASE].astype(np.int64)
    names = np.array(PHASE_NAMES, dtype=object)
    diag = {name: outs[:, i].copy() for i, name in enumerate(LY.OUT_NAMES[5:], start=5)}
    diag["reject_code"] = reject.astype(float)
    diag["obs_rejected"] = (reject != 0).astype(float)
    return SimResult(time_s=time_s, states=states, n_cmd_rps=n_cmd, n_act_rps=n_act,
                     psi_d_rad=outs[:, LY.OUT_PSI_D].copy(), u_d_mps=outs[:, LY.OUT_U_D].copy(),
                     phase=names[codes], diagnostics=diag, target_xy_m=target_xy, meta=meta)


def run_mission_compiled(scenario: Any, rng_seed: int | None = None) -> Any:
    """`run_scenario(scenario, rng_seed=...)` for a scenario run by the predictive controller,
    through the compiled loop. Returns a `scenarios.ScenarioRun`."""
    from usv_salvage.scenarios.base import KIND_HANDLERS, ScenarioRun

    handler = KIND_HANDLERS[scenario.kind]
    system = handler.build(scenario)
    if not isinstance(system, PredictiveSalvageController):
        raise TypeError(f"scenario {scenario.name!r} is not run by the predictive controller")
    env = handler.environment(scenario)
    rng = np.random.default_rng(scenario.seed if rng_seed is None else rng_seed)
    dt = float(scenario.dt_control_s)
    n_steps = int(round(scenario.duration_s / dt))
    n_sub = scenario.plant.substeps(dt)
    system.reset()
    states = np.empty((n_steps, 6))
    target_xy = np.empty((n_steps, 2))
    n_cmd = np.empty((n_steps, 2))
    n_act = np.empty((n_steps, 2))
    outs = np.empty((n_steps, LY.N_OUT))
    reject = np.empty(n_steps)
    status, done = mission_loop(system.cs, system.q, system.p, scenario.vessel.as_array(),
                                scenario.initial_state.as_array(), n_steps, dt, n_sub,
                                env.packed_current(), env.target.packed(), env.sensor.packed(), rng,
                                states, target_xy, n_cmd, n_act, outs, reject)
    if status != STATUS_OK:
        raise FloatingPointError(f"t = {done * dt:.2f} s: the vessel state became non-finite")
    meta = {"scenario": scenario.name, "kind": scenario.kind, "vessel": scenario.vessel.name,
            "description": scenario.description}
    result = result_from_logs(np.arange(n_steps) * dt, states, target_xy, n_cmd, n_act, outs, reject,
                              meta)
    summary = {"scenario": scenario.name, "kind": scenario.kind}
    summary.update(handler.summarize(scenario, result))
    result.meta["summary"] = summary
    return ScenarioRun(scenario, result, summary)


@njit
def plant_block(x, p, n_sub, n):
    """n control periods of the bare plant kernel (the reference figure of `bench`)."""
    for _ in range(n):
        advance_state(x, 3.0, 3.2, p, 0.1, 0.2, 0.1, n_sub, x)
