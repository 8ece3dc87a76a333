"""`roller-twin record DIR [TOPIC ...]`: record ROS 2 topics into a rosbag2 MCAP bag.

Same as the ``recorder`` executable (roller_twin.nodes.recorder); rclpy is imported only when run.
"""
from __future__ import annotations

import argparse

NAME = "record"
HELP = ("record the twin's topics (or any) into a rosbag2 MCAP bag; closed cleanly on Ctrl-C/SIGTERM, "
        "an unfinished bag is rebuilt with `roller-twin recover DIR`")

DEFAULT_TOPICS = ("/roller/vibration", "/twin/truth", "/roller/excitation_command",
                  "/roller/soil_stiffness", "/diagnostics", "/clock")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("output", metavar="DIR", help="bag directory to create")
    p.add_argument("topics", nargs="*", help=f"topics (default: {' '.join(DEFAULT_TOPICS)})")
    p.add_argument("-a", "--all", action="store_true", help="record every topic")
    p.add_argument("--overwrite", action="store_true", help="replace DIR if it is a bag")
    p.add_argument("--flush-period", type=float, default=1.0, help="s, longest time data waits in memory")
    p.add_argument("--compression", choices=("zstd", "lz4", "none"), default="zstd")
    p.add_argument("--duration", type=float, default=0.0, help="s of wall time, then stop (0 = until Ctrl-C)")


def run(args) -> int:
    from ..nodes.recorder import record_from_args
    return record_from_args(args)
