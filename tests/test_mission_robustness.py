"""The mission's additions to the paper (pivot and re-pivot, early brake, cross-track re-plan,
PLOS water bound, weathervaning and the sideways step in HOLD, the estimator configured from the
sensor, sensor outliers, first-capture and overlap figures): each does what it says, and each can
be switched off."""

from __future__ import annotations

import math

import numpy as np
import pytest

from usv_salvage.controller import HeadingSpeedController
from usv_salvage.params import PAPER_SIM, TABLE1_GAINS
from usv_salvage.salvage import Phase, PhaseMachine, SalvageParams, TerminalGuidance
from usv_salvage.salvage.estimator import EstimatorParams
from usv_salvage.salvage.rapid import RapidApproach, RapidStage
from usv_salvage.salvage.stt import PhaseInputs
from usv_salvage.salvage.terminal import Stage
from usv_salvage.scenarios import load_scenario, run_scenario
from usv_salvage.scenarios.kinds.target import estimator_noise_from_sensor
from usv_salvage.sim import SensorModel
from usv_salvage.sim.simulator import Observation
from usv_salvage.types import VesselState

L = PAPER_SIM.length_m


def _feed(m: PhaseMachine, t: float, distance: float, stop: float, speed: float = 5.0) -> Phase:
    return m.update(PhaseInputs(t, True, distance, speed, False, stop))


def test_brake_starts_early_when_the_stopping_distance_leaves_too_little():
    m = PhaseMachine(10 * L, 12 * L, 0.2, 3.0, 2.0, True, brake_clearance_m=2 * L)
    assert _feed(m, 0.0, 200.0, 64.0) is Phase.RAPID_APPROACH
    assert _feed(m, 0.1, 80.0, 64.0) is Phase.RAPID_APPROACH          # 16 m left > 12 m
    assert _feed(m, 0.2, 75.0, 64.0) is Phase.BRAKING                 # 11 m left < 12 m
    # Hysteresis above the distance the brake started at (75 m + 2 L), not above 12 L = 72 m.
    assert m.resume_m == pytest.approx(75.0 + 2 * L)
    assert _feed(m, 0.3, 86.0, 0.0) is Phase.BRAKING
    assert _feed(m, 0.4, 88.0, 0.0) is Phase.RAPID_APPROACH
    # Clearance 0: the paper's 10 L rule alone.
    m0 = PhaseMachine(10 * L, 12 * L, 0.2, 3.0, 2.0, True, brake_clearance_m=0.0)
    assert _feed(m0, 0.0, 200.0, 64.0) is Phase.RAPID_APPROACH
    assert _feed(m0, 0.1, 61.0, 64.0) is Phase.RAPID_APPROACH
    assert _feed(m0, 0.2, 59.0, 64.0) is Phase.BRAKING
    with pytest.raises(ValueError, match="brake_clearance_m"):
        PhaseMachine(10 * L, 12 * L, 0.2, 3.0, 2.0, True, brake_clearance_m=-1.0)


def _mission(psi_rad: float, pivot: bool):
    sc = load_scenario("mission").with_value("initial_state", "psi_rad", psi_rad)
    return run_scenario(sc.with_value("salvage", "rapid_pivot", pivot)).result


@pytest.fixture(scope="module")
def pivot_runs():
    # Target at bearing 0.46 rad, the boat facing the other way.
    return _mission(math.pi, True), _mission(math.pi, False)


def test_pivot_turns_in_place_then_follows_the_path(pivot_runs):
    res, _ = pivot_runs
    stage = res.diagnostics["rapid_stage_code"]
    phase = np.asarray(res.phase)
    rapid = phase == Phase.RAPID_APPROACH.value
    pivot = rapid & (stage == RapidStage.PIVOT.code)
    follow = rapid & (stage == RapidStage.FOLLOW.code)
    assert pivot.any() and follow.any()
    k_pivot = np.flatnonzero(pivot)
    k_follow = np.flatnonzero(follow)[0]
    assert k_pivot[-1] < k_follow                                   # pivot first, then the path
    # In place: the speed through the water stays small while turning (0.4 m/s current).
    wx, wy = 0.0, -0.4
    u_w = res.u_mps - (wx * np.cos(res.psi_rad) + wy * np.sin(res.psi_rad))
    assert np.max(np.abs(u_w[k_pivot])) < 0.5
    # It ends aligned with the path's end heading (tolerance 0.1 rad), turned by ~2.7 rad.
    err = res.diagnostics["pivot_heading_error_rad"][k_pivot[-1]]
    assert abs(err) < 0.15
    turned = abs(math.remainder(res.psi_rad[k_follow] - math.pi, 2 * math.pi))
    assert turned > 2.0


