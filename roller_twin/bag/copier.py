"""``--copy-input``: the input bag's topics into an output bag, each with its definition and QoS."""
from __future__ import annotations

from .reader import BagReader, RawMessage
from .typestore import typestore
from .writer import BagWriter

__all__ = ["Copier"]


class Copier:
    """--copy-input: every input topic into the output bag, with its definition and QoS
    (except ``skip``: the replayed estimates replace recorded ones)."""

    def __init__(self, writer: BagWriter, reader: BagReader, skip: str, problems: list[str]):
        self.writer, self.reader, self.problems = writer, reader, problems
        self.skipped = {skip}
        for info in reader.topics.values():
            self.add(info)

    def add(self, info) -> bool:
        w = self.writer
        if info.name in w.topics:
            return True
        if info.name in self.skipped:
            return False
        known = info.msgtype in typestore().types
        if not known and not info.definition:
            self.skipped.add(info.name)
            self.problems.append(f"--copy-input: {info.name} [{info.msgtype}] not copied (no message "
                                 "definition in the input bag)")
            return False
        w.add_topic(info.name, info.msgtype, qos=info.qos or None,
                    definition=None if known else info.definition, rihs01=info.type_hash or None)
        return True

    def write(self, batch: list[RawMessage]) -> None:
        from .reader import TopicInfo
        for m in batch:
            if m.topic not in self.writer.topics:
                info = self.reader.topics.get(m.topic) or TopicInfo(m.topic, m.msgtype)
                if not self.add(info):
                    continue
            self.writer.write(m.topic, m.log_time, m.data)
