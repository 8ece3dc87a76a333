"""Target bands (issue 24 §3) on a lane with known stiffness, the map's output unchanged without
them, which area each share is over, and the colours of unmapped cells in the PNG maps.

The lane: forward from x = -2 to 14 m (pass 1, ks 40 MN/m; estimates invalid where 3 <= x < 5 m),
back to 1 m (pass 2: 60 MN/m where x < 6 m, 45 MN/m from 6 m on; 3, 5 and 6 m are cell edges).
Target 50 MN/m, band 90-110 % = 45-55 MN/m: after pass 1 every cell with a value is under and
the cells 3 <= x < 5 m have none; after pass 2 a two-pass cell is over west of 6 m and on (45 =
the band's edge) east of it; a one-pass cell (west of 1 m) keeps 40: under."""
from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest

from roller_twin.cli.main import main
from roller_twin.site import bands
from roller_twin.site.map import MapConfig, build_map
from roller_twin.site.plots import NO_KS_COLOUR
from site_tracks import ORIGIN, T0_NS, Track, estimates_along, fixes_of, write_bag

W, CELL = 2.0, 0.5


def lane_data():
    tr = Track(-2.0, 1.0).lane(14.0).lane(1.0)
    t, x, y = tr.sample()
    est = estimates_along(t, lambda tt: 40e6 if tt < 16.0 else (60e6 if 14.0 - (tt - 16.0) < 6.0 else 45e6))
    for e in est:
        tc = (e.stamp_ns - T0_NS) / 1e9 - e.duration / 2
        if tc < 16.0 and 3.0 <= np.interp(tc, t, x) < 5.0:
            e.valid = False
    return fixes_of(t, x, y), est


def expected(m):
    """Bands after passes 1 and 2 from the construction (module docstring)."""
    xc = m.east
    after1 = np.where((xc >= 3.0) & (xc < 5.0), "", "under")
    after2 = np.where(m.passes < 2, "under", np.where(xc < 6.0, "over", "on"))
    return after1, after2


def shares(b):
    n = np.count_nonzero(b != "")
    return tuple(np.count_nonzero(b == k) / n for k in ("under", "on", "over")), n


def test_band_shares_after_each_pass():
    fixes, est = lane_data()
    m = build_map(fixes, est, MapConfig(cell=CELL, drum_width=W, origin=ORIGIN, target_ks=50e6,
                                        target_band=(90.0, 110.0), target_passes=(2, None)))
    assert set(m.passes.tolist()) == {1, 2} and m.max_passes == 2
    after1, after2 = expected(m)
    got = bands.ks_band_shares(m)
    for b, want in zip(got, (after1, after2)):
        (u, o, v), n = shares(want)
        assert (b.under, b.on, b.over, b.cells) == (pytest.approx(u), pytest.approx(o), pytest.approx(v), n)
        assert b.area_m2 == pytest.approx(n * CELL ** 2)
    assert got[0].under == 1.0 and got[0].cells < m.n_cells          # cells without a value do not count
    assert list(bands.ks_band(m)) == list(after2)
    assert list(bands.passes_band(m)) == ["under" if p < 2 else "on" for p in m.passes]
    p = bands.passes_band_shares(m)
    assert (p.under, p.over, p.cells) == (pytest.approx(np.mean(m.passes < 2)), 0.0, m.n_cells)


@pytest.fixture(scope="module")
def lane_bag(tmp_path_factory):
    fixes, est = lane_data()
    return write_bag(tmp_path_factory.mktemp("lane") / "bag", fixes, est)


def run_map(bag, out, *extra):
    assert main(["map", bag, "-o", str(out), "--cell", str(CELL), "--drum-width", str(W), "--origin",
                 f"{ORIGIN[0]},{ORIGIN[1]}", "--target-ks", "50e6", *extra]) == 0


def test_band_columns_and_tables(lane_bag, tmp_path):
    run_map(lane_bag, tmp_path / "b", "--target-band", "90,110", "--target-passes", "2")
    rows = list(csv.DictReader((tmp_path / "b" / "cells.csv").open()))
    assert list(rows[0])[-2:] == ["target_band", "passes_band"]
    m = build_map(*lane_data(), MapConfig(cell=CELL, drum_width=W, origin=ORIGIN))
    _, after2 = expected(m)
    band_of = {(round(float(e) / CELL - 0.5), round(float(n) / CELL - 0.5)): b for e, n, b in zip(m.east, m.north, after2)}
    for r in rows:
        assert r["target_band"] == band_of[(round(float(r["easting_m"]) / CELL - 0.5),
                                            round(float(r["northing_m"]) / CELL - 0.5))]
        assert r["passes_band"] == ("under" if int(r["passes"]) < 2 else "on")
    feats = json.loads((tmp_path / "b" / "cells.geojson").read_text())["features"]
    assert {f["properties"]["target_band"] for f in feats} == {"under", "on", "over"}
    assert {f["properties"]["passes_band"] for f in feats} == {"under", "on"}
    cov = (tmp_path / "b" / "coverage.md").read_text()
    (u, o, v), n = shares(after2)
    assert (f"| 2 | {100 * u:.1f} % | {100 * o:.1f} % | {100 * v:.1f} % | {n * CELL ** 2:.1f} m² ({n} cells) |"
            in cov)
    assert "Target band 90–110 % of 50 MN/m (45–55 MN/m)" in cov and "Target passes 2 or more" in cov
    assert f"Total mapped area: {m.area:.1f} m² ({m.n_cells} cells)." in cov


