"""The real-boat controllers cannot be poisoned (issue 10): every input is validated before any
state changes, a later good input always works, one exception type, picklable errors.

The contract is `salvage.inputs` (`CheckedController`), shared by both salvage controllers, so
the tests of it run over both: "predictive" (`PredictiveSalvageController`, the default
`SalvageController`) and "paper" (`PaperSalvageController`, the published STT)."""

from __future__ import annotations

import copy
import math
import pickle
from collections import namedtuple
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from usv_salvage.errors import (
    DivergenceError,
    MeasurementError,
    OptionError,
    ParameterError,
    PathError,
    ScenarioError,
    StateError,
)
from usv_salvage.limits import StateLimits
from usv_salvage.params import PAPER_EXPERIMENT, PAPER_SIM
from usv_salvage.salvage import (
    MissionSettings,
    PaperSalvageController,
    PredictiveSalvageController,
    SalvageController,
    SalvageParams,
)
from usv_salvage.salvage.inputs import ControlClock, InputLimits, check_navigation, check_observation
from usv_salvage.types import ControlOutput, PropellerCommand, VesselState

Nav = namedtuple("Nav", "x_m y_m psi_rad u_mps v_mps r_radps")
LIM = StateLimits.for_vessel(PAPER_SIM)
KINDS = ("predictive", "paper")


def make(kind: str, rapid: bool = True, vessel=PAPER_SIM, **kw):
    """A controller of either kind on paper-sim (6.25 m workspace); `rapid` only matters to the
    paper's STT (the predictive one has no switch: near targets start in terminal tracking)."""
    if kind == "paper":
        return PaperSalvageController(vessel, SalvageParams(rapid_approach_enabled=rapid, **kw))
    return PredictiveSalvageController(vessel, MissionSettings(workspace_radius_m=6.25, **kw))


def phase_of(ctrl) -> str:
    return getattr(ctrl.phase, "value", ctrl.phase)


def test_the_default_controller_is_the_predictive_one():
    assert SalvageController is PredictiveSalvageController


def finite(out) -> bool:
    vals = [out.propellers.n_left_rps, out.propellers.n_right_rps, out.psi_d_rad, out.u_d_mps,
            *out.diagnostics.values()]
    return all(math.isfinite(v) for v in vals)


def within_limits(out, vessel=PAPER_SIM) -> bool:
    return (abs(out.propellers.n_left_rps) <= vessel.n_max_rps
            and abs(out.propellers.n_right_rps) <= vessel.n_max_rps)


def rapid_controller(kind: str):
    """A controller in the rapid approach (target 300 m away, heading straight at it)."""
    ctrl = make(kind)
    for k in range(30):
        ctrl.update(0.1 * k, VesselState(), 0.0, 300.0)
    assert phase_of(ctrl) == "rapid_approach"
    return ctrl


def good_calls(ctrl, t0: float, n: int = 20):
    """n good calls after t0; every one must work."""
    out = None
    for k in range(n):
        out = ctrl.update(t0 + 0.1 * (k + 1), VesselState(), 0.0, 300.0)
        assert finite(out) and within_limits(out)
    return out


# --- the cases listed in issue 10 --------------------------------------------------------------

@pytest.mark.parametrize("kind", KINDS)
def test_a_5e_324_step_is_rejected_and_changes_nothing(kind):
    ctrl = rapid_controller(kind)
    t_prev = ctrl.clock.stamp_prev_s
    before = pickle.dumps(ctrl)          # every bit of the controller's state
    with pytest.raises(MeasurementError, match="dt_s"):
        ctrl.update(t_prev + 5e-324, VesselState(), 0.0, 300.0)
    with pytest.raises(MeasurementError, match="dt_s"):
        ctrl.update(t_prev + 1.0, VesselState(), 0.0, 300.0, dt_s=5e-324)
    assert pickle.dumps(ctrl) == before and ctrl.clock.stamp_prev_s == t_prev
    good_calls(ctrl, t_prev)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize(("field", "value"), [
    ("x_m", -1e300), ("y_m", 2e7), ("psi_rad", 1e300), ("u_mps", 1e6), ("v_mps", -50.0),
    ("r_radps", 300.0), ("u_mps", np.inf), ("r_radps", np.nan), ("x_m", 10**400),
])
def test_absurd_own_state_is_rejected_in_the_rapid_approach_and_leaves_it_working(kind, field, value):
    ctrl = rapid_controller(kind)
    t = ctrl.clock.stamp_prev_s
    nav = dict.fromkeys(Nav._fields, 0.0)
    nav[field] = value
    for k in range(5):   # repeatedly, as a stuck sensor would
        with pytest.raises(MeasurementError) as info:
            ctrl.update(t + 0.1 * (k + 1), Nav(**nav), 0.0, 300.0)
        assert info.value.field == f"nav.{field}"
    assert phase_of(ctrl) == "rapid_approach"
    good_calls(ctrl, t + 0.5, 50)


