"""Path scenarios (kind "path"), the compare CLI, the figures, and the fair-tuning procedure."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from usv_salvage.cli import main
from usv_salvage.errors import ScenarioError
from usv_salvage.guidance import LAW_NAMES, fairness, make_guidance
from usv_salvage.guidance.defaults import read_defaults_file
from usv_salvage.params import PAPER_SIM, TABLE1_GAINS
from usv_salvage.paths import PAPER_WAYPOINTS, CubicPath, DubinsPath
from usv_salvage.scenarios import load_scenario, run_scenario
from usv_salvage.scenarios.kinds.path import read_path

SHORT = """
name = "short-arc"
kind = "path"
duration_s = 40.0
[initial_state]
x_m = 0.0
y_m = 5.0
[path]
type = "straight_arc"
start_xy = [0.0, 0.0]
heading_rad = 0.0
straight_length_m = 60.0
arc_radius_m = 400.0
arc_angle_rad = 0.5
[guidance]
law = "los"
[guidance.plos]
horizon_steps = 20
[follow]
speed_mps = 5.0
"""


def write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_builtin_path_scenarios_have_the_documented_set_up():
    interp = load_scenario("path-interpolated")
    path = read_path(interp)
    assert isinstance(path, CubicPath) and path.method == "polynomial"
    for x, y in PAPER_WAYPOINTS:  # the single cubic y(x) goes through all four waypoints
        p = path.project(x, y)
        assert abs(p.cross_track_m) < 1e-6
    s0 = interp.initial_state
    assert (s0.x_m, s0.y_m, s0.psi_rad, s0.u_mps) == (0.0, 100.0, pytest.approx(-math.pi / 4), 0.0)
    dub = load_scenario("path-dubins")
    path = read_path(dub)
    assert isinstance(path, DubinsPath) and path.table.shape[0] == 2  # a straight and an arc
    assert path.segment_lengths_m[0] == pytest.approx(0.0, abs=1e-9)
    assert path.segment_lengths_m[1] == pytest.approx(300.0)
    assert path.segment_lengths_m[2] == pytest.approx(500.0 * math.pi / 2)
    assert path.start_pose == pytest.approx((-100.0, 300.0, 0.0))
    s0 = dub.initial_state
    assert (s0.x_m, s0.y_m, s0.psi_rad, s0.u_mps) == (-100.0, 300.0, 0.0, 0.0)
    for sc in (interp, dub):
        assert sc.sections["follow"]["speed_mps"] == 5.0 and sc.sections["guidance"]["law"] == "plos"


def test_short_path_run_summary_and_figure(tmp_path):
    run = run_scenario(load_scenario(write(tmp_path, SHORT)))
    s = run.summary
    for key in ("cte_mean_m", "cte_std_m", "cte_rmse_m", "cte_max_m", "guidance", "reached_end",
                "time_to_end_s", "stats_window_s", "path_length_m"):
        assert key in s
    assert s["guidance"] == "los" and s["kind"] == "path"
    assert s["cte_rmse_m"] ** 2 == pytest.approx(s["cte_mean_m"] ** 2 + s["cte_std_m"] ** 2, rel=1e-9)
    assert s["cte_max_m"] >= 5.0 - 1e-9  # starts 5 m left of the path
    fig = run.result.plot(tmp_path / "f.png")
    assert fig is not None and (tmp_path / "f.png").stat().st_size > 0


def test_guidance_law_from_the_scenario_and_overrides(tmp_path):
    sc = load_scenario(write(tmp_path, SHORT.replace('law = "los"', 'law = "plos"')))
    run = run_scenario(sc)
    assert run.summary["guidance"] == "plos"
    assert run.result.diagnostics["cost_evaluations"].max() >= 1  # the arc is curved
    assert np.abs(run.result.diagnostics["beta_rad"]).max() <= math.radians(15.0) + 1e-12


@pytest.mark.parametrize(("edit", "field", "problem"), [
    (('law = "los"', 'law = "lso"'), "guidance.law", "one of"),
    (('horizon_steps = 20', 'horizon_step = 20'), "guidance.plos.horizon_step", "one of"),
    (('horizon_steps = 20', 'horizon_steps = -3'), "guidance.plos.horizon_steps", ">= 1"),
    (('speed_mps = 5.0', 'speed_mps = -1.0'), "follow.speed_mps", "> 0"),
    (('arc_radius_m = 400.0', 'arc_radius_m = -4.0'), "path", "arc_radius_m"),
    (('type = "straight_arc"', 'type = "spiral"'), "path", "type"),
])
def test_bad_path_scenario_names_the_field(tmp_path, edit, field, problem):
    p = write(tmp_path, SHORT.replace(*edit))
    with pytest.raises(ScenarioError) as info:
        load_scenario(p)
    msg = str(info.value)
    assert f"'{field}'" in msg and problem in msg


def test_cli_run_with_guidance_override(tmp_path, capsys):
    assert main(["run", "path-dubins", "--guidance", "ilos", "--json", "--no-plot",
                 "--out", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["guidance"] == "ilos" and out["reached_end"] is True
    assert main(["run", "path-dubins", "--guidance", "nope", "--out", str(tmp_path)]) == 2
    assert "--guidance" in capsys.readouterr().err   # the option is blamed, not the file


def test_compare_cli_end_to_end(tmp_path, capsys):
    scen = write(tmp_path, SHORT)
    out = tmp_path / "cmp"
    assert main(["compare", str(scen), "--out", str(out), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["scenario"] == "short-arc" and list(res["laws"]) == list(LAW_NAMES)
    for stats in res["laws"].values():
        assert {"cte_mean_m", "cte_std_m", "cte_rmse_m", "cte_max_m"} <= set(stats)
    assert (out / "comparison.png").stat().st_size > 0 and (out / "plos.csv").exists()
    # Text table with the paper's values beside ours, on a shortened built-in scenario.
    assert main(["compare", "path-dubins", "--laws", "los,plos", "--duration", "15", "--no-plot",
                 "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "Table 4" in text and "1.504" in text and "PLOS reduction" in text
    assert main(["compare", str(scen), "--laws", "los,xlos", "--out", str(out)]) == 2
    assert "xlos" in capsys.readouterr().err


def test_fairness_procedure_smoke(tmp_path):
    cases = fairness.training_set(4, 123)
    again = fairness.training_set(4, 123)
    assert [c.path.to_spec() for c in cases] == [c.path.to_spec() for c in again]  # seeded
    paper = [read_path(load_scenario(n)).to_spec() for n in ("path-interpolated", "path-dubins")]
    for c in cases:  # the training paths are not the reported ones
        assert c.path.to_spec() not in paper
    short = [dataclasses.replace(c, duration_s=30.0) for c in cases[:2]]
    res = {law: fairness.tune_law(law, 3, short, 1, "paper", None, lambda *_: None)
           for law in ("los", "ilos")}
    assert res["los"].evaluations == 1 and res["ilos"].evaluations == 3
    assert res["ilos"].objective_m <= fairness.objective("ilos", res["ilos"].values, short)[0] + 1e-12
    out = tmp_path / "d.toml"
    fairness.write_defaults(out, res, {"command": "test", "seed": 1})
    data = read_defaults_file(out)
    g = make_guidance("ilos", PAPER_SIM, TABLE1_GAINS, defaults=data)
    assert g.params.sigma_mps == pytest.approx(res["ilos"].values["sigma_mps"], rel=1e-5)
    assert g.params.lookahead_m == 13.0
    # A later run for one law keeps the others (runs for different laws can share the file).
    fairness.write_defaults(out, {"los": res["los"]}, {"command": "again", "seed": 2}, keep=data)
    merged = read_defaults_file(out)
    assert merged["ilos"] == data["ilos"] and merged["objective"]["ilos"] == data["objective"]["ilos"]
    assert merged["procedure"]["runs"] == {"los": "again", "ilos": "test"}


def test_training_paths_are_not_the_held_out_ones():
    from usv_salvage.guidance.heldout import heldout_paths

    train = {c.path.to_spec().__repr__() for c in fairness.training_set()}
    held = {p.to_spec().__repr__() for _f, _n, p, _s, _c in heldout_paths()}
    assert not train & held and len(held) == 12
