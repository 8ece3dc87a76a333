"""``cells.geojson``: the IC map as an RFC 7946 FeatureCollection.

One Feature per cell: its square in the map's local east/north frame, corners SW-SE-NE-NW-SW
(counter-clockwise, RFC 7946 §3.1.6), in WGS84 lon/lat (§3.1.1, 9 decimals: 0.1 mm). A cell
that crosses the antimeridian (lon ±180°) is cut there into a MultiPolygon of two squares'
parts, each within [-180, 180] and still counter-clockwise (§3.1.9); the collection's ``bbox``
then has west > east (§5.2). The cut follows the straight edges in lon/lat (over a cell of
metres the geodesic differs by far less than the 9th decimal).
"""
from __future__ import annotations

import json

import numpy as np

__all__ = ["split_antimeridian", "feature_collection", "lon_bbox"]


def _wrap(lon):
    return (np.asarray(lon, float) + 180.0) % 360.0 - 180.0


def _clip(pts: list, edge: float, keep_west: bool) -> list:
    """Sutherland-Hodgman: the part of the open ring ``pts`` ([(lon, lat)]) west (or east) of
    the meridian ``edge``."""
    def inside(p):
        return p[0] <= edge if keep_west else p[0] >= edge

    out = []
    for k, cur in enumerate(pts):
        prev = pts[k - 1]
        if inside(cur) != inside(prev):
            u = (edge - prev[0]) / (cur[0] - prev[0])
            out.append((edge, prev[1] + u * (cur[1] - prev[1])))
        if inside(cur):
            out.append(cur)
    return out


def _closed(pts: list, shift: float = 0.0) -> list:
    ring = [[round(lo + shift, 9), round(la, 9)] for lo, la in pts]
    return ring + [ring[0]]


def split_antimeridian(lon: np.ndarray, lat: np.ndarray) -> list[list]:
    """The closed rings of one polygon (corners ``lon``, ``lat`` in order, not closed): itself,
    or its two parts either side of the antimeridian (module docstring)."""
    lon = _wrap(lon)
    cont = lon[0] + _wrap(lon - lon[0])          # continuous across ±180
    pts = list(zip(cont.tolist(), np.asarray(lat, float).tolist()))
    edge = 180.0 if cont.max() > 180.0 else -180.0 if cont.min() < -180.0 else None
    if edge is None:
        return [_closed(pts)]
    near = _clip(pts, edge, keep_west=edge > 0)     # the part on lon[0]'s side of the edge
    far = _clip(pts, edge, keep_west=edge < 0)
    return [r for r in (_closed(near), _closed(far, -360.0 if edge > 0 else 360.0))
            if len(r) >= 4]


def _corners(frame, i, j, cell):
    x0, y0 = np.asarray(i) * cell, np.asarray(j) * cell
    ex = np.stack([x0, x0 + cell, x0 + cell, x0], axis=1)
    ny = np.stack([y0, y0, y0 + cell, y0 + cell], axis=1)
    lat, lon, _ = frame.to_geodetic(ex, ny, 0.0)
    return lon, lat


def lon_bbox(lon: np.ndarray, lat: np.ndarray, lon0: float) -> list[float]:
    """[west, south, east, north]; lon unwrapped about ``lon0`` so a box across the antimeridian
    has west > east (RFC 7946 §5.2)."""
    cont = lon0 + _wrap(np.asarray(lon, float) - lon0)
    west, east = float(cont.min()), float(cont.max())
    west = west + 360.0 if west < -180.0 else west
    east = east - 360.0 if east > 180.0 else east
    return [round(west, 9), round(float(np.min(lat)), 9), round(east, 9), round(float(np.max(lat)), 9)]


def feature_collection(frame, i: np.ndarray, j: np.ndarray, cell: float, properties) -> str:
    """The FeatureCollection text of the cells (i, j) with ``properties`` (an iterable of one
    dict per cell), written one feature at a time: a big map's features as Python objects
    would take ten times its text."""
    dumps = json.JSONEncoder(allow_nan=False, separators=(",", ":")).encode
    lon, lat = _corners(frame, i, j, cell)
    feats = []
    for k, props in enumerate(properties):
        parts = split_antimeridian(lon[k], lat[k])
        geom = ({"type": "Polygon", "coordinates": parts} if len(parts) == 1 else
                {"type": "MultiPolygon", "coordinates": [[p] for p in parts]})
        feats.append(dumps({"type": "Feature", "geometry": geom, "properties": props}))
    bbox = f',"bbox":{dumps(lon_bbox(lon, lat, frame.lon0))}' if lon.size else ""
    return '{"type":"FeatureCollection","features":[' + ",".join(feats) + "]" + bbox + "}\n"
