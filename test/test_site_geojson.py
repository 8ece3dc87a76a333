"""cells.geojson across the antimeridian (RFC 7946 §3.1.9, §3.1.6, §5.2): a lane on Taveuni
(Fiji, lat -16.8) driven east from lon 179.9999 across 180°. Cells that cross it are cut into a
MultiPolygon whose parts stay within [-180, 180], run counter-clockwise and add up to the cell;
the others are plain Polygons; the bbox has west > east."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from roller_twin.cli.main import main
from roller_twin.geo import LocalFrame
from roller_twin.site.geojson import split_antimeridian
from site_tracks import Track, estimates_along, fixes_of, write_bag

ORIGIN = (-16.8, 179.9999)
CELL = 0.5


def shoelace(ring) -> float:
    x, y = np.asarray(ring, float).T
    return 0.5 * float(np.sum(x[:-1] * y[1:] - x[1:] * y[:-1]))


def unwrap(ring):
    r = np.asarray(ring, float).copy()
    r[:, 0] = np.where(r[:, 0] < 0, r[:, 0] + 360.0, r[:, 0])
    return r


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    tr = Track(-2.0, 1.0).lane(22.0)
    t, x, y = tr.sample()
    d = tmp_path_factory.mktemp("fiji")
    bag = write_bag(d / "bag", fixes_of(t, x, y, origin=ORIGIN), estimates_along(t, lambda t: 5e7))
    assert main(["map", bag, "-o", str(d / "map"), "--origin", f"{ORIGIN[0]},{ORIGIN[1]}"]) == 0
    return d / "map"


def test_cells_across_the_antimeridian_are_cut(out):
    doc = json.loads((out / "cells.geojson").read_text())
    frame = LocalFrame(*ORIGIN)
    cut = whole = 0
    for f in doc["features"]:
        g = f["geometry"]
        parts = [g["coordinates"]] if g["type"] == "Polygon" else g["coordinates"]
        for rings in parts:
            ring = np.asarray(rings[0])
            assert (ring[0] == ring[-1]).all() and len(ring) >= 4
            assert (np.abs(ring[:, 0]) <= 180.0).all()
            assert np.ptp(ring[:, 0]) < 1e-4                  # no ring spans the globe
            assert shoelace(ring) > 0                         # counter-clockwise
        # the cell itself, from the frame: its corners' lon unwrapped about 180
        i = round(f["properties"]["easting_m"] / CELL - 0.5)
        j = round(f["properties"]["northing_m"] / CELL - 0.5)
        lat, lon, _ = frame.to_geodetic(np.array([i, i + 1, i + 1, i]) * CELL, np.array([j, j, j + 1, j + 1]) * CELL)
        lon = np.where(lon < 0, lon + 360.0, lon)
        spans = lon.min() < 180.0 < lon.max()
        area = shoelace(np.column_stack([np.append(lon, lon[0]), np.append(lat, lat[0])]))
        if g["type"] == "MultiPolygon":
            cut += 1
            assert spans and len(parts) == 2
            lons = sorted(np.asarray(p[0])[:, 0].max() for p in parts)
            assert lons[1] == 180.0 and min(np.asarray(p[0])[:, 0].min() for p in parts) == -180.0
            assert sum(shoelace(unwrap(p[0])) for p in parts) == pytest.approx(area, rel=1e-6)
        else:
            whole += 1
            assert not spans
            assert shoelace(unwrap(parts[0][0])) == pytest.approx(area, rel=1e-6)
    assert cut == 4 and whole > 50          # one column of cells (4 across the 2.13 m drum) crosses
    west, south, east, north = doc["bbox"]
    assert 179.99 < west < 180.0 and -180.0 < east < -179.99 and west > east and south < north < -16.79


def test_other_outputs_across_the_antimeridian(out):
    rows = list(csv.DictReader((out / "cells.csv").open()))
    assert all(-180.0 <= float(r["lon_deg"]) <= 180.0 for r in rows)
    body = [ln for ln in (out / "points_veta.csv").read_text().splitlines() if not ln.startswith("#")]
    east = np.array([float(r["easting"]) for r in csv.DictReader(body)])
    assert "spatial-reference-id: 32760" in (out / "points_veta.csv").read_text()   # UTM 60S
    assert np.all(np.diff(east) > 0)        # one zone: eastings keep rising across 180°


def test_split_keeps_a_ring_that_does_not_cross():
    lon = np.array([10.0, 10.1, 10.1, 10.0])
    lat = np.array([1.0, 1.0, 1.1, 1.1])
    (ring,) = split_antimeridian(lon, lat)
    assert ring == [[10.0, 1.0], [10.1, 1.0], [10.1, 1.1], [10.0, 1.1], [10.0, 1.0]]
    # a square from 179.9 to -179.9: halves of equal area, each counter-clockwise
    parts = split_antimeridian(np.array([179.9, -179.9, -179.9, 179.9]), lat)
    assert len(parts) == 2 and all(shoelace(p) > 0 for p in parts)
    assert [shoelace(unwrap(p)) for p in parts] == pytest.approx([0.1 * 0.1] * 2)   # 0.2 deg x 0.1 deg, halved
