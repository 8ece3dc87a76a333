"""`roller-twin correlate` (issue 24 §3): the regression against independent computations
(scipy.stats.linregress, the matrix form of least squares, leave-one-out refits), its stated
95 % intervals against their coverage over many synthetic data sets, and the command end to end on
a map whose cells' ks is known: synthetic spots from ks = a + b value + noise recover b and the
target within their intervals; bad spot files give one line and exit 1."""
from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
from scipy import stats

from roller_twin.cli.main import main
from roller_twin.site.correlate import MapCells, match_spots, regress
from roller_twin.site.correlate_io import JSON_KEYS
from site_tracks import ORIGIN, Track, estimates_along, fixes_of, write_bag

A, B, SIGMA = 8e6, 0.55e6, 1.5e6          # ks = A + B x (x: LWD modulus, MPa), noise of ks (N/m)


def test_regression_matches_independent_computations():
    rng = np.random.default_rng(1)
    x = rng.uniform(40, 160, 15)
    y = A + B * x + rng.normal(0, SIGMA, x.size)
    y[4] += 12 * SIGMA                                   # a gross outlier
    r = regress(x, y, target=100.0)
    ref = stats.linregress(x, y)
    assert r.slope == pytest.approx(ref.slope, rel=1e-12) and r.intercept == pytest.approx(ref.intercept, rel=1e-12)
    assert r.r2 == pytest.approx(ref.rvalue ** 2, rel=1e-12)
    assert r.slope_se == pytest.approx(ref.stderr, rel=1e-10)
    assert r.intercept_se == pytest.approx(ref.intercept_stderr, rel=1e-10)
    # the matrix form: cov = s^2 (X'X)^-1, prediction variance s^2 (1 + x0' (X'X)^-1 x0)
    X = np.column_stack([np.ones_like(x), x])
    beta, res, *_ = np.linalg.lstsq(X, y, rcond=None)
    s2 = float(res[0]) / (x.size - 2)
    assert r.rmse == pytest.approx(math.sqrt(s2), rel=1e-10)
    x0 = np.array([1.0, 100.0])
    half = stats.t.ppf(0.975, x.size - 2) * math.sqrt(s2 * (1 + x0 @ np.linalg.inv(X.T @ X) @ x0))
    assert r.target_ks == pytest.approx(x0 @ beta, rel=1e-10)
    assert (r.target_ks_low, r.target_ks_high) == pytest.approx((x0 @ beta - half, x0 @ beta + half), rel=1e-10)
    # externally studentised residuals: each point against the line fitted without it
    for i in range(x.size):
        keep = np.arange(x.size) != i
        f = stats.linregress(x[keep], y[keep])
        e = y[keep] - f.intercept - f.slope * x[keep]
        s_i = math.sqrt(e @ e / (x.size - 3))
        sxx = np.sum((x[keep] - x[keep].mean()) ** 2)
        se = s_i * math.sqrt(1 + 1 / (x.size - 1) + (x[i] - x[keep].mean()) ** 2 / sxx)
        assert r.studentised[i] == pytest.approx((y[i] - f.intercept - f.slope * x[i]) / se, rel=1e-8)
    assert np.flatnonzero(r.outliers).tolist() == [4]


def test_stated_intervals_hold_their_coverage():
    """800 synthetic sets of 10 spots from the known line: the 95 % slope interval holds the
    true slope, and the prediction interval at the target a new cell's ks, in 95 % of them
    (binomial 3-sigma band for 800 trials: +- 2.3 %)."""
    rng = np.random.default_rng(2024)
    n_sets, hit_slope, hit_new = 800, 0, 0
    for _ in range(n_sets):
        x = rng.uniform(50, 150, 10)
        r = regress(x, A + B * x + rng.normal(0, SIGMA, x.size), target=120.0)
        hit_slope += r.slope_low <= B <= r.slope_high
        hit_new += r.target_ks_low <= A + B * 120.0 + rng.normal(0, SIGMA) <= r.target_ks_high
    band = 3 * math.sqrt(0.95 * 0.05 / n_sets)
    assert abs(hit_slope / n_sets - 0.95) < band and abs(hit_new / n_sets - 0.95) < band


