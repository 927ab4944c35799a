"""The four salvage scenarios end captured (the must-show), their summaries, files and figures."""

from __future__ import annotations

import math

import numpy as np
import pytest

from usv_salvage.errors import ScenarioError
from usv_salvage.scenarios import load_scenario, run_scenario

SCENARIOS = ("target-stationary", "target-moving", "mission", "experiment")
SUMMARY_KEYS = ("final_distance_m", "min_distance_m", "workspace_radius_m", "captured", "target_on_starboard",
                "time_to_capture_s", "phase_final", "final_heading_rad", "hull_overlap")


@pytest.fixture(scope="module")
def runs():
    # Full-length runs: all four together take ~4 s of simulation (measured; mission 1.4 s).
    return {name: run_scenario(load_scenario(name)) for name in SCENARIOS}


@pytest.mark.parametrize("name", SCENARIOS)
def test_must_show_captured_no_contact(runs, name):
    s = runs[name].summary
    for key in SUMMARY_KEYS:
        assert key in s
    assert s["captured"] is True
    assert s["target_on_starboard"] is True
    assert s["min_distance_m"] > 0.0
    assert s["hull_overlap"] is False
    assert s["final_distance_m"] <= s["workspace_radius_m"]
    assert s["phase_final"] == "holding"
    assert s["time_to_capture_s"] is not None and s["time_to_capture_s"] <= s["duration_s"] - 10.0


def test_stationary_matches_fig16(runs):
    s = runs["target-stationary"].summary
    assert s["final_heading_rad"] == pytest.approx(0.87, abs=0.05)        # paper: converges at 0.87 rad
    res = runs["target-stationary"].result
    stage = res.diagnostics["stage_code"]
    # Three stages in order: ALIGN (u_d = 0), APPROACH (1 m/s), BRAKE (full reverse), then HOLD.
    first = {code: int(np.flatnonzero(stage == code)[0]) for code in (0.0, 1.0, 2.0, 3.0)}
    assert first[0.0] < first[1.0] < first[2.0] < first[3.0]
    assert np.all(res.u_d_mps[: first[1.0]] == 0.0)
    assert np.max(res.u_mps[first[1.0]:first[2.0]]) == pytest.approx(1.0, abs=0.1)
    assert np.all(res.n_cmd_rps[stage == 2.0] == -15.0)
    # Before the approach the propellers turn in opposite directions (turning in place).
    n = res.n_act_rps[10: first[1.0]]
    assert np.all(n[:, 0] * n[:, 1] <= 0.0)
    assert abs(res.u_mps[-1]) < 0.05


def test_moving_matches_fig17(runs):
    s = runs["target-moving"].summary
    assert s["first_distance_peak_s"] is not None and s["first_distance_peak_s"] < 12.0   # paper ~5.5 s
    assert s["final_distance_m"] == pytest.approx(3.9, abs=1.5)                           # paper ~3.9 m
    assert s["final_speed_mps"] == pytest.approx(0.5, abs=0.25)   # moving with the target


def test_mission_phases_and_cross_track(runs):
    s = runs["mission"].summary
    phases = [tr[2] for tr in s["transitions"]]
    assert phases == ["rapid_approach", "braking", "terminal_tracking", "holding"]
    t_brake = s["transitions"][1][0]
    res = runs["mission"].result
    k = int(round(t_brake / 0.1))
    d = math.hypot(res.target_xy_m[k, 0] - res.x_m[k], res.target_xy_m[k, 1] - res.y_m[k])
    # Braking starts inside 10 L, or earlier when the predicted full-reverse stopping distance
    # would leave less than 2 L to the target (salvage/stt.py); here the latter (5 m/s: ~64 m).
    d_stop = res.diagnostics["stopping_distance_m"][k - 1]
    assert d < 60.0 + 1.0 or d - d_stop < 12.0 + 0.5
    assert d - d_stop > 12.0 - 1.0
    # ... so the boat is at rest before it reaches the target: it never passes closer than R_s.
    assert s["min_distance_m"] > 4.0
    assert 0.0 < s["cross_track_max_m"] < 20.0
    assert s["rapid_approach_s"] > 30.0


def test_experiment_matches_section5(runs):
    s = runs["experiment"].summary
    assert s["workspace_radius_m"] == pytest.approx(2.13)
    assert s["final_distance_m"] <= 1.13            # paper: final distance within 1.13 m


def test_plot_every_scenario(runs, tmp_path):
    for name, run in runs.items():
        path = tmp_path / f"{name}.png"
        run.result.plot(path)
        assert path.stat().st_size > 10_000


def test_noisy_sensor_needs_a_seed_and_still_captures():
    sc = load_scenario("target-stationary")
    for key, value in (("bearing_std_rad", 0.01), ("range_std_m", 0.1), ("dropout_probability", 0.1)):
        sc = sc.with_value("sensor", key, value)
    s = run_scenario(sc, rng_seed=3).summary
    assert s["captured"] and not s["hull_overlap"]


GOOD = """
name = "t"
kind = "target"
duration_s = 5.0
[target]
x_m = 30.0
y_m = 0.0
[salvage]
workspace_radius_m = 6.25
"""


