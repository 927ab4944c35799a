"""Compiled closed loops over many vessels: reference -> controller -> actuators -> plant.

The loop body calls the very kernels the interpreted simulator uses (`controller_step`,
`actuate_propeller`, `advance_components`); nothing of the model or the controller is restated
here. What is new is only the loop and a packed form of the reference signals
(`reference.Signal` as a row of floats) so that a compiled loop can evaluate them.

Per control period k (t_k = k dt) the order is exactly `sim.simulate`'s: log the state, evaluate
the references at t_k, one controller step, saturate and rate-limit the propellers, integrate the
plant over [t_k, t_k + dt] in `n_sub` RK4 sub-steps.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from usv_salvage._jit import njit
from usv_salvage.controller import N_CONTROLLER_STATE, controller_step
from usv_salvage.model import actuate_propeller, advance_components
from usv_salvage.reference import signal_value

# Per-vessel summary metrics (columns of the `metrics` array).
M_HEADING_ERR_MAX, M_HEADING_ERR_SUMSQ, M_SPEED_ERR_MAX, M_N_METRIC, M_N_SATURATED = range(5)
N_METRICS = 5

# Per-vessel status codes.
STATUS_OK = 0
STATUS_NONFINITE_STATE = 1
STATUS_NONFINITE_COMMAND = 2


@njit
def run_vessel(x0, g, p, cur_x, cur_y, heading, speed, n_steps, dt_s, n_sub, k_metrics, record,
               rec_states, rec_cmd, rec_act, rec_ref, rec_err, final_state, final_n, metrics):
    """Closed loop of one vessel for n_steps control periods.

    rec_* are this vessel's log rows (written only when `record`): states (K, 6), commanded and
    actual propeller speeds (K, 2), references (K, 2: psi_d, u_d), errors (K, 2: e_u, e_psi).
    final_state (6) and final_n (2) receive the state and propeller speeds after the last period;
    metrics (N_METRICS) the summary over periods k >= k_metrics. Returns (status, failed_step).
    """
    x = x0[0]
    y = x0[1]
    psi = x0[2]
    u = x0[3]
    v = x0[4]
    r = x0[5]
    cs = np.zeros(N_CONTROLLER_STATE)
    n_l = 0.0
    n_r = 0.0
    e_psi_max = 0.0
    e_psi_sumsq = 0.0
    e_u_max = 0.0
    n_metric = 0
    n_sat = 0
    status = STATUS_OK
    failed_step = -1
    for k in range(n_steps):
        t = k * dt_s
        if record:
            rec_states[k, 0] = x
            rec_states[k, 1] = y
            rec_states[k, 2] = psi
            rec_states[k, 3] = u
            rec_states[k, 4] = v
            rec_states[k, 5] = r
        psi_d = signal_value(heading, t)
        u_d = signal_value(speed, t)
        cmd_l, cmd_r, e_u, e_psi, sat = controller_step(cs, g, p, u_d, psi_d, u, psi, dt_s)
        if not (math.isfinite(cmd_l) and math.isfinite(cmd_r)):
            status = STATUS_NONFINITE_COMMAND
            failed_step = k
            break
        n_l = actuate_propeller(cmd_l, n_l, p, dt_s)
        n_r = actuate_propeller(cmd_r, n_r, p, dt_s)
        if record:
            rec_cmd[k, 0] = cmd_l
            rec_cmd[k, 1] = cmd_r
            rec_act[k, 0] = n_l
            rec_act[k, 1] = n_r
            rec_ref[k, 0] = psi_d
            rec_ref[k, 1] = u_d
            rec_err[k, 0] = e_u
            rec_err[k, 1] = e_psi
        if k >= k_metrics:
            a = abs(e_psi)
            if a > e_psi_max:
                e_psi_max = a
            e_psi_sumsq += e_psi * e_psi
            if abs(e_u) > e_u_max:
                e_u_max = abs(e_u)
            n_metric += 1
            if sat:
                n_sat += 1
        x, y, psi, u, v, r = advance_components(x, y, psi, u, v, r, n_l, n_r, p, cur_x, cur_y,
                                                dt_s, n_sub)
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(psi)
                and math.isfinite(u) and math.isfinite(v) and math.isfinite(r)):
            status = STATUS_NONFINITE_STATE
            failed_step = k
            break
    if status != STATUS_OK and record:
        # Rows after a failure are "not simulated", never stale values.
        for j in range(failed_step + 1, n_steps):
            for c in range(6):
                rec_states[j, c] = np.nan
            for c in range(2):
                rec_cmd[j, c] = np.nan
                rec_act[j, c] = np.nan
                rec_ref[j, c] = np.nan
                rec_err[j, c] = np.nan
    final_state[0] = x
    final_state[1] = y
    final_state[2] = psi
    final_state[3] = u
    final_state[4] = v
    final_state[5] = r
    final_n[0] = n_l
    final_n[1] = n_r
    metrics[M_HEADING_ERR_MAX] = e_psi_max
    metrics[M_HEADING_ERR_SUMSQ] = e_psi_sumsq
    metrics[M_SPEED_ERR_MAX] = e_u_max
    metrics[M_N_METRIC] = n_metric
    metrics[M_N_SATURATED] = n_sat
    return status, failed_step


@njit
def batch_loop(x0s, gains, p, currents, headings, speeds, n_steps, dt_s, n_sub, k_metrics, record,
               rec_states, rec_cmd, rec_act, rec_ref, rec_err, final_states, final_n, metrics,
               status, failed_step):
    """All vessels one after the other (one core; the default, as cheap to compile as any)."""
    for i in range(x0s.shape[0]):
        st, fk = run_vessel(x0s[i], gains[i], p, currents[i, 0], currents[i, 1], headings[i],
                            speeds[i], n_steps, dt_s, n_sub, k_metrics, record, rec_states[i],
                            rec_cmd[i], rec_act[i], rec_ref[i], rec_err[i], final_states[i],
                            final_n[i], metrics[i])
        status[i] = st
        failed_step[i] = fk


@njit(parallel=True)
def batch_loop_parallel(x0s, gains, p, currents, headings, speeds, n_steps, dt_s, n_sub, k_metrics,
                        record, rec_states, rec_cmd, rec_act, rec_ref, rec_err, final_states,
                        final_n, metrics, status, failed_step):
    """batch_loop with the vessels spread over Numba's threads (vessels are independent)."""
    for i in numba.prange(x0s.shape[0]):
        st, fk = run_vessel(x0s[i], gains[i], p, currents[i, 0], currents[i, 1], headings[i],
                            speeds[i], n_steps, dt_s, n_sub, k_metrics, record, rec_states[i],
                            rec_cmd[i], rec_act[i], rec_ref[i], rec_err[i], final_states[i],
                            final_n[i], metrics[i])
        status[i] = st
        failed_step[i] = fk
