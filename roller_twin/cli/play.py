"""`roller-twin play IN` and the ``play`` executable: publish a bag's messages over ROS 2 with
their original timing (:mod:`roller_twin.nodes.play`; rclpy is imported only when run).

Exit status (README): 0 played; 1 the bag cannot be played (one line: not a bag, no such topic,
``--start-offset`` beyond its end); 2 bad option; 3 played, but the bag was damaged or had
stamps out of order (one warning line per kind).
"""
from __future__ import annotations

import argparse
import sys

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


def parse_remaps(items) -> dict[str, str]:
    """['FROM:=TO', ...] -> {FROM: TO} (ValueError naming a malformed item)."""
    out = {}
    for item in items or []:
        src, sep, dst = item.partition(":=")
        if not sep or not src or not dst:
            from ..errors import UsageError
            raise UsageError(f"--remap {item!r}: expected FROM:=TO")
        out[src] = dst
    return out


def config_from_args(args):
    """PlayConfig of parsed arguments (ValueError naming a bad option)."""
    from ..nodes.play import PlayConfig
    return PlayConfig(input=args.input, rate=args.rate, loop=args.loop, start_offset=args.start_offset,
                      clock_hz=args.clock, topics=tuple(args.topics) if args.topics else None,
                      remap=parse_remaps(args.remap), wait_for_subscribers=args.wait_for_subscribers,
                      delay=args.delay)


def build_parser(prog: str = "play") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description="publish a bag's messages with their original timing")
    add_arguments(p)
    return p


def run(args) -> int:
    config = config_from_args(args)
    from ..nodes.common import run_in_own_context
    from ..nodes.play import play
    return run_in_own_context(lambda a, context: play(config, context), args)


def node_main(argv=None) -> int:
    """The ``play`` executable (``--ros-args`` accepted)."""
    from ..nodes.common import run_main
    from ..nodes.play import play
    return run_main("play", argv, build_parser(), lambda args, context: play(config_from_args(args), context))


if __name__ == "__main__":
    sys.exit(node_main())
