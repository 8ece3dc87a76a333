"""`roller-twin map` on small bags written with the project's bag writer: the output files
(RFC 7946 GeoJSON, CSV columns, Veta header and rows, PNGs, coverage), bad input, safe output."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from roller_twin.bag.writer import BagWriter
from roller_twin.cli.main import main
from roller_twin.site.export import OUTPUT_FILES
from roller_twin.streams import FIX_STATUS
from site_tracks import ORIGIN, Track, estimates_along, expected_passes, fixes_of

W, CELL = 2.0, 0.5


def job_track():
    tr = Track(-2.0, 1.0).lane(14.0).lane(-2.0).s_curve(-3.0, 2.5).lane(14.0).lane(-5.0)
    return tr


def write_bag(path, fixes, estimates, fix_topic="/roller/fix"):
    with BagWriter(path) as w:
        for f in fixes:
            w.write_record(fix_topic, f)
        for e in estimates:
            w.write_record("/roller/soil_stiffness", e)
    return str(path)


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    tr = job_track()
    t, x, y = tr.sample()
    path = tmp_path_factory.mktemp("bags") / "job"
    return write_bag(path, fixes_of(t, x, y), estimates_along(t, lambda t: 40e6 + 1e5 * t)), tr


def run(*argv):
    return main(["map", *map(str, argv)])


def test_outputs(bag, tmp_path, capsys):
    path, tr = bag
    out = tmp_path / "map"
    assert run(path, "-o", out, "--cell", CELL, "--drum-width", W, "--target-ks", 41e6,
               "--origin", f"{ORIGIN[0]},{ORIGIN[1]}") == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(OUTPUT_FILES)
    assert "mapped" in capsys.readouterr().out
    # GeoJSON: lon/lat order, closed counter-clockwise rings, the contract's properties
    doc = json.loads((out / "cells.geojson").read_text())
    assert doc["type"] == "FeatureCollection" and doc["features"]
    want = expected_passes(tr, CELL, W, (0.0, 12.0), (0.0, 3.5))
    by_centre = {}
    for f in doc["features"]:
        ring = np.array(f["geometry"]["coordinates"][0])
        assert f["geometry"]["type"] == "Polygon" and ring.shape == (5, 2)
        assert (ring[0] == ring[-1]).all()
        assert 8.5 < ring[0, 0] < 8.6 and 47.3 < ring[0, 1] < 47.4          # lon first
        x, y = ring[:, 0], ring[:, 1]
        assert np.sum(x[:-1] * y[1:] - x[1:] * y[:-1]) > 0                  # counter-clockwise
        p = f["properties"]
        for key in ("passes", "ks", "cmv", "frequency_hz", "eccentric_moment", "speed_m_s",
                    "last_time_s", "ks_pass_1"):
            assert key in p
        by_centre[(int(p["easting_m"] // CELL), int(p["northing_m"] // CELL))] = p
    for k, n in want.items():
        assert by_centre.get(k, {"passes": 0})["passes"] == n, k
    p = by_centre[(10, 1)]
    assert p["passes"] == 2 and p["ks"] == p["ks_pass_2"] > p["ks_pass_1"]
    assert "ks_pass_4" in p and p["ks_pass_4"] is None
    # cells.csv: same cells and columns
    rows = list(csv.DictReader((out / "cells.csv").open()))
    assert list(rows[0])[:11] == ["easting_m", "northing_m", "lat_deg", "lon_deg", "passes", "ks", "cmv",
                                  "frequency_hz", "eccentric_moment", "speed_m_s", "last_time_s"]
    assert len(rows) == len(doc["features"])
    r = next(r for r in rows if r["easting_m"] == "5.250" and r["northing_m"] == "0.750")
    assert int(r["passes"]) == 2 and float(r["ks"]) == pytest.approx(p["ks"], rel=1e-7)
    assert p["ks"] == pytest.approx(40e6 + 1e5 * (16.0 + 14.0 - 5.25), abs=3e3)   # second crossing
    # Veta points: header block, UTM zone 32N, one row per estimate
    text = (out / "points_veta.csv").read_text().splitlines()
    head = dict(line[2:].split(": ", 1) for line in text if line.startswith("# "))
    assert head["spatial-reference-authority"] == "EPSG" and head["spatial-reference-id"] == "32632"
    assert head["gridding-process"] == "ungridded" and head["gridding-width"] == "0.5"
    body = list(csv.DictReader([line for line in text if not line.startswith("#")]))
    assert list(body[0]) == ["timestamp", "easting", "northing", "icmv", "icmv-vibration-amplitude",
                             "icmv-vibration-frequency", "machine-speed", "pass", "gps-quality"]
    assert body[0]["timestamp"].startswith("2026-01-01T00:00:")
    assert {r["gps-quality"] for r in body} == {"4"}
    assert float(body[100]["machine-speed"]) == pytest.approx(3.6, rel=1e-3)
    assert 460_000 < float(body[0]["easting"]) < 470_000 and 5_240_000 < float(body[0]["northing"]) < 5_250_000
    assert {r["pass"] for r in body} >= {"1", "2"}
    # coverage
    cov = (out / "coverage.md").read_text()
    assert "Area mapped" in cov and "| 1 | 100.0 % |" in cov and "Target ks = 41 MN/m" in cov
    for name in ("passes.png", "ks.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and 10_000 < len(data) < 300_000


def test_output_is_never_overwritten_silently(bag, tmp_path, capsys):
    path, _ = bag
    out = tmp_path / "m"
    assert run(path, "-o", out) == 0
    before = (out / "cells.csv").read_bytes()
    assert run(path, "-o", out, "--cell", 1.0) == 1
    err = capsys.readouterr().err
    assert "exists already" in err and "--overwrite" in err and err.count("\n") == 1
    assert (out / "cells.csv").read_bytes() == before
    assert run(path, "-o", out, "--cell", 1.0, "--overwrite") == 0
    assert (out / "cells.csv").read_bytes() != before
    assert run(path, "-o", path) == 1
    assert "is the input" in capsys.readouterr().err


def test_bad_input_one_line_each_no_traceback(bag, tmp_path, capsys):
    path, tr = bag
    t, x, y = tr.sample()
    no_fix = write_bag(tmp_path / "nofix", [], estimates_along(t, lambda t: 5e7))
    renamed = write_bag(tmp_path / "renamed", fixes_of(t, x, y), [], fix_topic="/gnss/fix")
    fixes = fixes_of(t, x, y)
    for f in fixes[50:60]:
        f.status = FIX_STATUS["NO_FIX"]
    fixes[200].latitude += 1e-3                       # ~110 m jump
    est = estimates_along(t, lambda t: 5e7)
    est[-1].stamp_ns += 60 * 10**9                    # after the last fix
    damaged = write_bag(tmp_path / "damaged", fixes, est)
    out = tmp_path / "out"
    assert run(no_fix, damaged, "-o", out, "--drum-width", W) == 3
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert any("no fix topic /roller/fix" in ln for ln in lines)
    assert any("10 of" in ln and "NO_FIX" in ln for ln in lines)
    assert any("1 fixes jump" in ln for ln in lines)
    assert any("1 of" in ln and "outside the time range" in ln for ln in lines)
    assert all(ln.startswith("roller-twin map: warning: ") for ln in lines)
    assert (out / "cells.csv").exists()
    # only the bag without fixes: nothing to map, one error line
    assert run(no_fix, "-o", tmp_path / "none") == 1
    err = capsys.readouterr().err
    assert err.strip().splitlines()[-1].startswith("roller-twin map: error:") and "Traceback" not in err
    assert not (tmp_path / "none").exists()
    # a real roller's topic names
    assert run(renamed, "-o", tmp_path / "ren", "--fix-topic", "/gnss/fix") == 3   # no estimates
    assert "no estimate topic" in capsys.readouterr().err
    assert (tmp_path / "ren" / "passes.png").exists()


@pytest.mark.parametrize("argv", [["--help"], ["map", "--help"], ["site", "--help"]])
def test_help_renders(argv, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    assert "usage: roller-twin" in out and ("map" in out or "site" in out)
