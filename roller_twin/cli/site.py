"""`roller-twin site SCENARIO -o OUT`: the whole compaction job of a site scenario — every lane
and pass closed loop in simulated time, recorded (OUT/bag), mapped (the files of `roller-twin
map` in OUT/), and the passes needed until the target ks on 90 % of the lift, per pass, next to
the truth (printed and in OUT/job.md). See roller_twin.site.job.

Exit status: 0 done; 1 bad scenario or options (one line); 3 the job ran but its bag had
problems (reported, one line each).
"""
from __future__ import annotations

import os

from ..errors import EXIT_DAMAGED
from ..model.machine import ECCENTRIC_MOMENT_HIGH, ECCENTRIC_MOMENT_LOW

NAME = "site"
HELP = ("the compaction job of a site scenario: all lanes and passes closed loop, recorded, mapped; "
        "passes needed until a target ks on 90 per cent of the lift, estimated and true")


def add_arguments(p) -> None:
    from ..site.map import MapConfig   # its defaults are the options' defaults
    from .map import add_map_options

    p.add_argument("scenario", metavar="SCENARIO", help="site scenario: name in config/scenarios "
                   "(e.g. site_lift) or a file")
    p.add_argument("-o", "--output", metavar="OUT", required=True, help="output directory")
    p.add_argument("--strategy", default=None, choices=("fixed", "resonance_tracking", "decoupling_guard"),
                   help="controller strategy (default: from the parameter file, config/demo.yaml)")
    p.add_argument("--frequency", type=float, default=None, help="Hz, initial = nominal frequency")
    p.add_argument("--eccentric-moment", type=float, default=None,
                   help="kg*m, eccentric moment (default: the scenario's; DD138 "
                   f"{ECCENTRIC_MOMENT_LOW:g} low, {ECCENTRIC_MOMENT_HIGH:g} high)")
    p.add_argument("--params-file", default=None, help="twin parameter file (default: config/demo.yaml)")
    add_map_options(p, MapConfig.cell, " (default: the scenario's site.target_ks)")
    p.add_argument("--engine", choices=("auto", "loop", "ros"), default="auto",
                   help="closed loop in-process without ROS (loop) or through the in-process ROS twin "
                        "(ros); auto: the loop where available (default)")
    p.add_argument("--overwrite", action="store_true", help="replace OUT if it exists")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    from ..live.server import add_live_arguments
    add_live_arguments(p)   # --live: also the IC map as it grows (/site/ic_map) and the drum (/roller/fix)


def _live_view(args):
    """The started live server of ``--live`` (None without): the twin's topics, the IC map."""
    from ..live import LiveView, SiteMap, options_from_args, twin_types
    options = options_from_args(args)
    if options is None:
        return None
    return LiveView(options, "site", advertise=twin_types(fix=True), site_map=SiteMap(args.cell, args.target_ks))


def run(args) -> int:
    os.environ.setdefault("MPLBACKEND", "Agg")
    from ..site.job import run_site_job

    from .map import note_target

    sources = note_target(args, NAME)
    live = _live_view(args)
    try:
        r = run_site_job(args.scenario, args.output, strategy=args.strategy,
                         target_ks=args.target_ks.value if args.target_ks is not None else None,
                         params_file=args.params_file, frequency=args.frequency,
                         eccentric_moment=args.eccentric_moment, cell=args.cell, overwrite=args.overwrite,
                         quiet=args.quiet, engine=args.engine, max_cells=args.max_cells,
                         inputs=sources, live=live)
    finally:
        if live is not None:
            live.close()
    print(r.table())
    print(f"\n{r.areas()}")
    print(f"\n{r.verdict()}")
    print(f"closed loop: {r.simulated_s:.0f} s simulated in {r.run_wall_s:.1f} s; whole job {r.total_wall_s:.1f} s; "
          f"wrote {args.output}/ (bag/, job.md, cells.geojson, cells.csv, points_veta.csv, passes.png, ks.png, "
          "coverage.md)")
    for line in r.problems:
        print(f"roller-twin site: warning: {line}")
    return EXIT_DAMAGED if r.problems else 0
