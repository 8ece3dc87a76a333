"""Files of `roller-twin correlate`: the map directory and the spot tests in; correlation.md,
correlation.json and points.csv out (texts; correlation.png: :func:`.plots.correlation_png`).

- MAP_DIR: an output of `roller-twin map` (or `site`): ``cells.csv`` (cell centres
  ``easting_m, northing_m`` in the map's local frame, ``ks`` in N/m) and the header of
  ``points_veta.csv`` (``gridding-width``: the cell; ``local-origin``: the frame's origin).
- SPOTS.csv: a header row, then one spot test per row: ``easting_m, northing_m`` (the map's
  frame) or ``lat_deg, lon_deg`` (WGS84), the value column (``--value-col``, default
  ``value``), optional ``test`` (its name) and ``unit``; blanks after commas and ``#`` comment
  lines are allowed. A row whose value or position is not a number is reported and skipped.
"""
from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .correlate import MapCells, Regression, SpotMatch
from ..geo import LocalFrame

__all__ = ["MapDir", "Spots", "read_map_dir", "read_spots", "correlation_json", "correlation_md",
           "points_csv", "JSON_KEYS"]

JSON_KEYS = ("n", "slope", "intercept", "r2", "rmse", "target_ks", "target_ks_low", "target_ks_high")


@dataclass
class MapDir:
    path: Path
    cells: MapCells
    frame: LocalFrame


def _veta_header(path: Path) -> dict:
    head = {}
    try:
        with path.open() as f:
            for line in f:
                if not line.startswith("# "):
                    break
                key, _, value = line[2:].partition(": ")
                head[key.strip()] = value.strip()
    except OSError as exc:
        raise ValueError(f"{path}: {exc.strerror or exc} (MAP_DIR must be an output of roller-twin map)") from None
    return head


