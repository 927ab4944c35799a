"""The perception input: target observations as UDP datagrams of one JSON object each, or
through the Python API (`TargetFeed.submit`).

    {"time_s": 1752000000.25, "bearing_deg": 12.5, "range_m": 31.0}   bearing clockwise from the bow
    {"time_s": 1752000000.25, "lat_deg": 59.4371, "lon_deg": 24.7536}  WGS84 position

`time_s` is the sender's Unix time of the measurement in seconds; the companion compares it with
its own clock: an observation older than `max_age_s` or more than `max_future_s` ahead (clocks
not synchronised) is rejected, and the age of accepted ones is logged as the latency. Every
datagram that is not accepted is counted under one reason (`REJECT_REASONS`); nothing a sender
transmits can raise out of the feed.
"""

from __future__ import annotations

import json
import math
import socket
import threading
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from usv_salvage.errors import ParameterError

REJECT_REASONS = {
    "too_large": "datagram longer than max_bytes",
    "not_json": "not UTF-8 JSON",
    "not_object": "JSON but not an object",
    "bad_time": "time_s missing or not a finite number",
    "ambiguous": "both bearing/range and lat/lon, or unknown keys",
    "incomplete": "neither bearing_deg+range_m nor lat_deg+lon_deg",
    "bad_value": "a field is not a finite number",
    "out_of_range": "range outside [0, max_range_m], |bearing| > 360 deg, or lat/lon out of range",
    "too_old": "older than max_age_s",
    "from_future": "time_s ahead of the companion's clock by more than max_future_s",
    "out_of_order": "older than an observation already accepted",
    "no_pose": "bearing/range received before the boat's own pose is known at that time",
    "no_datum": "lat/lon received before the local datum is set",
}
_ALLOWED_KEYS = {"time_s", "bearing_deg", "range_m", "lat_deg", "lon_deg", "id", "confidence"}


@dataclass(frozen=True)
class TargetObservation:
    """One accepted observation; `age_s` at receipt, in the companion's time units."""

    time_s: float
    age_s: float
    bearing_cw_deg: float | None = None
    range_m: float | None = None
    lat_deg: float | None = None
    lon_deg: float | None = None

    @property
    def is_polar(self) -> bool:
        return self.bearing_cw_deg is not None

    def to_dict(self) -> dict[str, Any]:
        return {
            "time_s": self.time_s,
            "age_s": self.age_s,
            "bearing_cw_deg": self.bearing_cw_deg,
            "range_m": self.range_m,
            "lat_deg": self.lat_deg,
            "lon_deg": self.lon_deg,
        }


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    value = float(value)
    return value if math.isfinite(value) else None