def test_without_band_options_the_output_is_unchanged(lane_bag, tmp_path):
    run_map(lane_bag, tmp_path / "plain")
    run_map(lane_bag, tmp_path / "band", "--target-band", "90,110", "--target-passes", "2,3")
    plain, band = tmp_path / "plain", tmp_path / "band"
    head = (plain / "cells.csv").read_text().splitlines()[0]
    assert head == ("easting_m,northing_m,lat_deg,lon_deg,passes,ks,cmv,frequency_hz,eccentric_moment,"
                    "speed_m_s,last_time_s,ks_pass_1,ks_pass_2")
    a = list(csv.reader(io.StringIO((plain / "cells.csv").read_text())))
    b = list(csv.reader(io.StringIO((band / "cells.csv").read_text())))
    assert [r[:-2] for r in b] == a                                     # the bands only add columns
    pa = [f["properties"] for f in json.loads((plain / "cells.geojson").read_text())["features"]]
    pb = [f["properties"] for f in json.loads((band / "cells.geojson").read_text())["features"]]
    assert [{k: v for k, v in p.items() if not k.endswith("_band")} for p in pb] == pa
    cov_a, cov_b = (d.joinpath("coverage.md").read_text() for d in (plain, band))
    assert "band" not in cov_a.lower() and cov_b.startswith(cov_a.rstrip("\n"))
    for name in ("points_veta.csv", "passes.png", "ks.png"):
        assert (plain / name).read_bytes() == (band / name).read_bytes()


def test_every_share_says_which_area_it_is_over(lane_bag, tmp_path):
    run_map(lane_bag, tmp_path / "m")
    cov = (tmp_path / "m" / "coverage.md").read_text()
    assert "Every share below is of the mapped area: all" in cov
    assert "| passes ≥ | share of the mapped area |" in cov and "| pass | share of the mapped area ≥ target |" in cov
    from roller_twin.site.job import JobResult
    r = JobResult(out=tmp_path, scenario="s", strategy="fixed", engine="loop", target_ks=50e6, simulated_s=1,
                  run_wall_s=1, total_wall_s=1, estimated=[0.5, 0.938], truth=[0.5, 0.95], model=[0.6, 0.95],
                  passes_estimated=2, passes_truth=2, passes_model=2, cells=720, estimates=1, valid=1,
                  cell_m=0.5, mapped=[0.4, 0.885], mapped_cells=855)
    assert "| pass | share of the lift ≥ 50 MN/m: estimated |" in r.table()
    assert r.areas() == ("Shares of the lift: its 720 map cells whose centre lies on the lift (180.0 m²). "
                         "coverage.md gives the shares of the whole mapped area instead (855 cells, 213.8 m², "
                         "run-outs and lane changes included): 88.5 % at or above the target after pass 2.")


def _pixels(png: bytes, colour: str) -> int:
    import matplotlib.image
    from matplotlib.colors import to_rgb
    img = matplotlib.image.imread(io.BytesIO(png), format="png")[..., :3]
    return int(np.count_nonzero(np.all(np.abs(img - np.array(to_rgb(colour))) < 1.5 / 255, axis=-1)))


def test_unmapped_cells_are_white_and_cells_without_ks_grey(tmp_path):
    """An S-curve between two lanes leaves unmapped cells inside the map's box: white in both
    maps (they were #dddddd in ks.png, the colour it also gave cells without a valid ks)."""
    from roller_twin.site.plots import ks_png, passes_png
    tr = Track(-2.0, 1.0).lane(14.0).s_curve(3.0, 3.5).lane(30.0)
    t, x, y = tr.sample()
    cfg = MapConfig(cell=CELL, drum_width=W, origin=ORIGIN)
    full = build_map(fixes_of(t, x, y), estimates_along(t, lambda tt: 5e7), cfg)
    est = estimates_along(t, lambda tt: 5e7)
    for e in est[len(est) // 2:]:
        e.valid = False
    holes = build_map(fixes_of(t, x, y), est, cfg)
    ks_full, ks_holes, passes = ks_png(full), ks_png(holes), passes_png(full)
    # the unmapped cells (38 400 pixels of #dddddd in ks.png before): white in both maps alike
    white = [_pixels(png, "#ffffff") for png in (ks_full, ks_holes, passes)]
    assert max(white) - min(white) < 500 and _pixels(ks_full, "#dddddd") < 200   # anti-aliasing only
    legend = _pixels(ks_full, NO_KS_COLOUR)                 # the legend's patch only
    assert legend < 400 and _pixels(ks_holes, NO_KS_COLOUR) > legend + 5000
