"""Bayesian tuning (section 3.3.2): the objective by hand, penalties, bounds, determinism, files, CLI."""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from usv_salvage.cli import main
from usv_salvage.errors import ParameterError, ScenarioError
from usv_salvage.params import GAIN_NAMES, TABLE1_GAINS, ControllerGains
from usv_salvage.scenarios import load_gains_file, load_scenario, run_scenario
from usv_salvage.tuning import (
    GainSpace,
    ObjectiveSettings,
    default_config_path,
    evaluate_gains,
    load_tuning_config,
    objective_from_trace,
    parse_tuning_config,
    tune,
    write_study,
)
from usv_salvage.tuning import objective as objective_module

CAP_S = 40.0


@pytest.fixture(scope="module")
def config():
    return load_tuning_config()


@pytest.fixture(scope="module")
def small_study(config):
    """The start, 5 random points and 3 EI suggestions (tests keep studies short; the 60-evaluation
    figures are measured by `reproduce` and the report)."""
    return tune(config, evaluations=9, seed=0)


def _ramps(speed_final: float = 1.0):
    """Speed ramps 0 -> 1 m/s over 10 s (capped at speed_final), heading 0 -> 0.5 rad over 5 s."""
    t = np.round(np.arange(0.0, CAP_S, 0.1), 10)
    u = np.minimum(t / 10.0, speed_final)
    psi = 0.5 * np.minimum(t / 5.0, 1.0)
    return t, 1.0 - u, 0.5 - psi


def test_objective_of_known_trace_by_hand():
    t, e_u, e_h = _ramps()
    o = objective_from_trace(t, e_u, e_h, 1.0, 0.5, ObjectiveSettings(), CAP_S)
    # Rise 10 % -> 90 %: speed 1 s -> 9 s, heading 0.5 s -> 4.5 s.
    assert o.rise_time_speed_s == pytest.approx(8.0, abs=1e-9)
    assert o.rise_time_heading_s == pytest.approx(4.0, abs=1e-9)
    # 2 % band: speed |e| <= 0.02 at 9.8 s, heading |e| <= 0.01 at 4.9 s -> T_c = 9.8 s.
    assert o.t_reach_s == pytest.approx(9.8, abs=1e-9)
    assert (o.window_start_s, o.window_end_s) == pytest.approx((0.0, 14.8), abs=1e-9)
    # Integrals of the triangles: 1 m/s x 10 s / 2 = 5 m; 0.5 rad x 5 s / 2 = 1.25 rad s.
    assert o.speed_error_integral_m == pytest.approx(5.0, abs=1e-9)
    assert o.heading_error_integral_rad_s == pytest.approx(1.25, abs=1e-9)
    # J_c = 1 x 5 + 2 x 1.25 + 8 + 4.
    assert o.j_c == pytest.approx(19.5, abs=1e-9)
    assert not o.penalised


def test_objective_window_from_reach_is_the_papers_printed_limits():
    t, e_u, e_h = _ramps()
    o = objective_from_trace(t, e_u, e_h, 1.0, 0.5, ObjectiveSettings(integral_from="reach"), CAP_S)
    # [9.8, 14.8]: only the speed triangle's last 0.2 s (0.02 m/s high) is left: 0.002 m.
    assert o.speed_error_integral_m == pytest.approx(0.002, abs=1e-9)
    assert o.heading_error_integral_rad_s == pytest.approx(0.0, abs=1e-12)
    assert o.j_c == pytest.approx(0.002 + 8.0 + 4.0, abs=1e-9)


def test_never_reaching_trace_gets_the_documented_finite_penalty():
    settings = ObjectiveSettings()
    t, e_u, e_h = _ramps(speed_final=0.5)  # speed stalls at half the step
    o = objective_from_trace(t, e_u, e_h, 1.0, 0.5, settings, CAP_S)
    assert o.penalty_reason == "not_reached"
    assert o.rise_time_speed_s == CAP_S  # never reached 90 %: the cap
    # Whole trace: 3.75 m over the first 5 s, then 0.5 m/s for 34.9 s.
    assert o.speed_error_integral_m == pytest.approx(3.75 + 0.5 * 34.9, abs=1e-9)
    expected = o.speed_error_integral_m + 2.0 * 1.25 + CAP_S + 4.0 + settings.penalty
    assert o.j_c == pytest.approx(expected, abs=1e-9) and math.isfinite(o.j_c)


def test_limit_cycle_nan_and_saturation_penalties():
    settings = ObjectiveSettings()
    t, e_u, e_h = _ramps()
    cycling = e_u + np.where(t > 12.0, 0.3 * np.sin(0.3 * t), 0.0)  # passes the band, never stays
    o = objective_from_trace(t, cycling, e_h, 1.0, 0.5, settings, CAP_S)
    assert o.penalty_reason == "not_held"
    assert o.j_c == pytest.approx(
        objective_from_trace(t, e_u, e_h, 1.0, 0.5, settings, CAP_S).j_c + settings.penalty, rel=0.05)

    broken = e_u.copy()
    broken[50:] = np.nan
    o = objective_from_trace(t, broken, e_h, 1.0, 0.5, settings, CAP_S)
    rest = (1.0 * 1.0 + 2.0 * 0.5 + 1.0 + 1.0) * CAP_S
    assert o.penalty_reason == "diverged" and o.j_c == pytest.approx(settings.penalty + rest)

    o = objective_from_trace(t, e_u, e_h, 1.0, 0.5, settings, CAP_S, saturated_throughout=True)
    assert o.penalty_reason == "saturated" and o.j_c == pytest.approx(19.5 + settings.penalty)


