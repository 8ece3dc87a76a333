"""`roller-twin info BAG...`: what a bag holds — storage, duration, start and end (UTC and
seconds), topics with type, count and rate — and the configuration recorded in it (the
``roller_twin`` metadata record, in words; ``--parameters``: the parameter files in full).

Every message is read once, so damage is found as ``replay`` finds it. Exit status (as
``replay``): 0 every bag read; 1 a bag cannot be read at all (one line, the others are still
shown); 3 a bag is damaged (truncated or corrupt parts, missing files: one warning line per
problem, what is readable is shown).
"""
from __future__ import annotations

import argparse
import sys

from ..errors import EXIT_DAMAGED, EXIT_ERROR
from .options import add_time_range_options, time_range_of

NAME = "info"
HELP = ("what a bag holds (storage, duration, start/end, topics with type, count and rate) and the "
        "configuration it was made with (its roller_twin metadata record)")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bags", nargs="+", metavar="BAG", help="rosbag2 bag directories or .mcap files")
    p.add_argument("--parameters", action="store_true",
                   help="print the recorded parameter files (and input) in full")
    add_time_range_options(p, what="messages")


def run(args) -> int:
    from ..bag.info import describe, summarize

    rng = time_range_of(args)
    status = 0
    for k, bag in enumerate(args.bags):
        if k:
            print()
        try:
            summary = summarize(bag, rng)
        except (OSError, ValueError) as exc:
            print(f"roller-twin info: error: {' '.join(str(exc).split())}", file=sys.stderr)
            status = EXIT_ERROR
            continue
        print(describe(summary, parameters=args.parameters))
        for problem in summary.problems:
            print(f"roller-twin info: warning: {bag}: {problem}", file=sys.stderr)
        if summary.problems and status == 0:
            status = EXIT_DAMAGED
    return status
