"""`roller-twin record DIR [TOPIC ...]` and the ``recorder`` executable: record ROS 2 topics
into a rosbag2 MCAP bag (:mod:`roller_twin.nodes.recorder`; rclpy is imported only when run).

The bag is written into ``DIR.partial`` and renamed to ``DIR`` when it is closed (Ctrl-C,
SIGTERM, ``--duration``); a recording killed outright stays as ``DIR.partial``, rebuilt into
``DIR`` by ``roller-twin recover DIR``.
"""
from __future__ import annotations

import argparse
import sys

from ..topics import RECORD_DEFAULT

NAME = "record"
HELP = ("record the twin's topics (or any) into a rosbag2 MCAP bag; closed cleanly on Ctrl-C/SIGTERM, "
        "an unfinished bag (DIR.partial) is rebuilt with `roller-twin recover DIR`")

DEFAULT_TOPICS = RECORD_DEFAULT


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("output", metavar="DIR", help="bag directory to create")
    p.add_argument("topics", nargs="*", help=f"topics (default: {' '.join(DEFAULT_TOPICS)})")
    p.add_argument("-a", "--all", action="store_true", help="record every topic")
    p.add_argument("--overwrite", action="store_true", help="replace DIR if it is a bag")
    p.add_argument("--flush-period", type=float, default=1.0, help="s, longest time data waits in memory")
    p.add_argument("--compression", choices=("zstd", "lz4", "none"), default="zstd")
    p.add_argument("--duration", type=float, default=0.0, help="s of wall time, then stop (0 = until Ctrl-C)")


def config_from_args(args):
    """RecordConfig of parsed arguments (ValueError naming a bad option)."""
    from ..nodes.recorder import RecordConfig
    topics = None if args.all else tuple(args.topics or DEFAULT_TOPICS)
    return RecordConfig(output=args.output, topics=topics, overwrite=args.overwrite,
                        flush_period=args.flush_period, compression=args.compression, duration=args.duration)


def build_parser(prog: str = "recorder") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description="record roller_twin topics into a rosbag2 MCAP bag "
                                "(closed cleanly on Ctrl-C/SIGTERM; an unfinished bag is rebuilt with "
                                "`roller-twin recover DIR`)")
    add_arguments(p)
    return p


def run(args) -> int:
    config = config_from_args(args)          # bad options: one line before any ROS start-up
    from ..nodes.common import run_in_own_context
    from ..nodes.recorder import record
    return run_in_own_context(lambda a, context: record(config, context), args)


def node_main(argv=None) -> int:
    """The ``recorder`` executable (``--ros-args`` accepted)."""
    from ..nodes.common import run_main
    from ..nodes.recorder import record
    return run_main("recorder", argv, build_parser(), lambda args, context: record(config_from_args(args), context))


if __name__ == "__main__":
    sys.exit(node_main())
