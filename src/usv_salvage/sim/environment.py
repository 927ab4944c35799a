"""The world around the vessel: current, the salvage target's motion, perception noise."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from usv_salvage.params import check_finite, check_nonnegative, check_range


@dataclass(frozen=True)
class TargetMotion:
    """A floating target moving with constant velocity (a drifting target moves with the current)."""

    x0_m: float
    y0_m: float
    vx_mps: float = 0.0
    vy_mps: float = 0.0

    def __post_init__(self) -> None:
        for name in ("x0_m", "y0_m", "vx_mps", "vy_mps"):
            object.__setattr__(self, name, check_finite("target", name, getattr(self, name)))

    def position(self, t_s: float) -> tuple[float, float]:
        return self.x0_m + self.vx_mps * t_s, self.y0_m + self.vy_mps * t_s

    @property
    def speed_mps(self) -> float:
        return math.hypot(self.vx_mps, self.vy_mps)


@dataclass(frozen=True)
class SensorModel:
    """Perception of the target: Gaussian noise on bearing and range, random drop-outs, outliers
    and a maximum detection range. All zero/infinite by default (perfect perception).

    An outlier is a detection of something else (a wave crest, another object): with
    `outlier_probability` the measurement is replaced by a bearing uniform over the circle and a
    range uniform in [0, 2 x true range + 10 m]. The controller's estimator must reject it (its
    innovation gate); outliers are drawn after the noise, so `outlier_probability = 0` leaves
    every other random draw of a run unchanged."""

    bearing_std_rad: float = 0.0
    range_std_m: float = 0.0
    dropout_probability: float = 0.0
    max_range_m: float = math.inf
    outlier_probability: float = 0.0

    def __post_init__(self) -> None:
        check_nonnegative("sensor", "bearing_std_rad", self.bearing_std_rad)
        check_nonnegative("sensor", "range_std_m", self.range_std_m)
        check_range("sensor", "dropout_probability", self.dropout_probability, 0.0, 1.0)
        check_range("sensor", "outlier_probability", self.outlier_probability, 0.0, 1.0)
        if not (self.max_range_m > 0.0):
            raise ValueError(f"sensor: field 'max_range_m' = {self.max_range_m!r}: expected > 0")

    @property
    def is_perfect(self) -> bool:
        return (
            self.bearing_std_rad == 0.0
            and self.range_std_m == 0.0
            and self.dropout_probability == 0.0
            and self.outlier_probability == 0.0
            and math.isinf(self.max_range_m)
        )


@dataclass(frozen=True)
class Environment:
    """Constant current (global frame) acting on the vessel; optional target and sensor model."""

    current_x_mps: float = 0.0
    current_y_mps: float = 0.0
    target: TargetMotion | None = None
    sensor: SensorModel = field(default_factory=SensorModel)

    def __post_init__(self) -> None:
        check_finite("current", "current_x_mps", self.current_x_mps)
        check_finite("current", "current_y_mps", self.current_y_mps)

    @classmethod
    def from_current(cls, speed_mps: float, direction_rad: float, **kw) -> Environment:
        """Current given as speed and the direction it flows towards (CCW from east)."""
        check_nonnegative("current", "speed_mps", speed_mps)
        check_finite("current", "direction_rad", direction_rad)
        return cls(speed_mps * math.cos(direction_rad), speed_mps * math.sin(direction_rad), **kw)

    def observe_target(
        self, t_s: float, x_m: float, y_m: float, rng: np.random.Generator | None
    ) -> tuple[float, float] | None:
        """Global bearing (rad) and range (m) of the target as perception reports it, or None."""
        if self.target is None:
            return None
        xt, yt = self.target.position(t_s)
        bearing = math.atan2(yt - y_m, xt - x_m)
        rng_m = math.hypot(xt - x_m, yt - y_m)
        if rng_m > self.sensor.max_range_m:
            return None
        if not self.sensor.is_perfect:
            if rng is None:
                raise ValueError("a noisy sensor model needs a random generator (rng=...)")
            if rng.random() < self.sensor.dropout_probability:
                return None
            bearing += self.sensor.bearing_std_rad * rng.standard_normal()
            rng_m = abs(rng_m + self.sensor.range_std_m * rng.standard_normal())
            if self.sensor.outlier_probability > 0.0 and rng.random() < self.sensor.outlier_probability:
                bearing = rng.uniform(-math.pi, math.pi)
                rng_m = rng.uniform(0.0, 2.0 * rng_m + 10.0)
        return bearing, rng_m
