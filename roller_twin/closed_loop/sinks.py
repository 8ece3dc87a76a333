"""What the in-process loop emits besides the :mod:`roller_twin.streams` records
(:class:`ClockTick`, :class:`Serialized`), and the ``on_message`` sinks that take a run:
:class:`Collector` (in memory) and :class:`BagSink` (a rosbag2 MCAP bag as the twin records it).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

from ..streams import ExcitationCommand, StiffnessEstimate, TruthBlock, VibrationBlock
from ..topics import TOPICS
from .config import LoopConfig

__all__ = ["ClockTick", "Serialized", "Collector", "BagSink"]


@dataclass(frozen=True)
class ClockTick:
    """One rosgraph_msgs/Clock message: the simulated time ``stamp_ns``."""

    stamp_ns: int


@dataclass(frozen=True)
class Serialized:
    """A message already in CDR (for extra publishers of types the streams records lack)."""

    msgtype: str
    data: bytes
    stamp_ns: int = 0



@dataclass
class Collector:
    """``on_message`` that keeps the records by topic (in memory)."""

    vibration: list[VibrationBlock] = field(default_factory=list)
    truth: list[TruthBlock] = field(default_factory=list)
    estimates: list[StiffnessEstimate] = field(default_factory=list)
    commands: list[ExcitationCommand] = field(default_factory=list)
    other: list[tuple[str, Any, int]] = field(default_factory=list)
    keep: tuple[str, ...] = ("vibration", "truth", "estimate", "command")

    #: the kinds of record kept (``keep``) and the list each goes to
    _LISTS = {"vibration": "vibration", "truth": "truth", "estimate": "estimates", "command": "commands"}

    def __call__(self, topic: str, record, receive_ns: int) -> None:
        kind = next((k for k in self._LISTS if TOPICS[k] == topic), None)
        if kind is not None:
            if kind in self.keep:
                getattr(self, self._LISTS[kind]).append(record)
        elif topic != TOPICS["clock"]:
            self.other.append((topic, record, receive_ns))


class BagSink:
    """``on_message`` recording to a rosbag2 MCAP bag as the twin's recorder does: each message
    stamped with the simulated time at which it was published (the receive time of a recorder
    on simulated time). ``topics``: what to record (default: everything, extra publishers'
    topics included). Written through :mod:`roller_twin.output` into ``DIR.partial``, renamed to
    ``DIR`` by :meth:`close` (``with``: an exception discards it; :func:`run_loop` closes the
    sinks it was given); an existing bag is replaced only with ``overwrite``."""

    def __init__(self, path: str | Path, topics: Iterable[str] | None = None, overwrite: bool = False,
                 inputs: Iterable = (), label: str = ""):
        from ..bag.writer import BagWriter
        from ..output import BAG_FILES, PARTIAL_SUFFIX, OutputError, prepare_output
        self.path = Path(path)
        self.topics = None if topics is None else set(topics)
        partial = self.path.with_name(self.path.name + PARTIAL_SUFFIX)
        if partial.exists() and not overwrite:
            raise OutputError(f"{partial} exists: an unfinished recording into {self.path} (remove it, or "
                              "give overwrite)")
        if partial.exists():
            import shutil
            shutil.rmtree(partial)
        self._out = prepare_output(self.path, inputs=inputs, overwrite=overwrite, kind="dir",
                                   replace_only=BAG_FILES, label=label, tmp=partial)
        self.writer = BagWriter(partial, custom_data={"recorded_by": "roller_twin loop"},
                                file_name=f"{self.path.name}_0.mcap")
        self.writer.metadata.made_by = "roller_twin loop"
        self._finished = False

    def configure(self, config: LoopConfig) -> None:
        """Called by the loop when it starts: the run's parameters go into the bag's
        ``roller_twin`` metadata record (:class:`~roller_twin.bag.writer.BagWriter`)."""
        self.writer.metadata.parameters = config.parameters_yaml()

    def __call__(self, topic: str, record, receive_ns: int) -> None:
        if self.topics is not None and topic not in self.topics:
            return
        if self._finished:
            from ..output import OutputError
            raise OutputError(f"{self.path}: this BagSink is closed already (one BagSink per run)")
        from ..bag.convert import serialize
        from ..bag.typestore import CLOCK, typestore
        if isinstance(record, ClockTick):
            msgtype = CLOCK
            cls = typestore().types[CLOCK]
            time_cls = typestore().types["builtin_interfaces/msg/Time"]
            sec, nsec = divmod(record.stamp_ns, 1_000_000_000)
            data = bytes(typestore().serialize_cdr(cls(clock=time_cls(sec=sec, nanosec=nsec)), CLOCK))
        elif isinstance(record, Serialized):
            msgtype, data = record.msgtype, record.data
        else:
            msgtype, data = serialize(record)
        if topic not in self.writer.topics:
            self.writer.add_topic(topic, msgtype)
        self.writer.write(topic, receive_ns, data)

    def close(self) -> Path:
        """Finish the bag and move it into place; returns its path (again if already closed)."""
        if not self._finished:
            self._finished = True
            try:
                self.writer.close()
            except BaseException:
                self._out.discard()
                raise
            self._out.commit()   # a failed rename removes DIR.partial itself
        return self.path

    def discard(self) -> None:
        """Drop the unfinished bag (``DIR.partial``); nothing after :meth:`close`."""
        if not self._finished:
            self._finished = True
            self.writer.close()
            self._out.discard()

    def __enter__(self) -> "BagSink":
        return self

    def __exit__(self, exc_type, *exc) -> None:
        if exc_type is None:
            self.close()
        else:
            self.discard()

