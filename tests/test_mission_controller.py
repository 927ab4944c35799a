"""The predictive mission controller (`salvage.mission`): one kernel behind the real-boat wrapper
and the compiled campaign loop (identical results), hull contact as a measured quantity,
settings derived from the boat, and the campaign's safety figures."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from usv_salvage.batch.mission import run_mission_compiled
from usv_salvage.boat import load_boat
from usv_salvage.errors import MeasurementError, ParameterError, ScenarioError
from usv_salvage.params import PAPER_SIM
from usv_salvage.salvage import PaperSalvageController, SalvageController
from usv_salvage.salvage.mission import MissionSettings, PredictiveSalvageController, derive
from usv_salvage.salvage.mission import layout as LY
from usv_salvage.salvage.mission.kernels import hull_disc_clearance
from usv_salvage.scenarios import load_scenario, run_scenario
from usv_salvage.sim.environment import Environment, Gust, SensorModel, TargetMotion, observe_kernel
from usv_salvage.types import VesselState


def _noisy(sc, duration_s=150.0, **sensor):
    values = {"bearing_std_rad": 0.02, "range_std_m": 0.3, "dropout_probability": 0.15,
              "outlier_probability": 0.03, **sensor}
    for key, value in values.items():
        sc = sc.with_value("sensor", key, value)
    return replace(sc, duration_s=duration_s)


def _assert_same_run(a, b):
    ra, rb = a.result, b.result
    assert np.array_equal(ra.states, rb.states)
    assert np.array_equal(ra.n_cmd_rps, rb.n_cmd_rps) and np.array_equal(ra.n_act_rps, rb.n_act_rps)
    assert np.array_equal(ra.target_xy_m, rb.target_xy_m)
    assert list(ra.phase) == list(rb.phase)
    assert set(ra.diagnostics) == set(rb.diagnostics)
    for key in ra.diagnostics:
        assert np.array_equal(ra.diagnostics[key], rb.diagnostics[key], equal_nan=True), key
    assert a.summary == b.summary


@pytest.mark.parametrize("boat", ["paper-sim", "small-boat"])
def test_compiled_mission_equals_the_python_loop(boat):
    """The campaign's compiled loop and `run_scenario` (the wrapper's `step` in `sim.simulate`)
    give the same run bit for bit: same kernels, same order, same random draws."""
    sc = load_scenario("rescue")
    sc = sc if boat == "paper-sim" else sc.with_boat(boat)
    sc = _noisy(sc).with_value("target", "x_m", 60.0).with_value("target", "y_m", 25.0)
    sc = replace(sc, gust=Gust(0.08, 40.0, 0.7, 1.1))
    _assert_same_run(run_mission_compiled(sc, rng_seed=7), run_scenario(sc, rng_seed=7))


def test_compiled_mission_equals_the_python_loop_with_a_field_of_view():
    sc = _noisy(load_scenario("rescue"), duration_s=80.0, fov_rad=math.pi, fov_centre_rad=-0.8,
                max_range_m=500.0).with_value("initial_state", "psi_rad", 2.5)
    sc = replace(sc, initial_state=VesselState(psi_rad=2.5))
    _assert_same_run(run_mission_compiled(sc, rng_seed=3), run_scenario(sc, rng_seed=3))


def test_rescue_holds_the_target_without_contact():
    run = run_mission_compiled(load_scenario("rescue"))
    s = run.summary
    assert s["controller"] == "predictive"
    assert s["captured"] and s["hull_contacts"] == 0 and s["min_hull_clearance_m"] > 0.0
    assert s["final_distance_m"] <= s["workspace_radius_m"]


def test_hull_disc_clearance_geometry():
    L, b, r = 6.0, 1.5, 0.3
    assert hull_disc_clearance(0.0, -2.0, L, b, r) == pytest.approx(2.0 - 0.75 - 0.3)
    assert hull_disc_clearance(4.0, 0.0, L, b, r) == pytest.approx(1.0 - 0.3)
    assert hull_disc_clearance(4.0, 1.75, L, b, r) == pytest.approx(math.hypot(1.0, 1.0) - 0.3)
    assert hull_disc_clearance(0.0, 0.0, L, b, r) == pytest.approx(-0.3)


def test_summary_counts_contacts_and_reports_the_clearance():
    """A boat at rest and a target drifting across its bow: the summary sees the contact."""
    from usv_salvage.scenarios.kinds.target import hull_clearance_series

    t = np.linspace(0.0, 20.0, 201)
    xt = np.full_like(t, 2.0)
    yt = -3.0 + 0.3 * t                       # crosses the hull rectangle (|x| <= 3, |y| <= 0.75)
    zero = np.zeros_like(t)
    gap, inside = hull_clearance_series(zero, zero, zero, xt, yt, 6.0, 1.5, 0.3)
    assert gap.min() == pytest.approx(-0.3) and inside.any()
    touching = gap <= 0.0
    assert int(touching[0]) + int(np.count_nonzero(touching[1:] & ~touching[:-1])) == 1


def test_sensor_kernel_draws_as_before():
    """The sensor (now one compiled kernel for both loops) draws the same numbers in the same
    order as the former Python implementation: noise, then drop-out, then outlier."""
    env = Environment(target=TargetMotion(30.0, 40.0),
                      sensor=SensorModel(0.02, 0.3, 0.2, outlier_probability=0.1))
    rng = np.random.default_rng(11)
    ref = np.random.default_rng(11)
    for k in range(300):
        got = env.observe_target(0.1 * k, 1.0, 2.0, rng)
        bearing = math.atan2(38.0, 29.0)
        rng_m = math.hypot(29.0, 38.0)
        if ref.random() < 0.2:
            assert got is None
            continue
        bearing += 0.02 * ref.standard_normal()
        rng_m = abs(rng_m + 0.3 * ref.standard_normal())
        if ref.random() < 0.1:
            bearing = ref.uniform(-math.pi, math.pi)
            rng_m = ref.uniform(0.0, 2.0 * rng_m + 10.0)
        assert got == (bearing, rng_m)
    # outside the field of view or the range: nothing seen, nothing drawn
    state = rng.bit_generator.state
    narrow = SensorModel(0.02, fov_rad=1.0, fov_centre_rad=0.0, max_range_m=20.0)
    assert observe_kernel(rng, 0.0, 10.0, 0.0, 0.0, 0.0, *narrow.packed()[:7], False)[0] is False
    assert observe_kernel(rng, 30.0, 0.0, 0.0, 0.0, 0.0, *narrow.packed()[:7], False)[0] is False
    assert rng.bit_generator.state == state


def test_gust_moves_a_drifting_target_with_the_water():
    g = Gust(0.1, 50.0, 0.3, 0.4)
    env = Environment.from_current(0.2, 1.0, gust=g)
    target = TargetMotion(0.0, 0.0, env.current_x_mps, env.current_y_mps, g)
    # the target's velocity (finite difference) equals the current at that time
    for t in (3.0, 17.5, 61.0):
        h = 1e-4
        vx = (target.position(t + h)[0] - target.position(t - h)[0]) / (2 * h)
        vy = (target.position(t + h)[1] - target.position(t - h)[1]) / (2 * h)
        cx, cy = env.current_at(t)
        assert (vx, vy) == pytest.approx((cx, cy), abs=1e-7)


def test_settings_are_derived_from_the_boat_and_checked():
    paper = derive(PAPER_SIM, MissionSettings(workspace_radius_m=6.25))
    small = derive(load_boat("small-boat").vessel, MissionSettings(workspace_radius_m=1.5))
    # lengths relative to the hull, speeds from what each boat can do
    assert paper["lookahead_min_m"] == PAPER_SIM.length_m
    assert paper["transit_speed_mps"] <= 0.9 * paper.figures.top_speed_mps
    assert small["transit_speed_mps"] <= 0.9 * small.figures.top_speed_mps
    assert paper["band_lo_m"] > 0.5 * PAPER_SIM.beam_m + 0.3
    for d in (paper, small):
        assert d["band_lo_m"] < d["hold_abeam_m"] < d["band_hi_m"] < d["workspace_radius_m"]
    with pytest.raises(ParameterError, match="transit_speed_mps.*top speed"):
        derive(PAPER_SIM, MissionSettings(workspace_radius_m=6.25, transit_speed_mps=25.0))
    with pytest.raises(ParameterError, match="workspace_radius_m"):
        derive(PAPER_SIM, MissionSettings(workspace_radius_m=1.0))
    with pytest.raises(ParameterError, match="workspace_radius_m"):
        MissionSettings.from_mapping({})
    with pytest.raises(ParameterError, match="target_radius_m"):
        MissionSettings(workspace_radius_m=6.25, target_radius_m=-1.0)


def test_from_boat_and_the_published_controller():
    ctrl = SalvageController.from_boat("small-boat")
    assert isinstance(ctrl, PredictiveSalvageController)
    assert ctrl.settings.workspace_radius_m == load_boat("small-boat").salvage["workspace_radius_m"]
    paper = PredictiveSalvageController.from_boat(
        replace(load_boat("paper-sim"), salvage={"workspace_radius_m": 6.25, "controller": "paper"}))
    assert isinstance(paper, PaperSalvageController)
    with pytest.raises(ParameterError, match="salvage.controller"):
        SalvageController.from_boat(replace(load_boat("paper-sim"),
                                            salvage={"workspace_radius_m": 6.25, "controller": "x"}))


def test_update_contract():
    ctrl = SalvageController(PAPER_SIM, MissionSettings(workspace_radius_m=6.25))
    out = ctrl.update(0.0, VesselState(), 0.8, 300.0)
    assert out.phase == "rapid_approach" and math.isfinite(out.propellers.n_left_rps)
    # a bad observation is rejected, never raised; bad navigation raises and changes nothing
    out = ctrl.update(0.1, VesselState(), float("nan"), 300.0)
    assert out.diagnostics["reject_code"] == 2.0 and ctrl.last_rejection is not None
    before = ctrl.cs.copy()

    class Nav:
        x_m, y_m, psi_rad, u_mps, v_mps, r_radps = 0.0, float("nan"), 0.0, 0.0, 0.0, 0.0

    with pytest.raises(MeasurementError, match="nav.y_m"):
        ctrl.update(0.2, Nav())
    assert np.array_equal(before, ctrl.cs)
    # bearing frames: the same target seen in the body frame
    a = SalvageController(PAPER_SIM, MissionSettings(workspace_radius_m=6.25))
    b = SalvageController(PAPER_SIM, MissionSettings(workspace_radius_m=6.25))
    nav = VesselState(psi_rad=0.5)
    oa = a.update(0.0, nav, 0.8, 50.0)
    ob = b.update(0.0, nav, 0.3, 50.0, bearing_frame="body")
    assert oa.propellers == ob.propellers
    assert SalvageController.STOP.n_left_rps == 0.0 == SalvageController.STOP.n_right_rps
    assert len(ctrl.q) == LY.N_Q and len(ctrl.cs) == LY.N_CS


def test_kind_target_runs_the_published_controller_only(tmp_path):
    sc = load_scenario("target-stationary")
    with pytest.raises(ScenarioError, match="controller"):
        from usv_salvage.scenarios.kinds.target import read_controller_choice

        read_controller_choice(sc.with_value("salvage", "controller", "predictive"))
    assert load_scenario("mission").sections["salvage"]["controller"] == "paper"


def test_campaign_rows_and_summary_report_safety(tmp_path):
    from usv_salvage.campaign import replay, run_campaign
    from usv_salvage.campaign.ranges import Ranges

    ranges = Ranges(inputs={"target_distance_m": (25.0, 40.0), "target_bearing_rad": (-3.0, 3.0),
                            "initial_heading_rad": (-3.0, 3.0), "bearing_std_rad": (0.0, 0.02)},
                    scenario="rescue", duration_s=120.0)
    res = run_campaign(4, seed=5, out_dir=tmp_path / "mc", ranges=ranges, workers=0, progress=False)
    s = res.summary
    assert {"hull_contacts", "runs_with_contact", "min_hull_clearance_m"} <= set(s)
    assert s["hull_contacts"] == 0 and s["min_hull_clearance_m"]["min"] > 0.0
    assert set(res.table["controller"]) == {"predictive"}
    row = replay(tmp_path / "mc", 2)
    assert row["matches_stored"]


def test_a_run_of_outliers_does_not_restart_the_target_filter():
    """Three observations beyond the gate restart the filter only if they agree with each
    other (the target is elsewhere); three random outliers in a row do not (before: the filter
    re-started on the third, a metre or more off, and reported 0.06 m of uncertainty)."""
    ctrl = SalvageController(PAPER_SIM, MissionSettings(workspace_radius_m=6.25))
    nav = VesselState()
    t = 0.0

    def see(bearing, rng):
        nonlocal t
        t += 0.1
        out = ctrl.update(t, nav, bearing, rng)
        d = out.diagnostics
        return d["target_x_est_m"], d["target_y_est_m"], d["reject_code"]

    truth = (20.0 * math.cos(0.3), 20.0 * math.sin(0.3))
    for _ in range(30):
        see(0.3, 20.0)
    codes = [see(b, r)[2] for b, r in ((2.0, 5.0), (-1.0, 40.0), (3.0, 12.0))]
    assert codes == [5.0, 5.0, 5.0]
    x, y, code = see(0.3, 20.0)
    assert code == 0.0 and math.hypot(x - truth[0], y - truth[1]) < 0.05
    moved = (25.0 * math.cos(0.35), 25.0 * math.sin(0.35))
    codes = [see(0.35, 25.0)[2] for _ in range(3)]
    x, y, _ = see(0.35, 25.0)
    assert codes[:2] == [5.0, 5.0] and codes[2] == 0.0
    assert math.hypot(x - moved[0], y - moved[1]) < 0.05