@pytest.mark.parametrize(
    ("edit", "field", "problem"),
    [
        (("y_m = 0.0", "y_m = 0.0\nvx_mps = 0.3\ndrift_with_current = true"), "target.vx_mps", "not allowed"),
        (("workspace_radius_m = 6.25", "workspace_radius_m = -1.0"), "salvage.workspace_radius_m", "> 0"),
        (("workspace_radius_m = 6.25", "workspace_radius_m = 6.25\nbogus = 1"), "salvage.bogus", "unknown"),
        (("workspace_radius_m = 6.25", "rapid_approach_enabled = true"), "salvage.rapid_approach_enabled",
         "terminal tracking only"),
        (("y_m = 0.0", "y_m = 0.0\n[sensor]\nrange_std_m = -0.1"), "sensor.range_std_m", ">= 0"),
        (("x_m = 30.0\n", ""), "target.x_m", "missing"),
        (("workspace_radius_m = 6.25", "workspace_radius_m = 6.25\n[guidance]\nlaw = \"nope\""),
         "guidance.law", "one of"),
    ],
)
def test_bad_target_scenario_names_the_field(tmp_path, edit, field, problem):
    path = tmp_path / "s.toml"
    path.write_text(GOOD.replace(*edit))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert f"'{field}'" in str(info.value) and problem in str(info.value)


def test_drift_with_current_takes_the_current(tmp_path):
    path = tmp_path / "d.toml"
    path.write_text(GOOD.replace("y_m = 0.0", "y_m = 0.0\ndrift_with_current = true")
                    + "[current]\nspeed_mps = 0.4\ndirection_rad = 1.5707963267948966\n")
    run = run_scenario(load_scenario(path))
    assert run.result.target_xy_m[-1, 1] == pytest.approx(0.4 * 4.9, abs=1e-9)


def test_leeway_is_through_the_water_and_needs_drift_with_current(tmp_path):
    path = tmp_path / "d.toml"
    current = "[current]\nspeed_mps = 0.4\ndirection_rad = 1.5707963267948966\n"
    path.write_text(GOOD.replace("y_m = 0.0", "y_m = 0.0\ndrift_with_current = true\nleeway_x_mps = 0.1")
                    + current)
    run = run_scenario(load_scenario(path))
    assert run.result.target_xy_m[-1, 0] - run.result.target_xy_m[0, 0] == pytest.approx(0.1 * 4.9, abs=1e-9)
    assert run.result.target_xy_m[-1, 1] == pytest.approx(0.4 * 4.9, abs=1e-9)
    path.write_text(GOOD.replace("y_m = 0.0", "y_m = 0.0\nleeway_x_mps = 0.1") + current)
    with pytest.raises(ScenarioError, match="target.leeway_x_mps.*drift_with_current"):
        load_scenario(path)
    path.write_text(GOOD.replace("y_m = 0.0", "y_m = 0.0\ndrift_with_current = true\nleeway_y_mps = 90.0"))
    with pytest.raises(ScenarioError, match="leeway_y_mps.*top speed"):
        load_scenario(path)


def test_experiment_gains_come_from_the_documented_tuning_study():
    """The `experiment` scenario's gains are the best of the packaged study with the Table 5 boat
    swapped in (seed 0), not hand-picked: re-run the study and compare. To 1e-3, not to the
    last digit: the Gaussian-process fit moves the optimum at the 1e-4 level between library
    releases (a fresh install on 2026-12-23, scikit-learn 1.9.1 / SciPy 1.17.1 / NumPy 2.4.6,
    gave k_vi 1.442740 against the shipped 1.442816); a hand-picked gain is not that close."""
    from usv_salvage.experiments.target import tune_experiment_gains

    best = tune_experiment_gains().best.gains
    shipped = load_scenario("experiment").gains
    for name in ("k_vp", "k_vi", "k_vd", "k_hp", "k_hi", "k_hd"):
        assert math.isclose(getattr(best, name), getattr(shipped, name), rel_tol=1e-3), name


def test_outliers_are_gated_and_the_target_still_captured():
    # 10 % of the detections are something else (random bearing and range): the estimator's gate
    # rejects them (reject_code 5) and the terminal tracking still captures the target.
    sc = load_scenario("target-stationary")
    for key, value in (("bearing_std_rad", 0.01), ("range_std_m", 0.1), ("outlier_probability", 0.1)):
        sc = sc.with_value("sensor", key, value)
    run = run_scenario(sc, rng_seed=3)
    codes = run.result.diagnostics["reject_code"]
    n_steps = codes.size
    assert 0.05 * n_steps < np.count_nonzero(codes == 5) < 0.15 * n_steps
    assert run.summary["captured"] and not run.summary["hull_overlap"]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_experiment_boat_under_perception_noise_never_overlaps_the_dummy(seed):
    # The reproduce report's noise table; a sideways step towards the hull once broke this
    # (salvage/terminal.py, REPOSITION).
    sc = load_scenario("experiment")
    for key, value in (("bearing_std_rad", 0.01), ("range_std_m", 0.1), ("dropout_probability", 0.1)):
        sc = sc.with_value("sensor", key, value)
    s = run_scenario(sc, rng_seed=seed).summary
    assert s["captured"] and not s["hull_overlap"] and s["min_distance_m"] > 0.5


def test_bad_estimator_value_names_the_field(tmp_path):
    from usv_salvage.scenarios.base import builtin_dir

    text = (builtin_dir() / "target-stationary.toml").read_text()
    path = tmp_path / "bad.toml"
    path.write_text(text + "\n[salvage.estimator]\ngate_sigma = -1.0\n")
    with pytest.raises(ScenarioError, match=r"estimator.*gate_sigma.*-1\.0"):
        run_scenario(load_scenario(path))
