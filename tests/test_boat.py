"""Boat configurations: presets, boat.toml round trip, no silent Table 1 gains."""

from __future__ import annotations

import pytest

from usv_salvage.boat import BoatConfig, boat_presets, load_boat, preset_gains
from usv_salvage.errors import ParameterError, ScenarioError
from usv_salvage.params import TABLE1_GAINS
from usv_salvage.salvage import SalvageController
from usv_salvage.scenarios import load_scenario
from usv_salvage.vessels import PAPER_SIM, SMALL_BOAT


def test_presets_load_and_round_trip(tmp_path):
    assert {"paper-sim", "paper-experiment", "paper-sim-yv16", "small-boat"} <= set(boat_presets())
    for name in boat_presets():
        boat = load_boat(name)
        path = boat.write(tmp_path / name)
        again = load_boat(tmp_path / name)
        assert path.name == "boat.toml"
        assert (again.vessel, again.gains, again.salvage, again.name) == \
               (boat.vessel, boat.gains, boat.salvage, boat.name)
    assert load_boat("paper-sim").gains == TABLE1_GAINS


def test_bad_boat_files_name_file_and_field(tmp_path):
    good = (tmp_path / "good")
    load_boat("small-boat").write(good)
    text = (good / "boat.toml").read_text()
    cases = [
        (text.replace("m_v_kg = 162.5", "m_v_kg = -1.0"), "vessel.m_v_kg"),
        (text.replace("[salvage]", "[salvage]\n[wheels]\nn = 4"), "wheels"),
        (text.replace("k_vp =", "k_vq ="), "controller.gains.k_vq"),
        (text.replace("workspace_radius_m", "reach_m"), "workspace_radius_m"),
    ]
    for i, (bad, field) in enumerate(cases):
        d = tmp_path / f"bad{i}"
        d.mkdir()
        (d / "boat.toml").write_text(bad)
        with pytest.raises(ScenarioError) as info:
            load_boat(d)
        assert str(d / "boat.toml") in str(info.value) and field in str(info.value)
    with pytest.raises(ScenarioError, match="no such boat"):
        load_boat(tmp_path / "nowhere")


def test_no_silent_table1_gains():
    assert preset_gains(PAPER_SIM) == TABLE1_GAINS
    assert preset_gains(SMALL_BOAT) == load_boat("small-boat").gains
    with pytest.raises(ParameterError, match="gains"):
        preset_gains(SMALL_BOAT.replace(name="my-boat"))
    with pytest.raises(ParameterError, match="gains"):
        SalvageController(PAPER_SIM.replace(name="heavier", m_u_kg=50.0))
    ctrl = SalvageController.from_boat("paper-experiment")
    assert ctrl.gains == load_boat("paper-experiment").gains
    assert ctrl.params.workspace_radius_m == 2.13


def test_scenario_gains_default_to_the_boat_preset(tmp_path):
    base = load_scenario("experiment")
    assert base.gains == load_boat("paper-experiment").gains
    path = tmp_path / "s.toml"
    path.write_text('name = "s"\nkind = "controller"\nduration_s = 5.0\n'
                    '[vessel]\nmodel = "general"\n' + "\n".join(
                        f"{k} = {v!r}" for k, v in SMALL_BOAT.to_dict().items() if k != "name")
                    + '\n[command.heading]\nvalue = 0.0\n[command.speed]\nvalue = 1.0\n')
    with pytest.raises(ScenarioError, match="controller.gains"):
        load_scenario(path)


def test_boat_config_requires_the_workspace():
    with pytest.raises(ParameterError, match="workspace_radius_m"):
        BoatConfig("b", SMALL_BOAT, TABLE1_GAINS, {})
