"""`roller-twin replay-many INPUT... -o OUT`: many bags through the estimator, in parallel on Dask.

Each bag is one Dask task running `replay`'s code. OUT/<bag name>/ holds what `replay -o`
writes for it, OUT/estimates.parquet every estimate (a `bag` column, the SoilStiffness fields),
OUT/bags.parquet one row per bag. Exit status: 0 every bag ok; 1 bad option values, no bag
could be replayed, the output could not be written or the Dask scheduler was lost (nothing
written); 3 some bag damaged or unreadable (reported on one line each and in its row; the others
were processed), as `replay`; 130 interrupted (nothing written).
"""
from __future__ import annotations

import argparse
import sys

from ..errors import EXIT_DAMAGED

NAME = "replay-many"
HELP = "replay many bags (directories, .mcap files, globs) through the estimator in parallel on Dask"


def add_arguments(p: argparse.ArgumentParser) -> None:
    from .replay import add_adapter_arguments, add_replay_options
    from .study import add_dask_arguments

    p.add_argument("inputs", metavar="INPUT", nargs="+", help="rosbag2 bag directories, .mcap files or globs")
    p.add_argument("-o", "--output", metavar="OUT", required=True, help="output directory")
    add_dask_arguments(p)
    g = p.add_argument_group("replay options (as roller-twin replay, for every bag)")
    add_replay_options(g, out="each output bag")
    add_adapter_arguments(p)


def run(args) -> int:
    from ..batch.replay_many import ReplayOptions, replay_many
    from .options import time_range_of
    from .replay import adapter_config
    from .study import dask_options

    dask = dask_options(args, NAME)
    options = ReplayOptions(topic=args.topic, output_topic=args.output_topic, params=args.params,
                            copy_input=args.copy_input, merge=not args.no_merge, adapter=adapter_config(args),
                            time_range=time_range_of(args))
    show = False if args.quiet else (True if args.progress else None)
    result = replay_many(args.inputs, args.output, options, overwrite=args.overwrite, show_progress=show, **dask)
    for row in result.bad:
        print(f"roller-twin replay-many: {row['bag']} ({row['input']}): {row['status']}: {row['problems']}",
              file=sys.stderr)
    if not args.quiet:
        rows = result.rows
        print(f"{len(rows)} bags ({len(rows) - len(result.bad)} ok), {sum(r['messages'] for r in rows)} messages, "
              f"{sum(r['estimates'] for r in rows)} estimates ({sum(r['valid'] for r in rows)} valid) "
              f"in {result.wall_s:.1f} s")
        print(f"wrote {result.out}/<bag>/, {result.out / 'estimates.parquet'}, {result.out / 'bags.parquet'}")
    return EXIT_DAMAGED if result.bad else 0
