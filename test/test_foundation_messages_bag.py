"""Every roller_twin message is written to a rosbag2 MCAP bag with rosbags (types registered
from the msg_defs .msg text) and read back; the same file decodes with mcap + mcap-ros2-support."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from msg_samples import MSG_NAMES, fields_of, msg_text, sample_values


def typestore():
    ts = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name in MSG_NAMES:
        types.update(get_types_from_msg(msg_text(name), f"roller_twin_msgs/msg/{name}"))
    ts.register(types)
    return ts


def build(ts, name: str, vals: dict):
    kwargs = {}
    for typ, field, is_array in fields_of(name):
        v = vals[field]
        if typ == "std_msgs/Header":
            sec, nsec, frame = v
            kwargs[field] = ts.types["std_msgs/msg/Header"](
                stamp=ts.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec), frame_id=frame)
        elif is_array:
            kwargs[field] = np.asarray(v, dtype=bool if typ == "bool" else np.float64)
        else:
            kwargs[field] = v
    return ts.types[f"roller_twin_msgs/msg/{name}"](**kwargs)


def compare(name, msg, vals, header_of=lambda h: (h.stamp.sec, h.stamp.nanosec, h.frame_id)):
    for typ, field, is_array in fields_of(name):
        got, want = getattr(msg, field), vals[field]
        if typ == "std_msgs/Header":
            assert header_of(got) == want
        elif is_array:
            np.testing.assert_array_equal(np.asarray(got), np.asarray(want), err_msg=f"{name}.{field}")
        else:
            assert got == want, f"{name}.{field}"


def test_round_trip_mcap(tmp_path: Path):
    ts = typestore()
    bag = tmp_path / "bag"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        for i, name in enumerate(MSG_NAMES):
            msgtype = f"roller_twin_msgs/msg/{name}"
            conn = writer.add_connection(f"/test/{name}", msgtype, typestore=ts)
            data = ts.serialize_cdr(build(ts, name, sample_values(name, seed=i)), msgtype)
            writer.write(conn, 1_000_000_000 + i, data)
    assert (bag / "metadata.yaml").is_file()
    files = list(bag.glob("*.mcap"))
    assert len(files) == 1

    # rosbags reader
    seen = set()
    with Reader(bag) as reader:
        for conn, stamp, raw in reader.messages():
            name = conn.msgtype.rsplit("/", 1)[-1]
            compare(name, ts.deserialize_cdr(raw, conn.msgtype), sample_values(name, seed=MSG_NAMES.index(name)))
            seen.add(name)
    assert seen == set(MSG_NAMES)

    # independent reader: mcap + mcap-ros2-support, from the definitions embedded in the file
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    seen = set()
    with open(files[0], "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            assert schema.encoding == "ros2msg"
            assert channel.message_encoding == "cdr"
            name = schema.name.rsplit("/", 1)[-1]
            compare(name, decoded, sample_values(name, seed=MSG_NAMES.index(name)))
            seen.add(name)
    assert seen == set(MSG_NAMES)
