"""The STT phase machine (hysteresis, capture, loss), the terminal stage plan, the estimator."""

from __future__ import annotations

import math

import numpy as np
import pytest

from usv_salvage.params import PAPER_SIM, VesselParams
from usv_salvage.salvage import (
    EstimatorParams,
    Phase,
    PhaseInputs,
    PhaseMachine,
    SalvageParams,
    Stage,
    TargetEstimator,
    TerminalGuidance,
    tangent_point,
)
from usv_salvage.salvage.rapid import plan_end_pose, predicted_intercept
from usv_salvage.types import VesselState

L10 = 10 * PAPER_SIM.length_m  # 60 m
L12 = 12 * PAPER_SIM.length_m


def machine(rapid: bool = True) -> PhaseMachine:
    return PhaseMachine(L10, L12, braking_exit_speed_mps=0.2, capture_confirm_s=3.0,
                        release_confirm_s=2.0, rapid_enabled=rapid)


def feed(m: PhaseMachine, times, distances, speeds=None, captured=None, seen=None) -> list[Phase]:
    out = []
    for k, t in enumerate(times):
        out.append(m.update(PhaseInputs(
            float(t), True if seen is None else bool(seen[k]), float(distances[k]),
            0.0 if speeds is None else float(speeds[k]),
            False if captured is None else bool(captured[k]))))
    return out


def test_entry_by_distance():
    m = machine()
    assert feed(m, [0.0], [300.0])[-1] is Phase.RAPID_APPROACH
    m = machine()
    assert feed(m, [0.0], [40.0], speeds=[2.0])[-1] is Phase.BRAKING      # inside 10 L at speed
    m = machine()
    assert feed(m, [0.0], [40.0], speeds=[0.0])[-1] is Phase.TERMINAL_TRACKING
    m = machine(rapid=False)
    assert feed(m, [0.0], [300.0], speeds=[3.0])[-1] is Phase.TERMINAL_TRACKING
    m = machine()
    assert feed(m, [0.0], [300.0], seen=[False])[-1] is Phase.WAITING


def test_no_chattering_around_10_lengths():
    # The distance oscillates +-5 m around 60 m for 200 s: one switch to braking, no way back.
    t = np.arange(0.0, 200.0, 0.1)
    d = L10 + 5.0 * np.sin(0.5 * t) + 1.0
    m = machine()
    m.update(PhaseInputs(-0.1, True, 100.0, 3.0, False))  # start in rapid approach
    feed(m, t, d, speeds=np.full_like(t, 3.0))
    kinds = [(tr.from_phase, tr.to_phase) for tr in m.transitions]
    assert kinds == [(Phase.WAITING, Phase.RAPID_APPROACH), (Phase.RAPID_APPROACH, Phase.BRAKING)]
    # Beyond the 12 L band it does go back (and only once per excursion).
    m2 = machine()
    m2.update(PhaseInputs(-0.1, True, 100.0, 3.0, False))
    d2 = 66.0 + 10.0 * np.sin(0.05 * t)     # 56..76 m: down through 60 once, then up through 72
    feed(m2, t, d2, speeds=np.full_like(t, 3.0))
    to_rapid = [tr for tr in m2.transitions if tr.to_phase is Phase.RAPID_APPROACH]
    to_brake = [tr for tr in m2.transitions if tr.to_phase is Phase.BRAKING]
    assert len(to_brake) == 1 and len(to_rapid) == 2   # the start, then one excursion beyond 72 m
    k_back = int(round(to_rapid[1].t_s / 0.1))
    assert d2[k_back] > L12 >= d2[k_back - 1]


def test_braking_hands_over_when_slow():
    m = machine()
    m.update(PhaseInputs(0.0, True, 100.0, 5.0, False))
    m.update(PhaseInputs(1.0, True, 55.0, 5.0, False))
    assert m.phase is Phase.BRAKING
    m.update(PhaseInputs(2.0, True, 40.0, 0.5, False))
    assert m.phase is Phase.BRAKING
    m.update(PhaseInputs(3.0, True, 30.0, 0.19, False))
    assert m.phase is Phase.TERMINAL_TRACKING


