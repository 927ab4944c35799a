"""The one interface every path-following guidance law implements.

A law keeps its own internal state (projection hint, integral term, adaptive estimate, warm
start) explicitly, is reset explicitly, and takes dt as an argument. It sees a `Path` (never a
waypoint list) and the measured vessel state, and returns a typed `GuidanceOutput`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

from usv_salvage.types import VesselState


@dataclass(frozen=True)
class GuidanceOutput:
    psi_d_rad: float          # desired heading
    cross_track_m: float      # signed y_e (eq. 9), > 0 left of the path direction
    s_m: float                # arc length of the closest point
    tangent_rad: float        # gamma_c
    curvature_1pm: float      # signed curvature at the closest point
    curved: bool              # segment classification of eq. 10
    at_end: bool              # the closest point is the end of the path
    diagnostics: dict[str, float] = field(default_factory=dict)  # beta_rad, lookahead_m, ...


class GuidanceLaw(ABC):
    """Path-following guidance: heading from the path and the vessel state."""

    name: str = ""

    @abstractmethod
    def reset(self) -> None:
        """Forget all internal state (integrators, estimates, projection hint, warm start)."""

    @abstractmethod
    def update(self, path, state: VesselState, dt_s: float) -> GuidanceOutput:
        """One guidance period. `path` may change between calls (re-planning); a new path object
        resets the projection hint."""
