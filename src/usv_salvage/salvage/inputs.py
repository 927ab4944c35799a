"""Validation of what a real-boat salvage controller is given each control period.

Pure checks, one small clock object and the entry points built on them (`CheckedController`),
no STT logic. Both salvage controllers (`PaperSalvageController`, the published STT, and
`PredictiveSalvageController`, the default) take their `update` / `step` from
`CheckedController`, so they share one contract; a controller that cannot inherit can call the
checks the same way:

    from usv_salvage.salvage.inputs import InputLimits, ControlClock, check_navigation, check_observation

    limits = InputLimits.for_controller(vessel, salvage_params)
    clock = ControlClock.for_params(salvage_params)
    ...each period:
    tick = clock.tick(t_s, dt_s)                      # MeasurementError on a bad time / interval
    nav = check_navigation(nav_in, limits)            # MeasurementError on bad own navigation
    obs = check_observation(bearing, rng, limits, frame, nav.psi_rad)   # never raises
    ...compute with tick.t_s, tick.dt_s, nav, obs.bearing_rad / obs.range_m...
    clock.commit(tick)                                # only once the period has been computed

Rules (documented in the README, "Inputs and limits"):
- A number is any real number: int, float, numpy integer or floating (float32 included),
  `numbers.Real`; not bool. NaN, infinities and values outside the field's plausibility bound
  (`usv_salvage.limits`, derived from the vessel) are rejected.
- Own navigation or time that cannot be used raises `MeasurementError` (the one "input rejected"
  type; `VesselState`'s own `StateError` is a subclass) naming the field, the value and what was
  expected; the caller commands STOP for that period.
- A target observation that cannot be used is *rejected*: reported (code, error) and treated as
  missing, never raised (perception glitches are routine).
- Time (`ControlClock`): t_s finite, |t_s| <= 1e10 s. The interval is `dt_s` when given, else
  the time since the previous accepted call (`nominal_dt_s` on the first). It must lie in
  [`min_dt_s`, `max_dt_s`] (default [1 ms, 1 s]): a repeated stamp, or one a hair later (a
  5e-324 s step), is rejected and changes nothing. A stamp more than `max_dt_s` after the
  previous one (the loop stalled) is rejected and the next call measures from it. A stamp
  *before* the previous one (a restarted time source) is rejected once and re-bases the clock:
  the next call measures from it, and the controller's own clock, which its timers use, keeps
  running forward from where it was (`Tick.t_s` = caller's stamp + an offset that is 0 until
  the first backwards jump). Never a lock-out: a good call after any bad one works.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from usv_salvage.angles import wrap_angle
from usv_salvage.errors import MeasurementError
from usv_salvage.limits import ANGLE_LIMIT_RAD, TIME_LIMIT_S, StateLimits
from usv_salvage.params import Vessel
from usv_salvage.salvage.params import BEARING_FRAMES
from usv_salvage.types import ControlOutput, VesselState, real_value

NAV_FIELDS = ("x_m", "y_m", "psi_rad", "u_mps", "v_mps", "r_radps")

REJECT_CODES = {
    0: "accepted (or no observation)",
    1: "bearing and range must come together",
    2: "bearing not a finite angle within the angle bound",
    3: "range not a finite number",
    4: "range out of [0, max_range_m]",
    5: "outlier (estimator gate)",
}


@dataclass(frozen=True)
class InputLimits:
    """Everything the checks need: the vessel's state bounds and the controller's settings."""

    state: StateLimits
    max_range_m: float
    angle_rad: float = ANGLE_LIMIT_RAD

    @classmethod
    def for_controller(cls, vessel: Vessel, params: Any) -> InputLimits:
        """params: a `SalvageParams`, a `MissionSettings` (anything with `max_range_m`)."""
        return cls(StateLimits.for_vessel(vessel), float(params.max_range_m))


def check_bearing_frame(frame: Any) -> str:
    if not isinstance(frame, str) or frame not in BEARING_FRAMES:
        raise MeasurementError("bearing_frame", frame, f"one of {list(BEARING_FRAMES)}")
    return frame


def check_navigation(nav: Any, limits: InputLimits) -> VesselState:
    """Own navigation (anything with x_m, y_m, psi_rad, u_mps, v_mps, r_radps) as a VesselState;
    MeasurementError naming `nav.<field>` if a field is missing, not a real number, not finite
    or outside its plausibility bound."""
    if type(nav) is VesselState and limits.state.within(nav.x_m, nav.y_m, nav.psi_rad, nav.u_mps,
                                                        nav.v_mps, nav.r_radps):
        return nav     # finite floats by construction, within every bound: nothing to convert
    values = {}
    for name in NAV_FIELDS:
        try:
            raw = getattr(nav, name)
        except Exception:  # noqa: BLE001 - a missing or failing attribute is a bad input
            raise MeasurementError(f"nav.{name}", None, "a navigation object with x_m, y_m, psi_rad, "
                                   "u_mps, v_mps, r_radps") from None
        value = real_value(raw)
        if value is None:
            raise MeasurementError(f"nav.{name}", raw, "a real number")
        if not math.isfinite(value):
            raise MeasurementError(f"nav.{name}", raw, "a finite number")
        problem = limits.state.violation(name, value)
        if problem is not None:
            raise MeasurementError(f"nav.{name}", raw, problem)
        values[name] = value
    problem = limits.state.speed_violation(values["u_mps"], values["v_mps"])
    if problem is not None:
        raise MeasurementError("nav.u_mps", (values["u_mps"], values["v_mps"]), problem)
    return nav if type(nav) is VesselState else VesselState(**values)


@dataclass(frozen=True)
class ObservationCheck:
    """A checked target observation: the global bearing and range, or None (missing or
    rejected); `code` (see REJECT_CODES) and `error` say why it was rejected."""

    bearing_rad: float | None
    range_m: float | None
    code: int = 0
    error: MeasurementError | None = None

    @property
    def valid(self) -> bool:
        return self.bearing_rad is not None


_MISSING = ObservationCheck(None, None)


def check_observation(bearing: Any, range_m: Any, limits: InputLimits, frame: str, psi_rad: float
                      ) -> ObservationCheck:
    """The target as perception reports it (`frame`: "global", "body" = CCW from the bow,
    "body_cw" = CW from the bow), turned into a global bearing; never raises."""
    if bearing is None and range_m is None:
        return _MISSING
    if bearing is None or range_m is None:
        name = "target_range_m" if range_m is None else "target_bearing_rad"
        return ObservationCheck(None, None, 1, MeasurementError(
            name, None, "bearing and range together (or both None)"))
    b = real_value(bearing)
    if b is None or not math.isfinite(b) or abs(b) > limits.angle_rad:
        return ObservationCheck(None, None, 2, MeasurementError(
            "target_bearing_rad", bearing, f"a finite angle, |bearing| <= {limits.angle_rad:g} rad"))
    r = real_value(range_m)
    if r is None or not math.isfinite(r):
        return ObservationCheck(None, None, 3, MeasurementError(
            "target_range_m", range_m, "a finite range in m"))
    if not 0.0 <= r <= limits.max_range_m:
        return ObservationCheck(None, None, 4, MeasurementError(
            "target_range_m", range_m, f"a range in [0, {limits.max_range_m}] m"))
    if frame == "body":
        b = psi_rad + b
    elif frame == "body_cw":
        b = psi_rad - b
    return ObservationCheck(float(wrap_angle(b)), r)


@dataclass(frozen=True)
class Tick:
    """One accepted control period: `t_s` on the controller's clock (what its timers use),
    `dt_s` the interval, `stamp_s` the caller's time stamp, `offset_s` = t_s - stamp_s."""

    t_s: float
    dt_s: float
    stamp_s: float
    offset_s: float


