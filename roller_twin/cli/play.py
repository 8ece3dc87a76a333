"""`roller-twin play IN`: publish a bag's messages over ROS 2 with their original timing.

Same as the ``play`` executable (roller_twin.nodes.play); rclpy is imported only when run.
"""
from __future__ import annotations

import argparse

NAME = "play"
HELP = ("publish a bag's messages over ROS 2 with their original timing (rate factor, loop, "
        "start offset, /clock) so the estimator node processes it live")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("input", metavar="IN", help="rosbag2 bag directory or bare .mcap file")
    p.add_argument("-r", "--rate", type=float, default=1.0, help="playback rate factor (default 1)")
    p.add_argument("-l", "--loop", action="store_true", help="play again from the start, until stopped")
    p.add_argument("--start-offset", type=float, default=0.0, metavar="S",
                   help="start S seconds into the bag")
    p.add_argument("--clock", type=float, nargs="?", const=100.0, default=0.0, metavar="HZ",
                   help="publish the bag time on /clock at HZ (default 100 Hz when given)")
    p.add_argument("--topics", nargs="+", metavar="TOPIC", help="play only these topics")
    p.add_argument("--remap", nargs="+", default=[], metavar="FROM:=TO",
                   help="publish topic FROM as TO (e.g. /drum/vibration:=/roller/vibration)")
    p.add_argument("--wait-for-subscribers", type=float, default=0.0, metavar="S",
                   help="wait up to S seconds until every played topic has a subscriber")
    p.add_argument("--delay", type=float, default=0.0, metavar="S", help="sleep S seconds before playing")


def run(args) -> int:
    from ..nodes.play import play_from_args
    return play_from_args(args)
