"""Foxglove channels of the live view: ROS 2 messages as ``ros2msg`` schema + ``cdr`` payloads,
and the IC map as a ``foxglove.GeoJSON`` channel (foxglove-sdk; no rclpy here).

A ROS 2 channel carries exactly what a rosbag2 MCAP file carries for the topic: the schema
name is the message type (``roller_twin_msgs/msg/RollerVibration``), the schema encoding
``ros2msg`` with the full definition text (the type's .msg text and its dependencies as
``MSG: pkg/Type`` blocks), the message encoding ``cdr``, and every payload the serialized
message unchanged. So Foxglove decodes the live stream as it decodes the bag, and the shipped
layout's panels work on both.

:func:`msgtype_of` names the message type of a :mod:`roller_twin.closed_loop` record without
encoding it (a sink encodes only what a client has subscribed to).
"""
from __future__ import annotations

__all__ = ["ros2_channel", "geojson_channel", "log_geojson", "msgtype_of", "clock_cdr", "twin_types"]


def twin_types(*, truth: bool = True, command: bool = True, fix: bool = False) -> dict[str, str]:
    """Topic -> message type of what the twin publishes and records (default namespace): the
    vibration, truth, estimate and command streams, /clock, and a site's /roller/fix."""
    from ..topics import MSGTYPES, TOPICS

    keys = ("vibration", "truth", "estimate", "command", "clock", "fix")
    keep = {"truth": truth, "command": command, "fix": fix}
    return {TOPICS[k]: MSGTYPES[k] for k in keys if keep.get(k, True)}


def ros2_channel(context, topic: str, msgtype: str, definition: str):
    """A ``cdr`` channel on ``topic`` with the ``ros2msg`` schema ``msgtype`` / ``definition``."""
    from foxglove import Channel, Schema

    schema = Schema(name=msgtype, encoding="ros2msg", data=definition.encode())
    return Channel(topic, schema=schema, message_encoding="cdr", context=context)


def geojson_channel(context, topic: str):
    """A ``foxglove.GeoJSON`` channel (the SDK's well-known schema) on ``topic``."""
    from foxglove.channels import GeoJsonChannel

    return GeoJsonChannel(topic, context=context)


def log_geojson(channel, text: str, log_time: int) -> None:
    """One GeoJSON document (RFC 7946 text) on a :func:`geojson_channel`."""
    from foxglove.messages import GeoJson

    channel.log(GeoJson(geojson=text), log_time=int(log_time))


def msgtype_of(record) -> str:
    """The ROS 2 message type a loop record is published as (TypeError for anything else)."""
    from ..bag.convert import RECORD_TYPES
    from ..bag.typestore import CLOCK, FIX
    from ..closed_loop.sinks import ClockTick, Serialized
    from ..streams import GnssFix

    if isinstance(record, ClockTick):
        return CLOCK
    if isinstance(record, Serialized):
        return record.msgtype
    if isinstance(record, GnssFix):
        return FIX
    msgtype = RECORD_TYPES.get(type(record))
    if msgtype is None:
        raise TypeError(f"no message type for {type(record).__name__}")
    return msgtype


def clock_cdr(stamp_ns: int) -> bytes:
    """CDR of a rosgraph_msgs/Clock at ``stamp_ns`` (rosbags' serializer, as the bags hold it)."""
    from ..bag.typestore import CLOCK, typestore

    store = typestore()
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    msg = store.types[CLOCK](clock=store.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec))
    return bytes(store.serialize_cdr(msg, CLOCK))
