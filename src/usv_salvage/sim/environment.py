"""The world around the vessel: current (steady plus an optional gust), the salvage target's
motion, perception noise.

The per-period numbers (the current at t, the target's position, what the sensor reports) are
compiled kernels (`current_at`, `target_position`, `observe_kernel`) that the Python loop
(`sim.simulate`, through the dataclasses below) and the compiled mission loop of campaigns
(`usv_salvage.batch.mission`) both call, with the same `np.random.Generator`: the two give the
same draws in the same order, so a run is the same run whichever loop ran it.

Gust (an extension for robustness campaigns; zero by default): the current is
c(t) = c_mean + g e sin(2 pi t / T + phi), e = (cos theta, sin theta): a steady current whose
strength swings along a direction with amplitude g and period T. The plant holds the current of
the start of each control period over that period; a target that drifts with the water moves
with the exact integral (g e (cos phi - cos(omega t + phi)) / omega).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numba
import numpy as np

from usv_salvage._jit import njit
from usv_salvage.angles import wrap_angle
from usv_salvage.params import check_finite, check_nonnegative, check_range


@njit
def gust_velocity(t_s, ax, ay, omega, phase):
    """The gust's velocity (x, y) at t: a sin(omega t + phase)."""
    s = math.sin(omega * t_s + phase)
    return ax * s, ay * s


@njit
def gust_displacement(t_s, ax, ay, omega, phase):
    """Integral of gust_velocity from 0 to t (0 without a gust)."""
    if omega <= 0.0:
        return 0.0, 0.0
    k = (math.cos(phase) - math.cos(omega * t_s + phase)) / omega
    return ax * k, ay * k


@njit
def current_at(t_s, cx, cy, ax, ay, omega, phase):
    """The current at t: the steady one plus the gust."""
    if omega <= 0.0:
        return cx, cy
    gx, gy = gust_velocity(t_s, ax, ay, omega, phase)
    return cx + gx, cy + gy


@njit
def target_position(t_s, x0, y0, vx, vy, ax, ay, omega, phase):
    """Constant velocity plus (for a target drifting with the water) the gust's displacement."""
    dx, dy = gust_displacement(t_s, ax, ay, omega, phase)
    return x0 + vx * t_s + dx, y0 + vy * t_s + dy


# The object-mode block holds the GIL (a 2 us call per period); Numba warns about it for a
# nogil caller, which is expected here.
warnings.filterwarnings("ignore", message=".*Code running in object mode won.t allow parallel",
                        category=numba.NumbaWarning)


@njit
def sensor_range_m(dx_m, dy_m):
    """The target's true range as CPython's `math.hypot` computes it (through `numba.objmode`,
    about 2 us a call), not libm's `hypot`, which differs by an ulp in ~0.6 % of cases: the
    published experiments were recorded with CPython's, so `reproduce` stays bit-identical, and
    the Python and the compiled mission loops, which both call this, still agree exactly."""
    with numba.objmode(h="float64"):
        h = math.hypot(dx_m, dy_m)
    return h


@njit
def observe_kernel(rng, xt, yt, x, y, psi, bearing_std, range_std, p_dropout, p_outlier,
                   max_range, fov, fov_centre, perfect):
    """(seen, global bearing, range) of the target as the sensor reports it (SensorModel)."""
    bearing = math.atan2(yt - y, xt - x)
    rng_m = sensor_range_m(xt - x, yt - y)
    if rng_m > max_range:
        return False, 0.0, 0.0
    if fov < 2.0 * math.pi:
        rel = wrap_angle(bearing - psi - fov_centre)
        if abs(rel) > 0.5 * fov:
            return False, 0.0, 0.0
    if not perfect:
        if rng.random() < p_dropout:
            return False, 0.0, 0.0
        bearing += bearing_std * rng.standard_normal()
        rng_m = abs(rng_m + range_std * rng.standard_normal())
        if p_outlier > 0.0 and rng.random() < p_outlier:
            bearing = rng.uniform(-math.pi, math.pi)
            rng_m = rng.uniform(0.0, 2.0 * rng_m + 10.0)
    return True, bearing, rng_m


@dataclass(frozen=True)
class Gust:
    """c(t) = c_mean + speed e sin(2 pi t / period + phase), e at `direction_rad`."""

    speed_mps: float = 0.0
    period_s: float = 60.0
    direction_rad: float = 0.0
    phase_rad: float = 0.0

    def __post_init__(self) -> None:
        check_nonnegative("current", "gust_speed_mps", self.speed_mps)
        if not (math.isfinite(self.period_s) and self.period_s > 0.0):
            raise ValueError(f"current: field 'gust_period_s' = {self.period_s!r}: expected > 0")
        check_finite("current", "gust_direction_rad", self.direction_rad)
        check_finite("current", "gust_phase_rad", self.phase_rad)

    def packed(self) -> tuple[float, float, float, float]:
        """(ax, ay, omega, phase) for the kernels; omega = 0 means no gust."""
        if self.speed_mps == 0.0:
            return 0.0, 0.0, 0.0, 0.0
        return (self.speed_mps * math.cos(self.direction_rad),
                self.speed_mps * math.sin(self.direction_rad),
                2.0 * math.pi / self.period_s, self.phase_rad)


NO_GUST = Gust()


