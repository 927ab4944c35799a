"""The companion's clock, injected into its loop so that the loop logic runs on real or simulated
time alike.

A clock gives the companion's time `now()` (seconds; every period, age and timeout is in these
units), `unix_s()` (the time a target feed's `time_s` stamps are compared with), `scale`
(companion seconds per second of `unix_s`, used to turn a feed's age into companion seconds),
and `sleep_until(t)`.

- `ScaledClock` (the default): monotonic wall time times `scale` (1 on a boat; N for a simulator
  running N times faster than real time, e.g. ArduPilot SITL `--speedup N`).
- `SteppedClock`: simulated time that only moves in `sleep_until` (and `spend`, simulated work).
  `sleep_until(t)` first calls `advance(t)`, which runs whatever simulates the world up to t (an
  autopilot emulator, a perception sender), so a test is a deterministic lockstep simulation:
  the same run whatever the load on the machine.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Protocol

from usv_salvage.errors import ParameterError

# Unix time of a SteppedClock's zero (2023-11-14): any fixed value works, it only has to be a
# plausible Unix time for the feed's stamps.
STEPPED_EPOCH_UNIX_S = 1_700_000_000.0


class Clock(Protocol):
    scale: float

    def now(self) -> float: ...

    def unix_s(self) -> float: ...

    def sleep_until(self, t_s: float) -> None: ...


class ScaledClock:
    """Monotonic seconds since construction, times `scale`."""

    def __init__(self, scale: float = 1.0) -> None:
        if not (isinstance(scale, int | float) and 0.0 < scale <= 100.0):
            raise ParameterError("time_scale", scale, "a number in (0, 100]", "companion")
        self.scale = float(scale)
        self._m0 = time.monotonic()

    def now(self) -> float:
        return (time.monotonic() - self._m0) * self.scale

    def unix_s(self) -> float:
        return time.time()

    def sleep_until(self, t_s: float) -> None:
        dt = (t_s - self.now()) / self.scale
        if dt > 0:
            time.sleep(dt)


class SteppedClock:
    """Simulated time: `sleep_until(t)` runs `advance(t)` and then sets the time to t."""

    scale = 1.0

    def __init__(
        self,
        advance: Callable[[float], None] | None = None,
        start_s: float = 0.0,
        epoch_unix_s: float = STEPPED_EPOCH_UNIX_S,
    ) -> None:
        self.advance = advance
        self.t_s = float(start_s)
        self.epoch_unix_s = float(epoch_unix_s)

    def now(self) -> float:
        return self.t_s

    def unix_s(self) -> float:
        return self.epoch_unix_s + self.t_s

    def spend(self, dt_s: float) -> None:
        """Simulated work: the time moves on without the world advancing (a slow period)."""
        self.t_s += float(dt_s)

    def sleep_until(self, t_s: float) -> None:
        if t_s <= self.t_s:
            return
        if self.advance is not None:
            self.advance(t_s)
        self.t_s = float(t_s)