def test_matching_by_cell_and_by_radius():
    cell = 0.5
    i, j = np.meshgrid(np.arange(10), np.arange(4), indexing="ij")
    e, n = (i.ravel() + 0.5) * cell, (j.ravel() + 0.5) * cell
    ks = 1e6 * (i.ravel() + 10 * j.ravel())
    ks[5] = np.nan                                        # cell (1, 1)
    cells = MapCells(e, n, ks.astype(float), cell)
    m = match_spots(cells, np.array([1.3, 0.8, 9.0, 2.6]), np.array([0.6, 0.7, 0.4, 1.1]))
    assert m.ks[0] == 1e6 * (2 + 10) and m.cells[0] == 1 and not m.outside[:2].any()
    assert np.isnan(m.ks[1]) and m.cells[1] == 0          # on the cell without a valid ks
    assert m.outside.tolist() == [False, False, True, False]
    r = match_spots(cells, np.array([1.25]), np.array([0.75]), radius=0.55)
    near = (np.hypot(e - 1.25, n - 0.75) <= 0.55) & np.isfinite(ks)     # 5 centres, one without ks
    assert r.cells[0] == near.sum() == 4 and r.ks[0] == np.median(ks[near])


# --------------------------------------------------------------------------- the command
@pytest.fixture(scope="module")
def map_dir(tmp_path_factory):
    """Three lanes, one pass each, ks rising along x (30 + 4 x MN/m) and across the lanes."""
    tr = Track(-2.0, 1.0).lane(20.0).s_curve(3.0, 3.0).lane(-4.0)
    t, x, y = tr.sample()
    d = tmp_path_factory.mktemp("corr")
    ks = lambda tt: 30e6 + 4e6 * np.interp(tt, t, x) + 8e6 * (np.interp(tt, t, y) > 2.0)  # noqa: E731
    bag = write_bag(d / "bag", fixes_of(t, x, y), estimates_along(t, ks))
    assert main(["map", bag, "-o", str(d / "map"), "--origin", f"{ORIGIN[0]},{ORIGIN[1]}"]) == 0
    return d


def write_spots(path, rows, header="test, easting_m, northing_m, value, unit"):
    path.write_text(header + "\n" + "\n".join(", ".join(map(str, r)) for r in rows) + "\n")
    return str(path)


def synthetic_spots(map_dir, n=14, seed=3):
    """Spots at cells of the map: value = (ks_cell - A - noise) / B, so ks = A + B value + noise."""
    cells = [r for r in csv.DictReader((map_dir / "map" / "cells.csv").open())
             if r["ks"] and 0.0 < float(r["easting_m"]) < 18.0]
    rng = np.random.default_rng(seed)
    rows = []
    for k, c in enumerate(rng.choice(len(cells), n, replace=False)):
        r = cells[c]
        value = (float(r["ks"]) - A - rng.normal(0, SIGMA)) / B
        rows.append((f"LWD-{k + 1}", float(r["easting_m"]) + rng.uniform(-0.2, 0.2),
                     float(r["northing_m"]) + rng.uniform(-0.2, 0.2), f"{value:.4f}", "MPa"))
    return rows


