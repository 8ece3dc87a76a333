"""Issue 13 item 1: a bag recorded on simulated time carries simulated-time stamps only, and
`play` publishes every message in log-time order (or says what it did not wait for)."""
from __future__ import annotations

from pathlib import Path

import pytest

from roller_twin.bag.reader import BagReader
from roller_twin.bag.writer import BagWriter
from roller_twin.nodes.recorder import clock_stamp
from roller_twin.nodes.twin import main as twin_main

REPO = Path(__file__).resolve().parents[1]
WALL_2020 = 1_577_836_800 * 10**9


def clock_cdr(ns: int) -> bytes:
    sec, nsec = divmod(ns, 10**9)
    return b"\x00\x01\x00\x00" + sec.to_bytes(4, "little", signed=True) + nsec.to_bytes(4, "little")


def test_clock_stamp_decodes_clock_messages():
    from rosgraph_msgs.msg import Clock
    from rclpy.serialization import serialize_message
    from builtin_interfaces.msg import Time
    data = serialize_message(Clock(clock=Time(sec=12, nanosec=345)))
    assert clock_stamp(data) == 12 * 10**9 + 345 and clock_stamp(clock_cdr(7 * 10**9 + 1)) == 7 * 10**9 + 1


@pytest.fixture(scope="module")
def twin_bag(tmp_path_factory):
    import os

    from conftest import next_domain_id
    out = tmp_path_factory.mktemp("sim") / "r"
    old = os.environ.get("ROS_DOMAIN_ID")
    os.environ["ROS_DOMAIN_ID"] = str(next_domain_id())
    try:
        rc = twin_main(["twin", "--record", str(out), "--ros-args", "--params-file",
                        str(REPO / "config" / "twin.yaml"), "-p", "duration:=2.0"])
    finally:
        if old is None:
            os.environ.pop("ROS_DOMAIN_ID", None)
        else:
            os.environ["ROS_DOMAIN_ID"] = old
    assert rc == 0
    return out


def test_twin_record_has_sim_time_stamps_only(twin_bag):
    with BagReader(twin_bag) as r:
        msgs = list(r.messages())
        assert r.end_ns - r.start_ns <= 3 * 10**9           # ~2 s, not ~57 years
    assert {m.topic for m in msgs} >= {"/clock", "/roller/vibration", "/roller/soil_stiffness"}
    assert all(0 <= m.log_time <= 3 * 10**9 for m in msgs)   # simulated time, never the wall clock
    clocks = [m for m in msgs if m.topic == "/clock"]
    assert all(a.log_time <= b.log_time for a, b in zip(msgs, msgs[1:]))   # in receive order


def play_all(ros_context, bag, **kw):
    from rclpy.node import Node

    from roller_twin.nodes.play import BagPlayer
    node = Node("player", context=ros_context)
    try:
        player = BagPlayer(node, bag, **kw)
        n = player.play()
        return n, player.problems
    finally:
        node.destroy_node()


def test_play_publishes_every_message_of_a_sim_time_bag(twin_bag, ros_context):
    with BagReader(twin_bag) as r:
        total = r.message_count
    n, problems = play_all(ros_context, twin_bag, rate=50.0)
    assert n == total and problems == []


def test_legacy_wall_stamped_clock_is_played_and_reported(tmp_path, ros_context):
    """The defect's bags: the first /clock stamped with the wall clock, the rest in sim time.
    Before: 'published 1 messages'. Now every message, the stray one reported."""
    bag = tmp_path / "legacy"
    with BagWriter(bag) as w:
        w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        w.write("/clock", WALL_2020, clock_cdr(0))
        for k in range(1, 40):
            w.write("/clock", k * 10_000_000, clock_cdr(k * 10_000_000))
    n, problems = play_all(ros_context, bag, rate=20.0)
    assert n == 40
    assert len(problems) == 1 and "1 message(s) stamped more than" in problems[0]


def test_play_start_offset_beyond_the_end_is_an_error(twin_bag, capsys):
    from roller_twin.cli.main import main
    assert main(["play", str(twin_bag), "--start-offset", "100"]) == 1
    err = capsys.readouterr().err
    assert "beyond the end" in err and len(err.splitlines()) == 1
