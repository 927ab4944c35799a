"""Conventions at the edge: geodetic and compass values in, the package's local frame out.

The core (guidance, control, the STT) works in a local frame: x east, y north (m), heading psi
counter-clockwise from east, body velocities u forward and v to port, yaw rate r > 0 turning the
bow to port. A boat reports latitude/longitude (WGS84), a compass heading clockwise from north
and velocities in NED; perception reports bearings clockwise from the bow. Every conversion
between the two lives here, so nothing else ever sees a geodetic or compass value.

Local frame: East-North-Up about a `Datum` (pymap3d's WGS84 `geodetic2enu`, exact over the few
kilometres a salvage mission covers; the altitude is the datum's, a boat stays on the water).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pymap3d

from usv_salvage.angles import wrap_angle
from usv_salvage.errors import MeasurementError, ParameterError

TWO_PI = 2.0 * math.pi


def _finite(value: object) -> bool:
    return (not isinstance(value, bool)) and isinstance(value, int | float) and math.isfinite(value)


def check_latitude_longitude(lat_deg: object, lon_deg: object, field: str = "") -> tuple[float, float]:
    """(lat, lon) as floats, or MeasurementError naming the field (finite, |lat| <= 90, |lon| <= 180)."""
    prefix = f"{field}." if field else ""
    if not _finite(lat_deg) or not -90.0 <= float(lat_deg) <= 90.0:  # type: ignore[arg-type]
        raise MeasurementError(f"{prefix}lat_deg", lat_deg, "a latitude in [-90, 90] deg")
    if not _finite(lon_deg) or not -180.0 <= float(lon_deg) <= 180.0:  # type: ignore[arg-type]
        raise MeasurementError(f"{prefix}lon_deg", lon_deg, "a longitude in [-180, 180] deg")
    return float(lat_deg), float(lon_deg)  # type: ignore[arg-type]


@dataclass(frozen=True)
class Datum:
    """Origin of the local East-North-Up frame (WGS84 latitude, longitude in degrees)."""

    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0

    def __post_init__(self) -> None:
        try:
            lat, lon = check_latitude_longitude(self.lat_deg, self.lon_deg)
        except MeasurementError as exc:
            raise ParameterError(exc.field, exc.value, exc.expected, "datum") from None
        if not _finite(self.alt_m):
            raise ParameterError("alt_m", self.alt_m, "a finite altitude in m", "datum")
        object.__setattr__(self, "lat_deg", lat)
        object.__setattr__(self, "lon_deg", lon)
        object.__setattr__(self, "alt_m", float(self.alt_m))

    @classmethod
    def parse(cls, text: str) -> Datum:
        """'LAT,LON' or 'LAT,LON,ALT' (degrees, metres)."""
        parts = [p.strip() for p in str(text).split(",")]
        if len(parts) not in (2, 3):
            raise ParameterError("datum", text, "'LAT,LON' or 'LAT,LON,ALT' in degrees (and metres)")
        try:
            values = [float(p) for p in parts]
        except ValueError:
            raise ParameterError("datum", text, "numbers: 'LAT,LON' or 'LAT,LON,ALT'") from None
        return cls(*values)

    def to_local(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        """(x east, y north) in m of a WGS84 position, on the datum's altitude."""
        lat, lon = check_latitude_longitude(lat_deg, lon_deg)
        e, n, _u = pymap3d.geodetic2enu(lat, lon, self.alt_m, self.lat_deg, self.lon_deg, self.alt_m)
        return float(e), float(n)

    def to_geodetic(self, x_m: float, y_m: float) -> tuple[float, float]:
        """(lat, lon) in degrees of a local (x east, y north) position."""
        lat, lon, _h = pymap3d.enu2geodetic(
            float(x_m), float(y_m), 0.0, self.lat_deg, self.lon_deg, self.alt_m
        )
        return float(lat), float(lon)


def compass_to_psi(heading_cw_from_north_rad: float) -> float:
    """Compass heading (clockwise from north, rad) -> psi (counter-clockwise from east, (-pi, pi])."""
    return wrap_angle(0.5 * math.pi - float(heading_cw_from_north_rad))


def psi_to_compass(psi_rad: float) -> float:
    """psi (counter-clockwise from east) -> compass heading clockwise from north in [0, 2 pi)."""
    h = (0.5 * math.pi - float(psi_rad)) % TWO_PI
    return 0.0 if h >= TWO_PI else h


def ned_to_local_velocity(v_north_mps: float, v_east_mps: float) -> tuple[float, float]:
    """NED velocity -> (vx east, vy north)."""
    return float(v_east_mps), float(v_north_mps)


def ned_velocity_to_body(v_north_mps: float, v_east_mps: float, psi_rad: float) -> tuple[float, float]:
    """Over-ground NED velocity -> body (u forward, v to port) for a boat at heading psi."""
    c, s = math.cos(psi_rad), math.sin(psi_rad)
    return float(v_east_mps) * c + float(v_north_mps) * s, -float(v_east_mps) * s + float(v_north_mps) * c


def body_to_ned_velocity(u_mps: float, v_mps: float, psi_rad: float) -> tuple[float, float]:
    """Body (u forward, v to port) -> (v_north, v_east); the inverse of `ned_velocity_to_body`."""
    c, s = math.cos(psi_rad), math.sin(psi_rad)
    return u_mps * s + v_mps * c, u_mps * c - v_mps * s


def ned_yaw_rate_to_r(yaw_rate_cw_radps: float) -> float:
    """NED yaw rate (z down, > 0 turning clockwise seen from above) -> r (> 0 turning to port)."""
    return -float(yaw_rate_cw_radps)


def bow_bearing_to_global(bearing_cw_from_bow_rad: float, psi_rad: float) -> float:
    """A bearing clockwise from the bow (positive to starboard) -> global, counter-clockwise from east."""
    return wrap_angle(float(psi_rad) - float(bearing_cw_from_bow_rad))


def global_to_bow_bearing(bearing_global_rad: float, psi_rad: float) -> float:
    """Global bearing (counter-clockwise from east) -> clockwise from the bow, in (-pi, pi]."""
    return wrap_angle(float(psi_rad) - float(bearing_global_rad))


def polar_to_local(x_m: float, y_m: float, bearing_global_rad: float, range_m: float) -> tuple[float, float]:
    """The point at (global bearing, range) from (x, y)."""
    return x_m + range_m * math.cos(bearing_global_rad), y_m + range_m * math.sin(bearing_global_rad)


def local_to_polar(x_m: float, y_m: float, xt_m: float, yt_m: float) -> tuple[float, float]:
    """(global bearing, range) from (x, y) to (xt, yt)."""
    return math.atan2(yt_m - y_m, xt_m - x_m), math.hypot(xt_m - x_m, yt_m - y_m)
