"""The plant interface: the package's VesselPlant behaves exactly as the loop did before it,
and any object with reset/step (a user's simulator) runs through simulate, tune, scenarios and
mission campaigns."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plants import make_plant
from usv_salvage.errors import ParameterError
from usv_salvage.model import DEFAULT_PLANT_SUBSTEP_S, actuate_propeller, advance_state
from usv_salvage.params import TABLE1_GAINS
from usv_salvage.scenarios import load_scenario, run_scenario
from usv_salvage.sim import Environment, Plant, VesselPlant, check_plant, load_plant, simulate
from usv_salvage.tuning import evaluate_gains, load_tuning_config, simulate_manoeuvre
from usv_salvage.types import ControlOutput, PropellerCommand, VesselState
from usv_salvage.vessels import PAPER_SIM, SMALL_BOAT


class Zigzag:
    """A control system with varying, saturating commands (no controller state)."""

    def reset(self) -> None:
        pass

    def step(self, obs, dt_s):
        k = int(round(obs.t_s / dt_s))
        left = 20.0 * math.sin(0.05 * k)
        right = 20.0 * math.cos(0.031 * k)
        return ControlOutput(PropellerCommand(left, right), 0.0, 0.0, "test")


def _old_loop(vessel, duration_s, dt_s, env, initial):
    """The simulator's plant step as it was before the Plant interface (kernels called directly)."""
    p = vessel.as_array()
    n_sub = max(1, int(math.ceil(dt_s / DEFAULT_PLANT_SUBSTEP_S - 1e-9)))
    x = initial.as_array()
    n_l = n_r = 0.0
    states, applied = [], []
    sys = Zigzag()
    for k in range(int(round(duration_s / dt_s))):
        states.append(x.copy())
        out = sys.step(type("O", (), {"t_s": k * dt_s})(), dt_s)
        n_l = actuate_propeller(out.propellers.n_left_rps, n_l, p, dt_s)
        n_r = actuate_propeller(out.propellers.n_right_rps, n_r, p, dt_s)
        applied.append((n_l, n_r))
        advance_state(x, n_l, n_r, p, env.current_x_mps, env.current_y_mps, dt_s, n_sub, x)
    return np.array(states), np.array(applied)


@pytest.mark.parametrize("vessel", [PAPER_SIM, SMALL_BOAT], ids=lambda v: v.name)
def test_vessel_plant_is_bit_identical_to_the_direct_kernel_loop(vessel):
    env = Environment(0.2, -0.1)
    initial = VesselState(psi_rad=0.3, u_mps=0.5)
    res = simulate(Zigzag(), VesselPlant(vessel), initial, 60.0, 0.1, environment=env)
    states, applied = _old_loop(vessel, 60.0, 0.1, env, initial)
    assert np.array_equal(res.states, states)
    assert np.array_equal(res.n_act_rps, applied)


def test_one_plant_object_serves_runs_one_after_another():
    plant = VesselPlant(SMALL_BOAT)
    a = simulate(Zigzag(), plant, VesselState(), 20.0)
    b = simulate(Zigzag(), plant, VesselState(), 20.0)
    assert np.array_equal(a.states, b.states)


def test_check_plant_names_the_missing_method():
    with pytest.raises(ParameterError, match="missing: step"):
        check_plant(type("P", (), {"reset": lambda self, s, n: None})())
    assert isinstance(VesselPlant(PAPER_SIM), Plant)


def test_load_plant_builds_from_module_callable_and_names_bad_specs():
    plant = load_plant("plants:make_plant", ["cat-2m"])
    assert plant.spec.name == "cat-2m"
    for bad in ("no-colon", "plants:nope", "nope_module:f"):
        with pytest.raises(ParameterError, match="plant"):
            load_plant(bad)


def test_a_non_finite_plant_state_stops_the_run_with_an_error():
    class Broken:
        def reset(self, state, propellers_rps):
            pass

        def step(self, t_s, n_l, n_r, dt_s, environment):
            return np.full(6, np.nan), n_l, n_r

    with pytest.raises(FloatingPointError, match="non-finite"):
        simulate(Zigzag(), Broken(), VesselState(), 1.0)


def test_tuning_objective_runs_on_an_independent_plant():
    """The manoeuvre is driven through the plant given, not the config's vessel model."""
    config = load_tuning_config()
    on_model = simulate_manoeuvre(config.vessel, config.manoeuvre, TABLE1_GAINS)
    other = config.for_vessel(config.vessel, make_plant("cat-2m"))
    on_plant = simulate_manoeuvre(other.vessel, other.manoeuvre, TABLE1_GAINS, other.plant)
    assert not np.allclose(on_model.states, on_plant.states)
    j = evaluate_gains(other, TABLE1_GAINS).j_c
    assert math.isfinite(j) and j > 0.0


def test_scenario_runs_on_a_plant_given():
    sc = load_scenario("controller-1ms")
    own = run_scenario(sc)
    same = run_scenario(sc, plant=VesselPlant(sc.vessel, sc.plant_substep_s))
    other = run_scenario(sc, plant=make_plant("mono-5m"))
    assert np.array_equal(own.result.states, same.result.states)
    assert not np.allclose(own.result.states, other.result.states)


def test_mission_run_on_an_independent_plant_with_a_boat():
    from usv_salvage.campaign.runners import MissionRun

    run = MissionRun("mission", 30.0, True, boat="small-boat", plant="plants:make_plant",
                     plant_args=["cat-2m"])
    cfg = run.config()
    assert cfg["boat"] == "small-boat" and cfg["plant"] == "plants:make_plant"
    rebuilt = MissionRun(**cfg)
    sample = {"target_distance_m": 20.0, "target_bearing_rad": 0.5, "current_speed_mps": 0.1}
    a = rebuilt(sample, 3)
    b = run(sample, 3)
    assert a == b and set(run.outcome_keys) <= set(a)
    assert run.variant(sample).vessel == SMALL_BOAT
