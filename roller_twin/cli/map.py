"""`roller-twin map INPUT... -o OUT`: intelligent-compaction maps from bags with GNSS fixes and
soil stiffness estimates (the twin's or a real roller's).

Writes OUT/cells.geojson, cells.csv, points_veta.csv, passes.png, ks.png, coverage.md (see
:mod:`roller_twin.site.export`; the map itself: :mod:`roller_twin.site.map`).
Exit status: 0 done; 1 nothing could be mapped (one-line error); 3 some input was skipped
(no fix topic, NO_FIX fixes, fix jumps, estimates outside the fix time range, damaged parts):
the rest was mapped and written, each problem reported on one line.
"""
from __future__ import annotations

import argparse
import sys

NAME = "map"
HELP = ("IC maps from bags with /roller/fix (sensor_msgs/NavSatFix) and /roller/soil_stiffness: "
        "pass count and ks per cell, GeoJSON, CSV, Veta points, PNG maps, coverage report")

from ..errors import EXIT_DAMAGED


def _origin(text: str):
    try:
        lat, lon = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected LAT,LON in degrees") from None
    return lat, lon


def add_arguments(p: argparse.ArgumentParser) -> None:
    from ..site.map import MapConfig   # its defaults are the options' defaults

    p.add_argument("inputs", nargs="+", metavar="INPUT", help="rosbag2 bag directories or .mcap files")
    p.add_argument("-o", "--output", metavar="OUT", required=True, help="output directory")
    p.add_argument("--cell", type=float, default=MapConfig.cell, help="grid cell size in m (default %(default)s)")
    p.add_argument("--drum-width", type=float, default=MapConfig.drum_width,
                   help="drum footprint across the heading in m (default %(default)s, DD138)")
    p.add_argument("--target-ks", type=float, default=None, metavar="KS",
                   help="target soil stiffness in N/m: coverage per pass at or above it")
    p.add_argument("--origin", type=_origin, default=None, metavar="LAT,LON",
                   help="origin of the local east/north grid (default: the first usable fix)")
    p.add_argument("--fix-topic", default="/roller/fix", help="NavSatFix topic (default %(default)s)")
    p.add_argument("--estimate-topic", default="/roller/soil_stiffness",
                   help="SoilStiffness topic (default %(default)s)")
    p.add_argument("--overwrite", action="store_true", help="replace OUT if it exists")
    from .options import add_time_range_options
    add_time_range_options(p, what="fixes and estimates (seconds: from the start of the earliest input)")


def _time_window(args):
    """(start ns, end ns) of --start/--end: seconds from the earliest input bag's start."""
    from .options import time_range_of
    rng = time_range_of(args)
    if rng is None:
        return None, None
    from ..bag.reader import BagError, BagReader
    starts = []
    for path in args.inputs:
        try:
            starts.append(BagReader(path).start_ns)
        except BagError:
            pass     # reported by read_job
    known = [s for s in starts if s is not None]
    return rng.resolve(min(known) if known else None)


def run(args) -> int:
    from ..site.export import map_outputs, write_outputs
    from ..site.inputs import read_job
    from ..site.map import MapConfig, build_map

    start_ns, end_ns = _time_window(args)
    config = MapConfig(cell=args.cell, drum_width=args.drum_width, target_ks=args.target_ks,
                       origin=args.origin, start_ns=start_ns, end_ns=end_ns)
    job = read_job(args.inputs, args.fix_topic, args.estimate_topic)
    for line in job.problems:
        print(f"roller-twin map: warning: {line}", file=sys.stderr)
    if not job.used:
        raise ValueError("no input with GNSS fixes to map")
    m = build_map(job.fixes, job.estimates, config)
    for line in m.problems:
        print(f"roller-twin map: warning: {line}", file=sys.stderr)
    files = map_outputs(m, args.target_ks, inputs=[str(i) for i in args.inputs])
    write_outputs(args.output, files, overwrite=args.overwrite, inputs=args.inputs)
    valid = int(m.points.valid.sum())
    notes = "".join(f"; {n}" for n in m.notes)
    print(f"mapped {m.area:.1f} m² ({m.n_cells} cells of {args.cell:g} m, up to {m.max_passes} passes) "
          f"from {len(job.fixes)} fixes and {m.points.t.size} estimates ({valid} valid){notes}; wrote "
          f"{args.output}/ ({', '.join(files)})")
    return EXIT_DAMAGED if job.problems or m.problems else 0