@pytest.mark.parametrize("kind", KINDS)
def test_float32_and_other_real_numbers_are_accepted(kind):
    ctrl = make(kind, rapid=False)
    ref = make(kind, rapid=False)
    for k in range(30):
        b, r = 0.3, 20.0 - 0.1 * k
        nav32 = Nav(*(np.float32(v) for v in (1.0, 2.0, 0.5, 0.25, 0.0, 0.01)))
        out = ctrl.update(np.float32(0.5 * k), nav32, np.float32(b), np.float32(r))
        want = ref.update(float(np.float32(0.5 * k)), Nav(*(float(v) for v in nav32)),
                          float(np.float32(b)), float(np.float32(r)))
        assert out.diagnostics["target_seen"] == 1.0 and out.diagnostics["obs_rejected"] == 0.0
        assert out.propellers == want.propellers
    # numpy integers, Fractions and plain ints too
    out = ctrl.update(Fraction(31, 2), Nav(np.int64(1), 2, Fraction(1, 2), np.float16(0.25), 0, 0),
                      Fraction(3, 10), np.int32(17))
    assert out.diagnostics["target_seen"] == 1.0 and out.diagnostics["obs_rejected"] == 0.0


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("bad", [True, "1.0", None, [1.0], np.bool_(True), complex(1, 0), object()])
def test_non_numbers_are_rejected_with_the_field(kind, bad):
    ctrl = make(kind, rapid=False)
    ctrl.update(0.0, VesselState(), 0.3, 20.0)
    with pytest.raises(MeasurementError) as info:
        ctrl.update(0.1, Nav(0.0, 0.0, bad, 0.0, 0.0, 0.0), 0.3, 20.0)
    assert info.value.field == "nav.psi_rad"
    out = ctrl.update(0.1, VesselState(), bad, 20.0)      # a bad bearing is a rejection
    assert out.diagnostics["obs_rejected"] == 1.0 and ctrl.last_rejection.field == "target_bearing_rad"


@pytest.mark.parametrize("kind", KINDS)
def test_a_nav_object_that_raises_or_lacks_fields_is_a_measurement_error(kind):
    class Broken:
        @property
        def x_m(self):
            raise RuntimeError("driver crashed")

    ctrl = make(kind, rapid=False)
    for nav in (Broken(), object(), None, (0.0,) * 6):
        with pytest.raises(MeasurementError, match="nav.x_m"):
            ctrl.update(0.0, nav, 0.3, 20.0)
    assert finite(ctrl.update(0.0, VesselState(), 0.3, 20.0))


@pytest.mark.parametrize("kind", KINDS)
def test_a_backwards_clock_is_one_rejected_call_then_a_new_time_base(kind):
    ctrl = make(kind, rapid=False, capture_confirm_s=3.0)
    for k in range(1000):
        ctrl.update(1000.0 + 0.1 * k, VesselState(), 0.3, 20.0)
    internal = ctrl.clock.t_prev_s
    with pytest.raises(MeasurementError, match="backwards"):
        ctrl.update(3.0, VesselState(), 0.3, 20.0)            # the time source restarted
    out = ctrl.update(3.1, VesselState(), 0.3, 20.0)          # works at once: no lock-out
    assert finite(out)
    # The controller's own clock (its timers) kept running forward by the 0.1 s.
    assert ctrl.clock.t_prev_s == pytest.approx(internal + 0.1, abs=1e-9)
    for k in range(2, 50):
        assert finite(ctrl.update(3.0 + 0.1 * k, VesselState(), 0.3, 20.0))


def test_a_stall_is_rejected_then_measured_from_the_late_stamp():
    clock = ControlClock(1e-3, 1.0, 0.1)
    clock.commit(clock.tick(0.0))
    with pytest.raises(MeasurementError, match="dt_s"):
        clock.tick(7.0)
    tick = clock.tick(7.1)
    assert tick.dt_s == pytest.approx(0.1) and tick.t_s == pytest.approx(7.1)


def test_clock_rejections_never_lock_out():
    clock = ControlClock(1e-3, 1.0, 0.1)
    clock.commit(clock.tick(100.0))
    for bad in (100.0, 100.0 + 1e-12, float("nan"), 1e300, "t", -1e12, 5.0, 1e6):
        with pytest.raises(MeasurementError):
            clock.tick(bad)
        base = clock.stamp_prev_s
        tick = clock.tick(base + 0.1)          # the documented next good stamp
        clock.commit(tick)