def test_pivot_can_be_switched_off(pivot_runs):
    with_pivot, without = pivot_runs
    stage = without.diagnostics["rapid_stage_code"]
    rapid = np.asarray(without.phase) == Phase.RAPID_APPROACH.value
    assert not np.any(rapid & (stage == RapidStage.PIVOT.code))
    # Without it the boat sets off at u_max at once; with it, it is still turning in place for the
    # first 10 s.
    assert np.max(with_pivot.u_mps[:100]) < 0.1
    assert np.max(without.u_mps[:100]) > 1.0


def _rapid(**kw) -> RapidApproach:
    pr = SalvageParams(**kw)
    return RapidApproach(PAPER_SIM, TABLE1_GAINS, pr, HeadingSpeedController(PAPER_SIM, TABLE1_GAINS))


def test_plos_water_estimate_is_bounded_in_magnitude_not_direction():
    ra = _rapid(plos_water_speed_max_mps=1.0)
    wx, wy = ra._plos_water((3.0, 4.0))
    assert math.hypot(wx, wy) == pytest.approx(1.0, abs=1e-12)
    assert math.atan2(wy, wx) == pytest.approx(math.atan2(4.0, 3.0), abs=1e-12)
    assert ra._plos_water((0.3, -0.2)) == (0.3, -0.2)


def test_replan_when_far_off_the_path():
    ra = _rapid(rapid_pivot=False, replan_cross_track_m=39.0, replan_interval_s=5.0)
    target, tv, w = (400.0, 0.0), (0.0, 0.0), (0.0, 0.0)
    nav = VesselState(psi_rad=0.0, u_mps=5.0)
    ra.start(0.0, nav, target, tv, w, 0.0, 0.0)
    assert ra.stage is RapidStage.FOLLOW
    ra.step(Observation(0.1, nav), 0.1, nav, target, tv, w, 0.0, 0.0, 0.1)
    assert ra.cross_track_replans == 0
    # 50 m to the side of the planned straight line, 6 s later: the follower measures it, and the
    # next period plans anew from here.
    off = VesselState(x_m=30.0, y_m=50.0, psi_rad=0.0, u_mps=5.0)
    out = ra.step(Observation(6.0, off), 6.0, off, target, tv, w, 0.0, 0.0, 0.1)
    assert abs(out.diagnostics["cross_track_m"]) > 45.0
    assert ra.cross_track_replans == 0
    out = ra.step(Observation(6.1, off), 6.1, off, target, tv, w, 0.0, 0.0, 0.1)
    assert ra.cross_track_replans == 1
    # ... and that path starts at the boat.
    assert abs(out.diagnostics["cross_track_m"]) < 1.0
    # Not when the limit is larger than the offset.
    ra = _rapid(rapid_pivot=False, replan_cross_track_m=80.0, replan_interval_s=5.0)
    ra.start(0.0, nav, target, tv, w, 0.0, 0.0)
    for t in (0.1, 6.0, 6.1, 6.2):
        ra.step(Observation(t, off if t > 1 else nav), t, off if t > 1 else nav, target, tv, w,
                0.0, 0.0, 0.1)
    assert ra.cross_track_replans == 0


