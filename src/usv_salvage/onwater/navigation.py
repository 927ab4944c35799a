"""Own navigation from the autopilot's MAVLink messages, in the package's frame, with ages.

Sources (ArduPilot streams them on request): GLOBAL_POSITION_INT (position; velocity in cm/s if
nothing better), LOCAL_POSITION_NED (velocity in m/s, preferred when fresh), ATTITUDE (heading,
yaw rate). Each message carries the autopilot's `time_boot_ms`; `TimeSync` maps that onto the
companion's clock, so the age of the navigation is measured from when it was *measured*, not
when it arrived: a link that delivers old data late shows as old. The state handed to the
controller is assembled from the newest sample of each source; its age is that of the oldest
part. Values that cannot be measurements (NaN, a position of 0,0, speeds beyond 50 m/s, yaw
rates beyond 10 rad/s) are dropped and counted by reason.
"""

from __future__ import annotations

import math
from collections import Counter, deque
from dataclasses import dataclass
from typing import Any

from usv_salvage.onwater.frames import Datum, compass_to_psi, ned_velocity_to_body, ned_yaw_rate_to_r
from usv_salvage.types import VesselState

MAX_SPEED_MPS = 50.0
MAX_YAW_RATE_RADPS = 10.0
LOCAL_VELOCITY_PREFERRED_AGE_S = 0.5


class TimeSync:
    """Autopilot time (s since boot) -> companion clock: offset = min(arrival - stamp) over the
    last `window_s` of arrivals (the least-delayed message bounds the true offset). A stamp that
    jumps back by more than 1 s (an autopilot reboot) restarts the estimate."""

    def __init__(self, window_s: float = 1.0) -> None:
        self.window_s = window_s
        self._samples: deque[tuple[float, float]] = deque()
        self._last_stamp = -math.inf
        self.resets = 0

    def update(self, stamp_s: float, arrival_s: float) -> float:
        """Record a message; return its stamp on the companion's clock."""
        if stamp_s < self._last_stamp - 1.0:
            self._samples.clear()
            self.resets += 1
        self._last_stamp = stamp_s
        d = arrival_s - stamp_s
        # monotonic deque: offsets increasing from the front, so the front is the window's minimum
        while self._samples and self._samples[-1][1] >= d:
            self._samples.pop()
        self._samples.append((arrival_s, d))
        while self._samples[0][0] < arrival_s - self.window_s:
            self._samples.popleft()
        return stamp_s + self.offset_s

    @property
    def offset_s(self) -> float:
        return self._samples[0][1] if self._samples else 0.0

    def to_companion(self, stamp_s: float) -> float:
        return stamp_s + self.offset_s


@dataclass(frozen=True)
class NavFix:
    """The assembled own state with its age and where it came from."""

    state: VesselState
    measured_s: float  # companion clock time of the oldest part
    lat_deg: float
    lon_deg: float
    velocity_source: str  # "local_position_ned" or "global_position_int"


