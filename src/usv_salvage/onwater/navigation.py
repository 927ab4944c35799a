"""Own navigation from the autopilot's MAVLink messages, in the package's frame, with ages.

Sources (ArduPilot streams them on request): GLOBAL_POSITION_INT (position; velocity in cm/s if
nothing better), LOCAL_POSITION_NED (velocity in m/s, preferred when fresh), ATTITUDE (heading,
yaw rate). Each message carries the autopilot's `time_boot_ms`; `TimeSync` maps that onto the
companion's clock, so the age of the navigation is measured from when it was *measured*, not
when it arrived: a link that delivers old data late shows as old. Samples keep the autopilot's
own stamps and are mapped with the current offset when they are used, so a burst read after a
stalled period (all arriving at once) keeps its true spacing. The state handed to the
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
        # every accepted sample of each source (for logs that want all of them, not one a period)
        self.pos_samples: deque[tuple[float, float, float, float, float]] = deque(maxlen=256)
        self.att_samples: deque[tuple[float, float, float]] = deque(maxlen=256)
        self.vel_samples: deque[tuple[float, float, float]] = deque(maxlen=256)

    def _stamp(self, msg: Any, arrival_s: float) -> float | None:
        """The message's autopilot stamp (s since boot), after updating the time sync."""
        ms = getattr(msg, "time_boot_ms", None)
        if isinstance(ms, bool) or not isinstance(ms, int) or ms < 0:
            self.rejected["bad_time_boot_ms"] += 1
            return None
        resets = self.sync.resets
        self.sync.update(ms * 1e-3, arrival_s)
        if self.sync.resets != resets:  # the autopilot rebooted: older stamps mean nothing now
            self._pos = self._vel = self._att = None
            for d in (self.history, self.pos_samples, self.att_samples, self.vel_samples):
                d.clear()
        return ms * 1e-3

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
        self.pos_samples.append((t, *self._xy, vn, ve))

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
            self.vel_samples.append(self._vel)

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
            self.att_samples.append(self._att)

    def fix(self, now_s: float) -> NavFix | None:
        """The newest assembled state, or None before position and attitude are both known."""
        if self._pos is None or self._att is None or self.datum is None:
            return None
        to_c = self.sync.to_companion
        tp, lat, lon, vn, ve = self._pos
        ta, psi, r = self._att
        source = "global_position_int"
        t_parts = [tp, ta]
        if self._vel is not None and now_s - to_c(self._vel[0]) <= LOCAL_VELOCITY_PREFERRED_AGE_S:
            tv, vn, ve = self._vel
            t_parts.append(tv)
            source = "local_position_ned"
        x, y = self._xy
        u, v = ned_velocity_to_body(vn, ve, psi)
        state = VesselState(x, y, psi, u, v, r)
        measured = min(t_parts)
        if not self.history or self.history[-1][0] < measured:
            self.history.append((measured, x, y, psi))
        return NavFix(state, to_c(measured), lat, lon, source)

    def states_since(self, stamp_after_s: float, max_skew_s: float = 0.06) -> list[tuple[float, VesselState]]:
        """(autopilot stamp, state), one per position sample stamped after stamp_after_s (the
        autopilot's clock), with the attitude and velocity samples nearest to it in time (within
        max_skew_s, else the sample is skipped; velocity falls back to GLOBAL_POSITION_INT's).
        Independent of when the loop reads them."""
        out = []
        for t, x, y, vn, ve in self.pos_samples:
            if t <= stamp_after_s:
                continue
            att = _nearest(self.att_samples, t, max_skew_s)
            if att is None:
                continue
            vel = _nearest(self.vel_samples, t, max_skew_s)
            if vel is not None:
                vn, ve = vel[1], vel[2]
            u, v = ned_velocity_to_body(vn, ve, att[1])
            out.append((t, VesselState(x, y, att[1], u, v, att[2])))
        return out

    def pose_at(self, t_s: float, max_gap_s: float = 1.0) -> tuple[float, float, float] | None:
        """(x, y, psi) at companion time t_s, interpolated in the recent history (None if the
        history does not reach within max_gap_s of it)."""
        h = self.history
        t_s = t_s - self.sync.offset_s  # the history is in the autopilot's stamps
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


def _nearest(samples: deque, t_s: float, max_skew_s: float):
    best = None
    for sample in reversed(samples):
        d = abs(sample[0] - t_s)
        if d <= max_skew_s and (best is None or d < abs(best[0] - t_s)):
            best = sample
        if sample[0] < t_s - max_skew_s:
            break
    return best
