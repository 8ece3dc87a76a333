"""A bag's vibration input, chunk by chunk: RollerVibration messages decoded with numpy (runs of
consecutive messages merged into large blocks: the estimator is block-split independent, and
only blocks it would judge identically are merged, :func:`~.convert.merge_vibrations`), or
sensor_msgs/Imu + JointState through :class:`~.imu_feed.ImuFeed`; undecodable messages are
skipped and counted (the estimator then sees the lost samples and flags GAP).

:func:`vibration_blocks` yields ``(raw batch, blocks)``; before anything is read the bag's topic
list is checked (no such topic, another message type, another definition: one-line
``ValueError``).
"""
from __future__ import annotations

from typing import Iterator

from ..streams import VibrationBlock
from ..topics import TOPICS
from .adapters import AdapterConfig
from .convert import CdrError, decode_vibration, decode_vibrations
from .imu_feed import ImuFeed
from .reader import BagReader, RawMessage
from .typestore import IMU, JOINT_STATE, VIBRATION, type_hash

__all__ = ["vibration_blocks", "check_topics", "VibrationDecoder"]


def check_topics(reader: BagReader, topic: str, adapter: AdapterConfig | None) -> None:
    """Fail early (one line) when the bag's topic list shows the input is not there."""
    if not reader.topics:
        return  # unfinished bare MCAP: topics appear while reading
    listing = ", ".join(f"{t.name} [{t.msgtype}]" for t in reader.topics.values())
    if adapter is None:
        info = reader.topics.get(topic)
        if info is None:
            raise ValueError(f"{reader.path}: no topic {topic} (topics: {listing}); choose one with --topic")
        if info.msgtype != VIBRATION:
            hint = (" — for Imu/JointState input use --imu-drum/--imu-frame/--joint"
                    if info.msgtype in (IMU, JOINT_STATE) else "")
            raise ValueError(f"{reader.path}: {topic} has message type {info.msgtype}; replay reads "
                             f"{VIBRATION}{hint}")
        _check_hash(reader, info)
        return
    wanted = {adapter.drum_topic: IMU, adapter.frame_topic: IMU, adapter.joint_topic: JOINT_STATE}
    for t, msgtype in wanted.items():
        if not t:
            continue
        info = reader.topics.get(t)
        if info is None:
            raise ValueError(f"{reader.path}: no topic {t} (topics: {listing})")
        if info.msgtype != msgtype:
            raise ValueError(f"{reader.path}: {t} has message type {info.msgtype}, expected {msgtype}")
        _check_hash(reader, info)


def _check_hash(reader: BagReader, info) -> None:
    """A recorded type hash (Iron and later) that differs from ours: another definition."""
    mine = type_hash(info.msgtype)
    if info.type_hash and info.type_hash.startswith("RIHS01_") and info.type_hash != mine:
        raise ValueError(f"{reader.path}: {info.name} [{info.msgtype}] was recorded with a different "
                         f"message definition (type hash {info.type_hash[:19]}..., this version "
                         f"{mine[:19]}...)")


class VibrationDecoder:
    """RollerVibration batches -> blocks, skipping (and counting) undecodable messages."""

    def __init__(self, topic: str, merge: bool, problems: list[str]):
        self.topic, self.merge, self.problems = topic, merge, problems
        self.bad = 0
        self.first_bad: str | None = None
        self.wrong_type: str | None = None

    def __call__(self, batch: list[RawMessage]) -> list[VibrationBlock]:
        types = {m.msgtype for m in batch}
        if types != {VIBRATION}:
            other = next(t for t in (m.msgtype for m in batch) if t != VIBRATION)
            self.wrong_type = other
            raise ValueError(f"{self.topic} has message type {other}; replay reads {VIBRATION}")
        datas = [m.data for m in batch]
        try:
            return decode_vibrations(datas, merge=self.merge)
        except (CdrError, ValueError):
            pass
        good = []
        for m in batch:
            try:
                good.append(decode_vibration(m.data))
            except CdrError as exc:
                self.bad += 1
                if self.first_bad is None:
                    self.first_bad = f"at t={m.log_time * 1e-9:.6f} s: {exc}"
        if not self.merge:
            return good
        from .convert import merge_vibrations
        return merge_vibrations(good)

    def report(self) -> None:
        if self.bad:
            self.problems.append(f"{self.bad} message(s) on {self.topic} did not decode and were skipped "
                                 f"(first {self.first_bad})")


def vibration_blocks(reader: BagReader, topic: str = TOPICS["vibration"], adapter: AdapterConfig | None = None,
                     merge: bool = True, problems: list[str] | None = None, all_topics: bool = False,
                     notes: list[str] | None = None
                     ) -> Iterator[tuple[list[RawMessage], list[VibrationBlock]]]:
    """Yield (raw batch, VibrationBlocks decoded from its input messages), chunk by chunk.

    The raw batch holds the input topics only, or every topic with ``all_topics`` (to copy them).
    Damage goes to ``problems`` (default: the reader's), what was trimmed on purpose (the
    Imu/JointState streams' ends outside their common span) to ``notes``.
    """
    problems = reader.problems if problems is None else problems
    check_topics(reader, topic, adapter)
    feed = VibrationDecoder(topic, merge, problems) if adapter is None else ImuFeed(adapter, problems)
    inputs = [topic] if adapter is None else adapter.topics
    for batch in reader.batches(None if all_topics else inputs):
        mine = [m for m in batch if m.topic in inputs] if all_topics else batch
        yield batch, (feed(mine) if mine else [])
    if adapter is not None:
        yield [], feed.finish()
        if notes is not None:
            notes.extend(feed.notes())
    feed.report()
