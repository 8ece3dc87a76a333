"""`roller-twin recover BAG`: rebuild a bag left unfinished (killed recorder, cut file)."""
from __future__ import annotations

import sys

NAME = "recover"
HELP = ("rebuild a bag left unfinished (recorder killed, file cut short or damaged): read every "
        "readable chunk and write a complete MCAP and metadata.yaml")


def add_arguments(p) -> None:
    p.add_argument("bag", metavar="BAG", help="bag directory (or a bare .mcap: becomes the directory BAG/)")
    p.add_argument("--delete-original", action="store_true",
                   help="remove the unfinished file instead of keeping it as *.mcap.unfinished")


def run(args) -> int:
    from ..bag.recover import recover_bag

    report = recover_bag(args.bag, keep_original=not args.delete_original)
    for problem in report.problems:
        print(f"roller-twin recover: warning: {problem}", file=sys.stderr)
    print(report.summary())
    if report.original:
        print(f"original kept as {report.original}")
    return 0