class ControlClock:
    """Time stamps and control intervals (see the module docstring for the rules).

    `tick` checks and returns the period without committing it; `commit` makes it the previous
    one. A rejected stamp changes the clock only as documented (a stall or a backwards jump
    re-bases it), so no input can lock the controller out."""

    def __init__(self, min_dt_s: float, max_dt_s: float, nominal_dt_s: float) -> None:
        if not 0.0 < min_dt_s <= nominal_dt_s <= max_dt_s:
            raise ValueError(f"need 0 < min_dt_s = {min_dt_s} <= nominal_dt_s = {nominal_dt_s} <= "
                             f"max_dt_s = {max_dt_s}")
        self.min_dt_s = float(min_dt_s)
        self.max_dt_s = float(max_dt_s)
        self.nominal_dt_s = float(nominal_dt_s)
        self.reset()

    @classmethod
    def for_params(cls, params: Any) -> ControlClock:
        """params: a `SalvageParams` or `MissionSettings` (min_dt_s, max_dt_s, nominal_dt_s)."""
        return cls(params.min_dt_s, params.max_dt_s, params.nominal_dt_s)

    def reset(self) -> None:
        self.stamp_prev_s: float | None = None   # caller's stamp of the last accepted period
        self.t_prev_s: float | None = None       # controller's clock at the last accepted period
        self.offset_s = 0.0
        self.rebases = 0

    def _interval_error(self, dt: Any) -> MeasurementError:
        return MeasurementError("dt_s", dt, f"a control interval in [{self.min_dt_s:g}, "
                                f"{self.max_dt_s:g}] s")

    def tick(self, t_s: Any, dt_s: Any = None) -> Tick:
        t = real_value(t_s)
        if t is None or not math.isfinite(t) or abs(t) > TIME_LIMIT_S:
            raise MeasurementError("t_s", t_s, f"a finite time stamp, |t_s| <= {TIME_LIMIT_S:g} s")
        if dt_s is not None:
            dt = real_value(dt_s)
            if dt is None or not math.isfinite(dt) or not self.min_dt_s <= dt <= self.max_dt_s:
                raise self._interval_error(dt_s)
            offset = self.offset_s
            if self.t_prev_s is not None and t + offset <= self.t_prev_s:
                # The caller's clock did not advance but it says how long the period was: the
                # controller's clock advances by that.
                offset = self.t_prev_s + dt - t
            return Tick(t + offset, dt, t, offset)
        if self.stamp_prev_s is None:
            return Tick(t + self.offset_s, self.nominal_dt_s, t, self.offset_s)
        dt = t - self.stamp_prev_s
        if dt < 0.0:
            prev = self.stamp_prev_s
            # Re-base: the next call measures from this stamp; the controller's clock stays put.
            self.offset_s = self.t_prev_s - t  # type: ignore[operator]
            self.stamp_prev_s = t
            self.rebases += 1
            raise MeasurementError("t_s", t_s, f"a time stamp after the previous one ({prev!r} s): "
                                   "the clock went backwards; the next call measures its interval "
                                   "from this stamp")
        if dt < self.min_dt_s:
            raise self._interval_error(dt)
        if dt > self.max_dt_s:
            # A stall: skip the gap, the next call measures from this stamp.
            self.stamp_prev_s = t
            self.t_prev_s = t + self.offset_s
            raise self._interval_error(dt)
        return Tick(t + self.offset_s, dt, t, self.offset_s)

    def commit(self, tick: Tick) -> None:
        self.stamp_prev_s = tick.stamp_s
        self.t_prev_s = tick.t_s
        self.offset_s = tick.offset_s


