"""Identification trials on the boat: play a trial plan through MAVLink in thrust mode and record
the identification log that `usv-salvage identify` / `onboard` read.

Plan (what `usv-salvage trials` writes): CSV `time_s,n_left_rps,n_right_rps`, time from 0,
strictly increasing, propeller commands held until the next row (left = port), within the
boat's +-n_max. The companion plays it as its "controller" (`TrialController`), with every
failsafe and the operator's takeover exactly as in a mission; the plan's clock starts at the
first engaged period and keeps running through a failsafe (whose periods command neutral and are
logged as such), so the log stays one consistent time series.

Log: CSV `time_s,x_m,y_m,heading_rad,u_mps,v_mps,r_radps,n_left_rps,n_right_rps,
n_left_cmd_rps,n_right_cmd_rps` in the package's frame (x east, y north about the datum, heading
counter-clockwise from east and continuous across +-pi, u forward, v to port, r > 0 turning to
port), one row per new navigation sample (its time stamp, from the autopilot's clock, relative to
the plan's start).
`n_*_rps` are the propeller speeds as applied: the autopilot's SERVO_OUTPUT_RAW for the thrust
servos mapped through the boat's calibration (so ArduPilot's own slew or limits show), or, when
no fresh servo report is there, what the mixer model predicts for the command sent; `n_*_cmd_rps`
are what the companion commanded (the plan, or 0 in a failsafe).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from usv_salvage.errors import ParameterError, ScenarioError
from usv_salvage.types import ControlOutput, PropellerCommand, VesselState

PLAN_COLUMNS = ("time_s", "n_left_rps", "n_right_rps")
LOG_COLUMNS = (
    "time_s",
    "x_m",
    "y_m",
    "heading_rad",
    "u_mps",
    "v_mps",
    "r_radps",
    "n_left_rps",
    "n_right_rps",
    "n_left_cmd_rps",
    "n_right_cmd_rps",
)
N_MAX_TOLERANCE = 1e-6


@dataclass(frozen=True)
class TrialPlan:
    """Propeller commands by time (zero-order hold), validated against the boat's n_max."""

    time_s: tuple[float, ...]
    n_left_rps: tuple[float, ...]
    n_right_rps: tuple[float, ...]
    source: str = "trial plan"

    def __post_init__(self) -> None:
        n = len(self.time_s)
        if n < 2 or len(self.n_left_rps) != n or len(self.n_right_rps) != n:
            raise ParameterError("time_s", n, "at least 2 rows, each with time_s, n_left_rps, n_right_rps",
                                 self.source)
        for k in range(n):
            for name, seq in zip(PLAN_COLUMNS, (self.time_s, self.n_left_rps, self.n_right_rps), strict=True):
                v = seq[k]
                if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                    raise ParameterError(f"row {k + 1}.{name}", v, "a finite number", self.source)
            if k == 0 and self.time_s[0] < 0.0:
                raise ParameterError("row 1.time_s", self.time_s[0], "a time >= 0", self.source)
            if k > 0 and not self.time_s[k] > self.time_s[k - 1]:
                raise ParameterError(f"row {k + 1}.time_s", self.time_s[k],
                                     f"a time after the previous row's ({self.time_s[k - 1]})", self.source)

    @property
    def duration_s(self) -> float:
        """Until the last row's command has been held for the plan's median row spacing."""
        steps = sorted(b - a for a, b in zip(self.time_s, self.time_s[1:], strict=False))
        return self.time_s[-1] + steps[len(steps) // 2]

    def check_limits(self, n_max_rps: float) -> None:
        """Every command within +-n_max (the boat's), or an error naming the row."""
        for k, (nl, nr) in enumerate(zip(self.n_left_rps, self.n_right_rps, strict=True)):
            for name, v in (("n_left_rps", nl), ("n_right_rps", nr)):
                if abs(v) > n_max_rps * (1.0 + N_MAX_TOLERANCE):
                    raise ParameterError(f"row {k + 1}.{name}", v,
                                         f"a propeller command within the boat's +-n_max ({n_max_rps:g} r/s)",
                                         self.source)

    def command_at(self, t_s: float) -> tuple[float, float] | None:
        """The command held at plan time t (None before 0 and after the end)."""
        if t_s < self.time_s[0] or t_s >= self.duration_s:
            return None
        import bisect

        k = bisect.bisect_right(self.time_s, t_s) - 1
        return self.n_left_rps[k], self.n_right_rps[k]

    def to_rows(self) -> list[list[float]]:
        return [list(r) for r in zip(self.time_s, self.n_left_rps, self.n_right_rps, strict=True)]

    @classmethod
    def from_rows(cls, rows: Sequence[Sequence[float]], source: str = "trial plan") -> TrialPlan:
        cols = list(zip(*rows, strict=True)) if rows else [(), (), ()]
        return cls(tuple(cols[0]), tuple(cols[1]), tuple(cols[2]), source)

    @classmethod
    def from_csv(cls, path: str | Path) -> TrialPlan:
        """Read a plan CSV; a missing file, a missing column or a bad value is a ScenarioError naming
        the file, the line and the column."""
        path = Path(path)
        src = str(path)
        try:
            with open(path, newline="") as f:
                reader = csv.DictReader(f)
                header = reader.fieldnames or []
                missing = [c for c in PLAN_COLUMNS if c not in header]
                if missing:
                    raise ScenarioError(src, missing[0], f"missing column (the plan's columns are "
                                        f"{', '.join(PLAN_COLUMNS)}; found {header})")
                rows = []
                for line, row in enumerate(reader, start=2):
                    values = []
                    for c in PLAN_COLUMNS:
                        try:
                            v = float(row[c])
                        except (TypeError, ValueError):
                            raise ScenarioError(
                                src, f"line {line}.{c}", f"{row[c]!r}: expected a number"
                            ) from None
                        if not math.isfinite(v):
                            raise ScenarioError(src, f"line {line}.{c}", f"{v!r}: expected a finite number")
                        values.append(v)
                    rows.append(values)
        except FileNotFoundError:
            raise ScenarioError(src, "<file>", "file not found") from None
        except (OSError, UnicodeDecodeError, csv.Error) as exc:
            raise ScenarioError(src, "<file>", f"cannot read the plan: {exc}") from None
        try:
            return cls.from_rows(rows, src)
        except ParameterError as exc:
            raise ScenarioError(src, exc.field.replace("row ", "data row "), f"{exc.value!r}: expected "
                                f"{exc.expected}") from None


class TrialController:
    """Plays a `TrialPlan` as the companion's controller (the `update` contract of
    `SalvageController`). `start` is shared by every controller the core builds for this run, so a
    rebuild after a failsafe continues the plan on its own clock."""

    def __init__(self, plan: TrialPlan, start: dict[str, float | None]) -> None:
        self.plan = plan
        self.start = start

    def update(
        self,
        t_s: float,
        nav: VesselState,
        bearing: Any = None,
        rng: Any = None,
        bearing_frame: str = "global",
    ) -> ControlOutput:
        if self.start.get("t_s") is None:
            self.start["t_s"] = float(t_s)
        tp = float(t_s) - float(self.start["t_s"])  # type: ignore[arg-type]
        cmd = self.plan.command_at(tp)
        phase = "trial" if cmd is not None else "trial_done"
        nl, nr = cmd if cmd is not None else (0.0, 0.0)
        return ControlOutput(PropellerCommand(float(nl), float(nr), False), nav.psi_rad, nav.u_mps, phase,
                             {"trial_time_s": tp})


def trial_controller_factory(plan: TrialPlan):
    """A factory whose controllers share the plan's start time."""
    start: dict[str, float | None] = {"t_s": None}
    return lambda: TrialController(plan, start)


class TrialLog:
    """The identification log CSV, written row by row (flushed, so a run cut short keeps it)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.path, "w", newline="")  # noqa: SIM115 -- closed in close()
        self._w = csv.writer(self._f)
        self._w.writerow(LOG_COLUMNS)
        self.rows = 0
        self.predicted_rows = 0
        self._last_t = -math.inf
        self._psi_prev: float | None = None
        self._psi_unwrapped = 0.0

    def row(
        self,
        t_s: float,
        state: VesselState,
        n_applied: tuple[float, float],
        n_cmd: tuple[float, float],
        predicted: bool,
    ) -> bool:
        """Append a row if t_s is newer than the last one (one row per navigation sample)."""
        if not t_s > self._last_t:
            return False
        self._last_t = t_s
        s = state
        # heading continuous (unwrapped) across +-pi, so that a fit never sees a 2 pi jump
        if self._psi_prev is None:
            self._psi_unwrapped = s.psi_rad
        else:
            self._psi_unwrapped += math.remainder(s.psi_rad - self._psi_prev, 2.0 * math.pi)
        self._psi_prev = s.psi_rad
        values = (t_s, s.x_m, s.y_m, self._psi_unwrapped, s.u_mps, s.v_mps, s.r_radps, *n_applied, *n_cmd)
        self._w.writerow([repr(float(v)) for v in values])
        self._f.flush()
        self.rows += 1
        self.predicted_rows += int(predicted)
        return True

    def close(self) -> None:
        if not self._f.closed:
            self._f.close()
