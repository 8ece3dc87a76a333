"""rosbag2 bag writer: a directory with ``metadata.yaml`` and one MCAP file (no rclpy).

What it writes is what ``ros2 bag record -s mcap`` of ROS 2 Jazzy writes, so ``ros2 bag
info/play`` accept it:

- ``<dir>/<dir>_0.mcap``: MCAP profile ``ros2``; one schema per type with encoding
  ``ros2msg`` and the *full* definition (the type's .msg text and every dependency as
  ``====\\nMSG: pkg/Type`` blocks); channels with ``cdr`` encoding and metadata
  ``offered_qos_profiles`` / ``topic_type_hash``; zstd-compressed chunks of at most
  ``chunk_size`` bytes (1 MiB, rosbag2's default) with message indexes, a summary
  (schemas, channels, statistics, chunk indexes) and a ``rosbag2`` metadata record; and the
  project's own metadata record ``roller_twin`` (:mod:`.metadata`: package version, the
  parameters in effect, for replay outputs the estimator parameters and the input), written
  when the bag is closed and, after :meth:`BagWriter.write_metadata`, early as well (so that an
  unfinished recording keeps it: the last record counts).
- ``<dir>/metadata.yaml``: rosbag2 version 9 (Jazzy), storage ``mcap``, per-topic counts and
  RIHS01 type hashes. (``compression_mode`` is empty: chunk compression is internal to MCAP,
  as with rosbag2's ``zstd_fast`` storage preset.)

Crash safety: the open chunk is closed and flushed to the OS (mcap's public
``Writer.flush``) whenever it reaches ``chunk_size`` or ``flush_period`` seconds (wall clock)
have passed since the last flush, so after a SIGKILL
everything up to the last flushed chunk is readable (:mod:`roller_twin.bag.reader` reads a
file without summary; :mod:`roller_twin.bag.recover` rebuilds the summary and metadata.yaml).
Message bytes are CDR (rclpy ``raw=True`` bytes or :mod:`roller_twin.bag.convert` output),
written unchanged. Timestamps are integer nanoseconds.
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from mcap.writer import CompressionType, Writer as McapWriter

from .. import __version__
from .metadata import RECORD_NAME, BagMetadata
from .typestore import message_definition, type_hash, typestore

__all__ = ["BagWriter", "Qos", "RELIABLE", "SENSOR_DATA", "LATCHED", "qos_yaml",
           "TopicStats", "WriterError", "qos_profiles", "metadata_info"]

ROSBAG2_VERSION = 9
LIBRARY = f"roller_twin {__version__} (mcap-python)"
_INFINITE = {"sec": 9223372036, "nsec": 854775807}  # RMW_DURATION_INFINITE as rosbag2 writes it
_MESSAGE_OVERHEAD = 31  # bytes of an MCAP Message record besides the data (header + fields)


class WriterError(OSError):
    """The bag cannot be created or written (exists already, closed, unknown topic)."""


@dataclass(frozen=True)
class Qos:
    """Offered QoS of a recorded publisher (rosbag2 v9 YAML names)."""

    reliability: str = "reliable"       # reliable | best_effort
    durability: str = "volatile"        # volatile | transient_local
    history: str = "keep_last"
    depth: int = 10

    def as_dict(self) -> dict[str, Any]:
        return {"history": self.history, "depth": self.depth, "reliability": self.reliability,
                "durability": self.durability, "deadline": dict(_INFINITE), "lifespan": dict(_INFINITE),
                "liveliness": "automatic", "liveliness_lease_duration": dict(_INFINITE),
                "avoid_ros_namespace_conventions": False}


RELIABLE = Qos()
SENSOR_DATA = Qos(reliability="best_effort", depth=5)
LATCHED = Qos(durability="transient_local", depth=1)


def qos_profiles(qos) -> list[dict]:
    """QoS profiles as rosbag2 v9 dicts, from a Qos, a list of Qos/dicts, or stored YAML text."""
    if qos is None or qos == "" or qos == []:
        return [RELIABLE.as_dict()]
    if isinstance(qos, str):
        try:
            qos = yaml.safe_load(qos)
        except yaml.YAMLError:
            return [RELIABLE.as_dict()]
        if not isinstance(qos, list) or not all(isinstance(q, dict) for q in qos):
            return [RELIABLE.as_dict()]
    if isinstance(qos, (Qos, dict)):
        qos = [qos]
    return [q.as_dict() if isinstance(q, Qos) else dict(q) for q in qos]


def qos_yaml(profiles) -> str:
    """The YAML text rosbag2 stores in the MCAP channel metadata ``offered_qos_profiles``."""
    return yaml.safe_dump(qos_profiles(profiles), sort_keys=False).strip()


@dataclass
class TopicStats:
    """One recorded topic: name, type, definition, hash, QoS, message count."""

    name: str
    msgtype: str
    channel_id: int
    type_hash: str = ""
    qos: list[dict] = field(default_factory=lambda: [RELIABLE.as_dict()])
    count: int = 0


def metadata_info(files: list[dict], topics: list[TopicStats], start_ns: int, end_ns: int,
                  custom_data: dict[str, str] | None = None) -> dict:
    """The ``rosbag2_bagfile_information`` mapping of a rosbag2 v9 ``metadata.yaml`` for one or
    more storage files."""
    count = sum(t.count for t in topics)
    duration = max(0, end_ns - start_ns) if count else 0
    start = start_ns if count else 0
    info = {
        "version": ROSBAG2_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": {"name": t.name, "type": t.msgtype, "serialization_format": "cdr",
                                "offered_qos_profiles": t.qos,
                                "type_description_hash": t.type_hash},
             "message_count": t.count}
            for t in topics],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f["path"] for f in files],
        "files": files,
        "custom_data": dict(custom_data) if custom_data else None,
        "ros_distro": "jazzy",
    }
    return info


class BagWriter:
    """Write a rosbag2 MCAP bag directory. Use as a context manager (closes cleanly).

    ``compression``: "zstd" (default), "lz4" or "none" (per chunk). ``chunk_size`` in bytes
    (uncompressed). ``flush_period`` in s: the longest time data waits in memory.
    ``file_name``: the MCAP file's name inside the directory (default ``<dir>_0.mcap``).
    ``metadata``: the ``roller_twin`` record (:class:`~.metadata.BagMetadata`; may be filled in
    through :attr:`metadata` until the bag is closed).
    """

    def __init__(self, path: str | Path, *, compression: str = "zstd", chunk_size: int = 1 << 20,
                 flush_period: float = 1.0, overwrite: bool = False,
                 custom_data: dict[str, str] | None = None, file_name: str | None = None,
                 metadata: BagMetadata | None = None):
        self.path = Path(path)
        comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
        if compression not in comp:
            raise ValueError(f"compression {compression!r}: must be one of zstd, lz4, none")
        if chunk_size < 1024:
            raise ValueError(f"chunk_size {chunk_size}: must be >= 1024 bytes")
        if self.path.exists():
            if not overwrite:
                raise WriterError(f"{self.path} exists already (choose another output or remove it)")
            _remove_bag(self.path)
        try:
            self.path.mkdir(parents=True)
        except OSError as exc:
            raise WriterError(f"cannot create bag directory {self.path}: {exc.strerror}") from None
        self.file_name = file_name or f"{self.path.name}_0.mcap"
        self._stream = open(self.path / self.file_name, "wb")
        # chunks end at our flushes (size or age); mcap's own limit is only a backstop
        self._mcap = McapWriter(self._stream, chunk_size=2 * chunk_size, compression=comp[compression])
        self._mcap.start(profile="ros2", library=LIBRARY)
        self.chunk_size = chunk_size
        self.flush_period = flush_period
        self.custom_data = dict(custom_data or {})
        self.metadata = metadata if metadata is not None else BagMetadata()
        self.topics: dict[str, TopicStats] = {}
        self._schemas: dict[str, int] = {}
        self._pending = 0
        self._last_flush = time.monotonic()
        self.start_ns = 2**63 - 1
        self.end_ns = 0
        self._closed = False

    # ------------------------------------------------------------------ setup
    def add_topic(self, topic: str, msgtype: str, *, qos: Qos | list | str | None = None,
                  definition: str | None = None, rihs01: str | None = None) -> TopicStats:
        """Declare a topic. Known types (roller_twin_msgs, ROS 2 Jazzy) need only the name;
        foreign types (copied from another bag) pass their ``definition`` (ros2msg text)."""
        self._check_open()
        if topic in self.topics:
            if self.topics[topic].msgtype != msgtype:
                raise WriterError(f"topic {topic} already declared with type {self.topics[topic].msgtype}")
            return self.topics[topic]
        if msgtype not in self._schemas:
            if definition is None:
                if msgtype not in typestore().types:
                    raise WriterError(f"unknown message type {msgtype} for {topic} (no definition given)")
                definition = message_definition(msgtype)
            self._schemas[msgtype] = self._mcap.register_schema(msgtype, "ros2msg", definition.encode())
        if rihs01 is None:
            rihs01 = type_hash(msgtype) if msgtype in typestore().types else ""
        profiles = qos_profiles(qos)
        cid = self._mcap.register_channel(topic, "cdr", self._schemas[msgtype],
                                          {"offered_qos_profiles": qos_yaml(profiles),
                                           "topic_type_hash": rihs01})
        stats = TopicStats(topic, msgtype, cid, rihs01, profiles)
        self.topics[topic] = stats
        return stats

    # ------------------------------------------------------------------ data
    def write(self, topic: str, stamp_ns: int, data: bytes, publish_ns: int | None = None) -> None:
        """Append one serialized (CDR) message, received at ``stamp_ns`` (ns)."""
        stats = self._stats(topic)
        self._add(stats, stamp_ns, data, publish_ns)
        if self._pending and time.monotonic() - self._last_flush >= self.flush_period:
            self.flush()

    def write_many(self, topic: str, stamps_ns, datas) -> None:
        """Append many serialized messages of one topic (``stamps_ns[i]`` receive time of
        ``datas[i]``, ns): the same file as calling :meth:`write` for each."""
        stats = self._stats(topic)
        if len(stamps_ns) != len(datas):
            raise ValueError(f"{topic}: {len(stamps_ns)} stamps for {len(datas)} messages")
        for stamp_ns, data in zip(stamps_ns, datas):
            self._add(stats, stamp_ns, data, None)
        if self._pending and time.monotonic() - self._last_flush >= self.flush_period:
            self.flush()

    def _stats(self, topic: str) -> TopicStats:
        self._check_open()
        stats = self.topics.get(topic)
        if stats is None:
            raise WriterError(f"topic {topic} was not declared (add_topic first)")
        return stats

    def _add(self, stats: TopicStats, stamp_ns, data: bytes, publish_ns) -> None:
        """One message into the open chunk; the chunk is closed once it holds chunk_size bytes."""
        stamp_ns = int(stamp_ns)
        if stamp_ns < 0:
            raise ValueError(f"{stats.name}: negative receive time {stamp_ns} ns cannot be stored")
        self._mcap.add_message(stats.channel_id, stamp_ns, data,
                               stamp_ns if publish_ns is None else int(publish_ns), stats.count)
        stats.count += 1
        if stamp_ns < self.start_ns:
            self.start_ns = stamp_ns
        if stamp_ns > self.end_ns:
            self.end_ns = stamp_ns
        self._pending += len(data) + _MESSAGE_OVERHEAD
        if self._pending >= self.chunk_size:
            self.flush()

    def write_record(self, topic: str, record, stamp_ns: int | None = None) -> None:
        """Serialize a streams record (VibrationBlock, StiffnessEstimate, ...) and append it;
        the receive time defaults to the record's stamp."""
        from .convert import serialize

        msgtype, data = serialize(record)
        if topic not in self.topics:
            self.add_topic(topic, msgtype)
        self.write(topic, record.stamp_ns if stamp_ns is None else stamp_ns, data)

    def flush(self) -> None:
        """Close the open chunk and hand everything to the OS (survives a SIGKILL)."""
        self._check_open()
        if self._pending:
            self._mcap.flush()
        else:
            self._stream.flush()
        self._pending = 0
        self._last_flush = time.monotonic()

    def maybe_flush(self) -> None:
        """Flush if data has waited ``flush_period`` (call from a timer when input may stop)."""
        if not self._closed and self._pending and time.monotonic() - self._last_flush >= self.flush_period:
            self.flush()

    def write_metadata(self) -> None:
        """Write the ``roller_twin`` record now (a recording killed before it closes keeps it;
        :meth:`close` writes it again, as it is then)."""
        self._check_open()
        self._mcap.add_metadata(RECORD_NAME, self.metadata.record())

    # ------------------------------------------------------------------ closing
    def _metadata_info(self) -> dict:
        files = [{"path": self.file_name,
                  "starting_time": {"nanoseconds_since_epoch": self.start_ns if self.message_count else 0},
                  "duration": {"nanoseconds": max(0, self.end_ns - self.start_ns) if self.message_count else 0},
                  "message_count": self.message_count}]
        return metadata_info(files, list(self.topics.values()), self.start_ns, self.end_ns, self.custom_data)

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics.values())

    def close(self) -> None:
        """Finish the MCAP (summary, indexes, rosbag2 metadata record) and write metadata.yaml."""
        if self._closed:
            return
        info = self._metadata_info()
        text = yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False)
        self._mcap.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(info, sort_keys=False)})
        self._mcap.add_metadata(RECORD_NAME, self.metadata.record())
        self._mcap.finish()
        self._stream.flush()
        os.fsync(self._stream.fileno())
        self._stream.close()
        tmp = self.path / "metadata.yaml.tmp"
        tmp.write_text(text)
        tmp.replace(self.path / "metadata.yaml")
        self._closed = True

    def _check_open(self) -> None:
        if self._closed:
            raise WriterError(f"bag {self.path} is closed")

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _remove_bag(path: Path) -> None:
    """Remove an existing bag directory (only bag files: metadata.yaml and *.mcap)."""
    if not path.is_dir():
        raise WriterError(f"{path} exists and is not a bag directory")
    allowed = {".mcap", ".yaml", ".tmp", ".db3", ".zstd", ".unfinished"}
    others = [p.name for p in path.iterdir() if p.suffix not in allowed]
    if others:
        raise WriterError(f"{path} holds files that are not part of a bag ({', '.join(others[:3])}); "
                          "not overwriting")
    for p in path.iterdir():
        p.unlink()
    path.rmdir()
