"""`roller-twin map INPUT... -o OUT`: intelligent-compaction maps from bags with GNSS fixes and
soil stiffness estimates (the twin's or a real roller's).

Writes OUT/cells.geojson, cells.csv, points_veta.csv, passes.png, ks.png, coverage.md (see
:mod:`roller_twin.site.export`; the map itself: :mod:`roller_twin.site.map`).
Exit status: 0 done; 1 nothing could be mapped, or a bad option value (one-line error);
3 some input was skipped (no fix topic, NO_FIX fixes, fix jumps, estimates outside the fix
time range, damaged parts): the rest was mapped and written, each problem reported on one line.
An input given twice (or a bag directory and its own .mcap) is read once and noted.
"""
from __future__ import annotations

import sys

from ..topics import TOPICS
from .options import number_list, target_ks

NAME = "map"
HELP = ("IC maps from bags with /roller/fix (sensor_msgs/NavSatFix) and /roller/soil_stiffness: "
        "pass count and ks per cell, GeoJSON, CSV, Veta points, PNG maps, coverage report")

from ..errors import EXIT_DAMAGED


def add_map_options(p, cell_default: float, target_default: str = "") -> None:
    """--cell, --target-ks, --max-cells (shared with `roller-twin site`)."""
    from ..site.map import MapConfig

    p.add_argument("--cell", type=float, default=cell_default,
                   help="grid cell size in m, at most the drum width (default %(default)s)")
    p.add_argument("--target-ks", type=target_ks, default=None, metavar="KS|correlation.json",
                   help="target soil stiffness in N/m, or the correlation.json of `roller-twin "
                        "correlate` (its target_ks): coverage per pass at or above it" + target_default)
    p.add_argument("--max-cells", type=float, default=MapConfig.max_cells, metavar="N",
                   help="refuse a map of more than N grid cells or cell passes (default %(default)g: "
                        "about 1.5 GB of memory)")


def add_arguments(p) -> None:
    from ..site.map import MapConfig   # its defaults are the options' defaults

    p.add_argument("inputs", nargs="+", metavar="INPUT", help="rosbag2 bag directories or .mcap files")
    p.add_argument("-o", "--output", metavar="OUT", required=True, help="output directory")
    add_map_options(p, MapConfig.cell)
    p.add_argument("--drum-width", type=float, default=MapConfig.drum_width,
                   help="drum footprint across the heading in m (default %(default)s, DD138)")
    p.add_argument("--target-band", type=number_list(2, name="LO,HI in per cent of --target-ks"),
                   default=None, metavar="LO,HI",
                   help="per cell under / on / over LO..HI per cent of --target-ks (e.g. 80,130): "
                        "column target_band, shares in coverage.md")
    p.add_argument("--target-passes", type=number_list((1, 2), name="MIN[,MAX] passes", integer=True),
                   default=None, metavar="MIN[,MAX]",
                   help="per cell under / on / over MIN..MAX passes: column passes_band, shares in coverage.md")
    p.add_argument("--origin", type=number_list(2, name="LAT,LON in degrees"), default=None,
                   metavar="LAT,LON", help="origin of the local east/north grid (default: the first usable fix)")
    p.add_argument("--fix-topic", default=TOPICS["fix"], help="NavSatFix topic (default %(default)s)")
    p.add_argument("--estimate-topic", default=TOPICS["estimate"],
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


def map_config(args, **kw):
    """The MapConfig of the options (validated: ValueError, one line)."""
    from ..site.map import MapConfig

    target = args.target_ks.value if args.target_ks is not None else kw.pop("target_ks", None)
    return MapConfig(cell=args.cell, target_ks=target, max_cells=args.max_cells, **kw)


def note_target(args, command: str) -> list:
    """Say where a correlated target came from; its file is an input of the command."""
    if args.target_ks is None or args.target_ks.source is None:
        return []
    print(f"roller-twin {command}: note: target ks {args.target_ks.value / 1e6:.4g} MN/m from "
          f"{args.target_ks.source}", file=sys.stderr)
    return [args.target_ks.source]


def run(args) -> int:
    from ..site.export import map_outputs, write_outputs
    from ..site.inputs import read_job
    from ..site.map import build_map

    start_ns, end_ns = _time_window(args)
    config = map_config(args, drum_width=args.drum_width, origin=args.origin,
                        target_band=args.target_band, target_passes=args.target_passes,
                        start_ns=start_ns, end_ns=end_ns)
    extra_inputs = note_target(args, NAME)
    job = read_job(args.inputs, args.fix_topic, args.estimate_topic)
    for line in job.notes:
        print(f"roller-twin map: note: {line}", file=sys.stderr)
    for line in job.problems:
        print(f"roller-twin map: warning: {line}", file=sys.stderr)
    if not job.used:
        raise ValueError("no input with GNSS fixes to map")
    m = build_map(job.fixes, job.estimates, config)
    for line in m.problems:
        print(f"roller-twin map: warning: {line}", file=sys.stderr)
    files = map_outputs(m, config.target_ks, inputs=[str(i) for i in args.inputs])
    write_outputs(args.output, files, overwrite=args.overwrite, inputs=[*args.inputs, *extra_inputs])
    valid = int(m.points.valid.sum())
    notes = "".join(f"; {n}" for n in m.notes)
    print(f"mapped {m.area:.1f} m² ({m.n_cells} cells of {args.cell:g} m, up to {m.max_passes} passes) "
          f"from {len(job.fixes)} fixes and {m.points.t.size} estimates ({valid} valid){notes}; wrote "
          f"{args.output}/ ({', '.join(files)})")
    return EXIT_DAMAGED if job.problems or m.problems else 0