def test_diverging_and_never_reaching_runs_do_not_stop_anything(config, monkeypatch):
    lowest = ControllerGains.from_array(config.space.lower)
    o = evaluate_gains(config, lowest)
    assert o.penalty_reason == "not_reached" and math.isfinite(o.j_c) and o.j_c > config.objective.penalty

    def blow_up(*args, **kwargs):
        raise FloatingPointError("t = 3.00 s: the vessel state became non-finite")

    monkeypatch.setattr(objective_module, "simulate_manoeuvre", blow_up)
    o = evaluate_gains(config, TABLE1_GAINS)
    assert o.penalty_reason == "diverged" and math.isfinite(o.j_c)
    # A whole study where every run blows up still finishes, with finite values.
    result = tune(config.with_optimizer(init_points=2), evaluations=5, seed=0)
    assert len(result.evaluations) == 5
    assert all(e.objective.penalty_reason == "diverged" for e in result.evaluations)
    assert math.isfinite(result.j_best)


def test_table1_gains_reach_and_hold_on_the_default_manoeuvre(config):
    o = evaluate_gains(config, TABLE1_GAINS)
    assert not o.penalised
    assert 20.0 < o.t_reach_s < 40.0  # measured 27.8 s: the slow surge loop of Table 1
    start = evaluate_gains(config, config.start)
    assert not start.penalised and start.j_c > 2.0 * o.j_c  # the start is poor but feasible


def test_every_suggested_point_respects_the_bounds(config, small_study):
    lo, hi = np.array(config.space.lower), np.array(config.space.upper)
    assert len(small_study.evaluations) == 9
    assert [e.source for e in small_study.evaluations].count("ei") == 3
    for e in small_study.evaluations:
        g = e.gains.as_array()
        assert np.all(g >= lo) and np.all(g <= hi), (e.index, g)
        assert all(0.0 <= u <= 1.0 for u in e.unit)
    # The unit cube's corners and beyond map onto the bounds exactly.
    np.testing.assert_allclose(config.space.to_gains_array(np.zeros(6)), lo)
    np.testing.assert_allclose(config.space.to_gains_array(np.full(6, 1.5)), hi)
    assert small_study.evaluations[0].gains == config.start


def _config_data() -> dict:
    return tomllib.loads(default_config_path().read_text())


@pytest.mark.parametrize(("bound", "expected"), [
    ([60.0, 50.0], "lower bound < upper bound"),
    ([float("nan"), 50.0], "finite lower bound"),
    ([0.5, float("inf")], "finite upper bound"),
    ([-1.0, 50.0], ">= 0"),
    ([0.0, 50.0], "log scale"),
    ([1.0], "pair"),
])
def test_bad_bound_is_a_parameter_error_naming_the_gain(bound, expected):
    data = _config_data()
    data["bounds"]["k_hp"] = bound
    with pytest.raises(ParameterError) as info:
        parse_tuning_config(data, "my-tuning.toml")
    assert info.value.field == "k_hp"
    assert expected in str(info.value) and "my-tuning.toml" in str(info.value)


def test_bad_bound_in_a_toml_file_and_other_bad_fields(tmp_path):
    text = default_config_path().read_text().replace("k_vd = [0.001, 10.0]", "k_vd = [nan, 10.0]")
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    with pytest.raises(ParameterError, match="k_vd"):
        load_tuning_config(bad)
    data = _config_data()
    del data["bounds"]["k_vi"]
    with pytest.raises(ParameterError, match="k_vi"):
        parse_tuning_config(data, "x")
    data = _config_data()
    data["start"]["k_vp"] = 100.0  # outside [0.5, 50]
    with pytest.raises(ParameterError, match="k_vp"):
        parse_tuning_config(data, "x")
    data = _config_data()
    data["manoeuvre"]["heading_step_rad"] = 0.0
    with pytest.raises(ParameterError, match="heading_step_rad"):
        parse_tuning_config(data, "x")
    data = _config_data()
    data["objective"]["w5"] = 1.0  # a typo is an error, not a silently ignored setting
    with pytest.raises(ScenarioError, match="w5"):
        parse_tuning_config(data, "x")
    with pytest.raises(ParameterError, match="scale"):
        GainSpace.from_mapping({n: [0.1, 1.0] for n in GAIN_NAMES}, scale="cubic")


def test_same_seed_same_study_exactly(config, small_study):
    again = tune(config, evaluations=9, seed=0)
    assert again.j_best == small_study.j_best
    assert [e.gains for e in again.evaluations] == [e.gains for e in small_study.evaluations]
    assert [e.j_c for e in again.evaluations] == [e.j_c for e in small_study.evaluations]
    other = tune(config, evaluations=3, seed=4)
    assert [e.gains for e in other.evaluations[1:]] != [e.gains for e in small_study.evaluations[1:3]]


