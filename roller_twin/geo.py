"""WGS84 geodetic coordinates <-> a local east/north/up (ENU) tangent frame, and UTM.

The one place where positions change coordinates (the simulator's GNSS receiver, the IC map,
the exports all call these):

- :class:`LocalFrame`: ENU metres about an origin (lat0, lon0, h0) on the WGS84 ellipsoid, through
  Earth-centred Earth-fixed (ECEF) coordinates — exact in both directions (the inverse uses
  Bowring's closed form followed by two Newton refinements, sub-millimetre anywhere on Earth).
  On a lift a few hundred metres across the ENU frame is the site's plane to well below the
  GNSS noise (the Earth's curvature drops 8 mm at 300 m: the ``up`` of the far end).
- :func:`utm_from_geodetic`: UTM easting/northing (Transverse Mercator, Krüger's series to
  n^4: better than 1 mm within a zone), zone and hemisphere, for exports to QA software that
  expects a projected coordinate reference (EPSG 326zz / 327zz).

Angles in degrees at the interfaces, metres for lengths. Arrays broadcast.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["WGS84_A", "WGS84_F", "LocalFrame", "utm_zone", "utm_from_geodetic", "utm_epsg"]

WGS84_A = 6378137.0                  # m, semi-major axis
WGS84_F = 1.0 / 298.257223563        # flattening
_E2 = WGS84_F * (2.0 - WGS84_F)      # first eccentricity squared
_B = WGS84_A * (1.0 - WGS84_F)       # semi-minor axis
_EP2 = _E2 / (1.0 - _E2)             # second eccentricity squared


def _ecef(lat_deg, lon_deg, h):
    lat, lon = np.radians(lat_deg), np.radians(lon_deg)
    s, c = np.sin(lat), np.cos(lat)
    n = WGS84_A / np.sqrt(1.0 - _E2 * s * s)
    return ((n + h) * c * np.cos(lon), (n + h) * c * np.sin(lon), (n * (1.0 - _E2) + h) * s)


def _geodetic(x, y, z):
    lon = np.arctan2(y, x)
    p = np.hypot(x, y)
    theta = np.arctan2(z * WGS84_A, p * _B)
    lat = np.arctan2(z + _EP2 * _B * np.sin(theta) ** 3, p - _E2 * WGS84_A * np.cos(theta) ** 3)
    for _ in range(2):  # Newton refinement of Bowring's estimate
        s = np.sin(lat)
        n = WGS84_A / np.sqrt(1.0 - _E2 * s * s)
        h = p / np.maximum(np.cos(lat), 1e-12) - n
        lat = np.arctan2(z, p * (1.0 - _E2 * n / (n + h)))
    s, c = np.sin(lat), np.cos(lat)
    n = WGS84_A / np.sqrt(1.0 - _E2 * s * s)
    h = p * c + z * s - WGS84_A * WGS84_A / n
    return np.degrees(lat), np.degrees(lon), h


@dataclass(frozen=True)
class LocalFrame:
    """East/north/up metres about (lat0, lon0, h0) (degrees, degrees, m above the ellipsoid)."""

    lat0: float
    lon0: float
    h0: float = 0.0

    def __post_init__(self):
        if not (math.isfinite(self.lat0) and -90.0 < self.lat0 < 90.0):
            raise ValueError(f"origin latitude {self.lat0!r}: must be within (-90, 90) degrees")
        if not (math.isfinite(self.lon0) and -180.0 <= self.lon0 <= 360.0):
            raise ValueError(f"origin longitude {self.lon0!r}: must be within [-180, 360] degrees")
        if not math.isfinite(self.h0):
            raise ValueError(f"origin height {self.h0!r}: must be finite")

    def _rot(self):
        la, lo = math.radians(self.lat0), math.radians(self.lon0)
        sl, cl, so, co = math.sin(la), math.cos(la), math.sin(lo), math.cos(lo)
        # rows: east, north, up unit vectors in ECEF
        return np.array([[-so, co, 0.0], [-sl * co, -sl * so, cl], [cl * co, cl * so, sl]])

    def to_enu(self, lat_deg, lon_deg, h=0.0):
        """(east, north, up) in m of geodetic points (degrees, m)."""
        x, y, z = _ecef(np.asarray(lat_deg, float), np.asarray(lon_deg, float), np.asarray(h, float))
        x0, y0, z0 = _ecef(self.lat0, self.lon0, self.h0)
        d = np.stack(np.broadcast_arrays(x - x0, y - y0, z - z0))
        e, n, u = np.tensordot(self._rot(), d, axes=1)
        return e, n, u

    def to_geodetic(self, east, north, up=0.0):
        """(lat deg, lon deg, h m) of ENU points (m)."""
        d = np.stack(np.broadcast_arrays(np.asarray(east, float), np.asarray(north, float),
                                         np.asarray(up, float)))
        dx, dy, dz = np.tensordot(self._rot().T, d, axes=1)
        x0, y0, z0 = _ecef(self.lat0, self.lon0, self.h0)
        lat, lon, h = _geodetic(x0 + dx, y0 + dy, z0 + dz)
        lon = (lon + 180.0) % 360.0 - 180.0
        return lat, lon, h


# --------------------------------------------------------------------------- UTM
_K0 = 0.9996
_N = WGS84_F / (2.0 - WGS84_F)
_AA = WGS84_A / (1.0 + _N) * (1.0 + _N ** 2 / 4.0 + _N ** 4 / 64.0)   # rectifying radius
_ALPHA = (_N / 2 - 2 * _N ** 2 / 3 + 5 * _N ** 3 / 16 + 41 * _N ** 4 / 180,
          13 * _N ** 2 / 48 - 3 * _N ** 3 / 5 + 557 * _N ** 4 / 1440,
          61 * _N ** 3 / 240 - 103 * _N ** 4 / 140,
          49561 * _N ** 4 / 161280)


def utm_zone(lat_deg: float, lon_deg: float) -> int:
    """UTM zone number 1..60 (with the Norway/Svalbard exceptions)."""
    lon = (float(lon_deg) + 180.0) % 360.0 - 180.0
    zone = int((lon + 180.0) // 6.0) + 1
    if 56.0 <= lat_deg < 64.0 and 3.0 <= lon < 12.0:
        zone = 32
    if 72.0 <= lat_deg < 84.0 and lon >= 0.0:
        zone = 31 if lon < 9.0 else 33 if lon < 21.0 else 35 if lon < 33.0 else 37 if lon < 42.0 else zone
    return min(max(zone, 1), 60)


def utm_epsg(zone: int, north: bool) -> int:
    """EPSG code of WGS 84 / UTM zone (326zz north, 327zz south)."""
    return (32600 if north else 32700) + int(zone)


def utm_from_geodetic(lat_deg, lon_deg, zone: int | None = None):
    """(easting m, northing m, zone, north) — Krüger's series (Karney 2011, eq. 35-36, to n^4).

    ``zone`` forces one zone for all points (a site stays in the zone of its first point)."""
    lat = np.radians(np.asarray(lat_deg, float))
    lon_d = (np.asarray(lon_deg, float) + 180.0) % 360.0 - 180.0
    if zone is None:
        zone = utm_zone(float(np.ravel(lat_deg)[0]), float(np.ravel(lon_d)[0]))
    north = bool(np.ravel(lat_deg)[0] >= 0.0)
    lon0 = math.radians(6.0 * zone - 183.0)
    dl = np.radians(lon_d) - lon0
    dl = (dl + math.pi) % (2 * math.pi) - math.pi
    e = math.sqrt(_E2)
    t = np.sinh(np.arctanh(np.sin(lat)) - e * np.arctanh(e * np.sin(lat)))
    xi = np.arctan2(t, np.cos(dl))
    eta = np.arctanh(np.sin(dl) / np.sqrt(1.0 + t * t))
    x, y = eta.copy(), xi.copy()
    for j, a in enumerate(_ALPHA, start=1):
        x = x + a * np.cos(2 * j * xi) * np.sinh(2 * j * eta)
        y = y + a * np.sin(2 * j * xi) * np.cosh(2 * j * eta)
    easting = 500000.0 + _K0 * _AA * x
    northing = _K0 * _AA * y + (0.0 if north else 10_000_000.0)
    return easting, northing, int(zone), north