def test_capture_and_release_hysteresis():
    m = machine(rapid=False)
    t = np.arange(0.0, 20.0, 0.1)
    cap = (t >= 1.0) & ((t < 3.5) | (t >= 5.0)) & ~((t >= 12.0) & (t < 13.5)) & (t < 16.0)
    phases = feed(m, t, np.full_like(t, 5.0), captured=cap)
    ph = dict(zip(np.round(t, 1), phases, strict=True))
    assert ph[3.4] is Phase.TERMINAL_TRACKING      # captured 2.4 s only, then lost
    assert ph[7.9] is Phase.TERMINAL_TRACKING and ph[8.0] is Phase.HOLDING   # 3 s after 5.0
    assert ph[13.4] is Phase.HOLDING               # 1.5 s out: not released
    assert ph[17.9] is Phase.HOLDING and ph[18.0] is Phase.TERMINAL_TRACKING  # 2 s out: released
    assert [tr.to_phase for tr in m.transitions].count(Phase.HOLDING) == 1


def test_lost_and_reacquired():
    m = machine()
    m.update(PhaseInputs(0.0, True, 30.0, 0.0, False))
    assert m.phase is Phase.TERMINAL_TRACKING
    m.update(PhaseInputs(1.0, False, 30.0, 0.0, False))
    assert m.phase is Phase.TARGET_LOST
    m.update(PhaseInputs(2.0, True, 200.0, 0.0, False))
    assert m.phase is Phase.RAPID_APPROACH
    assert "re-acquired" in m.transitions[-1].reason
    assert all(isinstance(tr.as_dict()["t_s"], float) for tr in m.transitions)


def test_phase_machine_rejects_inverted_band():
    with pytest.raises(ValueError, match="hysteresis"):
        PhaseMachine(60.0, 50.0, 0.2, 3.0, 2.0)


# --- terminal stage plan (stationary target, eq. 18 / Fig. 7) -----------------------------------

def _guidance(**kw) -> TerminalGuidance:
    return TerminalGuidance(PAPER_SIM, SalvageParams(rapid_approach_enabled=False, **kw))


def test_align_waits_for_a_stable_heading():
    g = _guidance()
    target = (41.0, 43.0)
    psi_key = math.atan2(43, 41) + math.asin(5.0 / math.hypot(41, 43))
    # Heading error 0.04 rad (< 0.05) but yawing at 0.05 rad/s: not stable.
    for _ in range(50):
        cmd = g.update(VesselState(psi_rad=psi_key - 0.04, r_radps=0.05), target, (0, 0), (0, 0), 0.1)
        assert cmd.stage is Stage.ALIGN and cmd.u_d_mps == 0.0
    # Steady at 0.04 rad: APPROACH after 3 s (29 periods -> still ALIGN, the 30th -> APPROACH).
    g.reset()
    stages = [g.update(VesselState(psi_rad=psi_key - 0.04), target, (0, 0), (0, 0), 0.1).stage
              for _ in range(31)]
    assert stages[28] is Stage.ALIGN and stages[29] is Stage.APPROACH
    # Error 0.06 rad: never.
    g.reset()
    assert all(g.update(VesselState(psi_rad=psi_key - 0.06), target, (0, 0), (0, 0), 0.1).stage
               is Stage.ALIGN for _ in range(100))


def test_three_stage_speed_plan():
    g = _guidance()
    target = (41.0, 43.0)
    psi_key = math.atan2(43, 41) + math.asin(5.0 / math.hypot(41, 43))
    for _ in range(30):
        cmd = g.update(VesselState(psi_rad=psi_key), target, (0, 0), (0, 0), 0.1)
    assert cmd.stage is Stage.APPROACH and cmd.u_d_mps == pytest.approx(1.0) and cmd.reset_controller
    # Far from the circle at 1 m/s: keep approaching.
    nav = VesselState(x_m=10.0, y_m=10.0 * math.tan(psi_key), psi_rad=psi_key, u_mps=1.0)
    cmd = g.update(nav, target, (0, 0), (0, 0), 0.1, stopping_distance_m=4.4)
    assert cmd.stage is Stage.APPROACH and not cmd.brake
    # l_t - R_s <= 0.1 b (the paper's rule): full reverse. On the tangent line, 1.01 m before
    # the tangent point, l_t = sqrt(5^2 + 1.01^2) = 5.10 m.
    kx, ky = tangent_point(0.0, 0.0, *target, 5.0)
    s = math.sqrt(5.1**2 - 25.0)
    ax, ay = kx - s * math.cos(psi_key), ky - s * math.sin(psi_key)
    assert math.hypot(41.0 - ax, 43.0 - ay) == pytest.approx(5.1)
    cmd = g.update(VesselState(x_m=ax, y_m=ay, psi_rad=psi_key, u_mps=1.0), target, (0, 0), (0, 0), 0.1)
    assert cmd.stage is Stage.BRAKE and cmd.brake
    # Brake until the boat would be at rest once released, then hold (heading of the brake start).
    cmd = g.update(VesselState(x_m=ax, y_m=ay, psi_rad=psi_key, u_mps=0.3), target, (0, 0), (0, 0), 0.1,
                   release_speed_mps=0.1)
    assert cmd.brake
    cmd = g.update(VesselState(x_m=ax, y_m=ay, psi_rad=psi_key, u_mps=0.2), target, (0, 0), (0, 0), 0.1,
                   release_speed_mps=-0.01)
    assert cmd.stage is Stage.HOLD and not cmd.brake and cmd.psi_d_rad == pytest.approx(psi_key)
    assert abs(cmd.u_d_mps) <= 0.1 + 1e-12


