"""`demo --live --pace 0`: a real Foxglove WebSocket client (websockets) on the live server of a
short demo run sees every recorded topic advertised with the bag's schema and receives the bag's
messages — the same CDR bytes (and, in-process, the same log times), decoding with rosbags to
the same values as the run's bag."""
from __future__ import annotations

import time

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from foxglove_client import SUBPROTOCOL, FoxgloveClient
from roller_twin.cli.demo import run_demo
from roller_twin.live import LiveOptions, LiveView, twin_types

SEPARATOR = "\n" + "=" * 80 + "\n"


def read_bag(bag_dir):
    """{topic: [(log_time, bytes)]}, {topic: (schema name, encoding, text)} of a bag's MCAP."""
    (mcap,) = sorted(bag_dir.glob("*.mcap"))
    msgs, schemas = {}, {}
    with open(mcap, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
            msgs.setdefault(channel.topic, []).append((message.log_time, message.data))
            schemas[channel.topic] = (schema.name, schema.encoding, schema.data.decode(), channel.message_encoding)
    return msgs, schemas


def store_from_schema(name: str, text: str):
    """A rosbags type store with ``name`` parsed from the advertised ros2msg text (and its
    ``MSG:`` blocks): decodes what the schema says, independent of roller_twin's type store."""
    store = get_typestore(Stores.EMPTY)
    chunks = text.split(SEPARATOR)
    types = dict(get_types_from_msg(chunks[0], name))
    for chunk in chunks[1:]:
        head, _, body = chunk.partition("\n")
        pkg, typ = head.removeprefix("MSG: ").strip().split("/")
        types.update(get_types_from_msg(body, f"{pkg}/msg/{typ}"))
    store.register(types)
    return store


def start_view():
    view = LiveView(LiveOptions(port=0, pace=0), "demo", advertise=twin_types())
    client = FoxgloveClient(view.server.url, auto_subscribe=True)
    assert client.subprotocol == SUBPROTOCOL
    client.pump(lambda: len(client.channels) == 5, 5)
    client.subscribe(None)
    deadline = time.monotonic() + 5
    while not all(ch.has_sinks() for ch in view.server.channels.values()) and time.monotonic() < deadline:
        client.pump(timeout=0.02)
    return view, client.start()


def check_schemas(client, bag_schemas):
    adv = {ch["topic"]: ch for ch in client.channels.values()}
    assert set(bag_schemas) <= set(adv)           # every recorded topic is served
    for topic, (name, encoding, text, msg_encoding) in bag_schemas.items():
        ch = adv[topic]
        assert (ch["schemaName"], ch["schemaEncoding"], ch["encoding"]) == (name, "ros2msg", "cdr")
        assert encoding == "ros2msg" and msg_encoding == "cdr"
        assert ch["schema"] == text, topic        # the bag's definition text, exactly
    return adv


def check_values(adv, live, bag):
    """Vibration, estimates and commands decoded with rosbags from the advertised schemas equal
    the bag's messages decoded the same way (matched by their bytes' position in the bag)."""
    for topic, fields in (("/roller/vibration", ("first_index", "drum_acceleration", "eccentric_angle")),
                          ("/roller/soil_stiffness", ("ks", "cs", "valid", "reason", "cmv")),
                          ("/roller/excitation_command", ("frequency", "eccentric_moment"))):
        name = adv[topic]["schemaName"]
        store = store_from_schema(name, adv[topic]["schema"])
        index = {data: k for k, (_, data) in enumerate(bag[topic])}
        assert live[topic]
        for _, payload in live[topic]:
            got = store.deserialize_cdr(payload, name)
            ref = store.deserialize_cdr(bag[topic][index[payload]][1], name)
            for f in fields:
                np.testing.assert_array_equal(getattr(got, f), getattr(ref, f))
            assert got.header.stamp.sec == ref.header.stamp.sec
            assert got.header.stamp.nanosec == ref.header.stamp.nanosec


def test_demo_loop_live_serves_exactly_the_bag(tmp_path):
    view, client = start_view()
    try:
        assert client.server_info["name"] == "demo"
        # read-only: no client publishing, parameters, services or graph; only the server's time
        assert client.server_info["capabilities"] == ["time"]
        run_demo(duration=2.0, bag=tmp_path / "bag", out=tmp_path / "out", quiet=True, engine="loop", live=view)
        client.stop()
    finally:
        view.close()
    bag, schemas = read_bag(tmp_path / "bag")
    assert set(bag) == {"/roller/vibration", "/twin/truth", "/roller/soil_stiffness",
                        "/roller/excitation_command", "/clock"}
    adv = check_schemas(client, schemas)
    # every message, in order, with the bag's bytes and log time (simulated time)
    for topic in bag:
        assert client.messages[topic] == bag[topic], topic
    assert len(bag["/roller/vibration"]) == 80         # 2 s at 2 kHz, 50 samples per message
    check_values(adv, client.messages, bag)
    # the server time follows /clock: 2 s of it (from clock_start, or 1 ns: ROS's "time started")
    clock = [t for t, _ in bag["/clock"]]
    assert client.times == clock and abs(client.times[-1] - client.times[0] - 2_000_000_000) <= 1


def test_demo_ros_live_serves_the_bag(tmp_path, ros_context):
    view, client = start_view()
    try:
        run_demo(duration=2.0, bag=tmp_path / "bag", out=tmp_path / "out", quiet=True, engine="ros",
                 live=view, context=ros_context)
        client.stop()
    finally:
        view.close()
    bag, schemas = read_bag(tmp_path / "bag")
    assert "/diagnostics" in bag                      # the ROS twin also records /diagnostics
    adv = check_schemas(client, schemas)
    for topic in ("/roller/vibration", "/twin/truth", "/roller/soil_stiffness", "/roller/excitation_command",
                  "/clock", "/diagnostics"):
        sent = {data for _, data in bag[topic]}
        got = [data for _, data in client.messages[topic]]
        assert got and all(d in sent for d in got), topic     # the publishers' bytes, unchanged
        # subscribed before the run: everything arrives (the bridge's subscriptions precede it)
        assert len(set(got)) >= 0.9 * len(sent), (topic, len(set(got)), len(sent))
    check_values(adv, client.messages, bag)


@pytest.mark.parametrize("pace", [4.0])
def test_pace_holds_the_loop_to_the_wall_clock_and_changes_nothing_else(tmp_path, pace):
    """--pace 4: 2 s simulated take at least 0.5 s; the bag is the bag of the unpaced run."""
    view = LiveView(LiveOptions(port=0, pace=pace), "demo")
    try:
        t0 = time.perf_counter()
        run_demo(duration=2.0, bag=tmp_path / "paced", out=tmp_path / "o1", quiet=True, engine="loop", live=view)
        paced_wall = time.perf_counter() - t0
    finally:
        view.close()
    run_demo(duration=2.0, bag=tmp_path / "plain", out=tmp_path / "o2", quiet=True, engine="loop")
    assert paced_wall >= 2.0 / pace
    assert read_bag(tmp_path / "paced") == read_bag(tmp_path / "plain")
