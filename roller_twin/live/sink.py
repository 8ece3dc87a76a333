"""The in-process loop served live: :class:`LiveSink`, a :mod:`roller_twin.closed_loop` ``on_message``
sink that logs every message to the Foxglove channel of its topic (no rclpy).

Same topics, types, definitions and bytes as the bag: the channel of a topic is made at its
first message with the message type and the full definition a rosbag2 MCAP of the run embeds
(:func:`roller_twin.bag.typestore.message_definition`, what :class:`~roller_twin.closed_loop.sinks.BagSink`
writes), and each message is encoded as the BagSink encodes it (streams records through
:func:`roller_twin.bag.convert.serialize`, /clock through rosbags, :class:`~roller_twin.closed_loop.sinks.Serialized`
unchanged), logged with the simulated time it was published at (the bag's log time). A
message is encoded only when a client has subscribed to its topic, so serving costs next to
nothing while nobody watches. /clock also goes to the clients as the server time
(Foxglove's clock then follows the twin's).
"""
from __future__ import annotations

from typing import Callable, Iterable

from ..bag.convert import serialize
from ..bag.typestore import message_definition
from ..closed_loop.sinks import ClockTick, Serialized
from .channels import clock_cdr, msgtype_of
from .server import LiveServer

__all__ = ["LiveSink", "encode"]


def encode(record) -> bytes:
    """CDR bytes of a loop record, as the BagSink records it."""
    if isinstance(record, ClockTick):
        return clock_cdr(record.stamp_ns)
    if isinstance(record, Serialized):
        return record.data
    return serialize(record)[1]


class LiveSink:
    """``on_message`` logging to ``server`` (``topics``: what to serve; default everything)."""

    def __init__(self, server: LiveServer, topics: Iterable[str] | None = None,
                 definition: Callable[[str], str] = message_definition):
        self.server = server
        self.topics = None if topics is None else set(topics)
        self.definition = definition
        self._channels: dict = {}
        self.logged = 0

    def __call__(self, topic: str, record, receive_ns: int) -> None:
        ch = self._channels.get(topic)
        if ch is None:
            if self.topics is not None and topic not in self.topics:
                return
            msgtype = msgtype_of(record)
            ch = self._channels[topic] = self.server.channel(topic, msgtype, self.definition(msgtype))
        if isinstance(record, ClockTick):
            self.server.broadcast_time(record.stamp_ns)
        if ch.has_sinks():
            ch.log(encode(record), log_time=int(receive_ns))
            self.logged += 1
