"""Plausibility bounds: how large an input may be before it stops meaning anything physical.

A finite number can still be nonsense (a heading of 1e300 rad, a surge speed of 1e6 m/s, a
current of 100 m/s): it passes a NaN check and then breaks the arithmetic far from where it came
in. Every input is therefore checked against a bound, and the bounds that depend on the boat are
derived from the boat (its top speed, its turn rate), never a constant measured on one hull.
The bounds are listed in the README ("Inputs and limits"); the table there is generated from
`describe_limits`.

Fixed bounds (not the boat's): positions |x|, |y| <= 1e7 m (a local tangent-plane frame; 1e7 m
keeps the float resolution below 2 nm), angles |a| <= 1e4 rad (an unwrapped heading may grow past
2 pi; 1e4 rad keeps the resolution below 2e-12 rad), time stamps |t| <= 1e10 s (Unix time fits;
the resolution stays below 2 us), a control period in [1 ms, 1 s].

The boat's bounds (`StateLimits.for_vessel`, from `usv_salvage.vessels.capabilities`, so for
any model kind): speeds over ground |u|, |v|, |(u, v)| <= 2 U (U = the top speed through calm
water at full thrust, ahead or astern: the boat at full speed plus a current as fast, the largest
current a scenario accepts); yaw rate |r| <= 3 R (R = the steady spin rate in place at full
differential thrust: the boat's own turn plus waves and gusts); each capped at an absolute
ceiling (100 m/s, 20 rad/s) for a vessel whose
model has no damping and so no finite top speed or spin rate.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

from usv_salvage.params import Vessel

POSITION_LIMIT_M = 1e7
ANGLE_LIMIT_RAD = 1e4
TIME_LIMIT_S = 1e10
MIN_CONTROL_PERIOD_S = 1e-3
MAX_CONTROL_PERIOD_S = 1.0
SPEED_MARGIN = 2.0          # over-ground speeds: top speed through the water + a current as fast
YAW_RATE_MARGIN = 3.0       # the spin rate in place, plus waves and gusts
SPEED_CEILING_MPS = 100.0
YAW_RATE_CEILING_RADPS = 20.0


@functools.lru_cache(maxsize=64)
def _capabilities(vessel: Vessel) -> tuple[float, float]:
    """(top speed ahead or astern, spin rate) from `vessels.capabilities` (any model kind,
    simulated through the compiled kernels; about 0.2 s, once per vessel and process); inf for a
    model without the damping that makes them finite."""
    from usv_salvage.errors import ParameterError
    from usv_salvage.vessels.capabilities import capabilities

    try:
        cap = capabilities(vessel)
    except (ParameterError, ValueError, ArithmeticError):
        return math.inf, math.inf
    top = max(abs(cap.top_speed_mps), abs(cap.top_speed_astern_mps))
    spin = abs(cap.spin_rate_radps)
    return (top if math.isfinite(top) else math.inf), (spin if math.isfinite(spin) else math.inf)


def top_speed_mps(vessel: Vessel) -> float:
    """Steady speed through calm water at full thrust, ahead or astern (the larger)."""
    return _capabilities(vessel)[0]


def turn_rate_in_place_radps(vessel: Vessel) -> float:
    """Steady yaw rate turning in place at full differential thrust (the capabilities' spin)."""
    return _capabilities(vessel)[1]


def hull_radius_m(vessel: Vessel) -> float:
    """Half the diagonal of the L x b hull rectangle: a target farther than this from the body
    origin is outside the hull whatever the heading."""
    return 0.5 * math.hypot(vessel.length_m, vessel.beam_m)


@dataclass(frozen=True)
class StateLimits:
    """Bounds on a vessel state (own navigation, a scenario's initial state)."""

    position_m: float
    angle_rad: float
    speed_mps: float
    yaw_rate_radps: float

    @classmethod
    def for_vessel(cls, vessel: Vessel) -> StateLimits:
        return cls(position_m=POSITION_LIMIT_M, angle_rad=ANGLE_LIMIT_RAD,
                   speed_mps=min(SPEED_MARGIN * top_speed_mps(vessel), SPEED_CEILING_MPS),
                   yaw_rate_radps=min(YAW_RATE_MARGIN * turn_rate_in_place_radps(vessel),
                                      YAW_RATE_CEILING_RADPS))

    def within(self, x_m: float, y_m: float, psi_rad: float, u_mps: float, v_mps: float,
               r_radps: float) -> bool:
        """Every field within its bound (the fast path; `violation` says which one is not)."""
        pos, spd = self.position_m, self.speed_mps
        return (abs(x_m) <= pos and abs(y_m) <= pos and abs(psi_rad) <= self.angle_rad
                and abs(u_mps) <= spd and abs(v_mps) <= spd and abs(r_radps) <= self.yaw_rate_radps
                and u_mps * u_mps + v_mps * v_mps <= spd * spd)

    def bound(self, name: str) -> tuple[float, str]:
        """(limit on |value|, what it is) of a state field."""
        if name in ("x_m", "y_m"):
            return self.position_m, "m (a local frame)"
        if name == "psi_rad":
            return self.angle_rad, "rad"
        if name in ("u_mps", "v_mps"):
            return self.speed_mps, "m/s (2 x the vessel's top speed)"
        if name == "r_radps":
            return self.yaw_rate_radps, "rad/s (3 x the vessel's spin rate in place)"
        raise KeyError(name)

    def violation(self, name: str, value: float) -> str | None:
        """None if |value| is within the field's bound, else what was expected."""
        limit, what = self.bound(name)
        if abs(value) <= limit:
            return None
        return f"|{name}| <= {limit:.6g} {what}"

    def speed_violation(self, u_mps: float, v_mps: float) -> str | None:
        if math.hypot(u_mps, v_mps) <= self.speed_mps:
            return None
        return f"a speed |(u, v)| <= {self.speed_mps:.6g} m/s (2 x the vessel's top speed)"


def describe_limits(vessel: Vessel) -> dict[str, Any]:
    """The bounds for one vessel, for the README table and for error messages."""
    lim = StateLimits.for_vessel(vessel)
    return {"vessel": vessel.name, "top_speed_mps": top_speed_mps(vessel),
            "turn_rate_in_place_radps": turn_rate_in_place_radps(vessel),
            "position_m": lim.position_m, "angle_rad": lim.angle_rad, "speed_mps": lim.speed_mps,
            "yaw_rate_radps": lim.yaw_rate_radps, "hull_radius_m": hull_radius_m(vessel),
            "workspace_radius_max_m": 2.0 * vessel.length_m}
