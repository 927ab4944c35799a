"""Key-point geometry (eqs. 18-19), the speed-limiting factor, and the speed-channel helpers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from usv_salvage.params import PAPER_EXPERIMENT, PAPER_SIM
from usv_salvage.salvage import keypoint as kp
from usv_salvage.salvage.speed import speed_after_release_mps, stopping_distance_m, thrust_feedforward_rps


def test_tangent_point_by_hand():
    # USV at the origin, target 10 m east, R_s = 5 m: the tangent leaves the bearing by
    # asin(5/10) = 30 deg counter-clockwise, touches the circle sqrt(100 - 25) m away.
    psi_d = kp.stationary_heading(0.0, 10.0, 5.0)
    assert psi_d == pytest.approx(math.pi / 6, abs=1e-12)
    xk, yk = kp.tangent_point(0.0, 0.0, 10.0, 0.0, 5.0)
    d = math.sqrt(75.0)
    assert (xk, yk) == pytest.approx((d * math.cos(math.pi / 6), d * math.sin(math.pi / 6)), abs=1e-12)
    assert (xk, yk) == pytest.approx((7.5, 4.330127018922193), abs=1e-12)
    assert math.hypot(xk - 10.0, yk) == pytest.approx(5.0, abs=1e-12)
    # Tangent: the radius at the key point is perpendicular to the line of sight.
    assert (xk - 10.0) * xk + yk * yk == pytest.approx(0.0, abs=1e-9)


def test_tangent_side_leaves_the_target_to_starboard():
    for bearing in np.linspace(-3.0, 3.0, 13):
        l_t = 30.0
        xt, yt = l_t * math.cos(bearing), l_t * math.sin(bearing)
        psi_d = kp.stationary_heading(bearing, l_t, 5.0)
        _, yb = kp.body_offset(0.0, 0.0, psi_d, xt, yt)
        assert yb < 0.0  # starboard is the body's -y side
        xk, yk = kp.tangent_point(0.0, 0.0, xt, yt, 5.0)
        xb, yb = kp.body_offset(xk, yk, psi_d, xt, yt)
        assert xb == pytest.approx(0.0, abs=1e-9) and yb == pytest.approx(-5.0, abs=1e-9)  # abeam


def test_paper_stationary_case_heading():
    # Fig. 16: USV (0, 0), target (41, 43): atan2(43, 41) + asin(5 / 59.4) = 0.893 rad.
    l_t = math.hypot(41.0, 43.0)
    assert l_t == pytest.approx(59.41, abs=0.01)
    psi_d = kp.stationary_heading(math.atan2(43.0, 41.0), l_t, 5.0)
    assert psi_d == pytest.approx(math.atan2(43, 41) + math.asin(5 / 59.4), abs=2e-4)
    assert psi_d == pytest.approx(0.893, abs=1e-3)


def test_inside_the_auxiliary_circle():
    # asin undefined: continuous limit psi_t + pi/2 (target abeam to starboard), key point = own position.
    assert kp.stationary_heading(0.3, 4.0, 5.0) == pytest.approx(0.3 + math.pi / 2)
    assert kp.stationary_heading(0.3, 5.0, 5.0) == pytest.approx(0.3 + math.pi / 2)
    assert kp.stationary_heading(0.3, 5.0 + 1e-9, 5.0) == pytest.approx(0.3 + math.pi / 2, abs=1e-3)
    assert kp.tangent_point(1.0, 2.0, 3.0, 2.0, 5.0) == (1.0, 2.0)
    assert math.isfinite(kp.stationary_heading(0.0, 0.0, 5.0))


def test_target_behind_the_usv_is_a_large_heading_error():
    # Target dead astern: the key heading is astern too; the plan turns in place first (u_d = 0).
    psi_d = kp.stationary_heading(math.pi, 40.0, 5.0)
    assert abs(psi_d) > 2.5


def test_moving_keypoint_rotates_velocity_ccw():
    assert kp.moving_keypoint(20.0, 0.0, 0.0, 5.0) == pytest.approx((20.0, 5.0))           # east -> north
    assert kp.moving_keypoint(20.0, 0.0, math.pi / 2, 5.0) == pytest.approx((15.0, 0.0))   # north -> west
    # The target is then on the starboard side of a USV at the key point heading with it.
    for course in np.linspace(-3.0, 3.0, 7):
        xk, yk = kp.moving_keypoint(0.0, 0.0, course, 5.0)
        _, yb = kp.body_offset(xk, yk, course, 0.0, 0.0)
        assert yb == pytest.approx(-5.0)


def test_moving_aim_point():
    # Behind the key point on its line: aim `lookahead` ahead of it; lookahead 0 = eq. 19 exactly.
    xk, yk = 20.0, 5.0
    assert kp.moving_aim_point(0.0, 5.0, xk, yk, 0.0, 6.0) == pytest.approx((26.0, 5.0))
    assert kp.moving_heading(0.0, 5.0, xk, yk, 0.0, 0.0) == pytest.approx(math.atan2(0.0, 20.0))
    # Off the line, the intercept is at most 45 deg (lookahead >= cross-track offset).
    ax, ay = kp.moving_aim_point(0.0, -15.0, xk, yk, 0.0, 6.0)
    assert (ax, ay) == pytest.approx((40.0, 5.0))
    assert kp.moving_heading(0.0, -15.0, xk, yk, 0.0, 6.0) == pytest.approx(math.atan2(20.0, 40.0))
    # Ahead of the key point: the aim point stays ahead of the USV (it never turns back).
    ax, _ = kp.moving_aim_point(30.0, 5.0, xk, yk, 0.0, 6.0)
    assert ax == pytest.approx(36.0)
    assert kp.moving_heading(30.0, 5.0, xk, yk, 0.0, 6.0) == pytest.approx(0.0)


def test_projected_distance_error_sign():
    # Heading straight at the key point: the distance; past it: negative.
    assert kp.projected_distance_error(0.0, 0.0, 10.0, 0.0, 0.0) == pytest.approx(10.0)
    assert kp.projected_distance_error(12.0, 0.0, 10.0, 0.0, 0.0) == pytest.approx(-2.0)
    assert kp.paper_distance_error(12.0, 5.0) == pytest.approx(7.0)


def test_speed_limit_factor_shape():
    f = kp.speed_limit_factor
    assert f(0.0, 1.0) == 1.0
    assert f(3.0, 1.0) < 0.01 and f(math.pi, 1.0) < 0.004
    errors = np.linspace(0.0, math.pi, 200)
    values = np.array([f(e, 1.0) for e in errors])
    assert np.all(np.diff(values) < 0.0)           # strictly decreasing in |psi~|
    assert np.all((values > 0.0) & (values <= 1.0))
    # A wider scale limits less.
    assert f(0.5, 2.0) > f(0.5, 1.0)


@settings(max_examples=50, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(0.05, 3.0))
def test_speed_limit_factor_symmetric(e, scale):
    assert kp.speed_limit_factor(e, scale) == kp.speed_limit_factor(-e, scale)


@settings(max_examples=40, deadline=None)
@given(st.floats(-50, 50), st.floats(-50, 50), st.floats(-math.pi, math.pi), st.floats(0.5, 10.0))
def test_tangent_point_on_circle_and_tangent(xt, yt, psi_any, r_s):
    l_t = math.hypot(xt, yt)
    xk, yk = kp.tangent_point(0.0, 0.0, xt, yt, r_s)
    if l_t <= r_s:
        assert (xk, yk) == (0.0, 0.0)
        return
    assert math.hypot(xk - xt, yk - yt) == pytest.approx(r_s, rel=1e-9, abs=1e-9)
    assert (xk - xt) * xk + (yk - yt) * yk == pytest.approx(0.0, abs=1e-7 * max(1.0, l_t * l_t))


def test_hull_geometry():
    L, b = PAPER_SIM.length_m, PAPER_SIM.beam_m
    assert kp.inside_hull(0.0, 0.0, 0.0, 2.9, 0.7, L, b)
    assert not kp.inside_hull(0.0, 0.0, 0.0, 3.1, 0.0, L, b)
    assert not kp.inside_hull(0.0, 0.0, math.pi / 2, 2.9, 0.0, L, b)  # rotated: now beam-wise
    assert kp.hull_clearance(0.0, -1.75, L, b) == pytest.approx(1.0)
    assert kp.hull_clearance(4.0, 1.75, L, b) == pytest.approx(math.sqrt(2.0))
    assert kp.in_starboard_workspace(0.0, 0.0, 0.0, 1.0, -3.0, 6.25)
    assert not kp.in_starboard_workspace(0.0, 0.0, 0.0, 1.0, 3.0, 6.25)      # port
    assert not kp.in_starboard_workspace(0.0, 0.0, 0.0, 1.0, -7.0, 6.25)     # too far
    # Moving point: clearance shrinks on a collision course.
    assert kp.predicted_clearance(0.0, -5.0, 0.0, 0.5, L, b, 10.0, 20) == pytest.approx(0.0)
    assert kp.predicted_clearance(0.0, -5.0, 0.0, -0.5, L, b, 10.0, 20) == pytest.approx(4.25)


def test_thrust_feedforward_balances_drag():
    p = PAPER_SIM.as_array()
    for u in (0.5, 1.0, 2.0):
        n = thrust_feedforward_rps(u, 0.0, p)
        assert PAPER_SIM.steady_speed_mps(n) == pytest.approx(u, rel=1e-12)
    assert thrust_feedforward_rps(-0.1, 0.0, p) < 0.0
    assert thrust_feedforward_rps(1.0, 0.1, p) > thrust_feedforward_rps(1.0, 0.0, p)
    assert thrust_feedforward_rps(100.0, 0.0, p) == PAPER_SIM.n_max_rps


def test_stopping_prediction():
    p = PAPER_SIM.as_array()
    d1 = stopping_distance_m(1.0, 3.3, 3.3, p, 0.05)
    assert 3.0 < d1 < 6.0   # ~4.4 m: the propellers need ~3.6 s to reverse
    assert stopping_distance_m(0.5, 3.3, 3.3, p, 0.05) < d1
    assert stopping_distance_m(0.0, 3.3, 3.3, p, 0.05) == 0.0
    assert stopping_distance_m(1.0, 3.3, 3.3, PAPER_EXPERIMENT.as_array(), 0.05) > 10.0  # heavy boat
    # Released from full reverse at rest, the boat backs up: the brake must end earlier.
    assert speed_after_release_mps(0.0, -15.0, -15.0, p, 0.05) == pytest.approx(-0.24, abs=0.03)
    assert speed_after_release_mps(0.24, -15.0, -15.0, p, 0.05) == pytest.approx(0.0, abs=0.03)
