"""Scenario files: the built-ins load, and a bad file fails with the file, the field and the problem."""

from __future__ import annotations

import pytest

from usv_salvage.errors import ScenarioError
from usv_salvage.params import TABLE1_GAINS
from usv_salvage.scenarios import builtin_names, load_gains_file, load_scenario, run_scenario

GOOD = """
name = "t"
kind = "controller"
duration_s = 5.0
[vessel]
preset = "paper-sim"
[command]
speed = { type = "constant", value = 1.0 }
heading = { type = "sine", amplitude = 1.0, omega_radps = 0.01 }
"""


def write(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("name", builtin_names())
def test_every_builtin_scenario_loads(name):
    sc = load_scenario(name)
    assert sc.name == name and sc.duration_s > 0


def test_good_file_runs(tmp_path):
    run = run_scenario(load_scenario(write(tmp_path, GOOD)))
    assert len(run.result) == 50 and run.summary["kind"] == "controller"


@pytest.mark.parametrize(
    ("edit", "field", "problem"),
    [
        (('duration_s = 5.0', 'duration_s = -5.0'), "duration_s", "> 0"),
        (('duration_s = 5.0', 'duration_s = "long"'), "duration_s", "number"),
        (('preset = "paper-sim"', 'preset = "paper-sim"\nm_u_kg = -3.0'), "vessel.m_u_kg", "[0.1, "),
        (('preset = "paper-sim"', 'preset = "nope"'), "vessel.preset", "paper-sim"),
        (('kind = "controller"', 'kind = "bogus"'), "kind", "one of"),
        (('value = 1.0', 'value = 1.0, ampltude = 2'), "command.speed.ampltude", "unknown field"),
        (('name = "t"', 'name = "t"\ndurration_s = 3'), "durration_s", "unknown field"),
        (('[vessel]', '[current]\nspeed_mps = -1\n[vessel]'), "current.speed_mps", ">= 0"),
    ],
)
def test_bad_scenario_names_file_field_problem(tmp_path, edit, field, problem):
    path = write(tmp_path, GOOD.replace(*edit))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert str(path) in msg and f"'{field}'" in msg and problem in msg


def test_invalid_toml_and_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(write(tmp_path, "name = = 3"))
    with pytest.raises(ScenarioError, match="file not found"):
        load_scenario(tmp_path / "absent.toml")
    with pytest.raises(ScenarioError, match="no such built-in"):
        load_scenario("no-such-scenario")


def test_gains_file_round_trip(tmp_path):
    gains = write(tmp_path, "[gains]\nk_vp = 1.0\nk_vi = 0.1\nk_vd = 0.0\nk_hp = 2.0\nk_hi = 0.0\n"
                  "k_hd = 0.5\n", "g.toml")
    assert load_gains_file(gains).k_hp == 2.0
    sc = load_scenario(write(tmp_path, GOOD + '[controller]\ngains_file = "g.toml"\n'))
    assert sc.gains.k_hd == 0.5 and sc.gains != TABLE1_GAINS
    bad = write(tmp_path, "[gains]\nk_vp = 1.0\n", "bad.toml")
    with pytest.raises(ScenarioError, match="gains.k_vi"):
        load_gains_file(bad)


@pytest.mark.parametrize("name", builtin_names())
def test_every_builtin_run_respects_actuator_limits(name):
    """Whatever runs in the loop, the logged propeller speeds never exceed saturation or the rate
    limit (eqs. 30-31), and every logged state is finite."""
    import numpy as np

    sc = load_scenario(name)
    r = run_scenario(sc).result
    v = sc.vessel
    assert np.all(np.isfinite(r.states))
    assert np.max(np.abs(r.n_act_rps)) <= v.n_max_rps + 1e-12
    assert np.max(np.abs(r.n_cmd_rps)) <= v.n_max_rps + 1e-12
    rate = np.abs(np.diff(np.vstack([[0.0, 0.0], r.n_act_rps]), axis=0)) / sc.dt_control_s
    assert np.max(rate) <= v.ndot_max_rps2 + 1e-9
