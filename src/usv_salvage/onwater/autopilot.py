"""The autopilot side of thrust mode: propeller command -> servo PWM -> ArduPilot's skid-steer
mixer, and its inversion into the RC_CHANNELS_OVERRIDE steering/throttle that produce them.

Calibration (`AutopilotConfig`, the optional `[autopilot]` section of a boat configuration):
a propeller command n maps to servo PWM `pwm_neutral_us + pwm_range_us * n / n_max` (default
1500 + 500 n / n_max; left propeller on servo 1, right on servo 3), or through a table
(`n_rps`, `pwm_us`, strictly increasing, interpolated linearly, clamped at its ends).

ArduPilot Rover in MANUAL (Rover/mode_manual.cpp, Rover/mode.cpp, AR_Motors/AP_MotorsUGV.cpp):
1. RC input -> control value: steering in +-4500, throttle in +-100, integer, with a dead zone
   around trim: c = trunc(high * (pwm - (trim + dz)) / (max - (trim + dz))) above it, alike below.
2. Pilot steer type (`PILOT_STEER_TYPE`): 0/2 (default) reverses the steering when the throttle
   is negative; 3 leaves it; 1 ("two paddles") reads ch1 as the left and ch3 as the right motor.
   If |t| + |s| > 1 both are scaled down (skid steering).
3. Throttle slew (`MOT_SLEWRATE`, %/s of the throttle, default 100): the common-mode throttle
   moves at most that fast (a step to 57 % takes 0.57 s: measured on SITL, 500 us/s on the
   servos); while the slew-limited throttle has the other sign than the pilot's, types 0/2 flip
   the steering again. Thrust mode needs `MOT_SLEWRATE 0`: the boat's own propeller limits are in
   the vessel model, and with the slew the servos lag the commands by up to 2 s (this was the
   median 160 us "mixer error" once measured on SITL; with 0 the error is <= 1 us).
4. Mixer (`MOT_THST_ASYM` 1; `MOT_STR_THR_MIX` only matters when saturated, which the
   inversion never is): t, s in [-1, 1]; if |t| + |s| > 1, s is scaled by 1 / (|t| + |s|) and
   t set to +-(1 - |s|); left = t + s, right = t - s.
5. Servo: pwm = trim + m (max - trim) for m >= 0, trim + m (trim - min) below (reversed: -m);
   ArduPilot truncates towards trim (< 1 us).
`MANUAL_STR_EXPO` (0), `MOT_THST_EXPO` (0), `MOT_THR_MIN` (0) and `MOT_THR_MAX` (100) must
have their defaults; `expected_parameters` lists every parameter the inversion assumes, and the
companion reads them and warns about any that differs.

The inversion (`rc_override_for`): m_left, m_right from the calibration and step 5 inverted;
t = (m_l + m_r) / 2, s = (m_l - m_r) / 2 (then |t| + |s| = max(|m_l|, |m_r|) <= 1, so steps 2
and 4 never scale); the steering sign pre-flipped for types 0/2 when t < 0; each control value
rounded to the integer ArduPilot uses and the smallest PWM whose truncation gives it. Exact to
the control values' resolution (1 % throttle, 1/4500 steering; tested against the forward model)
and, on ArduPilot SITL with `MOT_SLEWRATE 0`, within 1 us of SERVO_OUTPUT_RAW on every steady
sample (`tests/test_onwater_sitl.py`). `skid_steer_servo_outputs` is the forward model (steps
1, 2, 4, 5), used by the tests and the emulator.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

from usv_salvage.errors import ParameterError

WHERE = "autopilot"
# guided output with `guided_turn_speed_mps` > 0: a heading error beyond this is a turn the boat
# makes with way on (a rudder boat, or ArduPilot's SITL motorboat, does not turn at rest)
GUIDED_TURN_ANGLE_RAD = math.radians(30.0)
STEERING_HIGH = 4500
THROTTLE_HIGH = 100
PILOT_STEER_TYPES = (0, 1, 2, 3)
SERVO_FUNCTION_THROTTLE_LEFT = 73
SERVO_FUNCTION_THROTTLE_RIGHT = 74


def _int_field(default: int, lo: int, hi: int) -> Any:
    return field(default=default, metadata={"int": (lo, hi)})


def _float_field(default: float, lo: float, hi: float) -> Any:
    return field(default=default, metadata={"float": (lo, hi)})


def _bool_field(default: bool) -> Any:
    return field(default=default, metadata={"bool": True})


@dataclass(frozen=True)
class AutopilotConfig:
    """Thrust-mode calibration and the ArduPilot settings the mixer inversion assumes.

    Defaults are ArduPilot Rover's skid-steer boat defaults with RC and servo ranges 1000-2000 us.
    `n_rps`/`pwm_us` (both or neither) replace the linear calibration by a table.
    """

    pwm_neutral_us: float = _float_field(1500.0, 800.0, 2200.0)
    pwm_range_us: float = _float_field(500.0, 1.0, 1000.0)
    n_rps: tuple[float, ...] | None = None
    pwm_us: tuple[float, ...] | None = None
    left_servo: int = _int_field(1, 1, 32)
    right_servo: int = _int_field(3, 1, 32)
    left_reversed: bool = _bool_field(False)
    right_reversed: bool = _bool_field(False)
    servo_min_us: int = _int_field(1000, 500, 2500)
    servo_max_us: int = _int_field(2000, 500, 2500)
    servo_trim_us: int = _int_field(1500, 500, 2500)
    steering_channel: int = _int_field(1, 1, 8)
    throttle_channel: int = _int_field(3, 1, 8)
    rc_min_us: int = _int_field(1000, 500, 2500)
    rc_max_us: int = _int_field(2000, 500, 2500)
    rc_trim_us: int = _int_field(1500, 500, 2500)
    rc_dead_zone_us: int = _int_field(30, 0, 200)
    pilot_steer_type: int = _int_field(0, 0, 3)
    check_parameters: bool = _bool_field(True)
    # guided output: the speed ahead asked for while the desired heading is more than
    # GUIDED_TURN_ANGLE_RAD off, the controller asks for less and the target is more than a boat
    # length away (0: the boat turns in place)
    guided_turn_speed_mps: float = _float_field(0.0, 0.0, 5.0)

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if "int" in f.metadata:
                lo, hi = f.metadata["int"]
                if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
                    raise ParameterError(f.name, value, f"a whole number in [{lo}, {hi}]", WHERE)
            elif "float" in f.metadata:
                lo, hi = f.metadata["float"]
                if (
                    isinstance(value, bool)
                    or not isinstance(value, int | float)
                    or not (math.isfinite(value) and lo <= value <= hi)
                ):
                    raise ParameterError(f.name, value, f"a number in [{lo}, {hi}]", WHERE)
                object.__setattr__(self, f.name, float(value))
            elif "bool" in f.metadata and not isinstance(value, bool):
                raise ParameterError(f.name, value, "true or false", WHERE)
        if (self.n_rps is None) != (self.pwm_us is None):
            raise ParameterError(
                "n_rps" if self.n_rps is None else "pwm_us",
                None,
                "n_rps and pwm_us together (a calibration table), or neither",
                WHERE,
            )
        if self.n_rps is not None:
            n = _number_tuple("n_rps", self.n_rps)
            pwm = _number_tuple("pwm_us", self.pwm_us)
            if len(n) != len(pwm) or len(n) < 2:
                raise ParameterError(
                    "pwm_us", list(pwm), f"as many entries as n_rps ({len(n)}), at least 2", WHERE
                )
            for name, seq in (("n_rps", n), ("pwm_us", pwm)):
                if any(b <= a for a, b in zip(seq, seq[1:], strict=False)):
                    raise ParameterError(name, list(seq), "strictly increasing values", WHERE)
            object.__setattr__(self, "n_rps", n)
            object.__setattr__(self, "pwm_us", pwm)
        if not self.servo_min_us < self.servo_trim_us < self.servo_max_us:
            raise ParameterError(
                "servo_trim_us",
                self.servo_trim_us,
                f"between servo_min_us ({self.servo_min_us}) and servo_max_us ({self.servo_max_us})",
                WHERE,
            )
        lo, hi = self.rc_trim_us - self.rc_dead_zone_us, self.rc_trim_us + self.rc_dead_zone_us
        if not self.rc_min_us < lo <= self.rc_trim_us <= hi < self.rc_max_us:
            raise ParameterError(
                "rc_dead_zone_us",
                self.rc_dead_zone_us,
                f"a dead zone around rc_trim_us ({self.rc_trim_us}) inside "
                f"[rc_min_us, rc_max_us] = [{self.rc_min_us}, {self.rc_max_us}]",
                WHERE,
            )
        if self.left_servo == self.right_servo:
            raise ParameterError("right_servo", self.right_servo, "a servo other than left_servo", WHERE)
        if self.steering_channel == self.throttle_channel:
            raise ParameterError(
                "throttle_channel", self.throttle_channel, "an RC channel other than steering_channel", WHERE
            )

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any] | None) -> AutopilotConfig:
        """From the `[autopilot]` section (None or {} = the defaults); unknown keys are errors."""
        if data is None:
            return cls()
        if not isinstance(data, Mapping):
            raise ParameterError("autopilot", data, "a table of settings", WHERE)
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ParameterError(unknown[0], data[unknown[0]], f"one of {sorted(names)}", WHERE)
        values = dict(data)
        for key in ("n_rps", "pwm_us"):
            if key in values and values[key] is not None:
                values[key] = _number_tuple(key, values[key])
        return cls(**values)

    def to_dict(self) -> dict[str, Any]:
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        for key in ("n_rps", "pwm_us"):
            out[key] = list(out[key]) if out[key] is not None else None
        return out

    # --- calibration ----------------------------------------------------------------------------

    def servo_pwm_for(self, n_rps: float, n_max_rps: float) -> float:
        """Servo PWM (us) that makes a propeller turn at n_rps, clamped to the servo range."""
        if self.n_rps is not None:
            pwm = _interp(n_rps, self.n_rps, self.pwm_us)  # type: ignore[arg-type]
        else:
            pwm = self.pwm_neutral_us + self.pwm_range_us * n_rps / n_max_rps
        return min(max(pwm, float(self.servo_min_us)), float(self.servo_max_us))

    def n_for_servo_pwm(self, pwm_us: float, n_max_rps: float) -> float:
        """The inverse of `servo_pwm_for` (the emulator's ESC)."""
        if self.n_rps is not None:
            return _interp(pwm_us, self.pwm_us, self.n_rps)  # type: ignore[arg-type]
        return (pwm_us - self.pwm_neutral_us) * n_max_rps / self.pwm_range_us

    def motor_for_servo_pwm(self, pwm_us: float, reversed_: bool) -> float:
        """Mixer output m in [-1, 1] that gives this servo PWM (step 5 inverted)."""
        trim = self.servo_trim_us
        if pwm_us >= trim:
            m = (pwm_us - trim) / (self.servo_max_us - trim)
        else:
            m = (pwm_us - trim) / (trim - self.servo_min_us)
        m = min(max(m, -1.0), 1.0)
        return -m if reversed_ else m

    def servo_pwm_for_motor(self, m: float, reversed_: bool) -> float:
        """Step 5: mixer output -> servo PWM."""
        m = min(max(-m if reversed_ else m, -1.0), 1.0)
        trim = self.servo_trim_us
        return trim + m * ((self.servo_max_us - trim) if m >= 0.0 else (trim - self.servo_min_us))

    # --- RC input model ---------------------------------------------------------------------------

    def control_in(self, pwm_us: int, high: int) -> int:
        """ArduPilot's RC_Channel::pwm_to_angle_dz_trim (integer arithmetic, truncation to zero)."""
        r = min(max(int(pwm_us), self.rc_min_us), self.rc_max_us)
        hi = self.rc_trim_us + self.rc_dead_zone_us
        lo = self.rc_trim_us - self.rc_dead_zone_us
        if r > hi:
            return _c_div(high * (r - hi), self.rc_max_us - hi)
        if r < lo:
            return _c_div(high * (r - lo), lo - self.rc_min_us)
        return 0

    def norm_input_dz(self, pwm_us: int) -> float:
        """ArduPilot's RC_Channel::norm_input_dz (float, for two-paddle steering)."""
        r = int(pwm_us)
        hi = self.rc_trim_us + self.rc_dead_zone_us
        lo = self.rc_trim_us - self.rc_dead_zone_us
        if r < lo:
            v = (r - lo) / (lo - self.rc_min_us)
        elif r > hi:
            v = (r - hi) / (self.rc_max_us - hi)
        else:
            v = 0.0
        return min(max(v, -1.0), 1.0)

    def pwm_for_control(self, value: int, high: int) -> int:
        """The PWM closest to trim whose control value is `value` (to the 1 us resolution)."""
        hi = self.rc_trim_us + self.rc_dead_zone_us
        lo = self.rc_trim_us - self.rc_dead_zone_us
        if value == 0:
            return self.rc_trim_us
        if value > 0:
            pwm = hi + math.ceil(value * (self.rc_max_us - hi) / high - 1e-9)
        else:
            pwm = lo - math.ceil(-value * (lo - self.rc_min_us) / high - 1e-9)
        return min(max(pwm, self.rc_min_us), self.rc_max_us)

    def pwm_for_norm(self, v: float) -> int:
        """Smallest-magnitude PWM whose `norm_input_dz` is closest to v."""
        hi = self.rc_trim_us + self.rc_dead_zone_us
        lo = self.rc_trim_us - self.rc_dead_zone_us
        v = min(max(v, -1.0), 1.0)
        if v > 0.0:
            pwm = hi + round(v * (self.rc_max_us - hi))
            return self.rc_trim_us if pwm == hi else pwm
        if v < 0.0:
            pwm = lo + round(v * (lo - self.rc_min_us))
            return self.rc_trim_us if pwm == lo else pwm
        return self.rc_trim_us

    # --- what ArduPilot must be set to -------------------------------------------------------------

    def expected_parameters(self) -> dict[str, float]:
        """ArduPilot parameters the inversion assumes, with the values it assumes."""
        out: dict[str, float] = {}
        for servo, function, rev in (
            (self.left_servo, SERVO_FUNCTION_THROTTLE_LEFT, self.left_reversed),
            (self.right_servo, SERVO_FUNCTION_THROTTLE_RIGHT, self.right_reversed),
        ):
            out[f"SERVO{servo}_FUNCTION"] = function
            out[f"SERVO{servo}_MIN"] = self.servo_min_us
            out[f"SERVO{servo}_MAX"] = self.servo_max_us
            out[f"SERVO{servo}_TRIM"] = self.servo_trim_us
            out[f"SERVO{servo}_REVERSED"] = 1 if rev else 0
        for ch in (self.steering_channel, self.throttle_channel):
            out[f"RC{ch}_MIN"] = self.rc_min_us
            out[f"RC{ch}_MAX"] = self.rc_max_us
            out[f"RC{ch}_TRIM"] = self.rc_trim_us
            out[f"RC{ch}_DZ"] = self.rc_dead_zone_us
            out[f"RC{ch}_REVERSED"] = 0
        out["RCMAP_ROLL"] = self.steering_channel
        out["RCMAP_THROTTLE"] = self.throttle_channel
        out["PILOT_STEER_TYPE"] = self.pilot_steer_type
        out["MOT_SLEWRATE"] = 0.0
        out["MOT_THST_ASYM"] = 1.0
        out["MOT_THST_EXPO"] = 0.0
        out["MOT_THR_MIN"] = 0
        out["MOT_THR_MAX"] = 100
        out["MANUAL_STR_EXPO"] = 0.0
        return out


@dataclass(frozen=True)
class RcOverride:
    """What thrust mode sends (RC PWM on the steering and throttle channels) and what ArduPilot's
    mixer will make of it (normalised motor outputs, servo PWM)."""

    steering_pwm_us: int
    throttle_pwm_us: int
    motor_left: float
    motor_right: float
    servo_left_us: float
    servo_right_us: float


def rc_override_for(
    n_left_rps: float, n_right_rps: float, n_max_rps: float, cfg: AutopilotConfig
) -> RcOverride:
    """Invert ArduPilot's MANUAL-mode pipeline: RC steering/throttle for these propeller commands."""
    m_l = cfg.motor_for_servo_pwm(cfg.servo_pwm_for(n_left_rps, n_max_rps), cfg.left_reversed)
    m_r = cfg.motor_for_servo_pwm(cfg.servo_pwm_for(n_right_rps, n_max_rps), cfg.right_reversed)
    if cfg.pilot_steer_type == 1:
        steer_pwm, thr_pwm = cfg.pwm_for_norm(m_l), cfg.pwm_for_norm(m_r)
    else:
        t = 0.5 * (m_l + m_r)
        s = 0.5 * (m_l - m_r)
        k_t = int(round(THROTTLE_HIGH * t))
        k_s = int(round(STEERING_HIGH * s))
        if cfg.pilot_steer_type in (0, 2) and k_t < 0:
            k_s = -k_s  # ArduPilot reverses the steering again when the throttle is negative
        steer_pwm = cfg.pwm_for_control(k_s, STEERING_HIGH)
        thr_pwm = cfg.pwm_for_control(k_t, THROTTLE_HIGH)
    out_l, out_r = skid_steer_servo_outputs(steer_pwm, thr_pwm, cfg)
    return RcOverride(
        steer_pwm,
        thr_pwm,
        out_l,
        out_r,
        cfg.servo_pwm_for_motor(out_l, cfg.left_reversed),
        cfg.servo_pwm_for_motor(out_r, cfg.right_reversed),
    )


def pilot_steering_throttle(steer_pwm: int, thr_pwm: int, cfg: AutopilotConfig) -> tuple[float, float]:
    """Steps 1-2: RC PWM -> (steering in +-4500, throttle in +-100) as ArduPilot's MANUAL mode."""
    if cfg.pilot_steer_type == 1:
        left = cfg.norm_input_dz(steer_pwm)
        right = cfg.norm_input_dz(thr_pwm)
        throttle = 0.5 * (left + right) * THROTTLE_HIGH
        steering = 0.5 * (left - right) * STEERING_HIGH
    else:
        throttle = float(cfg.control_in(thr_pwm, THROTTLE_HIGH))
        steering = float(cfg.control_in(steer_pwm, STEERING_HIGH))
        if cfg.pilot_steer_type in (0, 2) and throttle < 0.0:
            steering = -steering
    sn = min(max(steering / STEERING_HIGH, -1.0), 1.0)
    tn = min(max(throttle / THROTTLE_HIGH, -1.0), 1.0)
    sat = abs(sn) + abs(tn)
    if sat > 1.0:
        steering /= sat
        throttle /= sat
    return steering, throttle


def skid_steer_mix(steering: float, throttle: float) -> tuple[float, float]:
    """Step 4, AP_MotorsUGV::output_skid_steering with thrust asymmetry 1 and STR_THR_MIX 0.5:
    steering in +-4500, throttle in +-100 -> (left, right) motor outputs in [-1, 1]."""
    s = min(max(steering / STEERING_HIGH, -1.0), 1.0)
    t = min(max(throttle / THROTTLE_HIGH, -1.0), 1.0)
    sat = abs(t) + abs(s)
    if sat > 1.0:
        s /= sat
        t = (1.0 - abs(s)) if t >= 0.0 else (abs(s) - 1.0)
    return t + s, t - s


def skid_steer_servo_outputs(steer_pwm: int, thr_pwm: int, cfg: AutopilotConfig) -> tuple[float, float]:
    """Steps 1, 2 and 4 (no slew): RC PWM -> normalised left/right motor outputs."""
    steering, throttle = pilot_steering_throttle(steer_pwm, thr_pwm, cfg)
    return skid_steer_mix(steering, throttle)


def _c_div(a: int, b: int) -> int:
    """C integer division (truncation towards zero)."""
    q = abs(a) // abs(b)
    return q if (a >= 0) == (b > 0) else -q


def _interp(x: float, xs: tuple[float, ...], ys: tuple[float, ...]) -> float:
    if x <= xs[0]:
        return ys[0]
    if x >= xs[-1]:
        return ys[-1]
    for i in range(1, len(xs)):
        if x <= xs[i]:
            w = (x - xs[i - 1]) / (xs[i] - xs[i - 1])
            return ys[i - 1] + w * (ys[i] - ys[i - 1])
    return ys[-1]  # pragma: no cover


def _number_tuple(name: str, value: Any) -> tuple[float, ...]:
    if isinstance(value, str) or not hasattr(value, "__iter__"):
        raise ParameterError(name, value, "a list of numbers", WHERE)
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise ParameterError(name, list(value), "a list of finite numbers", WHERE)
        out.append(float(v))
    return tuple(out)
