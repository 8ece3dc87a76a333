"""IC map exports: GeoJSON, cell CSV, Veta-style point file, coverage report (text only; the
PNG maps are in :mod:`.plots`). Every function returns the file's text; :func:`write_outputs`
(through :mod:`roller_twin.output`) is the one place that puts files on disk.

- ``cells.geojson`` — RFC 7946 FeatureCollection, one Polygon per cell (WGS84 lon/lat, closed
  counter-clockwise ring SW-SE-NE-NW-SW; a MultiPolygon cut at the antimeridian: :mod:`.geojson`),
  properties ``easting_m, northing_m, passes, ks, cmv, frequency_hz, eccentric_moment,
  speed_m_s, last_time_s, ks_pass_1 ..`` (null where unknown; JSON has no NaN), then with
  target bands ``target_band`` / ``passes_band`` (:mod:`.bands`).
- ``cells.csv`` — one row per cell: ``easting_m, northing_m`` (cell centre in the local ENU
  frame of the map), ``lat_deg, lon_deg`` (centre) and the same columns; empty field = unknown.
- ``points_veta.csv`` — the estimate stream in the tagged-data style Veta reads (FHWA; agreed
  with the manufacturers for AASHTO PP 80/81 data): a ``# key: value`` header block (coordinate
  reference = WGS 84 / UTM zone as EPSG code, gridding, footprint, units) then one row per
  estimate: ``timestamp`` (ISO 8601 UTC), ``easting, northing`` (UTM, m), ``icmv`` (ks, MN/m;
  empty when the estimate is invalid), ``icmv-vibration-amplitude`` (drum amplitude, mm),
  ``icmv-vibration-frequency`` (Hz), ``machine-speed`` (km/h), ``pass`` (pass number of the cell
  under the drum centre), ``gps-quality`` (NMEA GGA quality: 4 RTK fixed, 2 differential,
  1 autonomous, 0 none).
- ``coverage.md`` — area mapped, share of it with >= 1, 2, ... passes, and with a target ks
  the share at or above the target after each pass; with target bands the shares under / on /
  over (:mod:`.bands`). Every share says which area it is over: here the *mapped area*, every
  cell with at least one pass (a site job's run-outs and lane changes included; its job.md
  gives the shares of the lift).

``last_time_s``: end of the cell's last pass, seconds on the input's clock (UNIX time for a
recorded roller, simulated time for the twin's bags).
"""
from __future__ import annotations

import csv
import io
import math
from datetime import datetime, timezone
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..output import BAG_FILES, staged_output
from . import bands
from ..geo import utm_epsg, utm_from_geodetic
from .geojson import feature_collection
from .map import CellMap, gps_quality

__all__ = ["CELL_COLUMNS", "VETA_COLUMNS", "cell_columns", "cells_geojson", "cells_csv",
           "points_veta_csv", "shares_at_target", "coverage_table", "coverage_md", "write_outputs", "map_outputs", "write_files",
           "OUTPUT_FILES"]

CELL_COLUMNS = ("passes", "ks", "cmv", "frequency_hz", "eccentric_moment", "speed_m_s", "last_time_s")
VETA_COLUMNS = ("timestamp", "easting", "northing", "icmv", "icmv-vibration-amplitude",
                "icmv-vibration-frequency", "machine-speed", "pass", "gps-quality")


def cell_columns(m: CellMap) -> dict[str, np.ndarray]:
    """Column name -> per-cell values (the contract's columns, ks_pass_1 .. ks_pass_K, then the
    bands the map's config asks for: ``target_band``, ``passes_band``, "" where none)."""
    cols = {"passes": m.passes, "ks": m.ks, "cmv": m.cmv, "frequency_hz": m.frequency_hz,
            "eccentric_moment": m.eccentric_moment, "speed_m_s": m.speed_m_s,
            "last_time_s": m.last_time_s + m.t0_ns * 1e-9}
    for k in range(m.max_passes):
        cols[f"ks_pass_{k + 1}"] = m.ks_pass[:, k]
    if m.config.target_band is not None:
        cols["target_band"] = bands.ks_band(m)
    if m.config.target_passes is not None:
        cols["passes_band"] = bands.passes_band(m)
    return cols


def _value(v):
    if isinstance(v, str):
        return v or None
    if isinstance(v, (np.integer, int)):
        return int(v)
    v = float(v)
    return v if math.isfinite(v) else None


def cells_geojson(m: CellMap) -> str:
    cols = cell_columns(m)
    east, north = m.east, m.north

    def props():
        for k in range(m.n_cells):
            p = {"easting_m": float(east[k]), "northing_m": float(north[k])}
            p.update({name: _value(v[k]) for name, v in cols.items()})
            yield p
    return feature_collection(m.frame, m.i, m.j, m.config.cell, props())


def _fmt(v, digits=6) -> str:
    if isinstance(v, str):
        return v
    if isinstance(v, (np.integer, int)):
        return str(int(v))
    v = float(v)
    return "" if not math.isfinite(v) else f"{v:.{digits}g}"


