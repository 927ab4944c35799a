"""The STT phase machine (Figs. 3 and 11): explicit phases, logged transitions, hysteresis.

    WAITING ──seen──> RAPID_APPROACH ──l < 10 L──> BRAKING ──speed <= exit──> TERMINAL_TRACKING
                            ^                         │                          │   ^
                            └────── l > 12 L ─────────┴──────────────────────────┤   │ released
                                                                                 v   │ (2 s)
                                                         captured for 3 s ──> HOLDING
    any phase ── no observation for lost_timeout_s ──> TARGET_LOST ── seen again ──> (by distance)

- Rapid approach beyond `terminal_switch_lengths` L (10 L, paper); back to it from inside only
  beyond `rapid_resume_lengths` L (12 L), so the machine cannot chatter around 10 L. An
  addition (`brake_clearance_lengths`): the brake also starts before 10 L when the distance minus
  the predicted full-reverse stopping distance (`speed.stopping_distance_m`) falls below that
  many L; the resume distance is then that brake distance + the same margin.
- BRAKING (full reverse) ends at `braking_exit_speed_mps` through the water; entering terminal
  tracking already slow skips it.
- HOLDING = inside the starboard workspace semicircle for `capture_confirm_s`, left after
  `release_confirm_s` outside; the terminal guidance keeps running (HOLDING reports that the arm
  can work). TARGET_LOST: zero propeller speed. With rapid approach disabled (scenario kind
  "target") RAPID_APPROACH and BRAKING are never entered.
Why, and the measurements: docs/decisions.md, "The published STT".
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum


class Phase(Enum):
    WAITING = "waiting"
    RAPID_APPROACH = "rapid_approach"
    BRAKING = "braking"
    TERMINAL_TRACKING = "terminal_tracking"
    HOLDING = "holding"
    TARGET_LOST = "target_lost"

    @property
    def code(self) -> float:
        """A number for the diagnostics columns (which are floats)."""
        return float(list(Phase).index(self))


@dataclass(frozen=True)
class Transition:
    t_s: float
    from_phase: Phase
    to_phase: Phase
    reason: str

    def as_dict(self) -> dict[str, object]:
        return {"t_s": self.t_s, "from": self.from_phase.value, "to": self.to_phase.value,
                "reason": self.reason}


@dataclass(frozen=True)
class PhaseInputs:
    """What the machine decides on, each control period."""

    t_s: float
    has_estimate: bool          # a target estimate exists and is not older than the lost timeout
    distance_m: float           # estimated distance to the target (any value if no estimate)
    water_speed_mps: float      # the USV's surge speed through the water
    captured: bool              # estimated target inside the starboard workspace semicircle
    stopping_distance_m: float = 0.0   # predicted full-reverse stopping distance towards the target


class PhaseMachine:
    """Phase logic only (no guidance): testable on its own with synthetic inputs."""

    def __init__(self, terminal_switch_m: float, rapid_resume_m: float, braking_exit_speed_mps: float,
                 capture_confirm_s: float, release_confirm_s: float, rapid_enabled: bool = True,
                 brake_clearance_m: float = 0.0) -> None:
        if not rapid_resume_m > terminal_switch_m:
            raise ValueError(f"rapid_resume_m = {rapid_resume_m} must exceed terminal_switch_m = "
                             f"{terminal_switch_m} (hysteresis)")
        if not brake_clearance_m >= 0.0:
            raise ValueError(f"brake_clearance_m = {brake_clearance_m} must be >= 0")
        self.brake_clearance_m = float(brake_clearance_m)
        self.terminal_switch_m = float(terminal_switch_m)
        self.rapid_resume_m = float(rapid_resume_m)
        self.braking_exit_speed_mps = float(braking_exit_speed_mps)
        self.capture_confirm_s = float(capture_confirm_s)
        self.release_confirm_s = float(release_confirm_s)
        self.rapid_enabled = bool(rapid_enabled)
        self.reset()

    def reset(self) -> None:
        self.phase = Phase.WAITING
        self.transitions: list[Transition] = []
        self._captured_since: float | None = None
        self._released_since: float | None = None
        self._switched_at_m = self.terminal_switch_m

    @property
    def resume_m(self) -> float:
        """Back to rapid approach beyond this: 12 L, or the hysteresis band (2 L) above the
        distance the last brake started at if that was farther than 10 L."""
        return max(self.rapid_resume_m,
                   self._switched_at_m + (self.rapid_resume_m - self.terminal_switch_m))

    def _go(self, t_s: float, to: Phase, reason: str) -> None:
        if to is not self.phase:
            self.transitions.append(Transition(t_s, self.phase, to, reason))
            self.phase = to
            self._captured_since = None
            self._released_since = None

    def _entry_phase(self, inp: PhaseInputs) -> tuple[Phase, str]:
        """Where to go when the target is (re-)acquired."""
        if self.rapid_enabled and inp.distance_m > self.terminal_switch_m:
            return Phase.RAPID_APPROACH, f"target at {inp.distance_m:.1f} m > {self.terminal_switch_m:.1f} m"
        if self.rapid_enabled and inp.water_speed_mps > self.braking_exit_speed_mps:
            return Phase.BRAKING, f"target at {inp.distance_m:.1f} m, speed {inp.water_speed_mps:.2f} m/s"
        return Phase.TERMINAL_TRACKING, f"target at {inp.distance_m:.1f} m"

    def update(self, inp: PhaseInputs) -> Phase:
        t = inp.t_s
        ph = self.phase
        if not inp.has_estimate:
            if ph not in (Phase.WAITING, Phase.TARGET_LOST):
                self._go(t, Phase.TARGET_LOST, "no valid observation within the lost timeout")
            return self.phase
        if ph in (Phase.WAITING, Phase.TARGET_LOST):
            to, why = self._entry_phase(inp)
            self._go(t, to, ("acquired: " if ph is Phase.WAITING else "re-acquired: ") + why)
            return self.phase
        if ph is Phase.RAPID_APPROACH:
            left = inp.distance_m - inp.stopping_distance_m
            if inp.distance_m < self.terminal_switch_m:
                self._switched_at_m = self.terminal_switch_m
                self._go(t, Phase.BRAKING,
                         f"distance {inp.distance_m:.1f} m < {self.terminal_switch_m:.1f} m")
            elif self.brake_clearance_m > 0.0 and left < self.brake_clearance_m:
                self._switched_at_m = inp.distance_m
                self._go(t, Phase.BRAKING,
                         f"distance {inp.distance_m:.1f} m - stopping distance "
                         f"{inp.stopping_distance_m:.1f} m < clearance {self.brake_clearance_m:.1f} m")
            return self.phase
        # Inside the terminal region: back to rapid approach only beyond the resume distance.
        if self.rapid_enabled and inp.distance_m > self.resume_m:
            self._go(t, Phase.RAPID_APPROACH,
                     f"distance {inp.distance_m:.1f} m > {self.resume_m:.1f} m")
            return self.phase
        if ph is Phase.BRAKING:
            if inp.water_speed_mps <= self.braking_exit_speed_mps:
                self._go(t, Phase.TERMINAL_TRACKING,
                         f"speed {inp.water_speed_mps:.2f} m/s <= {self.braking_exit_speed_mps:.2f} m/s")
            return self.phase
        if ph is Phase.TERMINAL_TRACKING:
            if inp.captured:
                if self._captured_since is None:
                    self._captured_since = t
                if t - self._captured_since >= self.capture_confirm_s - 1e-9:
                    self._go(t, Phase.HOLDING, f"target in the workspace for {self.capture_confirm_s:.1f} s")
            else:
                self._captured_since = None
            return self.phase
        if ph is Phase.HOLDING:
            if not inp.captured:
                if self._released_since is None:
                    self._released_since = t
                if t - self._released_since >= self.release_confirm_s - 1e-9:
                    self._go(t, Phase.TERMINAL_TRACKING,
                             f"target out of the workspace for {self.release_confirm_s:.1f} s")
            else:
                self._released_since = None
        return self.phase