def check_output(out: ControlOutput, n_max_rps: float, who: str) -> None:
    """A controller's output must be finite with |n| <= n_max; anything else is a bug of the
    controller (never of its input, which was checked before): RuntimeError / FloatingPointError."""
    n_l, n_r = out.propellers.n_left_rps, out.propellers.n_right_rps
    if not (abs(n_l) <= n_max_rps * (1.0 + 1e-12) and abs(n_r) <= n_max_rps * (1.0 + 1e-12)):
        if math.isfinite(n_l) and math.isfinite(n_r):
            raise RuntimeError(f"{who} produced a propeller command beyond n_max = "
                               f"{n_max_rps}: {out.propellers}")
    values = [n_l, n_r, out.psi_d_rad, out.u_d_mps]
    values += out.diagnostics.values()
    # A NaN or an infinity makes the sum non-finite (one C loop); only then look closer (a sum of
    # finite values can overflow too).
    if not math.isfinite(sum(values)) and not all(math.isfinite(v) for v in values):
        bad = {k: v for k, v in out.diagnostics.items() if not math.isfinite(v)}
        raise FloatingPointError(f"{who} produced a non-finite output: {out.propellers}, "
                                 f"psi_d={out.psi_d_rad}, u_d={out.u_d_mps}, diagnostics {bad}")


