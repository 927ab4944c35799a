"""Monte Carlo campaigns: determinism, failures, resume, replay, pool vs Dask, CLI."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from usv_salvage.campaign import (
    CampaignError,
    ControllerRun,
    MissionRun,
    Ranges,
    load_ranges,
    read_parts,
    replay,
    rows_equal,
    run_campaign,
    run_seed,
    wilson_interval,
)
from usv_salvage.campaign.runners import MISSION_INPUT_KEYS
from usv_salvage.errors import ScenarioError
from usv_salvage.scenarios import builtin_names
from usv_salvage.scenarios.kinds.target import read_target

CHEAP_RANGES = Ranges(inputs={"a": (0.0, 1.0), "b": (0.0, 1.0), "c": (2.0, 2.0)},
                      scenario="none", source="test-ranges")


class Cheap:
    """A run function that costs nothing: fails when a < fail_below, uses its seed for noise."""

    input_keys = ("a", "b", "c")
    outcome_keys = ("captured", "final_distance_m", "time_to_capture_s", "phase_final")
    success_key = "captured"

    def __init__(self, fail_below: float = 0.15, interrupt_from: int | None = None,
                 interrupt_above: float | None = None) -> None:
        self.fail_below = fail_below
        # Not part of config(): stand-ins for Ctrl-C (after n calls, or on a large input b).
        self.interrupt_from = interrupt_from
        self.interrupt_above = interrupt_above
        self.calls: list[float] = []

    def config(self) -> dict:
        return {"fail_below": self.fail_below}

    def __call__(self, sample: dict, seed: int) -> dict:
        self.calls.append(sample["a"])
        if self.interrupt_from is not None and len(self.calls) > self.interrupt_from:
            raise KeyboardInterrupt
        if self.interrupt_above is not None and sample["b"] > self.interrupt_above:
            raise KeyboardInterrupt
        if sample["a"] < self.fail_below:
            raise RuntimeError(f"a = {sample['a']:.3f} is below {self.fail_below}")
        noise = float(np.random.default_rng(seed).normal())
        captured = sample["b"] > 0.4
        return {"captured": captured, "final_distance_m": 10 * sample["a"] + noise,
                "time_to_capture_s": 100 * sample["b"] if captured else None,
                "phase_final": "done" if captured else "approach"}


def frame_without_wall(df: pd.DataFrame) -> pd.DataFrame:
    return df.drop(columns=["wall_s"]).reset_index(drop=True)


def test_wilson_interval_known_values():
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.27753), abs=1e-5)
    assert wilson_interval(10, 10) == pytest.approx((0.72247, 1.0), abs=1e-5)
    assert wilson_interval(50, 100) == pytest.approx((0.40383, 0.59617), abs=1e-5)
    lo, hi = wilson_interval(873, 1000)
    assert lo < 0.873 < hi and hi - lo < 0.05


def test_run_seeds_are_spawned_children_of_the_campaign_seed():
    children = np.random.SeedSequence(42).spawn(5)
    for i, child in enumerate(children):
        assert run_seed(42, i) == int(child.generate_state(1, np.uint64)[0] >> np.uint64(1))
    assert len({run_seed(42, i) for i in range(100)}) == 100
    assert run_seed(42, 3) != run_seed(43, 3)


def test_shipped_ranges_file_parses_and_samples_within_bounds():
    ranges = load_ranges()
    assert set(ranges.inputs) <= set(MISSION_INPUT_KEYS)
    assert ranges.scenario == "rescue"          # the default (predictive) controller's mission
    hard = load_ranges("hard")
    assert set(hard.inputs) <= set(MISSION_INPUT_KEYS) and hard.scenario == "rescue"
    assert hard.inputs["drift_speed_mps"][1] == 0.15 and hard.inputs["current_speed_mps"][1] == 0.5
    rng = np.random.default_rng(1)
    for _ in range(50):
        s = ranges.sample(rng)
        for key, (lo, hi) in ranges.inputs.items():
            assert lo <= s[key] <= hi
    assert ranges.sample(np.random.default_rng(3)) == ranges.sample(np.random.default_rng(3))
    assert Ranges.from_dict(ranges.to_dict()) .inputs == ranges.inputs


def test_editing_one_range_keeps_the_other_inputs():
    a = CHEAP_RANGES
    b = Ranges(inputs={**a.inputs, "b": (5.0, 6.0)})
    sa, sb = a.sample(np.random.default_rng(9)), b.sample(np.random.default_rng(9))
    assert sa["a"] == sb["a"] and sa["c"] == sb["c"] == 2.0 and sa["b"] != sb["b"]


def test_bad_ranges_name_the_field(tmp_path):
    bad = tmp_path / "r.toml"
    bad.write_text("[inputs]\ntarget_distance_m = [50.0, 10.0]\n")
    with pytest.raises(ScenarioError, match="inputs.target_distance_m"):
        load_ranges(bad)
    bad.write_text("[inputs]\ntarget_distance_m = 'far'\n")
    with pytest.raises(ScenarioError, match="inputs.target_distance_m"):
        load_ranges(bad)
    bad.write_text("[campaign]\nscenari = 'mission'\n[inputs]\n")
    with pytest.raises(ScenarioError, match="campaign.scenari"):
        load_ranges(bad)
    with pytest.raises(ScenarioError, match="inputs.wind_mps"):
        run_campaign(2, out_dir=tmp_path / "x", ranges=Ranges(inputs={"wind_mps": (0, 1)}),
                     run_fn=Cheap(), workers=0, progress=False)


def test_failing_runs_are_recorded_and_pool_equals_in_process(tmp_path):
    local = run_campaign(24, seed=5, out_dir=tmp_path / "pool", ranges=CHEAP_RANGES, run_fn=Cheap(),
                         workers=2, chunk_size=5, progress=False)
    inproc = run_campaign(24, seed=5, out_dir=tmp_path / "inproc", ranges=CHEAP_RANGES,
                          run_fn=Cheap(), workers=0, progress=False)
    table = local.table
    assert list(table["run_index"]) == list(range(24))
    failed = table[table["status"] == "failed"]
    expected_failed = (table["a"] < 0.15).sum()
    assert len(failed) == expected_failed > 0
    assert set(failed["error_type"]) == {"RuntimeError"}
    assert failed["error"].str.contains("is below").all()
    assert failed["captured"].isna().all()
    s = local.summary
    assert s["runs"] == 24 and s["failed_runs"] == expected_failed
    n_capt = int(((table["status"] == "ok") & (table["b"] > 0.4)).sum())
    assert s["captured"] == n_capt and s["success_rate"] == pytest.approx(n_capt / 24)
    assert s["success_rate_ci95"] == pytest.approx(list(wilson_interval(n_capt, 24)))
    assert s["failures_by_cause"]["error:RuntimeError"] == expected_failed
    assert sum(s["failures_by_cause"].values()) == 24 - n_capt
    pd.testing.assert_frame_equal(frame_without_wall(table), frame_without_wall(inproc.table))
    on_disk = pd.read_parquet(tmp_path / "pool" / "runs.parquet")
    pd.testing.assert_frame_equal(frame_without_wall(on_disk), frame_without_wall(table),
                                  check_dtype=False)
    assert json.loads((tmp_path / "pool" / "summary.json").read_text())["runs"] == 24


def test_an_interrupted_campaign_resumes_from_the_runs_written(tmp_path):
    out = tmp_path / "camp"
    with pytest.raises(KeyboardInterrupt):
        run_campaign(12, seed=1, out_dir=out, ranges=CHEAP_RANGES,
                     run_fn=Cheap(interrupt_from=6), workers=0, chunk_size=3, progress=False)
    assert sorted(read_parts(out)) == list(range(6))
    assert not list((out / "parts").glob("*.tmp"))
    fn = Cheap()
    resumed = run_campaign(12, seed=1, out_dir=out, ranges=CHEAP_RANGES, run_fn=fn, workers=0,
                           chunk_size=3, progress=False)
    assert resumed.executed == list(range(6, 12)) and resumed.resumed == 6
    assert len(fn.calls) == 6
    fresh = run_campaign(12, seed=1, out_dir=tmp_path / "fresh", ranges=CHEAP_RANGES,
                         run_fn=Cheap(), workers=0, progress=False)
    pd.testing.assert_frame_equal(frame_without_wall(resumed.table), frame_without_wall(fresh.table))
    # Finished: running again runs nothing; asking for more runs only runs the new ones.
    again = run_campaign(12, seed=1, out_dir=out, ranges=CHEAP_RANGES, run_fn=Cheap(), workers=0,
                         progress=False)
    assert again.executed == [] and again.summary["runs"] == 12
    more = run_campaign(15, seed=1, out_dir=out, ranges=CHEAP_RANGES, run_fn=Cheap(), workers=0,
                        progress=False)
    assert more.executed == [12, 13, 14]


def test_an_interrupted_pool_campaign_resumes(tmp_path):
    out = tmp_path / "camp"
    with pytest.raises(KeyboardInterrupt):
        run_campaign(30, seed=4, out_dir=out, ranges=CHEAP_RANGES,
                     run_fn=Cheap(interrupt_above=0.97), workers=2, chunk_size=2, progress=False)
    written = set(read_parts(out))
    assert len(written) < 30
    resumed = run_campaign(30, seed=4, out_dir=out, ranges=CHEAP_RANGES, run_fn=Cheap(),
                           workers=2, chunk_size=2, progress=False)
    assert set(resumed.executed) == set(range(30)) - written
    fresh = run_campaign(30, seed=4, out_dir=tmp_path / "fresh", ranges=CHEAP_RANGES,
                         run_fn=Cheap(), workers=0, progress=False)
    pd.testing.assert_frame_equal(frame_without_wall(resumed.table), frame_without_wall(fresh.table))


def test_resume_refuses_a_different_campaign(tmp_path):
    run_campaign(3, seed=1, out_dir=tmp_path, ranges=CHEAP_RANGES, run_fn=Cheap(), workers=0,
                 progress=False)
    with pytest.raises(CampaignError, match="different seed"):
        run_campaign(3, seed=2, out_dir=tmp_path, ranges=CHEAP_RANGES, run_fn=Cheap(), workers=0,
                     progress=False)
    with pytest.raises(CampaignError, match="different run_fn"):
        run_campaign(3, seed=1, out_dir=tmp_path, ranges=CHEAP_RANGES, run_fn=Cheap(0.5),
                     workers=0, progress=False)


def test_replaying_one_run_gives_the_same_row(tmp_path):
    result = run_campaign(10, seed=77, out_dir=tmp_path, ranges=CHEAP_RANGES, run_fn=Cheap(),
                          workers=0, progress=False)
    rows = read_parts(tmp_path)
    for i in (0, 4, 9):
        again = replay(tmp_path, i)
        assert again["matches_stored"] is True
        assert rows_equal(again, rows[i])
        by_seed = replay(77, i, ranges=CHEAP_RANGES, run_fn=Cheap())
        assert rows_equal(by_seed, rows[i])
    row = result.table.iloc[4]
    assert replay(tmp_path, 4)["seed"] == row["seed"] == run_seed(77, 4)
    assert replay(tmp_path, 4)["final_distance_m"] == row["final_distance_m"]


CONTROLLER_RANGES = Ranges(
    inputs={"current_speed_mps": (0.0, 0.3), "current_direction_rad": (-math.pi, math.pi),
            "initial_heading_rad": (-math.pi, math.pi), "speed_command_mps": (0.5, 2.0)},
    scenario="controller-1ms", duration_s=110.0, source="test-controller-ranges")


def test_local_pool_and_dask_localcluster_give_identical_runs(tmp_path):
    pytest.importorskip("dask.distributed")
    kw = dict(seed=3, ranges=CONTROLLER_RANGES, chunk_size=2, progress=False)
    pool = run_campaign(8, out_dir=tmp_path / "pool", workers=2, **kw)
    dask = run_campaign(8, out_dir=tmp_path / "dask", workers=2, scheduler="local", **kw)
    assert pool.summary["executor"] == "process-pool[2]"
    assert dask.summary["executor"] == "dask-localcluster[2]"
    assert (pool.table["status"] == "ok").all()
    pd.testing.assert_frame_equal(frame_without_wall(pool.table), frame_without_wall(dask.table))
    assert isinstance(replay(tmp_path / "dask", 5).get("matches_stored"), bool)
    assert replay(tmp_path / "dask", 5)["matches_stored"]


def test_controller_run_applies_the_sample():
    fn = ControllerRun("controller-1ms", duration_s=105.0)   # past its metrics_after_s = 100 s
    sc = fn.variant({"current_speed_mps": 0.2, "current_direction_rad": 1.0,
                     "initial_heading_rad": 0.5, "speed_command_mps": 1.5})
    assert sc.current_speed_mps == 0.2 and sc.current_direction_rad == 1.0
    assert sc.initial_state.psi_rad == 0.5
    assert sc.sections["command"]["speed"] == {"type": "constant", "value": 1.5}
    out = fn({"speed_command_mps": 1.5}, 0)
    assert set(out) == set(fn.outcome_keys)


def test_cli_montecarlo_json_and_replay(tmp_path, capsys):
    from usv_salvage.cli import main

    ranges = tmp_path / "r.toml"
    ranges.write_text('[campaign]\nscenario = "controller-1ms"\nduration_s = 105.0\n'
                      "[inputs]\ncurrent_speed_mps = [0.0, 0.2]\ninitial_heading_rad = [-1.0, 1.0]\n")
    out = tmp_path / "mc"
    assert main(["montecarlo", "--runs", "4", "--seed", "2", "--ranges", str(ranges), "--out",
                 str(out), "--workers", "0", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    for key in ("runs", "captured", "success_rate", "failed_runs", "wall_s", "success_rate_ci95"):
        assert key in summary
    assert summary["runs"] == 4
    assert (out / "runs.parquet").exists() and (out / "histograms.png").exists()
    assert main(["montecarlo", "--replay", "2", "--out", str(out), "--json"]) == 0
    row = json.loads(capsys.readouterr().out)
    assert row["run_index"] == 2 and row["matches_stored"] is True


MISSION_PRESENT = "mission" in builtin_names()


@pytest.mark.skipif(not MISSION_PRESENT, reason="the mission scenario is not there yet")
def test_mission_run_places_target_current_heading_and_noise():
    fn = MissionRun("mission")
    sample = {"target_distance_m": 30.0, "target_bearing_rad": 0.5, "drift_speed_mps": 0.2,
              "drift_direction_rad": -1.0, "current_speed_mps": 0.1, "current_direction_rad": 2.0,
              "initial_heading_rad": 1.0, "bearing_std_rad": 0.01, "range_std_m": 0.2}
    sc = fn.variant(sample)
    x0, y0 = sc.initial_state.x_m, sc.initial_state.y_m
    tgt = sc.sections["target"]
    assert math.hypot(tgt["x_m"] - x0, tgt["y_m"] - y0) == pytest.approx(30.0)
    assert math.atan2(tgt["y_m"] - y0, tgt["x_m"] - x0) == pytest.approx(0.5)
    assert (tgt["vx_mps"], tgt["vy_mps"]) == pytest.approx((0.2 * math.cos(-1), 0.2 * math.sin(-1)))
    assert sc.current_speed_mps == 0.1 and sc.current_direction_rad == 2.0
    assert sc.initial_state.psi_rad == 1.0
    assert sc.sections["sensor"]["bearing_std_rad"] == 0.01
    assert sc.sections["target"]["drift_with_current"] is False
    # drift_with_current: the target moves with the sampled current, its gust included, plus
    # the leeway through the water (the target once ignored the gust that moved the boat).
    gusty = {**sample, "gust_speed_mps": 0.1, "gust_period_s": 40.0, "gust_direction_rad": 0.7,
             "gust_phase_rad": 0.3}
    leeway = MissionRun("mission", drift_with_current=True).variant(gusty)
    tgt = leeway.sections["target"]
    assert tgt["drift_with_current"] is True and "vx_mps" not in tgt
    assert (tgt["leeway_x_mps"], tgt["leeway_y_mps"]) == (0.2 * math.cos(-1), 0.2 * math.sin(-1))
    motion = read_target(leeway)
    for t_s in (5.0, 23.0):
        h = 1e-4
        vx = (motion.position(t_s + h)[0] - motion.position(t_s - h)[0]) / (2 * h)
        vy = (motion.position(t_s + h)[1] - motion.position(t_s - h)[1]) / (2 * h)
        cx, cy = leeway.environment.current_at(t_s)
        assert (vx, vy) == pytest.approx((cx + tgt["leeway_x_mps"], cy + tgt["leeway_y_mps"]), abs=1e-7)
    no_leeway = MissionRun("mission", drift_with_current=True).variant({"current_speed_mps": 0.3})
    assert no_leeway.sections["target"]["drift_with_current"] is True
    assert "vx_mps" not in no_leeway.sections["target"]


@pytest.mark.skipif(not MISSION_PRESENT, reason="the mission scenario is not there yet")
def test_default_run_function_is_the_mission_with_the_shipped_ranges():
    from usv_salvage.campaign import default_run_fn

    ranges = load_ranges()
    fn = default_run_fn(ranges)
    assert isinstance(fn, MissionRun) and fn.drift_with_current is ranges.drift_with_current
    fn.check_ranges(ranges)
    sc = fn.variant(ranges.sample(np.random.default_rng(0)))
    assert sc.kind == "mission"


@pytest.mark.skipif(not MISSION_PRESENT, reason="the mission scenario is not there yet")
def test_mission_campaign_short(tmp_path):
    ranges = Ranges(inputs={"target_distance_m": (15.0, 25.0), "target_bearing_rad": (0.0, 1.0),
                            "initial_heading_rad": (0.0, 1.0), "bearing_std_rad": (0.0, 0.01)},
                    scenario="mission", duration_s=40.0)
    res = run_campaign(2, seed=0, out_dir=tmp_path, ranges=ranges, workers=0, progress=False)
    assert set(MissionRun.outcome_keys) <= set(res.table.columns)
    assert (res.table["status"] == "ok").all(), res.table["error"].tolist()
    assert rows_equal(replay(tmp_path, 1), read_parts(tmp_path)[1])


def test_out_dir_is_a_path(tmp_path):
    res = run_campaign(2, out_dir=str(tmp_path / "s"), ranges=CHEAP_RANGES, run_fn=Cheap(),
                       workers=0, progress=False)
    assert isinstance(res.out_dir, Path) and res.runs_path.exists()