def test_correlate_recovers_the_line_and_the_target(map_dir, capsys):
    spots = write_spots(map_dir / "spots.csv", synthetic_spots(map_dir))
    out = map_dir / "c"
    assert main(["correlate", str(map_dir / "map"), spots, "-o", str(out), "--target", "90"]) == 0
    assert "correlated 14 spots" in capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == ["correlation.json", "correlation.md",
                                                     "correlation.png", "points.csv"]
    doc = json.loads((out / "correlation.json").read_text())
    assert list(doc)[:len(JSON_KEYS)] == list(JSON_KEYS) and doc["n"] == 14
    assert doc["slope_low"] <= B <= doc["slope_high"]
    true_target = A + B * 90.0
    assert abs(doc["target_ks"] - true_target) < 2.1 * doc["target_ks_se"]
    assert doc["target_ks_low"] < true_target < doc["target_ks_high"]
    assert doc["rmse"] == pytest.approx(SIGMA, rel=0.5) and doc["r2"] > 0.9 and doc["outliers"] == []
    rows = list(csv.DictReader((out / "points.csv").open()))
    assert len(rows) == 14 and all(r["outlier"] == "no" for r in rows)
    assert sum(float(r["residual"]) for r in rows) == pytest.approx(0.0, abs=1e-3 * SIGMA)
    md = (out / "correlation.md").read_text()
    assert "IC target ks = " in md and "MPa" in md and "95 % prediction interval" in md
    assert (out / "correlation.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the map takes the correlated target
    assert main(["map", str(map_dir / "bag"), "-o", str(map_dir / "m2"), "--target-ks",
                 str(out / "correlation.json"), "--target-band", "80,130"]) == 0
    cap = capsys.readouterr()
    assert f"target ks {doc['target_ks'] / 1e6:.4g} MN/m from" in cap.err
    assert f"Target ks = {doc['target_ks'] / 1e6:.4g} MN/m" in (map_dir / "m2" / "coverage.md").read_text()
    # its file is an input: the map cannot overwrite it
    assert main(["map", str(map_dir / "bag"), "-o", str(out), "--overwrite", "--target-ks",
                 str(out / "correlation.json")]) == 1


def test_spots_in_lat_lon_give_the_same_fit(map_dir, tmp_path):
    from roller_twin.geo import LocalFrame
    rows = synthetic_spots(map_dir, n=8, seed=9)
    lat, lon, _ = LocalFrame(*ORIGIN).to_geodetic(np.array([r[1] for r in rows]), np.array([r[2] for r in rows]))
    a = write_spots(tmp_path / "en.csv", rows)
    b = write_spots(tmp_path / "ll.csv", [(r[0], f"{la:.10f}", f"{lo:.10f}", r[3]) for r, la, lo in zip(rows, lat, lon)],
                    header="test,lat_deg,lon_deg,value")
    assert main(["correlate", str(map_dir / "map"), a, "-o", str(tmp_path / "a")]) == 0
    assert main(["correlate", str(map_dir / "map"), b, "-o", str(tmp_path / "b")]) == 0
    ja, jb = (json.loads((tmp_path / d / "correlation.json").read_text()) for d in ("a", "b"))
    assert ja["slope"] == pytest.approx(jb["slope"], rel=1e-9) and ja["target_ks"] is None


@pytest.mark.parametrize("case,message", [
    ("two", "2 matched spot(s): a regression needs at least 3"),
    ("outside", "1 of 4 spots lie outside the map (first: far at east 500.0 m"),
    ("constant", "the spot values are all 100: a regression needs different values"),
    ("no_value", "no column 'value'"),
    ("units", "the unit column mixes MPa, kPa")])
def test_bad_spots_are_one_line(map_dir, tmp_path, capsys, case, message):
    good = [("s1", 2.2, 1.2, 90, "MPa"), ("s2", 6.2, 1.2, 100, "MPa"), ("s3", 10.2, 1.2, 120, "MPa")]
    rows = {"two": good[:2], "outside": good + [("far", 500.0, 1.0, 80, "MPa")],
            "constant": [(n, e, nn, 100, u) for n, e, nn, _, u in good],
            "no_value": good, "units": good[:2] + [("s3", 10.2, 1.2, 120, "kPa")]}[case]
    header = "test,easting_m,northing_m,lwd,unit" if case == "no_value" else "test,easting_m,northing_m,value,unit"
    spots = write_spots(tmp_path / "s.csv", rows, header)
    assert main(["correlate", str(map_dir / "map"), spots, "-o", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_damaged_rows_are_skipped_and_output_is_protected(map_dir, tmp_path, capsys):
    rows = synthetic_spots(map_dir, n=6, seed=4) + [("bad", "x", 1.0, 100, "MPa")]
    spots = write_spots(tmp_path / "s.csv", rows)
    assert main(["correlate", str(map_dir / "map"), spots, "-o", str(tmp_path / "o")]) == 3
    err = capsys.readouterr().err
    assert "line 8: easting_m 'x'" in err and "skipped" in err
    assert main(["correlate", str(map_dir / "map"), spots, "-o", str(tmp_path / "o")]) == 1
    assert "exists already" in capsys.readouterr().err
    assert main(["correlate", str(map_dir / "map"), spots, "-o", str(map_dir / "map" / "c"), "--overwrite"]) == 1
    assert "input" in capsys.readouterr().err