def cells_csv(m: CellMap) -> str:
    east, north = m.east, m.north
    lat, lon, _ = m.frame.to_geodetic(east, north, 0.0)
    cols = cell_columns(m)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["easting_m", "northing_m", "lat_deg", "lon_deg", *cols])
    for k in range(m.n_cells):
        w.writerow([f"{east[k]:.3f}", f"{north[k]:.3f}", f"{lat[k]:.9f}", f"{lon[k]:.9f}",
                    *(_fmt(v[k], 15 if name == "last_time_s" else 8) for name, v in cols.items())])
    return buf.getvalue()


def _iso(ns: int) -> str:
    dt = datetime.fromtimestamp(ns // 1_000_000_000, tz=timezone.utc)
    return dt.strftime("%Y-%m-%dT%H:%M:%S") + f".{(ns % 1_000_000_000) // 1_000_000:03d}Z"


def points_veta_csv(m: CellMap, lot_name: str = "roller_twin", machine_name: str = "roller_twin") -> str:
    p = m.points
    lat, lon, _ = m.frame.to_geodetic(p.east, p.north, 0.0)
    zone_lat, zone_lon = m.frame.lat0, m.frame.lon0
    _, _, zone, north = utm_from_geodetic(zone_lat, zone_lon)
    if p.t.size:
        e, n, _, _ = utm_from_geodetic(lat, lon, zone=zone)
    else:
        e = n = np.zeros(0)
    epsg = utm_epsg(zone, north)
    head = {
        "format": "tagged IC data (Veta style), one row per stiffness estimate",
        "data-lot-name": lot_name,
        "machine-type": "compactor",
        "machine-name": machine_name,
        "spatial-reference-authority": "EPSG",
        "spatial-reference-id": str(epsg),
        "spatial-reference-name": f"WGS 84 / UTM zone {zone}{'N' if north else 'S'}",
        "gridding-process": "ungridded",
        "gridding-width": f"{m.config.cell:g}",
        "gridding-height": f"{m.config.cell:g}",
        "footprint-perpendicular": f"{m.config.drum_width:g}",
        "footprint-parallel": f"{m.config.cell:g}",
        "offset-perpendicular": "0",
        "offset-parallel": "0",
        "recording-interval": "continuous",
        "measurement-name": "ks (soil stiffness, roller_twin estimator)",
        "icmv-compaction-mode": "vibratory",
        "units": "easting m, northing m, icmv MN/m, icmv-vibration-amplitude mm, "
                 "icmv-vibration-frequency Hz, machine-speed km/h",
        "local-origin": f"lat {m.frame.lat0:.9f} lon {m.frame.lon0:.9f} (cells.csv easting_m/northing_m)",
    }
    buf = io.StringIO()
    for k, v in head.items():
        buf.write(f"# {k}: {v}\n")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(VETA_COLUMNS)
    q = gps_quality(p.status)
    for k in range(p.t.size):
        ks = p.ks[k] / 1e6 if p.valid[k] and math.isfinite(p.ks[k]) else math.nan
        w.writerow([_iso(int(p.stamp_ns[k])), f"{e[k]:.3f}", f"{n[k]:.3f}", _fmt(ks),
                    _fmt(p.drum_amplitude[k] * 1e3, 5), _fmt(p.frequency[k], 6),
                    _fmt(abs(p.speed[k]) * 3.6, 4), int(p.pass_number[k]), int(q[k])])
    return buf.getvalue()


def shares_at_target(m: CellMap, target: float, cells: np.ndarray | None = None) -> list[float]:
    """Share of the cells (all, or the boolean mask ``cells``) whose value after pass k
    (:func:`.bands.ks_after_pass`) is >= target, for k = 1 .. max passes; a cell without a
    value yet counts as below."""
    sel = np.ones(m.n_cells, dtype=bool) if cells is None else np.asarray(cells, bool)
    if not sel.any() or m.max_passes == 0:
        return []
    after = np.nan_to_num(bands.ks_after_pass(m, sel), nan=-np.inf)
    return [float(np.mean(after[:, k] >= target)) for k in range(m.max_passes)]


def coverage_table(m: CellMap, target_ks: float | None = None) -> dict:
    """Shares of the mapped area: ``passes[k]`` = share with >= k passes (k = 1 .. max);
    ``at_target[k]`` = share at or above the target after pass k (:func:`shares_at_target`).
    Area in m^2."""
    n = max(m.n_cells, 1)
    out = {"area_m2": m.area, "cells": m.n_cells, "cell_m": m.config.cell,
           "passes": {k: float(np.count_nonzero(m.passes >= k)) / n for k in range(1, m.max_passes + 1)}}
    if target_ks is not None:
        out["at_target"] = dict(enumerate(shares_at_target(m, target_ks), start=1))
        out["target_ks"] = float(target_ks)
    return out


def _pct(v: float) -> str:
    return f"{100 * v:.1f} %" if math.isfinite(v) else "–"


def _band_lines(m: CellMap, area: str) -> list[str]:
    """The target-band tables of coverage.md (:mod:`.bands`)."""
    c = m.config
    lines = []
    if c.target_band is not None:
        lo, hi = c.target_band
        lines += ["", f"Target band {lo:g}–{hi:g} % of {c.target_ks / 1e6:.4g} MN/m "
                  f"({c.target_ks * lo / 1e8:.4g}–{c.target_ks * hi / 1e8:.4g} MN/m), after pass k: "
                  f"shares of the part of the {area} whose cells have a valid ks by then (cells with both a "
                  "value and a target; a cell keeps its latest valid ks), and that area:", "",
                  "| pass | under | on | over | area counted |", "|---:|---:|---:|---:|---:|"]
        for k, b in enumerate(bands.ks_band_shares(m), start=1):
            lines.append(f"| {k} | {_pct(b.under)} | {_pct(b.on)} | {_pct(b.over)} | "
                         f"{b.area_m2:.1f} m² ({b.cells} cells) |")
    if c.target_passes is not None:
        lo, hi = c.target_passes
        b = bands.passes_band_shares(m)
        lines += ["", f"Target passes {lo}{f'–{hi}' if hi is not None else ' or more'}: shares of the "
                  f"{area} ({b.area_m2:.1f} m², {b.cells} cells):", "",
                  "| under | on | over |", "|---:|---:|---:|",
                  f"| {_pct(b.under)} | {_pct(b.on)} | {_pct(b.over)} |"]
    if lines:
        lines += ["", f"Total {area}: {m.area:.1f} m² ({m.n_cells} cells)."]
    return lines


def coverage_md(m: CellMap, target_ks: float | None = None, title: str = "IC coverage",
                inputs: Sequence[str] = ()) -> str:
    cov = coverage_table(m, target_ks)
    area = "mapped area"
    lines = [f"# {title}", ""]
    if inputs:
        lines += ["Input: " + ", ".join(f"`{i}`" for i in inputs), ""]
    lines += [f"Grid: {m.config.cell:g} m cells in a local east/north frame at lat "
              f"{m.frame.lat0:.7f}, lon {m.frame.lon0:.7f}; drum footprint {m.config.drum_width:g} m.",
              f"Area mapped: **{cov['area_m2']:.1f} m²** ({cov['cells']} cells with at least one pass); "
              f"{m.points.t.size} estimates placed, {int(np.count_nonzero(m.points.valid))} valid.",
              f"Every share below is of the {area}: all {cov['cells']} cells with at least one pass "
              f"({cov['area_m2']:.1f} m²), run-outs and turns included.", ""]
    lines += [f"| passes ≥ | share of the {area} |", "|---:|---:|"]
    for k, share in cov["passes"].items():
        lines.append(f"| {k} | {100 * share:.1f} % |")
    if target_ks is not None:
        lines += ["", f"Target ks = {target_ks / 1e6:.4g} MN/m: share of the {area} at or above it "
                  "after pass k (ks of the cell's k-th pass, median of its valid estimates; a cell with "
                  "fewer passes keeps its last; a cell without a valid ks counts as below):", "",
                  f"| pass | share of the {area} ≥ target |", "|---:|---:|"]
        for k, share in cov["at_target"].items():
            lines.append(f"| {k} | {100 * share:.1f} % |")
    lines += _band_lines(m, area)
    if m.problems:
        lines += ["", "Input problems (skipped):", ""] + [f"- {p}" for p in m.problems]
    return "\n".join(lines) + "\n"


#: what the map and site commands write into OUT (an existing OUT holding anything else is kept)
OUTPUT_SUFFIXES = (".geojson", ".csv", ".png", ".md", ".json") + BAG_FILES


def write_files(directory: Path, files: Mapping[str, bytes | str]) -> None:
    """``files`` (name -> content) into ``directory`` (a staged output)."""
    for name, data in files.items():
        (Path(directory) / name).write_bytes(data.encode() if isinstance(data, str) else data)


def write_outputs(out: str | Path, files: Mapping[str, bytes | str], *, overwrite: bool = False,
                  inputs: Sequence[str | Path] = ()) -> Path:
    """Write ``files`` into the directory ``out`` all at once (:func:`roller_twin.output.staged_output`)."""
    with staged_output(out, replace_only=OUTPUT_SUFFIXES, overwrite=overwrite, inputs=inputs) as tmp:
        write_files(tmp, files)
    return Path(out)


OUTPUT_FILES = ("cells.geojson", "cells.csv", "points_veta.csv", "passes.png", "ks.png", "coverage.md")


def map_outputs(m: CellMap, target_ks: float | None = None, inputs: Sequence[str] = (),
                title: str = "IC coverage", outline=None) -> dict[str, bytes | str]:
    """Every output file of ``roller-twin map`` (name -> content, :data:`OUTPUT_FILES`);
    ``outline``: a polygon (east, north in the map's frame) drawn on the PNGs."""
    from .plots import ks_png, passes_png
    lot = Path(inputs[0]).name if inputs else "roller_twin"
    return {"cells.geojson": cells_geojson(m), "cells.csv": cells_csv(m),
            "points_veta.csv": points_veta_csv(m, lot_name=lot),
            "passes.png": passes_png(m, outline=outline),
            "ks.png": ks_png(m, target_ks=target_ks, outline=outline),
            "coverage.md": coverage_md(m, target_ks, title=title, inputs=inputs)}
