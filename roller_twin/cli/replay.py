"""`roller-twin replay IN -o OUT`: run the soil stiffness estimator over a bag, offline.

Exit status (README): 0 done; 1 the input cannot be replayed, an output cannot be written or
an option value or the parameter file is bad (one-line error, nothing written); 2 the command
line does not parse; 3 the input is damaged (truncated/corrupt parts, undecodable messages,
NaN/inf samples, first_index jumps or restarts, time going backwards, bad sample_rate):
everything readable was processed and written, each kind of problem is reported on one
warning line with its count.
"""
from __future__ import annotations

import argparse
import sys
import time

from ..topics import TOPICS
from .options import add_param_option, add_time_range_options, time_range_of

NAME = "replay"
HELP = ("run the soil stiffness estimator over a recorded or measured bag (rosbag2 dir or .mcap), "
        "as fast as possible; write the estimates as a bag and/or CSV")


def add_adapter_arguments(p: argparse.ArgumentParser) -> None:
    """Options of the sensor_msgs/Imu + JointState input (shared with `play`-free tools); type,
    default and choices of each from its AdapterConfig field. --imu-frame alone defaults to ''
    (no frame stream unless named), not to the record's '/frame/imu'."""
    from ..bag.adapters import ADAPTER_PARAMS

    g = p.add_argument_group("measured input: sensor_msgs/Imu + sensor_msgs/JointState instead of "
                             "RollerVibration (REP 145: gravity included)")
    g.add_argument("--imu-drum", metavar="TOPIC", help="drum accelerometer Imu topic (enables this input)")
    g.add_argument("--imu-frame", metavar="TOPIC", default="", help="frame accelerometer Imu topic")

    def option(name, help=None, **kw):   # type, default, choices: the parameter's declaration
        add_param_option(g, ADAPTER_PARAMS, name, help, **kw)
    option("joint_topic", "eccentric JointState topic (default %(default)s)", flag="--joint",
           metavar="TOPIC")
    option("joint_name", "eccentric joint name (default: first joint)")
    option("drum_axis", "vertical axis of the drum IMU")
    option("drum_sign", "+1 axis points up, -1 down")
    option("frame_axis")
    option("frame_sign")
    g.add_argument("--no-gravity", action="store_true",
                   help="the IMUs already removed gravity (not REP 145)")
    option("gravity", "m/s^2 subtracted (default %(default)s)")
    option("angle_sign")
    option("angle_offset", "rad: theta = sign*position + offset; eccentric lowest at theta = pi/2")
    option("eccentric_moment", "m0e0 in kg*m (default %(default)s)")
    option("sample_rate", "Hz (default: from the drum stamps)")


def adapter_config(args):
    """AdapterConfig from the options, or None without --imu-drum."""
    if not getattr(args, "imu_drum", None):
        return None
    from ..bag.adapters import AdapterConfig
    return AdapterConfig.from_params(dict(
        drum_topic=args.imu_drum, frame_topic=args.imu_frame, joint_topic=args.joint_topic,
        joint_name=args.joint_name, drum_axis=args.drum_axis, drum_sign=args.drum_sign,
        frame_axis=args.frame_axis, frame_sign=args.frame_sign, gravity_included=not args.no_gravity,
        gravity=args.gravity, angle_sign=args.angle_sign, angle_offset=args.angle_offset,
        eccentric_moment=args.eccentric_moment, sample_rate=args.sample_rate))


def add_replay_options(p, out: str = "OUT") -> None:
    """The options of one replay, shared by `replay` and `replay-many` (on a parser or an
    argument group; ``out`` names the output bag in the help)."""
    p.add_argument("--copy-input", action="store_true", help=f"copy the input topics into {out}")
    p.add_argument("--topic", default=TOPICS["vibration"],
                   help="RollerVibration input topic (default %(default)s)")
    p.add_argument("--output-topic", default=TOPICS["estimate"],
                   help=f"estimate topic in {out} (default %(default)s)")
    p.add_argument("--params", metavar="FILE",
                   help="ROS 2 parameter file with an 'estimator' section (e.g. config/estimator.yaml)")
    p.add_argument("--no-merge", action="store_true",
                   help="feed messages to the estimator one by one (same result, slower)")
    add_time_range_options(p)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("input", metavar="IN", help="rosbag2 bag directory or bare .mcap file")
    p.add_argument("-o", "--output", metavar="OUT", help="output rosbag2 MCAP bag directory")
    p.add_argument("--csv", metavar="FILE", help="also write the estimates as CSV")
    add_replay_options(p)
    p.add_argument("--params-from-bag", action="store_true",
                   help="the estimator parameters IN was made with (its roller_twin metadata record: "
                        "estimator_parameters, else the estimator section of its parameters); not with --params")
    p.add_argument("--overwrite", action="store_true", help="replace OUT if it exists")
    p.add_argument("--progress", action="store_true", help="show progress even when not on a terminal")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress, no summary")
    add_adapter_arguments(p)