class NavigationAssembler:
    """Keeps the newest valid sample of each source and assembles `NavFix`es."""

    def __init__(self, datum: Datum | None = None) -> None:
        self.datum = datum
        self.sync = TimeSync()
        self.rejected: Counter[str] = Counter()
        self._pos: tuple[float, float, float, float, float] | None = None  # t, lat, lon, vn, ve
        self._xy: tuple[float, float] = (0.0, 0.0)
        self._vel: tuple[float, float, float] | None = None  # t, vn, ve
        self._att: tuple[float, float, float] | None = None  # t, psi, r
        self.history: deque[tuple[float, float, float, float]] = deque(maxlen=200)  # t, x, y, psi

    def _stamp(self, msg: Any, arrival_s: float) -> float | None:
        ms = getattr(msg, "time_boot_ms", None)
        if isinstance(ms, bool) or not isinstance(ms, int) or ms < 0:
            self.rejected["bad_time_boot_ms"] += 1
            return None
        return self.sync.update(ms * 1e-3, arrival_s)

    def on_global_position(self, msg: Any, arrival_s: float) -> None:
        lat, lon = getattr(msg, "lat", None), getattr(msg, "lon", None)
        vx, vy = getattr(msg, "vx", None), getattr(msg, "vy", None)
        if not all(isinstance(v, int) and not isinstance(v, bool) for v in (lat, lon, vx, vy)):
            self.rejected["global_position_bad_type"] += 1
            return
        if lat == 0 and lon == 0:
            self.rejected["global_position_no_fix"] += 1
            return
        lat_deg, lon_deg = lat * 1e-7, lon * 1e-7
        if not (-90.0 <= lat_deg <= 90.0 and -180.0 <= lon_deg <= 180.0):
            self.rejected["global_position_out_of_range"] += 1
            return
        vn, ve = vx * 0.01, vy * 0.01
        if math.hypot(vn, ve) > MAX_SPEED_MPS:
            self.rejected["global_position_speed"] += 1
            return
        t = self._stamp(msg, arrival_s)
        if t is None:
            return
        if self.datum is None:
            self.datum = Datum(lat_deg, lon_deg)
        self._pos = (t, lat_deg, lon_deg, vn, ve)
        self._xy = self.datum.to_local(lat_deg, lon_deg)

    def on_local_position(self, msg: Any, arrival_s: float) -> None:
        vn, ve = getattr(msg, "vx", None), getattr(msg, "vy", None)
        if not all(isinstance(v, float) and math.isfinite(v) for v in (vn, ve)):
            self.rejected["local_position_not_finite"] += 1
            return
        if math.hypot(vn, ve) > MAX_SPEED_MPS:
            self.rejected["local_position_speed"] += 1
            return
        t = self._stamp(msg, arrival_s)
        if t is not None:
            self._vel = (t, vn, ve)

    def on_attitude(self, msg: Any, arrival_s: float) -> None:
        yaw, yawspeed = getattr(msg, "yaw", None), getattr(msg, "yawspeed", None)
        if not all(isinstance(v, float) and math.isfinite(v) for v in (yaw, yawspeed)):
            self.rejected["attitude_not_finite"] += 1
            return
        if abs(yaw) > 2.0 * math.pi + 0.01 or abs(yawspeed) > MAX_YAW_RATE_RADPS:
            self.rejected["attitude_out_of_range"] += 1
            return
        t = self._stamp(msg, arrival_s)
        if t is not None:
            self._att = (t, compass_to_psi(yaw), ned_yaw_rate_to_r(yawspeed))

    def fix(self, now_s: float) -> NavFix | None:
        """The newest assembled state, or None before position and attitude are both known."""
        if self._pos is None or self._att is None or self.datum is None:
            return None
        tp, lat, lon, vn, ve = self._pos
        ta, psi, r = self._att
        source = "global_position_int"
        t_parts = [tp, ta]
        if self._vel is not None and now_s - self._vel[0] <= LOCAL_VELOCITY_PREFERRED_AGE_S:
            tv, vn, ve = self._vel
            t_parts.append(tv)
            source = "local_position_ned"
        x, y = self._xy
        u, v = ned_velocity_to_body(vn, ve, psi)
        state = VesselState(x, y, psi, u, v, r)
        measured = min(t_parts)
        if not self.history or self.history[-1][0] < measured:
            self.history.append((measured, x, y, psi))
        return NavFix(state, measured, lat, lon, source)

    def pose_at(self, t_s: float, max_gap_s: float = 1.0) -> tuple[float, float, float] | None:
        """(x, y, psi) at companion time t_s, interpolated in the recent history (None if the
        history does not reach within max_gap_s of it)."""
        h = self.history
        if not h or t_s < h[0][0] - max_gap_s or t_s > h[-1][0] + max_gap_s:
            return None
        if t_s <= h[0][0]:
            return h[0][1:]
        if t_s >= h[-1][0]:
            return h[-1][1:]
        for i in range(len(h) - 1, 0, -1):
            t0, t1 = h[i - 1][0], h[i][0]
            if t0 <= t_s <= t1:
                w = (t_s - t0) / (t1 - t0) if t1 > t0 else 1.0
                a, b = h[i - 1], h[i]
                dpsi = math.remainder(b[3] - a[3], 2.0 * math.pi)
                return a[1] + w * (b[1] - a[1]), a[2] + w * (b[2] - a[2]), a[3] + w * dpsi
        return h[-1][1:]  # pragma: no cover
