"""Test harness: the companion against the emulator (or SITL) with a simulated perception sender."""

from __future__ import annotations

import json
import math
import socket
import threading
import time
from dataclasses import dataclass, field

from usv_salvage.onwater.frames import global_to_bow_bearing, local_to_polar
from usv_salvage.salvage import in_starboard_workspace


def free_udp_port() -> int:
    """A UDP port nothing listens on now (bound and released)."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


class PerceptionSender(threading.Thread):
    """Sends the target as the boat's camera would see it: bearing clockwise from the bow and
    range from the true own pose (`pose()` -> (x, y, psi) or None), or as lat/lon."""

    def __init__(self, port: int, pose, target_xy, period_s: float, form: str = "polar", datum=None) -> None:
        super().__init__(daemon=True)
        self.addr = ("127.0.0.1", port)
        self.pose, self.target_xy, self.period_s, self.form, self.datum = (
            pose,
            target_xy,
            period_s,
            form,
            datum,
        )
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._halt = threading.Event()
        self.sent = 0
        self.extra: list[bytes] = []  # raw datagrams to inject (malformed-data tests)

    def run(self) -> None:
        while not self._halt.is_set():
            p = self.pose()
            if p is not None:
                x, y, psi = p
                xt, yt = self.target_xy()
                if self.form == "polar":
                    b, r = local_to_polar(x, y, xt, yt)
                    obj = {
                        "time_s": time.time(),
                        "bearing_deg": math.degrees(global_to_bow_bearing(b, psi)),
                        "range_m": r,
                    }
                else:
                    lat, lon = self.datum.to_geodetic(xt, yt)
                    obj = {"time_s": time.time(), "lat_deg": lat, "lon_deg": lon}
                self.sock.sendto(json.dumps(obj).encode(), self.addr)
                self.sent += 1
            while self.extra:
                self.sock.sendto(self.extra.pop(0), self.addr)
            time.sleep(self.period_s)

    def stop(self) -> None:
        self._halt.set()
        self.join(timeout=2)
        self.sock.close()


@dataclass
class CaptureFigures:
    first_capture_s: float | None
    final_distance_m: float
    captured_at_end: bool
    samples: int
    track: list = field(default_factory=list)


def capture_figures(track, workspace_radius_m: float, window_s: float = 10.0) -> CaptureFigures:
    """track: [(t, x, y, psi, xt, yt)] ground truth. First capture: start of the first interval of
    window_s with the true target in the starboard workspace; final distance at the end."""
    start = None
    first = None
    cap = False
    for t, x, y, psi, xt, yt in track:
        cap = bool(in_starboard_workspace(x, y, psi, xt, yt, workspace_radius_m))
        if cap:
            start = t if start is None else start
            if first is None and t - start >= window_s:
                first = start
        else:
            start = None
    t, x, y, psi, xt, yt = track[-1]
    return CaptureFigures(first, math.hypot(xt - x, yt - y), cap, len(track), track)
