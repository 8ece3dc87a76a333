"""`roller-twin correlate MAP_DIR SPOTS.csv -o OUT [--value-col value] [--target VALUE] [--radius R]`:
spot tests (plate load, LWD, ...) matched to the cells of an IC map, the linear regression of the
cells' ks on the spot value and, with --target, the IC target ks of AASHTO PP 81 (the line's ks
at the target spot value) with its 95 % prediction interval (:mod:`roller_twin.site.correlate`).

Writes OUT/correlation.md, correlation.json, points.csv, correlation.png; `roller-twin map
--target-ks OUT/correlation.json` then maps against that target.
Exit status: 0 done; 1 fewer than 3 matched spots, spots outside the map, a constant value
column, a bad file (one line); 3 done, but rows of SPOTS.csv were skipped (one line each).
"""
from __future__ import annotations

import math
import os
import sys

from ..errors import EXIT_DAMAGED

NAME = "correlate"
HELP = ("IC target by correlation with spot tests (AASHTO PP 81): spots matched to a map's cells, "
        "regression of ks on the spot value, target ks and its 95 per cent prediction interval")


def add_arguments(p) -> None:
    p.add_argument("map_dir", metavar="MAP_DIR", help="output directory of `roller-twin map` (cells.csv)")
    p.add_argument("spots", metavar="SPOTS.csv", help="spot tests: easting_m, northing_m (map frame) or "
                   "lat_deg, lon_deg; a value column; optional test, unit")
    p.add_argument("-o", "--output", metavar="OUT", required=True, help="output directory")
    p.add_argument("--value-col", default="value", help="column of the spot value (default %(default)s)")
    p.add_argument("--target", type=float, default=None, metavar="VALUE",
                   help="target spot value (in the spot test's unit): gives the target ks")
    p.add_argument("--radius", type=float, default=None, metavar="R",
                   help="match each spot to the median ks of the cells within R m (default: the cell "
                        "containing it)")
    p.add_argument("--overwrite", action="store_true", help="replace OUT if it exists")


def _outside_error(spots, m, mapdir) -> ValueError:
    k = int(m.outside.nonzero()[0][0])
    c = mapdir.cells
    return ValueError(
        f"{int(m.outside.sum())} of {len(spots.names)} spots lie outside the map (first: {spots.names[k]} at "
        f"east {spots.east[k]:.1f} m, north {spots.north[k]:.1f} m; the map's cells span east "
        f"{c.east.min():.1f}..{c.east.max():.1f} m, north {c.north.min():.1f}..{c.north.max():.1f} m): check "
        "their frame (easting_m/northing_m are the map's local frame, as in cells.csv) or remove them")


def run(args) -> int:
    os.environ.setdefault("MPLBACKEND", "Agg")
    from ..site.correlate import match_spots, regress
    from ..site.correlate_io import (correlation_json, correlation_md, points_csv, read_map_dir,
                                     read_spots)
    from ..site.export import write_outputs
    from ..site.plots import correlation_png

    if args.radius is not None and not (math.isfinite(args.radius) and args.radius > 0):
        raise ValueError(f"--radius {args.radius:g}: must be a distance > 0 m")
    if args.target is not None and not math.isfinite(args.target):
        raise ValueError(f"--target {args.target}: must be a finite spot value")
    mapdir = read_map_dir(args.map_dir)
    spots = read_spots(args.spots, mapdir.frame, args.value_col)
    for line in spots.problems:
        print(f"roller-twin correlate: warning: {line}", file=sys.stderr)
    m = match_spots(mapdir.cells, spots.east, spots.north, args.radius)
    if m.outside.any():
        raise _outside_error(spots, m, mapdir)
    matched = ~m.outside & (m.ks == m.ks)
    if (~matched).any():
        print(f"roller-twin correlate: note: {int((~matched).sum())} spot(s) on cells without a valid ks: "
              "not in the regression", file=sys.stderr)
    x, y = spots.value[matched], m.ks[matched]
    reg = regress(x, y, args.target)
    unit = f" ({spots.unit})" if spots.unit else ""
    files = {"correlation.md": correlation_md(reg, spots, mapdir, m, args.radius, matched, args.output),
             "correlation.json": correlation_json(reg, spots, m, args.radius, matched),
             "points.csv": points_csv(reg, spots, m, matched),
             "correlation.png": correlation_png(reg, x, y, f"spot value: {spots.value_col}{unit}")}
    write_outputs(args.output, files, overwrite=args.overwrite, inputs=[args.map_dir, args.spots])
    target = (f"; target {reg.target:g}{unit} -> ks {reg.target_ks / 1e6:.4g} MN/m (95 % prediction "
              f"interval {reg.target_ks_low / 1e6:.4g}..{reg.target_ks_high / 1e6:.4g})"
              if math.isfinite(reg.target) else "")
    print(f"correlated {reg.n} spots: ks = {reg.intercept / 1e6:.4g} MN/m + {reg.slope / 1e6:.4g} MN/m per "
          f"{spots.unit or 'unit'}, R² {reg.r2:.3f}, RMSE {reg.rmse / 1e6:.3g} MN/m, "
          f"{int(reg.outliers.sum())} outlier(s){target}; wrote {args.output}/ ({', '.join(files)})")
    return EXIT_DAMAGED if spots.problems else 0