@pytest.mark.parametrize("kind", KINDS)
def test_nan_in_from_array_is_caught_by_the_readme_pattern(kind):
    ctrl = make(kind, rapid=False)
    state = np.array([0.0, np.nan, 0.0, 0.0, 0.0, 0.0])
    try:
        ctrl.update(0.0, VesselState.from_array(state), 0.3, 20.0)
        raise AssertionError("no error")
    except MeasurementError as exc:         # the README's try/except
        assert isinstance(exc, StateError) and exc.field == "y_m"
    for bad in ([0.0] * 5, "abc", [[0.0] * 6]):
        with pytest.raises(MeasurementError):
            VesselState.from_array(bad)
    with pytest.raises(ParameterError):          # still a ParameterError for scenario code
        VesselState(x_m=float("inf"))


@pytest.mark.parametrize("kind", KINDS)
def test_update_raises_nothing_but_measurement_error_for_bad_frames_and_times(kind):
    ctrl = make(kind, rapid=False)
    for kwargs in ({"bearing_frame": "ned"}, {"bearing_frame": 3}, {"dt_s": "0.1"},
                   {"dt_s": -1.0}, {"dt_s": 2.0}):
        with pytest.raises(MeasurementError):
            ctrl.update(0.0, VesselState(), 0.3, 20.0, **kwargs)
    assert finite(ctrl.update(0.0, VesselState(), 0.3, 20.0))


@pytest.mark.parametrize("kind", KINDS)
def test_an_outlier_is_reported_as_code_5_and_a_later_good_call_works(kind):
    ctrl = make(kind, rapid=False)
    for k in range(60):
        out = ctrl.update(0.1 * k, VesselState(), 0.3, 20.0)
    out = ctrl.update(6.0, VesselState(), -2.5, 200.0)       # 180 m off the settled estimate
    assert out.diagnostics["reject_code"] == 5.0 and out.diagnostics["obs_rejected"] == 1.0
    assert ctrl.last_rejection.field == "target"
    out = ctrl.update(6.1, VesselState(), 0.3, 20.0)
    assert out.diagnostics["reject_code"] == 0.0 and ctrl.last_rejection is None


def _bad_output(*_args):
    return ControlOutput(PropellerCommand(math.nan, 0.0, False), 0.0, 0.0, "waiting", {})


def _raising(*_args):
    raise ZeroDivisionError("a bug inside the period")


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize(("period", "exc"), [(_bad_output, FloatingPointError),
                                             (_raising, ZeroDivisionError)])
def test_an_internal_failure_resets_the_controller_and_the_next_call_works(kind, period, exc):
    """A non-finite output or an exception inside the period is a bug, not an input: it
    propagates (it is not a MeasurementError), after the controller has reset itself."""
    ctrl = rapid_controller(kind)
    t = ctrl.clock.stamp_prev_s
    ctrl._period = period                       # the bug, for one call
    with pytest.raises(exc):
        ctrl.update(t + 0.1, VesselState(), 0.0, 300.0)
    del ctrl._period
    assert phase_of(ctrl) == "waiting" and ctrl.clock.stamp_prev_s is None and ctrl.last_output is None
    fresh = make(kind)
    for k in range(20):                         # the next calls work, exactly as a fresh one
        want = fresh.update(t + 0.1 * (k + 2), VesselState(), 0.0, 300.0)
        got = ctrl.update(t + 0.1 * (k + 2), VesselState(), 0.0, 300.0)
        assert got.propellers == want.propellers and got.phase == want.phase


# --- errors pickle and copy -----------------------------------------------------------------------

@pytest.mark.parametrize("exc", [
    ParameterError("m_u_kg", -3.0, "a number > 0", "vessel"),
    ScenarioError("bad.toml", "duration_s", "expected a number > 0"),
    MeasurementError("nav.x_m", np.float32(1e30), "a finite number"),
    StateError("y_m", float("nan"), "a finite number"),
    OptionError("--seed", -5, "a whole number >= 0"),
    PathError("no path"),
    DivergenceError("diverged"),
    MeasurementError("nav", object(), "a navigation object"),   # an object: kept as its repr
])
def test_errors_pickle_and_deepcopy(exc):
    for clone in (pickle.loads(pickle.dumps(exc)), copy.deepcopy(exc)):
        assert type(clone) is type(exc) and str(clone) == str(exc) and clone.args == exc.args
        for key, value in vars(exc).items():
            assert repr(getattr(clone, key)) == repr(value)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("rapid", [False, True])