class TargetFeed:
    """Validates observations and keeps the newest one not yet used by the control loop.

    Thread-safe: `submit` may be called from a perception thread while the loop calls `take`.
    `time_scale` > 1 is for simulators that run faster than real time (ages are multiplied by it,
    so they are in the simulator's seconds like the rest of the companion's clock).
    """

    def __init__(
        self,
        max_age_s: float = 1.0,
        max_future_s: float = 0.5,
        max_range_m: float = 10000.0,
        max_bytes: int = 4096,
        time_scale: float = 1.0,
    ) -> None:
        for name, value in (
            ("max_age_s", max_age_s),
            ("max_future_s", max_future_s),
            ("max_range_m", max_range_m),
            ("time_scale", time_scale),
        ):
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ParameterError(name, value, "a number > 0", "target feed")
        self.max_age_s = float(max_age_s)
        self.max_future_s = float(max_future_s)
        self.max_range_m = float(max_range_m)
        self.max_bytes = int(max_bytes)
        self.time_scale = float(time_scale)
        self.rejected: Counter[str] = Counter()
        self.accepted = 0
        self._lock = threading.Lock()
        self._pending: TargetObservation | None = None
        self._last_time_s = -math.inf

    def reject(self, reason: str) -> None:
        with self._lock:
            self.rejected[reason] += 1

    def submit(self, payload: bytes | str | Mapping[str, Any], now_unix_s: float) -> TargetObservation | None:
        """Validate one observation (raw datagram, JSON text or a mapping); None if rejected."""
        try:
            obs, reason = self._parse(payload, now_unix_s)
        except Exception:  # noqa: BLE001 -- the feed never raises on what a sender transmits
            obs, reason = None, "not_json"
        with self._lock:
            if obs is None:
                self.rejected[reason] += 1
                return None
            if obs.time_s < self._last_time_s:
                self.rejected["out_of_order"] += 1
                return None
            self._last_time_s = obs.time_s
            self._pending = obs
            self.accepted += 1
            return obs

    def submit_bearing_range(
        self, time_s: float, bearing_cw_deg: float, range_m: float, now_unix_s: float
    ) -> TargetObservation | None:
        return self.submit({"time_s": time_s, "bearing_deg": bearing_cw_deg, "range_m": range_m}, now_unix_s)

    def submit_position(
        self, time_s: float, lat_deg: float, lon_deg: float, now_unix_s: float
    ) -> TargetObservation | None:
        return self.submit({"time_s": time_s, "lat_deg": lat_deg, "lon_deg": lon_deg}, now_unix_s)

    def take(self) -> TargetObservation | None:
        """The newest accepted observation not taken before (each is used by one cycle only)."""
        with self._lock:
            obs, self._pending = self._pending, None
            return obs

    def poll(self, now_unix_s: float) -> int:
        """Read what a transport has received (nothing here; see `UdpTargetFeed`)."""
        return 0

    def counters(self) -> dict[str, int]:
        with self._lock:
            out = {"accepted": self.accepted}
            out.update({f"rejected_{k}": v for k, v in sorted(self.rejected.items())})
            return out

    def close(self) -> None:
        pass

    def _parse(self, payload: Any, now_unix_s: float) -> tuple[TargetObservation | None, str]:
        if isinstance(payload, bytes | bytearray | memoryview):
            payload = bytes(payload)
            if len(payload) > self.max_bytes:
                return None, "too_large"
            try:
                payload = payload.decode("utf-8")
            except UnicodeDecodeError:
                return None, "not_json"
        if isinstance(payload, str):
            if len(payload) > self.max_bytes:
                return None, "too_large"
            try:
                payload = json.loads(payload, parse_constant=lambda _c: None)
            except (ValueError, RecursionError):
                return None, "not_json"
        if not isinstance(payload, Mapping):
            return None, "not_object"
        t = _number(payload.get("time_s"))
        if t is None:
            return None, "bad_time"
        keys = set(payload)
        polar = {"bearing_deg", "range_m"} & keys
        geo = {"lat_deg", "lon_deg"} & keys
        if (polar and geo) or (keys - _ALLOWED_KEYS):
            return None, "ambiguous"
        age = (float(now_unix_s) - t) * self.time_scale
        if polar:
            if polar != {"bearing_deg", "range_m"}:
                return None, "incomplete"
            b, r = _number(payload["bearing_deg"]), _number(payload["range_m"])
            if b is None or r is None:
                return None, "bad_value"
            if not (0.0 <= r <= self.max_range_m) or abs(b) > 360.0:
                return None, "out_of_range"
            obs = TargetObservation(t, age, bearing_cw_deg=b, range_m=r)
        elif geo:
            if geo != {"lat_deg", "lon_deg"}:
                return None, "incomplete"
            lat, lon = _number(payload["lat_deg"]), _number(payload["lon_deg"])
            if lat is None or lon is None:
                return None, "bad_value"
            if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
                return None, "out_of_range"
            obs = TargetObservation(t, age, lat_deg=lat, lon_deg=lon)
        else:
            return None, "incomplete"
        if age > self.max_age_s:
            return None, "too_old"
        if age < -self.max_future_s:
            return None, "from_future"
        return obs, ""


def parse_udp_url(url: str) -> tuple[str, int]:
    """'udp:HOST:PORT' -> (host, port)."""
    parts = str(url).split(":")
    if len(parts) != 3 or parts[0] != "udp":
        raise ParameterError("target", url, "udp:HOST:PORT, e.g. udp:127.0.0.1:14600")
    try:
        port = int(parts[2])
    except ValueError:
        raise ParameterError("target", url, "a port number after udp:HOST:") from None
    if not 0 <= port <= 65535:
        raise ParameterError("target", url, "a port in [0, 65535]")
    return parts[1] or "127.0.0.1", port


class UdpTargetFeed(TargetFeed):
    """A `TargetFeed` that reads datagrams from a bound UDP socket (non-blocking)."""

    def __init__(self, url: str, max_per_poll: int = 100, **kw: Any) -> None:
        super().__init__(**kw)
        host, port = parse_udp_url(url)
        self.url = url
        self.max_per_poll = int(max_per_poll)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind((host, port))
        except OSError as exc:
            self.sock.close()
            raise ParameterError("target", url, f"a free local UDP address ({exc.strerror})") from None
        self.sock.setblocking(False)

    @property
    def port(self) -> int:
        return int(self.sock.getsockname()[1])

    def poll(self, now_unix_s: float) -> int:
        n = 0
        for _ in range(self.max_per_poll):
            try:
                data = self.sock.recv(65536)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                self.reject("not_json")
                break
            self.submit(data, now_unix_s)
            n += 1
        return n

    def close(self) -> None:
        self.sock.close()