def test_parallel_batches_do_not_depend_on_the_executor(config):
    with ThreadPoolExecutor(2) as pool:
        threads = tune(config.with_optimizer(init_points=1), evaluations=4, seed=1, workers=2,
                       executor=pool)
    processes = tune(config.with_optimizer(init_points=1), evaluations=4, seed=1, workers=2)
    assert threads.j_best == processes.j_best
    assert [e.gains for e in threads.evaluations] == [e.gains for e in processes.evaluations]
    assert [e.round for e in threads.evaluations] == [0, 0, 1, 1]
    assert [e.source for e in threads.evaluations][-2:] == ["ei", "ei"]  # a constant-liar batch


def test_a_short_study_halves_the_poor_start(small_study):
    # Seed 0: 101.4 -> 19.9 within 9 evaluations (13.6 after 60; see the report).
    assert small_study.j_best <= 0.5 * small_study.j_initial
    assert small_study.j_best < small_study.j_table1
    assert not small_study.best.objective.penalised
    assert small_study.best_so_far()[-1] == small_study.j_best


def test_tuned_gains_file_round_trips_into_a_scenario(tmp_path, small_study):
    paths = write_study(small_study, tmp_path)
    gains = load_gains_file(paths["gains"])
    assert gains == small_study.best.gains  # floats written with repr: exact
    meta = tomllib.loads(paths["gains"].read_text())
    assert meta["j_c"] == small_study.j_best and meta["seed"] == 0
    scenario_file = tmp_path / "tuned-1ms.toml"
    scenario_file.write_text(
        'name = "tuned-1ms"\nkind = "controller"\nduration_s = 60.0\n'
        '[controller]\ngains_file = "gains.toml"\n'
        '[command]\nspeed = { type = "constant", value = 1.0 }\n'
        'heading = { type = "sine", amplitude = 1.0, omega_radps = 0.01 }\nmetrics_after_s = 40.0\n')
    scenario = load_scenario(scenario_file)
    assert scenario.gains == gains
    run = run_scenario(scenario)
    # The same run as controller-1ms (shortened) with the gains handed over in Python.
    direct = run_scenario(dataclasses.replace(load_scenario("controller-1ms"), duration_s=60.0)
                          .with_value("command", "metrics_after_s", 40.0).with_gains(gains))
    np.testing.assert_array_equal(run.result.states, direct.result.states)
    assert math.isfinite(run.summary["heading_error_max_rad"])
    history = paths["history"].read_text().splitlines()
    assert len(history) == 1 + len(small_study.evaluations)
    assert history[0].split(",")[:9] == ["eval", "round", "source", *GAIN_NAMES]


def test_cli_tune_end_to_end(tmp_path, capsys):
    out = tmp_path / "tune"
    assert main(["tune", "--evaluations", "7", "--seed", "2", "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.strip())
    for key in ("j_initial", "j_table1", "j_best", "evaluations", "best_gains", "seed", "wall_s",
                "stopped_reason"):
        assert key in summary
    assert summary["evaluations"] == 7 and summary["seed"] == 2
    assert set(summary["best_gains"]) == set(GAIN_NAMES)
    assert summary["j_best"] <= summary["j_initial"]
    for name in ("gains.toml", "history.csv", "convergence.png", "step_responses.png", "summary.json"):
        assert (out / name).stat().st_size > 0
    # The tuned file works with `run --gains`.
    assert main(["run", "controller-1ms", "--gains", str(out / "gains.toml"), "--out",
                 str(tmp_path / "run"), "--json", "--no-plot"]) == 0
    assert json.loads(capsys.readouterr().out.strip())["heading_error_max_rad"] < 0.15
    # The human-readable table prints Table 1's J_c beside the tuned one.
    assert main(["tune", "--evaluations", "3", "--out", str(out), "--no-plot"]) == 0
    text = capsys.readouterr().out
    assert "Table 1 gains" in text and "tuned gains" in text


def test_cli_bad_tuning_file_exits_2_naming_the_field(tmp_path, capsys):
    text = default_config_path().read_text().replace("k_hi = [0.0001, 0.5]", "k_hi = [0.5, 0.0001]")
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    assert main(["tune", "--scenario", str(bad), "--evaluations", "2", "--out", str(tmp_path)]) == 2
    assert "k_hi" in capsys.readouterr().err
    assert main(["tune", "--evaluations", "0", "--out", str(tmp_path)]) == 2
    assert "evaluations" in capsys.readouterr().err


def test_config_is_a_plain_value(config):
    changed = config.with_optimizer(seed=5)
    assert changed.optimizer.seed == 5 and config.optimizer.seed == 0
    assert dataclasses.replace(config.manoeuvre, speed_step_mps=2.0).speed_step_mps == 2.0


def test_python_defaults_are_the_packaged_file(config):
    plain = type(config)()
    for part in ("vessel", "manoeuvre", "objective", "space", "start", "optimizer"):
        assert getattr(plain, part) == getattr(config, part), part
