"""Batch simulation: equal to one-by-one `sim.simulate` runs, compiled == interpreted, failures."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from usv_salvage.batch import (
    measure_batch_throughput,
    measure_sim_throughput,
    signal_table,
    simulate_batch,
    simulate_compiled,
)
from usv_salvage.controller import HeadingSpeedController
from usv_salvage.errors import ParameterError
from usv_salvage.params import PAPER_SIM, TABLE1_GAINS, ControllerGains
from usv_salvage.reference import ReferenceTracking, Signal
from usv_salvage.scenarios import load_scenario, run_scenario
from usv_salvage.sim import Environment, VesselPlant, simulate
from usv_salvage.types import VesselState

TOL = 1e-9

INITIAL = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [5.0, -3.0, 2.5, 0.8, 0.05, -0.02],
    [-10.0, 4.0, -1.2, 1.5, 0.0, 0.1],
    [1.0, 1.0, 3.1, 0.0, -0.1, 0.0],
])
CURRENTS = np.array([[0.0, 0.0], [0.2, -0.1], [-0.3, 0.05], [0.0, 0.25]])
GAINS = TABLE1_GAINS.as_array()[None, :] * np.array([[1.0], [0.8], [1.3], [1.1]])
HEADINGS = [Signal("sine", 0.0, 1.0, 0.01), Signal("constant", 1.5),
            Signal("step", -0.5, step_time_s=7.3, step_value=2.0), Signal("sine", 0.3, 0.7, 0.2)]
SPEEDS = [Signal("constant", 1.0), Signal("step", 0.0, step_time_s=4.0, step_value=2.0),
          Signal("sine", 1.0, 0.5, 0.3), Signal("constant", 0.0)]


def one_by_one(i: int, duration_s: float, dt_s: float = 0.1, substep_s: float = 0.02):
    gains = ControllerGains.from_array(GAINS[i])
    system = ReferenceTracking(HeadingSpeedController(PAPER_SIM, gains), HEADINGS[i], SPEEDS[i])
    return simulate(system, VesselPlant(PAPER_SIM, substep_s), VesselState.from_array(INITIAL[i]),
                    duration_s, dt_s, environment=Environment(*CURRENTS[i]))


def max_diff(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a, float) - np.asarray(b, float))))


@pytest.mark.parametrize("parallel", [False, True])
def test_batch_equals_one_by_one_simulate(parallel):
    duration = 25.0
    batch = simulate_batch(PAPER_SIM, INITIAL, HEADINGS, SPEEDS, duration, gains=GAINS,
                           currents_xy_mps=CURRENTS, parallel=parallel)
    assert batch.ok.all()
    assert batch.states.shape == (4, 250, 6)
    for i in range(4):
        ref = one_by_one(i, duration)
        got = batch.to_sim_result(i)
        np.testing.assert_array_equal(got.time_s, ref.time_s)
        assert max_diff(got.states, ref.states) <= TOL
        assert max_diff(got.n_cmd_rps, ref.n_cmd_rps) <= TOL
        assert max_diff(got.n_act_rps, ref.n_act_rps) <= TOL
        assert max_diff(got.psi_d_rad, ref.psi_d_rad) <= TOL
        assert max_diff(got.u_d_mps, ref.u_d_mps) <= TOL
        for key in ("heading_error_rad", "speed_error_mps"):
            assert max_diff(got.diagnostics[key], ref.diagnostics[key]) <= TOL
        # The state after the last period: one more plant step from the last logged row.
        x_end = VesselPlant(PAPER_SIM).advance(ref.states[-1], *ref.n_act_rps[-1], 0.1,
                                               Environment(*CURRENTS[i]))
        assert max_diff(batch.final_states[i], x_end) <= TOL
        assert max_diff(batch.final_n_rps[i], ref.n_act_rps[-1]) <= TOL


def test_record_false_keeps_finals_and_metrics():
    kw = dict(gains=GAINS, currents_xy_mps=CURRENTS, metrics_after_s=5.0)
    full = simulate_batch(PAPER_SIM, INITIAL, HEADINGS, SPEEDS, 15.0, record=True, **kw)
    lean = simulate_batch(PAPER_SIM, INITIAL, HEADINGS, SPEEDS, 15.0, record=False, **kw)
    assert lean.states is None and not lean.recorded
    with pytest.raises(ValueError, match="record=False"):
        lean.to_sim_result(0)
    np.testing.assert_array_equal(lean.final_states, full.final_states)
    np.testing.assert_array_equal(lean.final_n_rps, full.final_n_rps)
    mask = full.time_s >= 5.0 - 1e-9
    e_psi = full.heading_error_rad[:, mask]
    np.testing.assert_allclose(lean.heading_error_max_rad, np.abs(e_psi).max(axis=1), atol=1e-12)
    np.testing.assert_allclose(lean.heading_error_rms_rad, np.sqrt((e_psi**2).mean(axis=1)),
                               atol=1e-12)
    np.testing.assert_allclose(lean.speed_error_max_mps,
                               np.abs(full.speed_error_mps[:, mask]).max(axis=1), atol=1e-12)
    assert np.all((lean.saturated_fraction >= 0) & (lean.saturated_fraction <= 1))


def test_simulate_compiled_equals_run_scenario():
    sc = replace(load_scenario("controller-1ms"), duration_s=40.0)
    sc = replace(sc, current_speed_mps=0.2, current_direction_rad=0.7)
    ref = run_scenario(sc)
    got = simulate_compiled(sc)
    assert max_diff(got.states, ref.result.states) <= TOL
    assert max_diff(got.n_act_rps, ref.result.n_act_rps) <= TOL
    assert list(got.phase) == list(ref.result.phase)
    for key, value in ref.summary.items():
        if isinstance(value, float):
            assert got.meta["summary"][key] == pytest.approx(value, abs=1e-9), key
        else:
            assert got.meta["summary"][key] == value, key


_INTERPRETED_SCRIPT = """
import json, numba
from usv_salvage.batch import kernels, simulate_batch, varied_inputs
from usv_salvage.params import PAPER_SIM
res = simulate_batch(PAPER_SIM, duration_s=3.0, **varied_inputs(3, seed=7))
print(json.dumps({"states": res.states.tolist(), "n_act": res.n_act_rps.tolist(),
                  "final": res.final_states.tolist(), "jit_disabled": bool(numba.config.DISABLE_JIT),
                  "loop_is_python": not hasattr(kernels.batch_loop, "py_func")}))
