"""Conventions at the edge (frames), the skid-steer mixer inversion, the target feed, time sync."""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from usv_salvage.errors import ParameterError
from usv_salvage.onwater import AutopilotConfig, Datum, TargetFeed, rc_override_for, skid_steer_servo_outputs
from usv_salvage.onwater import frames as fr
from usv_salvage.onwater.navigation import TimeSync

angles = st.floats(-10.0, 10.0)


def test_local_frame_is_east_north_about_the_datum():
    d = Datum(59.4370, 24.7536)
    assert d.to_local(59.4370, 24.7536) == pytest.approx((0.0, 0.0), abs=1e-9)
    x, y = d.to_local(59.4370 + 100 / 111_000, 24.7536)  # ~100 m north
    assert abs(x) < 0.01 and y == pytest.approx(100.0, rel=0.01)
    x, y = d.to_local(59.4370, 24.7536 + 0.001)  # east
    assert x > 50 and abs(y) < 0.01
    lat, lon = d.to_geodetic(123.4, -56.7)
    assert d.to_local(lat, lon) == pytest.approx((123.4, -56.7), abs=1e-6)


def test_datum_and_positions_are_validated():
    with pytest.raises(ParameterError, match="lat_deg"):
        Datum(91.0, 0.0)
    with pytest.raises(ParameterError, match="datum"):
        Datum.parse("59.4,abc")
    assert Datum.parse("59.4, 24.7").lon_deg == 24.7


@settings(deadline=None)
@given(angles)
def test_compass_and_psi_are_inverse(h):
    psi = fr.compass_to_psi(h)
    assert -math.pi < psi <= math.pi
    assert math.cos(fr.psi_to_compass(psi) - h) == pytest.approx(1.0)
    assert 0.0 <= fr.psi_to_compass(psi) < 2 * math.pi


def test_compass_cardinal_points():
    assert fr.compass_to_psi(0.0) == pytest.approx(math.pi / 2)  # north
    assert fr.compass_to_psi(math.pi / 2) == pytest.approx(0.0)  # east
    assert fr.psi_to_compass(math.pi) == pytest.approx(1.5 * math.pi)  # west = 270 deg
    assert fr.ned_yaw_rate_to_r(0.1) == -0.1  # clockwise = starboard


@settings(deadline=None)
@given(st.floats(-5, 5), st.floats(-5, 5), angles)
def test_ned_velocity_to_body_round_trip(u, v, psi):
    vn, ve = fr.body_to_ned_velocity(u, v, psi)
    assert fr.ned_velocity_to_body(vn, ve, psi) == pytest.approx((u, v), abs=1e-9)


def test_body_velocity_examples():
    # heading north (psi = pi/2), moving north at 2 m/s -> u = 2; drifting east -> v < 0 (starboard)
    assert fr.ned_velocity_to_body(2.0, 0.0, math.pi / 2) == pytest.approx((2.0, 0.0))
    assert fr.ned_velocity_to_body(0.0, 1.0, math.pi / 2) == pytest.approx((0.0, -1.0))


@settings(deadline=None)
@given(angles, angles)
def test_bow_bearings_clockwise(b, psi):
    g = fr.bow_bearing_to_global(b, psi)
    assert math.cos(fr.global_to_bow_bearing(g, psi) - b) == pytest.approx(1.0)


def test_bow_bearing_example():
    # boat heading east, target 90 deg to starboard (clockwise) is to the south
    assert fr.bow_bearing_to_global(math.pi / 2, 0.0) == pytest.approx(-math.pi / 2)


# --- mixer ------------------------------------------------------------------------------------------

CFGS = [
    AutopilotConfig(),
    AutopilotConfig(pilot_steer_type=3),
    AutopilotConfig(pilot_steer_type=1),
    AutopilotConfig(rc_dead_zone_us=0, servo_min_us=1100, servo_max_us=1900),
]


