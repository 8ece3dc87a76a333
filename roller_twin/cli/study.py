"""`roller-twin study SPEC.yaml -o OUT`: closed-loop runs over a parameter grid on Dask.

Each run is one Dask task running the in-process closed loop (roller_twin.loop); see
roller_twin.batch.study for the spec. Writes OUT/runs.parquet, OUT/runs.csv (one row per
run), OUT/summary.md and OUT/summary.png; with --keep-bags every run's bag in OUT/runs/<run>/.
Exit status: 0 every run ok; 1 the spec or the set-up is bad (nothing ran); 4 some runs failed
(their rows say why).
"""
from __future__ import annotations

import argparse
import sys

from ..errors import EXIT_RUNS_FAILED

NAME = "study"
HELP = "closed-loop runs over a parameter grid / Monte Carlo samples, in parallel on Dask (no ROS)"


def add_dask_arguments(p: argparse.ArgumentParser) -> None:
    """--workers / --scheduler (shared with replay-many)."""
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes of the embedded Dask LocalCluster (default: one per core)")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run on an existing Dask cluster instead (e.g. tcp://host:8786)")
    p.add_argument("--overwrite", action="store_true", help="replace OUT if it exists")
    p.add_argument("--progress", action="store_true", help="show progress even when not on a terminal")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress, no summary")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", metavar="SPEC.yaml", help="study spec (scenario, params, duration, grid, samples)")
    p.add_argument("-o", "--output", metavar="OUT", required=True, help="output directory")
    p.add_argument("--keep-bags", action="store_true", help="record every run's bag under OUT/runs/<run>/")
    add_dask_arguments(p)


def run(args) -> int:
    import os

    from ..batch.study import run_study

    os.environ.setdefault("MPLBACKEND", "Agg")
    show = False if args.quiet else (True if args.progress else None)
    result = run_study(args.spec, args.output, workers=args.workers, scheduler=args.scheduler,
                       keep_bags=args.keep_bags, overwrite=args.overwrite, show_progress=show)
    for row in result.rows:
        if row["status"] != "ok":
            print(f"roller-twin study: run {row['run']} failed: {row['reason']}", file=sys.stderr)
    if not args.quiet:
        ok = len(result.rows) - result.failed
        print(f"{len(result.rows)} runs ({ok} ok, {result.failed} failed) in {result.wall_s:.1f} s")
        for name in ("runs.parquet", "runs.csv", "summary.md", "summary.png"):
            print(f"wrote {result.out / name}")
        if args.keep_bags:
            print(f"wrote {result.out / 'runs'}/<run>/ (bags)")
    return EXIT_RUNS_FAILED if result.failed else 0