class CheckedController:
    """The entry points of a salvage controller, with the contract above: `update` (a real
    boat) and `step` (the simulator's `ControlSystem`) validate time, navigation and the
    observation before any state changes, run the subclass's `_period`, check its output, and
    only then commit the clock. An exception inside `_period` or a bad output is a bug, not an
    input: the controller resets itself before it propagates, so the next good call works.

    A subclass sets `vessel`, `limits` (InputLimits), `clock` (ControlClock) and
    `_default_frame` (the configured bearing frame) and implements `reset()` (which must call
    `self.clock.reset()`) and `_period(t_s, dt_s, nav, obs) -> ControlOutput`."""

    vessel: Any
    limits: InputLimits
    clock: ControlClock
    _default_frame: str

    def step(self, obs: Any, dt_s: float) -> ControlOutput:
        """ControlSystem interface: the Observation's bearing is global (simulator contract)."""
        return self._step(obs.t_s, obs.vessel, obs.target_bearing_rad, obs.target_range_m,
                          dt_s, "global")

    def update(self, t_s: float, nav: Any, bearing_rad: float | None = None,
               range_m: float | None = None, *, dt_s: float | None = None,
               bearing_frame: str | None = None) -> ControlOutput:
        """One control period for a real boat.

        nav: anything with x_m, y_m, psi_rad, u_mps, v_mps, r_radps (VesselState, a dataclass, a
        namedtuple); numbers may be any real type (float32 included). bearing/range: the target
        as perception sees it, or None. dt_s defaults to the time since the previous call
        (`nominal_dt_s` on the first call). Raises MeasurementError (and only that) for bad own
        navigation or time (module docstring of `salvage.inputs`).
        """
        frame = self._default_frame if bearing_frame is None else check_bearing_frame(bearing_frame)
        return self._step(t_s, nav, bearing_rad, range_m, dt_s, frame)

    def _step(self, t_s: Any, nav_in: Any, bearing: Any, rng: Any, dt_s: Any, frame: str
              ) -> ControlOutput:
        tick = self.clock.tick(t_s, dt_s)
        nav = check_navigation(nav_in, self.limits)
        obs = check_observation(bearing, rng, self.limits, frame, nav.psi_rad)
        try:
            out = self._period(tick.t_s, tick.dt_s, nav, obs)
            check_output(out, self.vessel.n_max_rps, type(self).__name__)
        except Exception:
            # Not an input error (those are caught above): a bug. Do not leave a half-updated
            # controller behind; the next call starts afresh (WAITING, estimator empty).
            self.reset()
            raise
        self.last_output = out
        self.clock.commit(tick)
        return out

    def reset(self) -> None:  # pragma: no cover - the subclass's
        raise NotImplementedError

    def _period(self, t_s: float, dt_s: float, nav: VesselState, obs: ObservationCheck
                ) -> ControlOutput:  # pragma: no cover - the subclass's
        raise NotImplementedError


__all__ = [
    "BEARING_FRAMES",
    "CheckedController",
    "NAV_FIELDS",
    "REJECT_CODES",
    "ControlClock",
    "InputLimits",
    "ObservationCheck",
    "Tick",
    "check_bearing_frame",
    "check_navigation",
    "check_observation",
    "check_output",
]