def test_brake_on_predicted_stopping_distance():
    g = _guidance()
    target = (41.0, 43.0)
    psi_key = math.atan2(43, 41) + math.asin(5.0 / math.hypot(41, 43))
    for _ in range(30):
        g.update(VesselState(psi_rad=psi_key), target, (0, 0), (0, 0), 0.1)
    # 4 m before the tangent point with a 4.4 m stopping distance: brake now.
    d_key = math.sqrt(math.hypot(41, 43) ** 2 - 25.0) - 4.0
    nav = VesselState(x_m=d_key * math.cos(psi_key), y_m=d_key * math.sin(psi_key), psi_rad=psi_key,
                      u_mps=1.0)
    assert g.update(nav, target, (0, 0), (0, 0), 0.1, stopping_distance_m=4.4).brake
    g2 = _guidance(brake_on_stopping_distance=False)
    for _ in range(30):
        g2.update(VesselState(psi_rad=psi_key), target, (0, 0), (0, 0), 0.1)
    assert not g2.update(nav, target, (0, 0), (0, 0), 0.1, stopping_distance_m=4.4).brake


def test_moving_logic_switch_with_hysteresis():
    g = _guidance(water_velocity_model="none")
    nav = VesselState(psi_rad=0.0)
    speeds = [0.0, 0.1, 0.16, 0.12, 0.09, 0.07, 0.1, 0.2]
    moving = [g.update(nav, (20.0, 0.0), (v, 0.0), (0, 0), 0.1).stage is Stage.MOVING for v in speeds]
    assert moving == [False, False, True, True, True, False, False, True]
    # With the target assumed to drift with the water, a drifting target is stationary in the
    # water frame: never the moving logic.
    g2 = _guidance(water_velocity_model="target_drift")
    assert all(g2.update(nav, (20.0, 0.0), (0.5, 0.0), (0.5, 0.0), 0.1).stage is not Stage.MOVING
               for _ in range(10))


def test_moving_speed_law_limits():
    g = _guidance(water_velocity_model="none")
    # Target far ahead on course: positive speed, capped (closing 1 m/s + target 0.5 m/s).
    cmd = g.update(VesselState(psi_rad=0.0), (200.0, -5.0), (0.5, 0.0), (0, 0), 0.1)
    assert cmd.stage is Stage.MOVING
    assert 0.0 < cmd.u_d_mps <= 1.5 + 1e-9
    # Heading error pi/2: the speed-limiting factor (1 - tanh(pi/2) = 0.083) slows it right down.
    cmd2 = g.update(VesselState(psi_rad=math.pi / 2), (200.0, -5.0), (0.5, 0.0), (0, 0), 0.1)
    expected = 1 - math.tanh(abs(math.pi / 2 - cmd2.psi_d_rad))
    assert cmd2.diagnostics["k_barrier"] == pytest.approx(expected, abs=1e-9)
    assert cmd2.u_d_mps < 0.2
    # USV ahead of the key point: slower than the target, never below the reverse cap.
    cmd3 = g.update(VesselState(x_m=40.0, y_m=0.0, psi_rad=0.0), (20.0, -5.0), (0.5, 0.0), (0, 0), 0.1)
    assert -0.1 - 1e-12 <= cmd3.u_d_mps < 0.5


def test_params_validation():
    from usv_salvage.errors import ParameterError

    for bad in ({"workspace_radius_m": -1.0}, {"aux_circle_ratio": 1.5}, {"moving_off_speed_mps": 0.2},
                {"rapid_resume_lengths": 9.0}, {"water_velocity_model": "wet"}, {"bearing_frame": "north"},
                {"speed_feedforward": 1}, {"k_pt_1ps": float("nan")}):
        with pytest.raises(ParameterError):
            SalvageParams(**bad)
    with pytest.raises(ParameterError, match="reinit_after_rejections"):
        EstimatorParams(reinit_after_rejections=0)
    assert SalvageParams().aux_radius_m == pytest.approx(5.0)
    assert SalvageParams().brake_margin_m(PAPER_SIM) == pytest.approx(0.15)
    assert isinstance(PAPER_SIM, VesselParams)