def test_a_replan_that_would_loop_pivots_instead():
    ra = _rapid(replan_interval_s=5.0)
    nav = VesselState(psi_rad=0.0, u_mps=5.0)
    target, tv, w = (400.0, 0.0), (0.0, 0.0), (0.0, 0.0)
    ra.start(0.0, nav, target, tv, w, 0.0, 0.0)
    assert ra.stage is RapidStage.FOLLOW                   # aligned: straight on
    # The target is now 150 m abeam to port: a 200 m radius Dubins path to it loops.
    moved = (0.0, 150.0)
    cmd = ra.step(Observation(6.0, nav), 6.0, nav, moved, tv, w, 0.0, 0.0, 0.1)
    assert ra.stage is RapidStage.PIVOT and ra.repivots == 1
    assert cmd.output is None and cmd.u_d_mps == 0.0       # stop (zero speed through the water)
    assert cmd.psi_d_rad > 1.0                             # and turn towards the target
    # With rapid_pivot off the loop is followed.
    ra = _rapid(replan_interval_s=5.0, rapid_pivot=False)
    ra.start(0.0, nav, target, tv, w, 0.0, 0.0)
    cmd = ra.step(Observation(6.0, nav), 6.0, nav, moved, tv, w, 0.0, 0.0, 0.1)
    assert ra.stage is RapidStage.FOLLOW and cmd.output is not None
    assert ra.path.length_m > 1.5 * 150.0


def _hold_guidance(**kw) -> TerminalGuidance:
    return TerminalGuidance(PAPER_SIM, SalvageParams(**kw))


@pytest.mark.parametrize("kw, turns", [({}, True), ({"weathervane_gain_radpm": 0.0}, False),
                                       ({"weathervane_deadband_mps": 0.06}, False)])
def test_weathervane_turns_the_hold_heading_towards_the_drift(kw, turns):
    g = _hold_guidance(**kw)
    g._psi_hold = 0.0
    nav = VesselState(psi_rad=0.0)
    g.track_sway(nav, (0.0, 0.0), 0.1)
    # The target drifts to port (body +y) at 0.05 m/s relative to a boat at rest in still water.
    for _ in range(600):
        g._weathervane(nav, 0.0, 0.05, 0.1)
    if turns:
        # Counter-clockwise (towards the drift), at the 0.02 rad/s cap once the filter has settled.
        assert g.hold_turn_rate_radps == pytest.approx(0.02, abs=1e-9)
        assert 0.8 < g._psi_hold < 1.2
    else:
        assert g._psi_hold == 0.0


def test_estimator_is_configured_from_the_scenario_sensor():
    floor = EstimatorParams()
    noisy = SensorModel(bearing_std_rad=0.02, range_std_m=0.5)
    assert estimator_noise_from_sensor(noisy, {}) == {"bearing_std_rad": 0.02, "range_std_m": 0.5}
    perfect = SensorModel()
    assert estimator_noise_from_sensor(perfect, {}) == {"bearing_std_rad": floor.bearing_std_rad,
                                                        "range_std_m": floor.range_std_m}
    # An explicit [salvage.estimator] value wins.
    assert estimator_noise_from_sensor(noisy, {"range_std_m": 0.2})["range_std_m"] == 0.2


def test_first_capture_is_the_first_stretch_as_long_as_the_window():
    from usv_salvage.scenarios.kinds.target import first_capture_s

    t = np.arange(0.0, 100.0, 0.1)
    inside = np.zeros(t.size, dtype=bool)
    inside[(t >= 20.0) & (t < 25.0)] = True        # 5 s: too short
    inside[(t >= 40.0) & (t < 60.0)] = True        # 20 s: the first capture, lost at 60 s
    assert first_capture_s(t, inside, 10.0) == pytest.approx(40.0)
    assert first_capture_s(t, inside, 30.0) is None
    assert first_capture_s(t, inside, 4.0) == pytest.approx(20.0)


def test_campaign_summary_counts_captured_once_and_hull_overlaps():
    import pandas as pd

    from usv_salvage.campaign.summary import summarize

    table = pd.DataFrame({
        "status": ["ok", "ok", "ok", "error"],
        "captured": [True, False, False, None],
        "first_capture_s": [50.0, 80.0, None, None],
        "hull_overlap": [False, True, False, None],
        "phase_final": ["holding", "terminal_tracking", "terminal_tracking", None],
        "error_type": ["", "", "", "ValueError"],
    })
    s = summarize(table)
    assert (s["captured"], s["captured_once"], s["hull_overlap_runs"], s["failed_runs"]) == (1, 2, 1, 1)
    assert s["first_capture_s"]["median"] == pytest.approx(65.0)


