"""A compiled path-following closed loop that takes any law's kernel as a first-class function.

It is `sim.simulate` running a `PathFollowingSystem`, step for step, with the very kernels both
use (the law's kernel, ``controller_step``, ``actuate_propeller``, ``advance_components``); only
the loop itself is compiled, so the fair-tuning procedure and benchmarks can run thousands of
periods without Python overhead. tests/test_guidance.py checks it against `simulate`.

Per period k (t_k = k dt): log the state; fill ctx (desired speed, expected propeller speeds,
controller state, assumed current) as the follower does; guidance kernel; controller step;
actuators (saturation, rate limit); plant over [t_k, t_k + dt] in n_sub RK4 sub-steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import types

from usv_salvage import _jit
from usv_salvage.controller import N_CONTROLLER_STATE, controller_step
from usv_salvage.guidance import kernels as K
from usv_salvage.guidance.laws import KernelGuidanceLaw, readonly_table
from usv_salvage.model import actuate_propeller, advance_components
from usv_salvage.params import ControllerGains, VesselParams
from usv_salvage.paths.kernels import path_length
from usv_salvage.sim.simulator import DEFAULT_PLANT_SUBSTEP_S
from usv_salvage.types import VesselState

STATUS_OK = 0
STATUS_NONFINITE = 1

# Columns of the per-period log.
L_X, L_Y, L_PSI, L_U, L_V, L_R, L_PSI_D, L_CTE, L_S, L_BETA, L_CURVED, L_N_LEFT, L_N_RIGHT = range(13)
N_LOG = 13

_vec = types.Array(types.float64, 1, "C")
_mat = types.Array(types.float64, 2, "C")
_table = types.Array(types.float64, 2, "C", readonly=True)
_f8 = types.float64
_i8 = types.int64
_LOOP_SIG = types.Tuple((_i8, _i8))(
    K.GUIDANCE_KERNEL_TYPE, _vec, _vec, _table, _vec, _vec, _vec, _vec, _f8, _f8, _i8, _i8,
    _f8, _f8, _f8, _f8, _mat, types.boolean,
)


@_jit.njit(_LOOP_SIG)
def follow_path_loop(kernel, gstate, gparams, table, ctx, g, p, x0, u_d, dt, n_steps, n_sub,
                     cur_x, cur_y, pred_cur_x, pred_cur_y, log, stop_at_end):
    """Run n_steps periods from state x0 (6), propellers at rest, controller reset.
    Writes `log` rows (n_steps, N_LOG); returns (status, periods completed). With `stop_at_end`
    the run stops after the first period whose closest point is the path end (the statistics
    window of guidance.metrics ends there); the rows after it are NaN."""
    total = path_length(table)
    x = x0[0]
    y = x0[1]
    psi = x0[2]
    u = x0[3]
    v = x0[4]
    r = x0[5]
    cs = np.zeros(N_CONTROLLER_STATE)
    n_l = 0.0
    n_r = 0.0
    for k in range(n_steps):
        ctx[K.CTX_U_D] = u_d
        ctx[K.CTX_N_LEFT] = n_l
        ctx[K.CTX_N_RIGHT] = n_r
        ctx[K.CTX_CUR_X] = pred_cur_x
        ctx[K.CTX_CUR_Y] = pred_cur_y
        for j in range(N_CONTROLLER_STATE):
            ctx[K.CTX_CS0 + j] = cs[j]
        psi_d, ye, s, _gam, _kap, curved, beta = kernel(gstate, gparams, table, ctx, x, y, psi, u, v, r, dt)
        cmd_l, cmd_r, _e_u, _e_psi, _sat = controller_step(cs, g, p, u_d, psi_d, u, psi, dt)
        n_l = actuate_propeller(cmd_l, n_l, p, dt)
        n_r = actuate_propeller(cmd_r, n_r, p, dt)
        log[k, L_X] = x
        log[k, L_Y] = y
        log[k, L_PSI] = psi
        log[k, L_U] = u
        log[k, L_V] = v
        log[k, L_R] = r
        log[k, L_PSI_D] = psi_d
        log[k, L_CTE] = ye
        log[k, L_S] = s
        log[k, L_BETA] = beta
        log[k, L_CURVED] = 1.0 if curved else 0.0
        log[k, L_N_LEFT] = n_l
        log[k, L_N_RIGHT] = n_r
        if stop_at_end and s >= total - 1e-9 * max(1.0, total):
            for kk in range(k + 1, n_steps):
                for c in range(N_LOG):
                    log[kk, c] = np.nan
            return STATUS_OK, k + 1
        x, y, psi, u, v, r = advance_components(x, y, psi, u, v, r, n_l, n_r, p, cur_x, cur_y, dt, n_sub)
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(psi) and math.isfinite(u)
                and math.isfinite(v) and math.isfinite(r) and math.isfinite(psi_d)):
            for kk in range(k + 1, n_steps):
                for c in range(N_LOG):
                    log[kk, c] = np.nan
            return STATUS_NONFINITE, k + 1
    return STATUS_OK, n_steps


@dataclass(frozen=True)
class ClosedLoopRun:
    """Log of one compiled run (row k: state at t_k and what guidance did at t_k)."""

    time_s: np.ndarray
    log: np.ndarray
    status: int
    path_length_m: float

    @property
    def ok(self) -> bool:
        return self.status == STATUS_OK

    @property
    def cross_track_m(self) -> np.ndarray:
        return self.log[:, L_CTE]

    @property
    def s_m(self) -> np.ndarray:
        return self.log[:, L_S]


def run_closed_loop(law: KernelGuidanceLaw, path, vessel: VesselParams, gains: ControllerGains,
                    initial: VesselState, duration_s: float, speed_mps: float, dt_s: float = 0.1,
                    plant_substep_s: float = DEFAULT_PLANT_SUBSTEP_S,
                    current_xy_mps: tuple[float, float] = (0.0, 0.0),
                    current_estimate_mps: tuple[float, float] = (0.0, 0.0),
                    stop_at_end: bool = False) -> ClosedLoopRun:
    """Compiled equivalent of simulate(PathFollowingSystem(path, law, controller, speed), ...).
    The law is reset first; afterwards it holds the final state. `stop_at_end`: see
    follow_path_loop (the statistics are the same, the time after the end is not simulated)."""
    law.reset()
    n_steps = int(round(duration_s / dt_s))
    n_sub = max(1, int(math.ceil(dt_s / plant_substep_s - 1e-9)))
    log = np.empty((n_steps, N_LOG))
    kernel, gstate, gparams, ctx = law.kernel_args()
    status, _done = follow_path_loop(
        kernel, gstate, gparams, readonly_table(path.table), ctx, gains.as_array(), vessel.as_array(),
        initial.as_array(), float(speed_mps), float(dt_s), n_steps, n_sub,
        float(current_xy_mps[0]), float(current_xy_mps[1]),
        float(current_estimate_mps[0]), float(current_estimate_mps[1]), log, bool(stop_at_end),
    )
    return ClosedLoopRun(np.arange(n_steps) * dt_s, log, int(status), path.length_m)