@pytest.mark.parametrize("cfg", CFGS, ids=["type0", "type3", "paddles", "dz0-servo1100"])
@settings(max_examples=300, deadline=None)
@given(st.floats(-15, 15), st.floats(-15, 15))
def test_mixer_inversion_reproduces_the_propeller_commands(cfg, n_l, n_r):
    """Forward ArduPilot model (RC -> pilot input -> mixer -> servo) of the inverse = the command,
    to the control values' resolution (1 % throttle, 1 us steering)."""
    rc = rc_override_for(n_l, n_r, 15.0, cfg)
    m_l, m_r = skid_steer_servo_outputs(rc.steering_pwm_us, rc.throttle_pwm_us, cfg)
    want_l = cfg.motor_for_servo_pwm(cfg.servo_pwm_for(n_l, 15.0), False)
    want_r = cfg.motor_for_servo_pwm(cfg.servo_pwm_for(n_r, 15.0), False)
    tol = 0.012
    assert m_l == pytest.approx(want_l, abs=tol) and m_r == pytest.approx(want_r, abs=tol)
    assert 1000 <= rc.steering_pwm_us <= 2000 and 1000 <= rc.throttle_pwm_us <= 2000


def test_mixer_examples_default_calibration():
    cfg = AutopilotConfig()
    rc = rc_override_for(0.0, 0.0, 15.0, cfg)
    assert (rc.steering_pwm_us, rc.throttle_pwm_us) == (1500, 1500)
    rc = rc_override_for(7.5, 7.5, 15.0, cfg)  # half ahead both: servo 1750 us
    assert rc.steering_pwm_us == 1500 and rc.servo_left_us == pytest.approx(1750, abs=5)
    rc = rc_override_for(-7.5, -15.0, 15.0, cfg)  # astern, left weaker: steering flipped (type 0)
    assert rc.motor_left == pytest.approx(-0.5, abs=0.011) and rc.motor_right == pytest.approx(
        -1.0, abs=0.011
    )
    assert rc.steering_pwm_us < 1500  # s = +0.25 sent as -0.25 because the throttle is negative
    rc3 = rc_override_for(-7.5, -15.0, 15.0, AutopilotConfig(pilot_steer_type=3))
    assert rc3.steering_pwm_us > 1500


def test_table_calibration_and_validation():
    cfg = AutopilotConfig.from_mapping({"n_rps": [-10, 0, 10], "pwm_us": [1100, 1500, 1900]})
    assert cfg.servo_pwm_for(5.0, 10.0) == pytest.approx(1700.0)
    assert cfg.servo_pwm_for(50.0, 10.0) == 1900.0
    with pytest.raises(ParameterError, match="pwm_us"):
        AutopilotConfig.from_mapping({"n_rps": [0, 1]})
    with pytest.raises(ParameterError, match="increasing"):
        AutopilotConfig.from_mapping({"n_rps": [0, 0], "pwm_us": [1, 2]})
    with pytest.raises(ParameterError, match="bogus"):
        AutopilotConfig.from_mapping({"bogus": 1})
    with pytest.raises(ParameterError, match="left_servo"):
        AutopilotConfig.from_mapping({"left_servo": 0})
    assert AutopilotConfig().expected_parameters()["SERVO1_FUNCTION"] == 73


# --- target feed ------------------------------------------------------------------------------------

