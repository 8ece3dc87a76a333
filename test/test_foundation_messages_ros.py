"""Every roller_twin message round-trips through a real rclpy publisher and subscription."""
from __future__ import annotations

import importlib
import time

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy

from msg_samples import MSG_NAMES, fields_of, sample_values

msgs = importlib.import_module("roller_twin_msgs.msg")


def build(name: str, vals: dict):
    msg = getattr(msgs, name)()
    for typ, field, is_array in fields_of(name):
        v = vals[field]
        if typ == "std_msgs/Header":
            msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = v
        elif is_array and typ == "bool":
            setattr(msg, field, [bool(b) for b in v])
        elif is_array:
            setattr(msg, field, np.asarray(v, dtype=np.float64))
        else:
            setattr(msg, field, v)
    return msg


def compare(name: str, msg, vals: dict):
    for typ, field, is_array in fields_of(name):
        got, want = getattr(msg, field), vals[field]
        if typ == "std_msgs/Header":
            assert (got.stamp.sec, got.stamp.nanosec, got.frame_id) == want
        elif is_array:
            np.testing.assert_array_equal(np.asarray(got), np.asarray(want), err_msg=f"{name}.{field}")
        else:
            assert got == want, f"{name}.{field}: {got!r} != {want!r}"


def test_message_set_is_the_contract():
    assert MSG_NAMES == ["ExcitationCommand", "RollerVibration", "SoilStiffness", "TwinTruth"]
    rv = [f for _, f, _ in fields_of("RollerVibration")]
    assert rv == ["header", "first_index", "sample_rate", "eccentric_moment", "drum_acceleration",
                  "frame_acceleration", "eccentric_angle", "excitation_frequency", "contact_force"]
    assert [f for _, f, _ in fields_of("ExcitationCommand")] == ["header", "frequency", "eccentric_moment"]
    ss = {f for _, f, _ in fields_of("SoilStiffness")}
    assert {"header", "ks", "cs", "frequency", "valid", "cmv", "rmv", "ccv", "phase_lag",
            "drum_amplitude", "contact_loss_fraction", "e_modulus", "quality"} <= ss


def test_stream_records_mirror_messages():
    from roller_twin import streams
    est = set(streams.StiffnessEstimate.field_names())
    assert est == {f for _, f, _ in fields_of("SoilStiffness")} - {"header"}
    for rec, name in [(streams.VibrationBlock, "RollerVibration"), (streams.TruthBlock, "TwinTruth"),
                      (streams.ExcitationCommand, "ExcitationCommand")]:
        have = set(rec.__dataclass_fields__) - {"stamp_ns", "frame_id"}
        assert have == {f for _, f, _ in fields_of(name)} - {"header"}, name
    bits = {k[len("STATUS_"):]: getattr(msgs.SoilStiffness, k) for k in dir(msgs.SoilStiffness)
            if k.startswith("STATUS_") and k != "STATUS_OK"}
    assert bits == streams.STATUS


@pytest.mark.parametrize("name", MSG_NAMES)
def test_round_trip_rclpy(name, ros_context):
    node = rclpy.create_node(f"rt_{name.lower()}", context=ros_context)
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    received = []
    cls = getattr(msgs, name)
    node.create_subscription(cls, f"/test/{name}", received.append, qos)
    pub = node.create_publisher(cls, f"/test/{name}", qos)
    vals = sample_values(name)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    try:
        pub.publish(build(name, vals))
        deadline = time.monotonic() + 10.0
        while not received and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert received, f"{name} not received within 10 s"
        compare(name, received[0], vals)
    finally:
        executor.shutdown()
        node.destroy_node()