def estimator_from_bag(path: str):
    """SoilStiffnessEstimator with the parameters a bag was made with (its ``roller_twin``
    metadata record, :meth:`~roller_twin.bag.metadata.BagMetadata.estimator`); the node's
    own settings (topics, QoS, diagnostics) among them are left out. ValueError in words when
    the bag carries none."""
    from ..bag.metadata import read_bag_metadata
    from ..estimation.config import ESTIMATOR_PARAMS
    from ..estimation.estimator import SoilStiffnessEstimator

    md = read_bag_metadata(path)
    values = md.estimator() if md is not None else None
    if values is None:
        what = "no roller_twin metadata record" if md is None else "no estimator parameters in its metadata"
        raise ValueError(f"{path}: --params-from-bag: the bag carries {what} (recorded before roller_twin "
                         "wrote them, or by another tool); give --params FILE")
    names = {p.name for p in ESTIMATOR_PARAMS}
    return SoilStiffnessEstimator.from_params({k: v for k, v in values.items()
                                               if k in names or k.startswith("machine.")})


class _TimedEstimator:
    """The estimator with the wall time spent in it counted (:attr:`seconds`), for the summary
    line: on a short bag the replay's fixed costs (opening the bag, the outputs) dominate its
    wall-clock figure, the estimator's own rate is the one that scales with the bag."""

    def __init__(self, estimator):
        self.estimator = estimator
        self.seconds = 0.0

    def process(self, block):
        t0 = time.perf_counter()
        try:
            return self.estimator.process(block)
        finally:
            self.seconds += time.perf_counter() - t0

    def flush(self):
        t0 = time.perf_counter()
        try:
            return self.estimator.flush()
        finally:
            self.seconds += time.perf_counter() - t0

    @property
    def stats(self) -> dict:
        return self.estimator.stats


def summary_line(result, estimator_seconds: float) -> str:
    """The replay's summary (messages, samples, estimates, wall time and real-time factor), and
    the estimator's own share and rate beside it."""
    rate = result.bag_seconds / estimator_seconds if estimator_seconds > 0 else float("inf")
    return (f"{result.summary()}; the estimator itself {estimator_seconds:.2f} s ({rate:.0f}x real time), "
            "the rest reading the bag and writing the outputs")


def run(args) -> int:
    from ..bag.replay import replay
    from ..estimation.param_file import make_estimator

    def warn(msg: str) -> None:
        print(f"roller-twin replay: warning: {msg}", file=sys.stderr)

    if args.copy_input and not args.output:
        raise ValueError("--copy-input needs -o OUT")
    if args.params_from_bag and args.params:
        raise ValueError("--params-from-bag and --params: give one of them")
    estimator = _TimedEstimator(estimator_from_bag(args.input) if args.params_from_bag
                                else make_estimator(args.params, warn))
    show = not args.quiet and (args.progress or sys.stderr.isatty())
    shown = [False]

    def progress(frac: float, seconds: float, estimates: int) -> None:
        shown[0] = True
        end = "\r" if sys.stderr.isatty() else "\n"
        print(f"replay: {100 * frac:5.1f}%  {seconds:9.1f} s of data  {estimates} estimates",
              end=end, file=sys.stderr, flush=True)

    result = replay(args.input, args.output, estimator=estimator, topic=args.topic,
                    output_topic=args.output_topic, copy_input=args.copy_input, csv_path=args.csv,
                    adapter=adapter_config(args), merge=not args.no_merge, overwrite=args.overwrite,
                    progress=progress if show else None, time_range=time_range_of(args))
    if shown[0] and sys.stderr.isatty():
        print(file=sys.stderr)
    for problem in result.problems:
        warn(problem)
    if not args.quiet:
        print(summary_line(result, estimator.seconds))
        if result.output:
            print(f"wrote {result.output}")
        if result.csv:
            print(f"wrote {result.csv}")
    if result.problems:
        print(f"roller-twin replay: error: input damaged ({len(result.problems)} problem(s)); everything "
              "readable was processed and written", file=sys.stderr)
    return result.exit_code
