"""Decode the records of chosen topics of a bag: the one loop behind the tools that read a
bag's records back (run report, site job inputs, truth of a site run).

Each message is decoded with the bag's own recorded definition of its type
(:func:`roller_twin.bag.convert.deserialize`: older message versions read too) or with a
decoder given per topic (e.g. :func:`roller_twin.bag.convert.decode_fix`, the fast path);
a message that does not decode is counted per topic and skipped.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Mapping, Sequence

from .convert import CdrError, deserialize
from .reader import BagReader, RawMessage

__all__ = ["TopicRecords", "read_topics"]


@dataclass
class TopicRecords:
    """Records by topic in recorded order, and the count of undecodable messages by topic."""

    records: dict[str, list] = field(default_factory=dict)
    undecodable: dict[str, int] = field(default_factory=dict)

    @property
    def bad(self) -> int:
        """Undecodable messages on all topics."""
        return sum(self.undecodable.values())


def read_topics(reader: BagReader, topics: Sequence[str],
                decoders: Mapping[str, Callable[[RawMessage], object]] | None = None) -> TopicRecords:
    """Decode every message of ``topics`` in ``reader`` (an open :class:`BagReader`)."""
    decoders = decoders or {}
    out = TopicRecords({t: [] for t in topics}, {t: 0 for t in topics})
    for msg in reader.messages(list(topics)):
        decode = decoders.get(msg.topic)
        try:
            if decode is not None:
                record = decode(msg)
            else:
                record = deserialize(msg.msgtype, msg.data, reader.topics[msg.topic].definition)
        except (CdrError, TypeError, ValueError):
            out.undecodable[msg.topic] += 1
            continue
        out.records[msg.topic].append(record)
    return out