def test_a_controller_holding_last_rejection_pickles_and_copies(kind, rapid):
    ctrl = rapid_controller(kind) if rapid else make(kind, rapid=False)
    t = ctrl.clock.stamp_prev_s or 0.0
    ctrl.update(t + 0.1, VesselState(), float("nan"), 20.0)
    assert isinstance(ctrl.last_rejection, MeasurementError)
    clones = [pickle.loads(pickle.dumps(ctrl)), copy.deepcopy(ctrl)]
    for clone in clones:
        assert str(clone.last_rejection) == str(ctrl.last_rejection)
    for k in range(2, 12):       # the copies go on exactly as the original
        want = ctrl.update(t + 0.1 * k, VesselState(), 0.0, 300.0)
        for clone in clones:
            got = clone.update(t + 0.1 * k, VesselState(), 0.0, 300.0)
            assert got.propellers == want.propellers and got.phase == want.phase


# --- the validation module on its own ------------------------------------------------------------

def test_navigation_bounds_come_from_the_vessel():
    fast = InputLimits.for_controller(PAPER_SIM, SalvageParams())
    slow = InputLimits.for_controller(PAPER_EXPERIMENT, SalvageParams())
    nav = VesselState(u_mps=10.0)                # fine for a 20 m/s boat, not for a 3 m/s one
    assert check_navigation(nav, fast) is nav
    with pytest.raises(MeasurementError, match="nav.u_mps"):
        check_navigation(nav, slow)
    assert slow.state.speed_mps == pytest.approx(6.0) and fast.state.speed_mps > 40.0


def test_observation_check_frames_and_codes():
    lim = InputLimits.for_controller(PAPER_SIM, SalvageParams())
    ok = check_observation(np.float32(0.5), 10, lim, "body", 1.0)
    assert ok.valid and ok.bearing_rad == pytest.approx(1.5) and ok.range_m == 10.0
    assert check_observation(0.5, 10.0, lim, "body_cw", 1.0).bearing_rad == pytest.approx(0.5)
    assert check_observation(None, None, lim, "global", 0.0).code == 0
    assert check_observation(0.5, None, lim, "global", 0.0).code == 1
    assert check_observation(1e5, 10.0, lim, "global", 0.0).code == 2
    assert check_observation(0.5, "10", lim, "global", 0.0).code == 3
    assert check_observation(0.5, -1.0, lim, "global", 0.0).code == 4


# --- property: any sequence of good and bad inputs ----------------------------------------------

_bad_numbers = st.sampled_from([math.nan, math.inf, -math.inf, 1e300, -1e300, 10**400, "x", None, True])


def _number(lo: float, hi: float):
    return st.one_of(
        st.floats(lo, hi),
        st.floats(lo, hi).map(np.float32).filter(lambda v: lo <= float(v) <= hi),
        st.integers(int(math.ceil(lo)), int(math.floor(hi))) if hi - lo >= 1 else st.floats(lo, hi),
        _bad_numbers,
    )


_nav = st.builds(
    Nav,
    _number(-LIM.position_m, LIM.position_m), _number(-LIM.position_m, LIM.position_m),
    _number(-LIM.angle_rad, LIM.angle_rad), _number(-LIM.speed_mps / 1.5, LIM.speed_mps / 1.5),
    _number(-LIM.speed_mps / 1.5, LIM.speed_mps / 1.5), _number(-LIM.yaw_rate_radps, LIM.yaw_rate_radps),
)
_call = st.tuples(
    st.one_of(st.floats(-0.5, 2.0), st.just(0.1), _bad_numbers),       # step of the time stamp
    st.one_of(_nav, st.just(None)),                                     # None: the true, calm state
    st.one_of(st.tuples(_number(-4.0, 4.0), _number(-10.0, 400.0)), st.just((None, None))),
    st.one_of(st.none(), st.just(0.1), _bad_numbers),                  # explicit dt_s
)


@pytest.mark.parametrize("kind", KINDS)
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(calls=st.lists(_call, min_size=1, max_size=25), rapid=st.booleans())
def test_any_input_sequence_raises_only_measurement_error_and_never_breaks(kind, calls, rapid):
    ctrl = make(kind, rapid=rapid)
    t = 0.0
    for step, nav, (bearing, rng), dt in calls:
        t_call = t + step if isinstance(step, float) else step
        try:
            out = ctrl.update(t_call, nav if nav is not None else VesselState(), bearing, rng,
                              dt_s=dt)
        except MeasurementError:
            pass
        else:
            assert finite(out) and within_limits(out)
            t = float(t_call)
        if isinstance(t_call, float) and math.isfinite(t_call) and abs(t_call) < 1e9:
            t = max(t, t_call) if ctrl.clock.stamp_prev_s is None else ctrl.clock.stamp_prev_s
    # A later good input always works.
    base = ctrl.clock.stamp_prev_s or 0.0
    for k in range(10):
        out = ctrl.update(base + 0.1 * (k + 1), VesselState(), 0.3, 150.0)
        assert finite(out) and within_limits(out)