@dataclass(frozen=True)
class TargetMotion:
    """A floating target moving with constant velocity (a drifting target moves with the
    current) plus, when it drifts with a gusty current, the gust's displacement."""

    x0_m: float
    y0_m: float
    vx_mps: float = 0.0
    vy_mps: float = 0.0
    gust: Gust = field(default=NO_GUST)

    def __post_init__(self) -> None:
        for name in ("x0_m", "y0_m", "vx_mps", "vy_mps"):
            object.__setattr__(self, name, check_finite("target", name, getattr(self, name)))

    def position(self, t_s: float) -> tuple[float, float]:
        ax, ay, om, ph = self.gust.packed()
        return target_position(float(t_s), self.x0_m, self.y0_m, self.vx_mps, self.vy_mps,
                               ax, ay, om, ph)

    def packed(self) -> np.ndarray:
        ax, ay, om, ph = self.gust.packed()
        return np.array([self.x0_m, self.y0_m, self.vx_mps, self.vy_mps, ax, ay, om, ph])

    @property
    def speed_mps(self) -> float:
        return math.hypot(self.vx_mps, self.vy_mps)


@dataclass(frozen=True)
class SensorModel:
    """Perception of the target: Gaussian noise on bearing and range, random drop-outs, outliers,
    a maximum detection range and a field of view. All zero/infinite/full by default.

    An outlier is a detection of something else (a wave crest, another object): with
    `outlier_probability` the measurement is replaced by a bearing uniform over the circle and a
    range uniform in [0, 2 x true range + 10 m]. The controller's estimator must reject it (its
    innovation gate); outliers are drawn after the noise, so `outlier_probability = 0` leaves
    every other random draw of a run unchanged. The field of view (`fov_rad`, centred on
    `fov_centre_rad` relative to the bow, counter-clockwise) and the maximum range are
    geometric: a target outside them is not seen, and no random number is drawn."""

    bearing_std_rad: float = 0.0
    range_std_m: float = 0.0
    dropout_probability: float = 0.0
    max_range_m: float = math.inf
    outlier_probability: float = 0.0
    fov_rad: float = 2.0 * math.pi
    fov_centre_rad: float = 0.0

    def __post_init__(self) -> None:
        check_nonnegative("sensor", "bearing_std_rad", self.bearing_std_rad)
        check_nonnegative("sensor", "range_std_m", self.range_std_m)
        check_range("sensor", "dropout_probability", self.dropout_probability, 0.0, 1.0)
        check_range("sensor", "outlier_probability", self.outlier_probability, 0.0, 1.0)
        check_range("sensor", "fov_rad", self.fov_rad, 1e-3, 2.0 * math.pi)
        check_range("sensor", "fov_centre_rad", self.fov_centre_rad, -math.pi, math.pi)
        if not (self.max_range_m > 0.0):
            raise ValueError(f"sensor: field 'max_range_m' = {self.max_range_m!r}: expected > 0")

    @property
    def is_perfect(self) -> bool:
        """No random draw at all (noise, drop-outs and outliers off)."""
        return (
            self.bearing_std_rad == 0.0
            and self.range_std_m == 0.0
            and self.dropout_probability == 0.0
            and self.outlier_probability == 0.0
        )

    def packed(self) -> np.ndarray:
        return np.array([self.bearing_std_rad, self.range_std_m, self.dropout_probability,
                         self.outlier_probability, self.max_range_m, self.fov_rad,
                         self.fov_centre_rad, 1.0 if self.is_perfect else 0.0])


_UNUSED_RNG = np.random.default_rng(0)


@dataclass(frozen=True)
class Environment:
    """Current (global frame, steady plus optional gust) acting on the vessel; optional target
    and sensor model."""

    current_x_mps: float = 0.0
    current_y_mps: float = 0.0
    target: TargetMotion | None = None
    sensor: SensorModel = field(default_factory=SensorModel)
    gust: Gust = field(default=NO_GUST)

    def __post_init__(self) -> None:
        check_finite("current", "current_x_mps", self.current_x_mps)
        check_finite("current", "current_y_mps", self.current_y_mps)

    @classmethod
    def from_current(cls, speed_mps: float, direction_rad: float, **kw) -> Environment:
        """Current given as speed and the direction it flows towards (CCW from east)."""
        check_nonnegative("current", "speed_mps", speed_mps)
        check_finite("current", "direction_rad", direction_rad)
        return cls(speed_mps * math.cos(direction_rad), speed_mps * math.sin(direction_rad), **kw)

    def current_at(self, t_s: float) -> tuple[float, float]:
        ax, ay, om, ph = self.gust.packed()
        return current_at(float(t_s), self.current_x_mps, self.current_y_mps, ax, ay, om, ph)

    def packed_current(self) -> np.ndarray:
        ax, ay, om, ph = self.gust.packed()
        return np.array([self.current_x_mps, self.current_y_mps, ax, ay, om, ph])

    def observe_target(
        self, t_s: float, x_m: float, y_m: float, rng: np.random.Generator | None,
        psi_rad: float = 0.0,
    ) -> tuple[float, float] | None:
        """Global bearing (rad) and range (m) of the target as perception reports it, or None."""
        if self.target is None:
            return None
        xt, yt = self.target.position(t_s)
        s = self.sensor
        perfect = s.is_perfect
        if not perfect and rng is None:
            raise ValueError("a noisy sensor model needs a random generator (rng=...)")
        seen, bearing, rng_m = observe_kernel(
            rng if rng is not None else _UNUSED_RNG, xt, yt, float(x_m), float(y_m),
            float(psi_rad), s.bearing_std_rad, s.range_std_m, s.dropout_probability,
            s.outlier_probability, s.max_range_m, s.fov_rad, s.fov_centre_rad, perfect)
        return (bearing, rng_m) if seen else None
