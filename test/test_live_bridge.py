"""`roller-twin bridge` over a real simulator node: a real WebSocket client gets every topic the
simulator publishes, advertised with the installed interface packages' definitions (whose type
hash is the publisher's own, from rosidl), and the publisher's CDR bytes — the same messages
the simulator's own recording holds; the server listens on 127.0.0.1 only; Ctrl-C ends it with
exit status 0."""
from __future__ import annotations

import re
import signal
import subprocess
import sys
import time

import numpy as np

from conftest import REPO, ros_env
from foxglove_client import FoxgloveClient, listening_addresses
from roller_twin.nodes.common import make_executor
from roller_twin.nodes.simulator import SimulatorNode, recording
from test_live_demo import SEPARATOR, read_bag, store_from_schema

SHARE = __import__("pathlib").Path(sys.prefix) / "share"


def start_bridge(domain: int, *args):
    proc = subprocess.Popen([sys.executable, "-m", "roller_twin.cli.main", "bridge", "--port", "0", *args],
                            env=ros_env(domain), cwd=REPO, stderr=subprocess.PIPE, text=True)
    line = proc.stderr.readline()
    m = re.search(r"ws://127\.0\.0\.1:(\d+)", line)
    assert m, line + proc.stderr.read()
    return proc, int(m.group(1)), line


def stop(proc) -> tuple[int, str]:
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=15)
    return proc.returncode, err


def wait_for(cond, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > end:
            return False
        time.sleep(0.02)
    return True


def test_bridge_serves_a_live_simulator(ros_context, ros_domain_id, tmp_path):
    proc, port, line = start_bridge(ros_domain_id)
    try:
        assert f"ROS_DOMAIN_ID={ros_domain_id}" in line
        assert listening_addresses(port) == {"127.0.0.1"}      # loopback only, by default
        client = FoxgloveClient(f"ws://127.0.0.1:{port}", auto_subscribe=True).start()
        assert client.server_info["capabilities"] == []          # read-only, wall-clock stamps
        node = SimulatorNode(context=ros_context, defaults={"scenario": "dd138_sand_bed", "duration": 1.5,
                                                           "samples_per_message": 10, "clock": "real_time"})
        executor = make_executor("single", ros_context)
        executor.add_node(node)
        try:
            with recording(node, tmp_path / "bag"):
                # the bridge found the topics, the client subscribed, the bridge's subscription matched
                assert wait_for(lambda: client.by_topic("/roller/vibration") and client.by_topic("/twin/truth")
                                and node.count_subscribers("/roller/vibration") >= 2
                                and node.count_subscribers("/twin/truth") >= 2, 15)
                time.sleep(0.3)
                hashes = {t: str(node.get_publishers_info_by_topic(t)[0].topic_type_hash)
                          for t in ("/roller/vibration", "/twin/truth", "/diagnostics")}
                node.run(executor)
        finally:
            node.destroy_node()
        client.stop(quiet=1.0)
    finally:
        code, err = stop(proc)
    assert code == 0 and "Traceback" not in err, err
    assert re.search(r"bridge: stopped; \d+ messages on \d+ topics forwarded", err)

    bag, schemas = read_bag(tmp_path / "bag")
    assert {"/roller/vibration", "/twin/truth", "/diagnostics"} <= set(bag)
    for topic, publisher_hash in hashes.items():
        ch = client.by_topic(topic)
        name = schemas[topic][0]
        assert (ch["schemaName"], ch["schemaEncoding"], ch["encoding"]) == (name, "ros2msg", "cdr")
        text = ch["schema"]
        # the installed .msg files, rosbag2 style: the type's own text, then MSG: blocks
        pkg, _, typ = name.split("/")
        blocks = text.split(SEPARATOR)
        assert blocks[0] == (SHARE / pkg / "msg" / f"{typ}.msg").read_text()
        for block in blocks[1:]:
            head, _, body = block.partition("\n")
            dep_pkg, dep = head.removeprefix("MSG: ").split("/")
            assert body == (SHARE / dep_pkg / "msg" / f"{dep}.msg").read_text()
        # the same type as the publisher's (rosidl's hash) and as the bag's embedded schema
        assert store_from_schema(name, text).hash_rihs01(name) == publisher_hash
        assert store_from_schema(name, schemas[topic][2]).hash_rihs01(name) == publisher_hash
    for topic in ("/roller/vibration", "/twin/truth"):
        # the publisher's bytes, unchanged: every one the client got is in the recording
        sent = {data for _, data in bag[topic]}
        got = [data for _, data in client.messages[topic]]
        assert got and all(d in sent for d in got), topic
    vib = [store_from_schema("roller_twin_msgs/msg/RollerVibration", client.by_topic("/roller/vibration")["schema"])
           .deserialize_cdr(d, "roller_twin_msgs/msg/RollerVibration") for _, d in client.messages["/roller/vibration"]]
    first = np.array([v.first_index for v in vib])
    # subscribed before the simulator started: all 300 blocks of 10 samples, in order, no gap
    assert len(first) == len(bag["/roller/vibration"]) == 300 and np.all(np.diff(first) == 10)
    assert all(v.drum_acceleration.size == 10 for v in vib)
    # stamped with the time the bridge received them (wall clock): after the sensor time
    stamps = np.array([t for t, _ in client.messages["/roller/vibration"]])
    sample_t = np.array([v.header.stamp.sec * 10**9 + v.header.stamp.nanosec for v in vib])
    assert np.all(stamps >= sample_t) and np.all(np.diff(stamps) >= 0)


def test_bridge_serves_only_the_topics_given_and_new_ones_as_they_appear(ros_context, ros_domain_id):
    from rclpy.node import Node
    from std_msgs.msg import String

    proc, port, _ = start_bridge(ros_domain_id, "--topics", "/late", "chatter")
    try:
        client = FoxgloveClient(f"ws://127.0.0.1:{port}", auto_subscribe=True).start()
        node = Node("talker", context=ros_context)
        other = node.create_publisher(String, "/other", 10)
        time.sleep(1.0)
        assert not client.channels                               # nothing given is on the graph yet
        late = node.create_publisher(String, "/late", 10)        # appears later: picked up
        assert wait_for(lambda: client.by_topic("/late") and node.count_subscribers("/late") >= 1, 10)
        time.sleep(0.3)
        for k in range(5):
            late.publish(String(data=f"hello {k}"))
            other.publish(String(data="not served"))
        assert wait_for(lambda: len(client.messages["/late"]) == 5, 10)
        node.destroy_node()
        client.stop()
    finally:
        code, err = stop(proc)
    assert code == 0 and "Traceback" not in err
    assert {c["topic"] for c in client.channels.values()} == {"/late"}
    ch = client.by_topic("/late")
    assert ch["schemaName"] == "std_msgs/msg/String" and ch["schema"] == (SHARE / "std_msgs/msg/String.msg").read_text()
    store = store_from_schema("std_msgs/msg/String", ch["schema"])
    assert [store.deserialize_cdr(d, "std_msgs/msg/String").data for _, d in client.messages["/late"]] == \
        [f"hello {k}" for k in range(5)]
