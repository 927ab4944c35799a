"""The trial plan: propeller commands a user runs on the water to identify the boat.

`trial_plan(n_max_rps)` gives a 10 Hz sequence of piecewise-constant commands within +-n_max
(left = port), made of named manoeuvres. The first part identifies, the last part (a bit over
30 %, the share `identify` holds out by default) repeats every kind of manoeuvre with other
amplitudes, so the held-out validation sees what the fit saw, not one straight run.

Why each manoeuvre is there (what it makes identifiable in the general model):
- rest: zero thrust, the boat drifts: the constant disturbance (tau_x, tau_y, tau_n);
- acceleration: both ahead to 25, 50, 75, 100 % of n_max: ahead thrust against linear and
  quadratic surge damping (two or more steady speeds separate X_u from X_uu), surge mass;
- stop: coasting and a crash stop from speed: surge damping alone, astern thrust while moving;
- reverse: both astern at 50 and 100 %: the astern thrust coefficient;
- turn-in-place (port, starboard): yaw inertia, linear and quadratic yaw damping, the lever arm
  of the thrust, and from the difference of the two directions the yaw disturbance;
- turning-circle (both ways, two radii): sway at speed: the Coriolis coupling m_u u r, sway
  damping, Munk moment, the sway-yaw cross terms;
- zig-zag: alternating differential thrust at speed: the sway-yaw mass coupling and transients;
- mixed: random held levels of both propellers (seeded): persistent excitation of everything,
  including combinations the structured part misses;
- slow: random low levels (within 35 % of n_max): the low-speed regime in which a salvage
  mission holds its target, so that the fit weighs it (a boat's damping and thrust at low
  speed differ from those at speed, and the model is a compromise between them).
Durations are multiples of `hold_s` (10 s by default, fit for boats of 2-6 m; use about 3 x the
time the boat takes to reach speed). The whole plan lasts about 7 minutes at hold_s = 10 s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from usv_salvage.errors import ParameterError

PLAN_DT_S = 0.1
MANOEUVRES = ("rest", "acceleration", "stop", "reverse", "turn-in-place", "turning-circle", "zig-zag",
              "mixed", "slow")


@dataclass(frozen=True)
class TrialSegment:
    """One manoeuvre of the plan: [start_s, end_s), its kind and which part it belongs to."""

    start_s: float
    end_s: float
    manoeuvre: str
    description: str
    part: str  # "identification" or "validation"


@dataclass(frozen=True)
class TrialPlan:
    """Commands at 10 Hz (row k is held over [t_k, t_k + 0.1 s)) and the manoeuvre table."""

    time_s: np.ndarray
    n_left_rps: np.ndarray
    n_right_rps: np.ndarray
    segments: tuple[TrialSegment, ...]
    n_max_rps: float

    @property
    def duration_s(self) -> float:
        return float(len(self.time_s) * PLAN_DT_S)

    @property
    def commands(self) -> np.ndarray:
        return np.column_stack([self.n_left_rps, self.n_right_rps])

    @property
    def validation_start_s(self) -> float:
        return min(s.start_s for s in self.segments if s.part == "validation")

    def write(self, path: str | Path) -> tuple[Path, Path]:
        """PLAN.csv (time_s,n_left_rps,n_right_rps) and PLAN.manoeuvres.csv beside it."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        lines = ["time_s,n_left_rps,n_right_rps"]
        lines += [f"{t:.1f},{a:.4f},{b:.4f}" for t, a, b in zip(self.time_s, self.n_left_rps,
                                                                  self.n_right_rps, strict=True)]
        path.write_text("\n".join(lines) + "\n")
        table = path.with_name(path.stem + ".manoeuvres.csv")
        rows = ["start_s,end_s,part,manoeuvre,description"]
        rows += [f"{s.start_s:.1f},{s.end_s:.1f},{s.part},{s.manoeuvre},\"{s.description}\""
                 for s in self.segments]
        table.write_text("\n".join(rows) + "\n")
        return path, table


class _Builder:
    def __init__(self, n_max: float, hold_s: float) -> None:
        self.n_max = n_max
        self.hold = hold_s
        self.rows: list[tuple[float, float]] = []
        self.segments: list[TrialSegment] = []
        self.part = "identification"

    @property
    def t(self) -> float:
        return len(self.rows) * PLAN_DT_S

    def hold_cmd(self, left: float, right: float, holds: float) -> None:
        k = max(1, int(round(holds * self.hold / PLAN_DT_S)))
        self.rows += [(left * self.n_max, right * self.n_max)] * k

    def segment(self, manoeuvre: str, description: str, steps) -> None:
        t0 = self.t
        for left, right, holds in steps:
            self.hold_cmd(left, right, holds)
        self.segments.append(TrialSegment(round(t0, 1), round(self.t, 1), manoeuvre, description, self.part))

    def random_levels(self, rng: np.random.Generator, holds: float, lo: float = -0.6, hi: float = 1.0
                      ) -> list[tuple[float, float, float]]:
        """Random held levels (each 0.2-0.5 holds) of both propellers in [lo, hi] x n_max."""
        steps = []
        left_holds = holds
        while left_holds > 1e-9:
            h = min(left_holds, float(rng.uniform(0.2, 0.5)))
            steps.append((float(rng.uniform(lo, hi)), float(rng.uniform(lo, hi)), h))
            left_holds -= h
        return steps