def test_sensor_outliers_frequency_and_unchanged_draws_when_off():
    from usv_salvage.sim import Environment, TargetMotion

    def observe(sensor: SensorModel, n: int = 4000) -> np.ndarray:
        env = Environment(target=TargetMotion(30.0, 40.0, 0.0, 0.0), sensor=sensor)
        rng = np.random.default_rng(7)
        return np.array([env.observe_target(0.1 * k, 0.0, 0.0, rng) for k in range(n)])

    clean = observe(SensorModel(bearing_std_rad=0.01, range_std_m=0.1))
    same = observe(SensorModel(bearing_std_rad=0.01, range_std_m=0.1, outlier_probability=0.0))
    np.testing.assert_array_equal(clean, same)       # the field at 0 draws nothing extra
    wild = observe(SensorModel(bearing_std_rad=0.01, range_std_m=0.1, outlier_probability=0.2))
    off = (np.abs(np.angle(np.exp(1j * (wild[:, 0] - math.atan2(40, 30))))) > 0.1) | \
        (np.abs(wild[:, 1] - 50.0) > 1.0)
    assert 0.17 < off.mean() < 0.21                  # 20 %, minus the few that land near the truth
    assert np.all((wild[:, 1] >= 0.0) & (wild[:, 1] <= 2 * 51.0 + 10.0))
    with pytest.raises(ValueError, match="outlier_probability"):
        SensorModel(outlier_probability=1.5)


def test_hold_band_of_the_paper_boat():
    g = _hold_guidance(workspace_radius_m=6.25)
    lo, hi = g.lateral_band_m()
    assert lo == pytest.approx(0.75 + 0.1)
    assert hi == pytest.approx(6.25 - 0.15 * (6.25 - 0.75))


@pytest.mark.parametrize("lateral_m, ahead_m, closing, forwards",
                         [(6.0, 0.5, True, True), (6.0, -0.5, True, False)])
def test_reposition_steps_sideways_towards_the_band_middle(lateral_m, ahead_m, closing, forwards):
    g = _hold_guidance(workspace_radius_m=6.25)
    lo, hi = g.lateral_band_m()
    g._set_stage(Stage.HOLD)
    g._psi_hold = 0.0
    nav = VesselState(psi_rad=0.0)
    target = (ahead_m, -lateral_m)                        # starboard of a boat heading east
    for _ in range(19):                                   # 1.9 s: not yet (confirm time 2 s)
        g._reposition_transitions(nav, *target, 0.1)
    assert g.stage is Stage.HOLD
    g._reposition_transitions(nav, *target, 0.1)
    assert g.stage is Stage.REPOSITION and g._psi_hold == 0.0
    psi_d, u = g._reposition_command(nav, *target)
    # Moving forwards shifts the boat towards the side the bow is tilted to: clockwise (negative)
    # to close on a starboard target; backwards the other way round.
    tilt_sign = -1.0 if closing == forwards else 1.0
    assert psi_d == pytest.approx(tilt_sign * 0.5)
    assert u == 0.0                                       # turn first
    aligned = VesselState(psi_rad=psi_d)
    _, u = g._reposition_command(aligned, *target)
    assert (u > 0.0) == forwards and u != 0.0
    # Done once the abeam distance is near the band's middle: HOLD again, same hold heading.
    mid = 0.5 * (lo + hi)
    g._reposition_transitions(VesselState(y_m=-(lateral_m - mid)), *target, 0.1)
    assert g.stage is Stage.HOLD and g._psi_hold == 0.0


def test_target_inside_the_band_is_left_alone():
    g = _hold_guidance(workspace_radius_m=6.25)
    g._set_stage(Stage.HOLD)
    g._psi_hold = 0.0
    for _ in range(100):
        g._reposition_transitions(VesselState(), 0.0, -3.0, 0.1)
    assert g.stage is Stage.HOLD
    # Too close is left to the keep-out: turning in place would swing the hull towards it.
    for _ in range(100):
        g._reposition_transitions(VesselState(), 0.5, -0.8, 0.1)
    assert g.stage is Stage.HOLD
    off = _hold_guidance(workspace_radius_m=6.25, hold_reposition=False)
    off._set_stage(Stage.HOLD)
    off._psi_hold = 0.0
    for _ in range(100):
        off._reposition_transitions(VesselState(), 0.0, -6.0, 0.1)
    assert off.stage is Stage.HOLD