"""


def test_compiled_and_interpreted_paths_agree():
    from usv_salvage.batch import varied_inputs

    compiled = simulate_batch(PAPER_SIM, duration_s=3.0, **varied_inputs(3, seed=7))
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    out = subprocess.run([sys.executable, "-c", _INTERPRETED_SCRIPT], env=env, capture_output=True,
                         text=True, timeout=120, check=True)
    interp = json.loads(out.stdout.strip().splitlines()[-1])
    assert interp["jit_disabled"] and interp["loop_is_python"]
    assert max_diff(compiled.states, interp["states"]) <= TOL
    assert max_diff(compiled.n_act_rps, interp["n_act"]) <= TOL
    assert max_diff(compiled.final_states, interp["final"]) <= TOL


def test_a_diverging_vessel_is_flagged_not_fatal():
    # A yaw inertia this small makes the plant far too stiff for one RK4 step per 0.1 s.
    stiff = PAPER_SIM.replace(m_r_kgm2=1e-3, name="stiff")
    x0 = np.array([[0, 0, 0, 3.0, 0, 0.5], [0, 0, 0, 3.0, 0, 0.5]], dtype=float)
    res = simulate_batch(stiff, x0, Signal("constant", 1.0), Signal("constant", 3.0), 20.0,
                         substep_s=0.1)
    assert not res.ok.any()
    k = int(res.failed_step[0])
    assert 0 <= k < res.n_steps - 1
    assert np.isnan(res.states[0, k + 1:]).all()
    assert np.isfinite(res.states[0, : k + 1]).all()
    sc = replace(load_scenario("controller-1ms"), vessel=stiff, plant_substep_s=0.1, duration_s=20.0,
                 initial_state=VesselState(u_mps=3.0, r_radps=0.5))
    with pytest.raises(FloatingPointError, match="non-finite"):
        simulate_compiled(sc)


def test_bad_inputs_raise_named_errors():
    with pytest.raises(ParameterError, match="initial_states"):
        simulate_batch(PAPER_SIM, np.zeros((3, 5)), Signal(), Signal(), 1.0)
    with pytest.raises(ParameterError, match="currents_xy_mps"):
        simulate_batch(PAPER_SIM, np.zeros((3, 6)), Signal(), Signal(), 1.0,
                       currents_xy_mps=np.zeros((2, 2)))
    with pytest.raises(ParameterError, match="gains"):
        simulate_batch(PAPER_SIM, np.zeros((2, 6)), Signal(), Signal(), 1.0, gains=-np.ones(6))
    with pytest.raises(ParameterError, match="heading"):
        simulate_batch(PAPER_SIM, np.zeros((2, 6)), [Signal()], Signal(), 1.0)
    with pytest.raises(ParameterError, match="duration_s"):
        simulate_batch(PAPER_SIM, np.zeros((2, 6)), Signal(), Signal(), float("nan"))
    with pytest.raises(ParameterError, match="speed"):
        signal_table(np.full((2, 6), 5.0), 2, "speed")


def test_throughput_functions_report_figures():
    b = measure_batch_throughput(n_vessels=20, duration_s=2.0, repeats=1, parallel=False)
    assert b["vessel_steps_per_s"] > 0 and b["compile_s"] >= 0 and b["all_ok"]
    assert b["n_steps"] == 20 and b["n_substeps"] == 5
    s = measure_sim_throughput(repeats=1)
    assert s["sim_steps_per_s"] > 0 and s["n_steps"] == 6000