def trial_plan(n_max_rps: float, hold_s: float = 10.0, seed: int = 0) -> TrialPlan:
    """The trial plan of the module docstring for propellers limited to +-n_max_rps."""
    if not (isinstance(n_max_rps, int | float) and math.isfinite(n_max_rps) and 0.0 < n_max_rps <= 1000.0):
        raise ParameterError("n_max_rps", n_max_rps, "a propeller speed limit in (0, 1000] r/s", "trials")
    if not (isinstance(hold_s, int | float) and math.isfinite(hold_s) and 2.0 <= hold_s <= 120.0):
        raise ParameterError("hold_s", hold_s, "a hold time in [2, 120] s", "trials")
    rng = np.random.default_rng(seed)
    b = _Builder(float(n_max_rps), float(hold_s))
    # --- identification part -------------------------------------------------------------------
    b.segment("rest", "both propellers stopped: the boat drifts", [(0.0, 0.0, 0.5)])
    b.segment("acceleration", "both ahead at 25, 50, 75, 100 % of n_max",
              [(0.25, 0.25, 1.0), (0.5, 0.5, 1.0), (0.75, 0.75, 1.0), (1.0, 1.0, 1.0)])
    b.segment("stop", "coast from full speed, then 60 % ahead and a crash stop (full astern)",
              [(0.0, 0.0, 1.0), (0.6, 0.6, 0.8), (-1.0, -1.0, 0.4), (0.0, 0.0, 0.6)])
    b.segment("reverse", "both astern at 50 and 100 % of n_max, then stop",
              [(-0.5, -0.5, 1.0), (-1.0, -1.0, 1.0), (0.0, 0.0, 0.8)])
    b.segment("turn-in-place", "spin to port and to starboard at 50 % and 100 % differential",
              [(-0.5, 0.5, 1.0), (0.0, 0.0, 0.5), (0.5, -0.5, 1.0), (0.0, 0.0, 0.5),
               (-1.0, 1.0, 0.8), (1.0, -1.0, 0.8), (0.0, 0.0, 0.5)])
    b.segment("turning-circle", "steady turns at speed to port and starboard, two radii",
              [(0.3, 0.9, 1.5), (0.9, 0.3, 1.5), (0.6, 0.85, 1.0), (0.85, 0.6, 1.0), (0.0, 0.0, 0.5)])
    zig = []
    for i in range(8):
        d = 0.3 if i % 2 == 0 else -0.3
        zig.append((0.7 - d, 0.7 + d, 0.4))
    for i in range(6):
        d = 0.4 if i % 2 == 0 else -0.4
        zig.append((0.45 - d, 0.45 + d, 0.4))
    b.segment("zig-zag", "alternating differential thrust at speed (4 s switching), two amplitudes", zig)
    b.segment("mixed", "random held levels of both propellers", b.random_levels(rng, 3.0))
    b.segment("slow", "random low levels (within 35 % of n_max): manoeuvring at low speed, as "
              "when holding a target", b.random_levels(rng, 3.0, -0.35, 0.35))
    b.segment("rest", "both propellers stopped", [(0.0, 0.0, 0.5)])
    # --- validation part (held out by `identify`) ----------------------------------------------
    b.part = "validation"
    b.segment("acceleration", "both ahead at 80 %", [(0.8, 0.8, 1.0)])
    zig = []
    for i in range(4):
        d = 0.35 if i % 2 == 0 else -0.35
        zig.append((0.5 - d, 0.5 + d, 0.6))
    b.segment("zig-zag", "alternating differential thrust (6 s switching)", zig)
    b.segment("turning-circle", "a turn at speed to port", [(0.4, 0.9, 1.0)])
    b.segment("turn-in-place", "spin to starboard at 70 %", [(0.7, -0.7, 0.8), (0.0, 0.0, 0.4)])
    # Short: going astern a boat is directionally unstable (its Munk moment), and a free-run
    # prediction through a long astern run measures which way tiny asymmetries tip it, not the model.
    b.segment("reverse", "both astern at 60 %, briefly", [(-0.6, -0.6, 0.4)])
    b.segment("stop", "stop", [(0.0, 0.0, 0.6)])
    b.segment("mixed", "random held levels of both propellers", b.random_levels(rng, 5.0))
    b.segment("slow", "random low levels (within 35 % of n_max)", b.random_levels(rng, 2.0, -0.35, 0.35))
    b.segment("rest", "both propellers stopped", [(0.0, 0.0, 0.8)])
    rows = np.array(b.rows)
    time_s = np.round(np.arange(len(rows)) * PLAN_DT_S, 10)
    return TrialPlan(time_s=time_s, n_left_rps=rows[:, 0], n_right_rps=rows[:, 1],
                     segments=tuple(b.segments), n_max_rps=float(n_max_rps))