NOW = 1_752_000_000.0
BAD = [
    (b"\xff\xfe", "not_json"),
    (b"{not json", "not_json"),
    (b"[1, 2]", "not_object"),
    (b"x" * 5000, "too_large"),
    (json.dumps({"bearing_deg": 1, "range_m": 2}).encode(), "bad_time"),
    (json.dumps({"time_s": "now", "bearing_deg": 1, "range_m": 2}).encode(), "bad_time"),
    (b'{"time_s": NaN, "bearing_deg": 1, "range_m": 2}', "bad_time"),
    (json.dumps({"time_s": NOW, "bearing_deg": 1}).encode(), "incomplete"),
    (json.dumps({"time_s": NOW}).encode(), "incomplete"),
    (
        json.dumps({"time_s": NOW, "bearing_deg": 1, "range_m": 2, "lat_deg": 1, "lon_deg": 2}).encode(),
        "ambiguous",
    ),
    (json.dumps({"time_s": NOW, "bearing_deg": 1, "range_m": 2, "speed": 3}).encode(), "ambiguous"),
    (json.dumps({"time_s": NOW, "bearing_deg": "1", "range_m": 2}).encode(), "bad_value"),
    (b'{"time_s": 1752000000.0, "bearing_deg": Infinity, "range_m": 2}', "bad_value"),
    (json.dumps({"time_s": NOW, "bearing_deg": 1, "range_m": -2}).encode(), "out_of_range"),
    (json.dumps({"time_s": NOW, "bearing_deg": 400, "range_m": 2}).encode(), "out_of_range"),
    (json.dumps({"time_s": NOW, "lat_deg": 91, "lon_deg": 2}).encode(), "out_of_range"),
    (json.dumps({"time_s": NOW - 5, "bearing_deg": 1, "range_m": 2}).encode(), "too_old"),
    (json.dumps({"time_s": NOW + 5, "bearing_deg": 1, "range_m": 2}).encode(), "from_future"),
    (b"[" * 100000, "too_large"),
    (b"[" * 4000, "not_json"),
]


@pytest.mark.parametrize("payload,reason", BAD, ids=[r for _p, r in BAD])
def test_feed_rejects_with_a_counted_reason(payload, reason):
    feed = TargetFeed()
    assert feed.submit(payload, NOW) is None
    assert feed.rejected[reason] == 1 and feed.accepted == 0 and feed.take() is None


def test_feed_accepts_both_forms_keeps_the_newest_and_rejects_out_of_order():
    feed = TargetFeed()
    a = feed.submit_bearing_range(NOW - 0.2, 10.0, 30.0, NOW)
    assert a is not None and a.age_s == pytest.approx(0.2) and a.is_polar
    b = feed.submit(json.dumps({"time_s": NOW - 0.1, "lat_deg": 59.4, "lon_deg": 24.7}), NOW)
    assert b is not None and not b.is_polar
    assert feed.take() is b and feed.take() is None
    assert feed.submit_bearing_range(NOW - 0.3, 1.0, 1.0, NOW) is None
    assert feed.rejected["out_of_order"] == 1
    assert feed.counters()["accepted"] == 2


@settings(max_examples=200, deadline=None)
@given(
    st.one_of(
        st.binary(max_size=300),
        st.text(max_size=300),
        st.dictionaries(
            st.text(max_size=12),
            st.one_of(st.none(), st.floats(), st.text(max_size=5), st.integers()),
            max_size=6,
        ),
    )
)
def test_feed_never_raises(payload):
    feed = TargetFeed()
    feed.submit(payload, NOW)
    assert feed.accepted + sum(feed.rejected.values()) == 1


def test_time_sync_offset_is_the_least_delayed_message():
    ts = TimeSync(window_s=1.0)
    for k, delay in enumerate([0.05, 0.02, 0.08, 0.03]):
        ts.update(10.0 + 0.1 * k, 100.0 + 0.1 * k + delay)
    assert ts.offset_s == pytest.approx(90.02)
    # a late message shows its age: it is mapped to when it was measured
    assert 100.5 - ts.update(10.0, 100.5) == pytest.approx(0.48)


# --- clocks -----------------------------------------------------------------------------------------


def test_stepped_clock_advances_the_world_only_when_sleeping():
    from usv_salvage.onwater.clock import STEPPED_EPOCH_UNIX_S, ScaledClock, SteppedClock

    seen = []
    c = SteppedClock(seen.append)
    assert c.now() == 0.0 and c.unix_s() == STEPPED_EPOCH_UNIX_S and c.scale == 1.0
    c.sleep_until(0.1)
    c.spend(0.05)  # simulated work: time moves, the world does not
    c.sleep_until(0.12)  # already past: nothing to run
    c.sleep_until(0.3)
    assert seen == [0.1, 0.3] and c.now() == 0.3
    with pytest.raises(ParameterError, match="time_scale"):
        ScaledClock(0.0)
    assert ScaledClock(10.0).scale == 10.0