def read_map_dir(path) -> MapDir:
    """The cells and frame of a map directory (module docstring); ValueError, one line."""
    path = Path(path)
    if not path.is_dir():
        raise ValueError(f"{path}: not a directory (give the output directory of roller-twin map)")
    head = _veta_header(path / "points_veta.csv")
    try:
        cell = float(head["gridding-width"])
        parts = head["local-origin"].split()
        frame = LocalFrame(float(parts[parts.index("lat") + 1]), float(parts[parts.index("lon") + 1]))
    except (KeyError, ValueError, IndexError):
        raise ValueError(f"{path / 'points_veta.csv'}: no gridding-width / local-origin in its header "
                         "(MAP_DIR must be an output of roller-twin map)") from None
    try:
        with (path / "cells.csv").open(newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as exc:
        raise ValueError(f"{path / 'cells.csv'}: {exc.strerror or exc}") from None
    if not rows or not {"easting_m", "northing_m", "ks"} <= set(rows[0]):
        raise ValueError(f"{path / 'cells.csv'}: no cells, or no easting_m, northing_m, ks columns")
    try:
        e, n = (np.array([float(r[c]) for r in rows]) for c in ("easting_m", "northing_m"))
        ks = np.array([float(r["ks"]) if r["ks"] else math.nan for r in rows])
    except ValueError as exc:
        raise ValueError(f"{path / 'cells.csv'}: {exc}") from None
    return MapDir(path, MapCells(e, n, ks, cell), frame)


@dataclass
class Spots:
    path: Path
    value_col: str
    names: list[str]
    east: np.ndarray
    north: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    value: np.ndarray
    unit: str
    problems: list[str] = field(default_factory=list)


def _rows(path: Path) -> list[tuple[int, dict]]:
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: {getattr(exc, 'strerror', None) or exc}") from None
    lines = [(k, ln) for k, ln in enumerate(text.splitlines(), start=1) if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise ValueError(f"{path}: empty (expected a header row and one spot test per row)")
    reader = csv.DictReader(io.StringIO("\n".join(ln for _, ln in lines)), skipinitialspace=True)
    reader.fieldnames = [c.strip() for c in reader.fieldnames or []]
    return [(lines[k + 1][0], {key.strip(): (v or "").strip() for key, v in row.items() if key})
            for k, row in enumerate(reader)]


def read_spots(path, frame: LocalFrame, value_col: str = "value") -> Spots:
    """The spot tests of ``path`` (module docstring), positions in ``frame``; ValueError, one line."""
    path = Path(path)
    rows = _rows(path)
    cols = set(rows[0][1]) if rows else set()
    if value_col not in cols:
        raise ValueError(f"{path}: no column {value_col!r} (columns: {', '.join(sorted(cols)) or 'none'}; "
                         "--value-col names the spot value)")
    pos = ("easting_m", "northing_m") if {"easting_m", "northing_m"} <= cols else (
        ("lat_deg", "lon_deg") if {"lat_deg", "lon_deg"} <= cols else None)
    if pos is None:
        raise ValueError(f"{path}: no easting_m, northing_m (the map's frame) or lat_deg, lon_deg columns")
    keep, problems = [], []
    for line, row in rows:
        try:
            vals = [float(row[c]) for c in (*pos, value_col)]
            if not all(math.isfinite(v) for v in vals):
                raise ValueError
        except (ValueError, TypeError):
            problems.append(f"{path} line {line}: {', '.join(f'{c} {row.get(c)!r}' for c in (*pos, value_col))}: "
                            "not all numbers: skipped")
            continue
        keep.append((row.get("test") or f"line {line}", vals, row.get("unit", "")))
    units = sorted({u for *_, u in keep if u})
    if len(units) > 1:
        raise ValueError(f"{path}: the unit column mixes {', '.join(units)}: give one unit")
    a, b, v = (np.array([k[1][c] for k in keep], float) for c in range(3))
    if pos[0] == "easting_m":
        e, n = a, b
        lat, lon, _ = frame.to_geodetic(e, n, 0.0) if e.size else (e, e, e)
    else:
        lat, lon = a, b
        e, n, _ = frame.to_enu(lat, lon, 0.0) if a.size else (a, a, a)
    return Spots(path, value_col, [k[0] for k in keep], np.asarray(e), np.asarray(n), np.asarray(lat),
                 np.asarray(lon), v, units[0] if units else "", problems)


def _num(v):
    v = float(v)
    return v if math.isfinite(v) else None


def correlation_json(reg: Regression, spots: Spots, match: SpotMatch, radius: float | None,
                     matched: np.ndarray) -> str:
    """The contract's keys (ks N/m, slope N/m per unit of the spot value), then the rest."""
    doc = {"n": reg.n, "slope": _num(reg.slope), "intercept": _num(reg.intercept), "r2": _num(reg.r2),
           "rmse": _num(reg.rmse), "target_ks": _num(reg.target_ks),
           "target_ks_low": _num(reg.target_ks_low), "target_ks_high": _num(reg.target_ks_high),
           "target": _num(reg.target), "target_ks_se": _num(reg.target_ks_se),
           "slope_se": _num(reg.slope_se), "slope_low": _num(reg.slope_low),
           "slope_high": _num(reg.slope_high), "intercept_se": _num(reg.intercept_se),
           "dof": reg.n - 2, "t_975": _num(reg.t975), "value_col": spots.value_col,
           "value_unit": spots.unit, "ks_unit": "N/m", "spots": len(spots.names),
           "outliers": [spots.names[k] for k in np.flatnonzero(matched)[reg.outliers]],
           "radius_m": radius, "interval": "95 % prediction interval of the ks of one cell at the target"}
    return json.dumps(doc, indent=2, allow_nan=False) + "\n"


def points_csv(reg: Regression, spots: Spots, match: SpotMatch, matched: np.ndarray) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["test", "easting_m", "northing_m", "lat_deg", "lon_deg", spots.value_col, "unit", "ks",
                "cells", "fitted_ks", "residual", "studentised_residual", "outlier"])
    fit = {int(k): m for m, k in enumerate(np.flatnonzero(matched))}

    def g(v, d=8):
        return "" if v is None or not math.isfinite(v) else f"{v:.{d}g}"
    for k, name in enumerate(spots.names):
        m = fit.get(k)
        row = [name, f"{spots.east[k]:.3f}", f"{spots.north[k]:.3f}", f"{spots.lat[k]:.9f}",
               f"{spots.lon[k]:.9f}", g(spots.value[k]), spots.unit, g(match.ks[k]), int(match.cells[k])]
        if m is None:
            row += ["", "", "", "outside the map" if match.outside[k] else "no valid ks"]
        else:
            row += [g(reg.fitted[m]), g(reg.residuals[m]), g(reg.studentised[m], 4),
                    "yes" if reg.outliers[m] else "no"]
        w.writerow(row)
    return buf.getvalue()


def correlation_md(reg: Regression, spots: Spots, mapdir: MapDir, match: SpotMatch, radius: float | None,
                   matched: np.ndarray, out: str = "OUT") -> str:
    u = spots.unit or "unit"
    rule = (f"the median ks of the mapped cells whose centres lie within {radius:g} m (and the cell containing it)"
            if radius is not None else "the ks of the map cell containing it")
    out_names = [spots.names[k] for k in np.flatnonzero(matched)[reg.outliers]]
    lines = [
        "# Correlation of the IC map with spot tests", "",
        f"Map: `{mapdir.path}` ({mapdir.cells.cell:g} m cells, ks of each cell's last pass); spots: "
        f"`{spots.path}`, value column `{spots.value_col}`{f' ({spots.unit})' if spots.unit else ''}.",
        f"Each spot is matched to {rule}: {reg.n} of {len(spots.names)} spots matched"
        + (f", {int((~matched & ~match.outside).sum())} on cells without a valid ks" if (~matched).any() else "")
        + ".", "",
        f"Linear regression of ks on the spot value (AASHTO PP 81): **ks = {reg.intercept / 1e6:.4g} MN/m "
        f"+ {reg.slope / 1e6:.4g} MN/m per {u} × value**", "",
        "| statistic | value |", "|---|---:|",
        f"| n | {reg.n} |",
        f"| slope | {reg.slope:.5g} N/m per {u} (95 % CI {reg.slope_low:.5g} … {reg.slope_high:.5g}) |",
        f"| intercept | {reg.intercept:.5g} N/m (standard error {reg.intercept_se:.3g}) |",
        f"| R² | {reg.r2:.4f} |",
        f"| RMSE (√(SSE/(n − 2))) | {reg.rmse:.4g} N/m |",
        f"| outliers (\\|studentised residual\\| > 3) | {', '.join(out_names) if out_names else 'none'} |", ""]
    if math.isfinite(reg.target):
        lines += [f"Target spot value {reg.target:g} {spots.unit}: **IC target ks = {reg.target_ks / 1e6:.4g} MN/m** "
                  f"(the line there: ± {reg.target_ks_se / 1e6:.3g} MN/m standard error); 95 % prediction "
                  f"interval of one cell's ks {reg.target_ks_low / 1e6:.4g} … {reg.target_ks_high / 1e6:.4g} MN/m.",
                  f"Use it: `roller-twin map BAG... -o MAP --target-ks {out}/correlation.json` "
                  f"(or `--target-ks {reg.target_ks:.4g}`, N/m).", ""]
    lines += [f"- {note}" for note in reg.notes]
    lines += ["", "Assumes a linear relation over the spots' range, spot values without error (ks is "
              "regressed on them) and spots taken on the state of the lift the map shows (its last pass). "
              "Outliers are reported, not removed. Per spot: points.csv."]
    return "\n".join(lines) + "\n"
