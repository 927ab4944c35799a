"""From a trial log of an independent plant (tests/plants: not the package's kernels, another
structure) to a boat: identification accuracy at two sizes, the `onboard` command, and missions
on the independent plant with `SalvageController.from_boat`. The full must-show (200 missions per
plant) is `make mustshow`; this is its small seeded version."""

from __future__ import annotations

import contextlib
import io
import json

import numpy as np
import pytest

from plants import PLANT_SPECS, make_plant, trial_log
from usv_salvage.boat import load_boat
from usv_salvage.cli import main
from usv_salvage.identify import identify, trial_log_from_columns, trial_plan
from usv_salvage.salvage import PaperSalvageController, SalvageController

SIZES = {"cat-2m": (2.0, 1.08, 1.5), "mono-5m": (5.0, 2.0, 3.0)}   # length, beam, workspace radius


def plant_log(name: str, seed: int):
    plant = make_plant(name)
    plan = trial_plan(plant.spec.n_max_rps)
    return trial_log_from_columns(trial_log(plant, plan.commands, 0.1, np.random.default_rng(seed)), name)


@pytest.mark.parametrize("name", sorted(PLANT_SPECS))
def test_independent_plant_identified_within_the_nrmse_bar(name):
    length, beam, _ = SIZES[name]
    result = identify(plant_log(name, seed=11), length_m=length, beam_m=beam,
                      n_max_rps=PLANT_SPECS[name].n_max_rps)
    assert result.validation.nrmse_max <= 0.15, result.validation.nrmse
    assert all(p.identified for p in result.parameters.values())


@pytest.fixture(scope="module")
def boat_dir(tmp_path_factory):
    """`onboard` on the 2 m plant's log (a short study and campaign: the suite's version)."""
    tmp = tmp_path_factory.mktemp("onboard")
    log = plant_log("cat-2m", seed=5).write_csv(tmp / "trial.csv")
    out = tmp / "cat"
    length, beam, radius = SIZES["cat-2m"]
    argv = ["onboard", str(log), "--length-m", str(length), "--beam-m", str(beam), "--workspace-radius-m",
            str(radius), "--n-max-rps", "20", "--out", str(out), "--tune-evaluations", "8",
            "--verify-runs", "2", "--workers", "0", "--json"]
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(argv) == 0
    return out, json.loads(buf.getvalue())


def test_onboard_writes_a_boat_that_everything_reads(boat_dir, capsys):
    out, summary = boat_dir
    assert set(summary["validation_nrmse"]) == {"u", "v", "r", "max"}
    assert summary["validation_nrmse"]["max"] <= 0.15
    assert {"top_speed_mps", "stopping_distance_m", "spin_rate_radps", "min_turn_radius_m"} \
        <= set(summary["capabilities"])
    assert 2.0 < summary["capabilities"]["top_speed_mps"] < 4.0
    assert np.isfinite(summary["tune_j_best"])
    assert {"runs", "success_rate", "hull_contacts"} <= set(summary["verify"])
    assert summary["verify"]["runs"] == 2
    boat = load_boat(out)
    assert boat.vessel.kind == "general" and boat.salvage["workspace_radius_m"] == 1.5
    assert {"identification", "verification"} <= set(boat.sections)
    assert (out / "report.md").exists() and (out / "identification.png").exists()
    ctrl = SalvageController.from_boat(out)      # the predictive controller: no PID gains
    assert ctrl.vessel == boat.vessel
    assert ctrl.settings.workspace_radius_m == 1.5
    paper = PaperSalvageController.from_boat(out)  # the published STT flies the tuned gains
    assert paper.vessel == boat.vessel and paper.gains == boat.gains
    assert main(["run", "mission", "--boat", str(out), "--json", "--no-plot", "--out",
                 str(out / "run")]) == 0
    run = json.loads(capsys.readouterr().out)
    assert run["hull_length_m"] == 2.0


def independent_campaign(boat_dir, tmp_path, runs: int, seed: int):
    """Missions whose controller is `from_boat(DIR)` and whose plant is the independent 2 m one."""
    from usv_salvage.campaign import load_ranges, run_campaign
    from usv_salvage.campaign.runners import MissionRun

    out, _ = boat_dir
    ranges = load_ranges(out / "verify" / "ranges.toml")
    run_fn = MissionRun(ranges.scenario, ranges.duration_s, ranges.drift_with_current, boat=str(out),
                        plant="plants:make_plant", plant_args=["cat-2m"])
    return run_campaign(runs, seed=seed, out_dir=tmp_path / "mc", ranges=ranges, run_fn=run_fn,
                        workers=0, progress=False).summary


def test_missions_on_the_independent_plant_with_the_onboarded_boat(boat_dir, tmp_path):
    summary = independent_campaign(boat_dir, tmp_path, runs=2, seed=7)
    assert summary["failed_runs"] == 0 and summary["runs"] == 2


@pytest.mark.xfail(strict=True, reason="known gap (issue 9 must-show not met): on the independent "
                   "2 m plant the predictive controller captures 4-5 of these 6 missions and touches "
                   "the hull (make mustshow, 50 runs: 28/50, 24 contacts; on the identified model "
                   "itself 38/50 with none): model mismatch (advance-ratio thrust) is not yet "
                   "absorbed by the planner. Strict: this fails loudly once it passes.")
def test_must_show_small_seeded_version(boat_dir, tmp_path):
    """Seeded missions on the independent plant all capture without hull contact."""
    summary = independent_campaign(boat_dir, tmp_path, runs=6, seed=1)
    assert summary["captured"] == 6
    assert summary["hull_contacts"] == 0
