"""A tuning study scaled to the boat: manoeuvre and gain bounds from what the vessel can do.

So that one study file tunes a 2 m and a 6 m boat alike (`data/tuning-boat.toml`), a study with
a [boat_relative] section is written in the boat's own units, resolved for each vessel here:
- speed step = `speed_step_fraction` x the top speed (capabilities); heading step as given (rad);
- authority time scales: T_u = speed step / full-thrust acceleration (the time to reach the step
  at full thrust, drag ignored), T_psi = the time to turn the heading step in place at full
  differential thrust, max(step / spin rate, sqrt(2 step / initial yaw acceleration));
- duration cap = `duration_time_constants` x max(T_u, T_psi) + the objective's settle and hold
  windows (so the windows always fit);
- gain scales (propeller r/s per unit error): the speed channel's n_max / speed step, the
  heading channel's n_max / heading step (full thrust at a full-step error); integral gains
  (per-sample at the 0.1 s reference period of `controller`) scale with 0.1 s / T, derivative
  gains with T. Bounds and the start are given in these units (dimensionless K), and the gains
  are K x scale.
How well this puts different boats' gains on one scale: docs/decisions.md, "Tuning scaled to the
boat".
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from usv_salvage.controller import INTEGRAL_REFERENCE_PERIOD_S
from usv_salvage.errors import ParameterError
from usv_salvage.model import vessel_derivative
from usv_salvage.vessels import Vessel, capabilities


@dataclass(frozen=True)
class GainScales:
    """The boat's scales for the six gains (eq. 25 order) and the numbers they come from."""

    speed_step_mps: float
    heading_step_rad: float
    top_speed_mps: float
    accel_mps2: float
    spin_rate_radps: float
    yaw_accel_radps2: float
    speed_time_s: float
    heading_time_s: float
    gains: tuple[float, float, float, float, float, float]

    @property
    def time_constant_s(self) -> float:
        return max(self.speed_time_s, self.heading_time_s)

    def to_dict(self) -> dict[str, float | list[float]]:
        d = asdict(self)
        d["gains"] = list(self.gains)
        d["time_constant_s"] = self.time_constant_s
        return d


def gain_scales(vessel: Vessel, speed_step_fraction: float, heading_step_rad: float) -> GainScales:
    """The scales of the module docstring for `vessel` (calm water, no disturbance)."""
    if not 0.0 < speed_step_fraction <= 1.0:
        raise ParameterError("speed_step_fraction", speed_step_fraction, "a fraction in (0, 1]",
                             "tuning.boat_relative")
    if not (math.isfinite(heading_step_rad) and heading_step_rad != 0.0):
        raise ParameterError("heading_step_rad", heading_step_rad, "a non-zero step", "tuning.manoeuvre")
    caps = capabilities(vessel)
    step_u = speed_step_fraction * caps.top_speed_mps
    accel = vessel.max_thrust_accel_mps2()
    p = vessel.as_array()
    n_max = vessel.n_max_rps
    yaw_accel = abs(float(vessel_derivative(0.0, 0.0, 0.0, 0.0, -n_max, n_max, p, 0.0, 0.0)[5]))
    spin = abs(caps.spin_rate_radps)
    if not (accel > 0.0 and yaw_accel > 0.0 and spin > 0.0):
        raise ParameterError("vessel", vessel.name, "a vessel that can accelerate and turn in place "
                             f"(acceleration {accel:.3g} m/s^2, yaw acceleration {yaw_accel:.3g} "
                             f"rad/s^2, spin rate {spin:.3g} rad/s)", "tuning.boat_relative")
    step_psi = abs(heading_step_rad)
    t_u = step_u / accel
    t_psi = max(step_psi / spin, math.sqrt(2.0 * step_psi / yaw_accel))
    ref = INTEGRAL_REFERENCE_PERIOD_S
    kv = n_max / step_u
    kh = n_max / step_psi
    scales = (kv, kv * ref / t_u, kv * t_u, kh, kh * ref / t_psi, kh * t_psi)
    return GainScales(step_u, heading_step_rad, caps.top_speed_mps, accel, spin, yaw_accel, t_u, t_psi,
                      tuple(float(s) for s in scales))  # type: ignore[arg-type]


def to_boat_units(gains: np.ndarray, scales: GainScales) -> np.ndarray:
    """Absolute gains -> dimensionless K (the inverse of `from_boat_units`)."""
    return np.asarray(gains, dtype=float) / np.asarray(scales.gains)


def from_boat_units(k: np.ndarray, scales: GainScales) -> np.ndarray:
    return np.asarray(k, dtype=float) * np.asarray(scales.gains)