# --- estimator ---------------------------------------------------------------------------------

def _track(speed_mps: float, seed: int, seconds: float = 40.0, bearing_std=0.01, range_std=0.1):
    rng = np.random.default_rng(seed)
    est = TargetEstimator(EstimatorParams(bearing_std_rad=bearing_std, range_std_m=range_std))
    speeds = []
    for k in range(int(seconds / 0.1)):
        t = k * 0.1
        xt, yt = 20.0 + speed_mps * t, 0.0
        b = math.atan2(yt, xt) + bearing_std * rng.standard_normal()
        r = math.hypot(xt, yt) + range_std * rng.standard_normal()
        est.predict(0.1)
        est.update(0.0, 0.0, b, r)
        speeds.append(est.speed_mps)
    return est, np.array(speeds)


def test_estimator_velocity_converges_with_noise():
    est, speeds = _track(0.5, seed=1)
    assert abs(speeds[100:] - 0.5).max() < 0.05          # within 0.05 m/s after 10 s
    x, y = est.position_m
    assert math.hypot(x - (20.0 + 0.5 * 39.9), y) < 0.3
    # A stationary target with the same noise stays well below the moving threshold (0.15 m/s).
    _, still = _track(0.0, seed=2)
    assert still[50:].max() < 0.1


def test_estimator_gate_and_reinit():
    est = TargetEstimator()
    for _ in range(20):
        est.predict(0.1)
        assert est.update(0.0, 0.0, 0.0, 20.0)
    est.predict(0.1)
    assert not est.update(0.0, 0.0, 0.0, 40.0)            # 20 m jump: outlier
    assert est.position_m[0] == pytest.approx(20.0, abs=0.01)
    est.predict(0.1)
    assert not est.update(0.0, 0.0, 0.0, 40.0)
    est.predict(0.1)
    assert est.update(0.0, 0.0, 0.0, 40.0)                # third in a row: restart there
    assert est.position_m[0] == pytest.approx(40.0)


def test_predicted_intercept_and_plan_end():
    px, py, t = predicted_intercept(0.0, 0.0, (300.0, 0.0), (0.0, 0.4), 5.0)
    assert t == pytest.approx(math.hypot(px, py) / 5.0, rel=1e-3)
    assert py == pytest.approx(0.4 * t, rel=1e-9) and px == 300.0
    x, y, h = plan_end_pose(0.0, 0.0, (300.0, 0.0), (0.0, 0.0), 5.0, 5.0)
    assert math.hypot(x - 300.0, y) == pytest.approx(5.0, rel=1e-9)   # on the auxiliary circle
    assert h == pytest.approx(math.asin(5.0 / 300.0), rel=1e-9)        # the tangent heading


def test_table1_speed_loop_is_slow_and_underdamped():
    """Why terminal tracking shapes the speed channel (salvage/speed.py): a 0 -> 0.5 m/s step with
    the Table 1 PID overshoots to ~0.62 m/s about 60 s later; the same change as the terminal
    phases command it (slewed reference + thrust feed-forward) settles without that overshoot."""
    from usv_salvage.controller import HeadingSpeedController
    from usv_salvage.model import actuate_propeller, advance_state
    from usv_salvage.salvage import SpeedSlew, max_thrust_accel_mps2, thrust_feedforward_rps

    p = PAPER_SIM.as_array()
    accel = 0.5 * max_thrust_accel_mps2(PAPER_SIM)

    def run(shaped: bool) -> np.ndarray:
        ctrl = HeadingSpeedController(PAPER_SIM)
        slew = SpeedSlew(accel, accel)
        slew.reset(0.0)
        x = np.zeros(6)
        n_l = n_r = 0.0
        u = []
        for _ in range(800):
            u_ref = slew.step(0.5, 0.1) if shaped else 0.5
            cmd = ctrl.step(u_ref, 0.0, x[3], x[2], 0.1)
            ff = thrust_feedforward_rps(u_ref, slew.rate_mps2, p) if shaped else 0.0
            n_l = actuate_propeller(cmd.n_left_rps + ff, n_l, p, 0.1)
            n_r = actuate_propeller(cmd.n_right_rps + ff, n_r, p, 0.1)
            advance_state(x, n_l, n_r, p, 0.0, 0.0, 0.1, 5, x)
            u.append(x[3])
        return np.array(u)

    plain = run(False)
    assert plain.max() == pytest.approx(0.62, abs=0.02) and 50.0 < 0.1 * plain.argmax() < 75.0
    shaped = run(True)
    assert shaped.max() < 0.55 and abs(shaped[-1] - 0.5) < 0.02
