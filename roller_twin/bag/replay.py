"""Offline replay: stream a bag's vibration through the soil stiffness estimator (no rclpy).

The replay driver; each of its concerns is a module of its own:

- the input, chunk by chunk (rosbag2 directory or bare .mcap, :mod:`.reader`): RollerVibration
  decoded and merged into large blocks, or Imu/JointState adapted (:mod:`.vibration_input`,
  :mod:`.imu_feed`), so a bag with one message per sample replays as fast as one with blocks;
- the damage of the stream itself (NaN/inf samples, first_index jumps or steps back, time
  going backwards, bad sample_rate: :class:`~.stream_check.StreamCheck`);
- the outputs, written as the estimates come (memory stays flat however long the bag): the
  output bag (direct CDR encoding, :meth:`~.writer.BagWriter.write_many`), the input's topics
  copied into it with ``copy_input`` (:class:`~.copier.Copier`), the CSV
  (:class:`~.estimate_csv.EstimateCsv`, the one CSV writer of estimates), all with the same
  bytes as the straightforward path (rosbags serializer, ``csv.writer``).

Outputs go through :mod:`roller_twin.output`: checked before the input is read (never the
input, inside it or containing it; never replacing without ``overwrite``), written under
temporary names and renamed into place only when the replay finished; an exception or Ctrl-C
leaves the targets as they were.

Bad input: undecodable messages are skipped (the estimator then sees the lost samples and
flags GAP); damage found by the reader and damage of the stream are collected in
:attr:`ReplayResult.problems`, one line per kind with counts; what cannot be replayed at all
(no such topic, wrong message type, not a bag) raises ``ValueError``/``OSError`` with a
one-line message.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from ..errors import EXIT_DAMAGED   # README: damaged input, everything readable processed and written
from ..output import BAG_FILES, check_outputs, prepare_output
from ..params import record_values
from ..streams import StiffnessEstimate
from ..topics import TOPICS
from .adapters import AdapterConfig
from .convert import serialize
from .copier import Copier
from .estimate_csv import CSV_COLUMNS, EstimateCsv, estimate_row
from .metadata import BagMetadata, estimator_values, input_yaml, parameters_yaml, read_bag_metadata
from .reader import BagReader
from .stream_check import Span, StreamCheck
from .timerange import TimeRange, cut_block
from .typestore import STIFFNESS
from .vibration_input import check_topics, vibration_blocks
from .writer import BagWriter

__all__ = ["replay", "ReplayResult", "estimate_bag", "replay_metadata", "protected_inputs", "EXIT_DAMAGED",
           "DEFAULT_TOPIC", "DEFAULT_OUTPUT_TOPIC",
           # the replay's parts, where they were (their modules: the module docstring)
           "vibration_blocks", "StreamCheck", "CSV_COLUMNS", "estimate_row", "EstimateCsv"]

DEFAULT_TOPIC, DEFAULT_OUTPUT_TOPIC = TOPICS["vibration"], TOPICS["estimate"]


@dataclass
class ReplayResult:
    """What a replay did. Times in s; ``realtime_factor`` = bag seconds per wall second."""

    input: Path
    output: Path | None = None
    csv: Path | None = None
    messages: int = 0
    samples: int = 0
    estimates: int = 0
    valid: int = 0
    bag_seconds: float = 0.0
    wall_seconds: float = 0.0
    problems: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)     # what was left out on purpose (not damage)
    stats: dict = field(default_factory=dict)

    @property
    def exit_code(self) -> int:
        """0, or EXIT_DAMAGED (3) when the input was damaged but processed (README)."""
        return EXIT_DAMAGED if self.problems else 0

    @property
    def realtime_factor(self) -> float:
        return self.bag_seconds / self.wall_seconds if self.wall_seconds > 0 else math.inf

    def summary(self) -> str:
        """One line: counts, speed, and what was trimmed (``notes``)."""
        notes = "".join(f"; {n}" for n in self.notes)
        return (f"{self.messages} messages, {self.samples} samples ({self.bag_seconds:.1f} s of data) -> "
                f"{self.estimates} estimates ({self.valid} valid) in {self.wall_seconds:.2f} s "
                f"({self.realtime_factor:.0f}x real time){notes}")


def _default_estimator():
    from ..estimation.estimator import SoilStiffnessEstimator
    return SoilStiffnessEstimator()


def estimate_bag(path, estimator=None, topic: str = DEFAULT_TOPIC, adapter: AdapterConfig | None = None,
                 merge: bool = True) -> list[StiffnessEstimate]:
    """All estimates for a bag (in memory; for notebooks and tests). See :func:`replay`."""
    est = estimator or _default_estimator()
    out: list[StiffnessEstimate] = []
    with BagReader(path) as reader:
        for _, blocks in vibration_blocks(reader, topic, adapter, merge):
            for b in blocks:
                out.extend(est.process(b))
    out.extend(est.flush())
    return out


def protected_inputs(path) -> list[Path]:
    """What an output of a replay of ``path`` must not touch: the input, and for a bare .mcap
    inside a rosbag2 directory that directory too (its metadata.yaml belongs to it)."""
    p = Path(path)
    out = [p]
    if p.is_file() and (p.parent / "metadata.yaml").exists():
        out.append(p.parent)
    return out


class _ReplayOutputs:
    """The outputs of one replay (bag with ``--copy-input``, CSV), written under temporary
    names: :meth:`emit` writes estimates as they come, :meth:`commit` puts everything in
    place, :meth:`discard` leaves the targets as they were."""

    def __init__(self, input_path, output_path, csv_path, output_topic: str, overwrite: bool):
        self.protected = protected_inputs(input_path)
        # checked before anything is read: not an input, not existing (unless overwrite)
        check_outputs([(output_path, "dir", "-o", BAG_FILES), (csv_path, "file", "--csv", None)],
                      self.protected, overwrite)
        self.input_path, self.output_path, self.csv_path = Path(input_path), output_path, csv_path
        self.output_topic, self.overwrite = output_topic, overwrite
        self.pending = []
        self.writer = self.copier = self.csv_file = self.csv_out = None

    def open(self, reader: BagReader, copy_input: bool, problems: list[str],
             metadata: BagMetadata | None = None) -> None:
        """Prepare the targets (temporary names) and open the writers."""
        if self.output_path is not None:
            bag = prepare_output(self.output_path, inputs=self.protected, overwrite=self.overwrite,
                                 kind="dir", label="-o", replace_only=BAG_FILES)
            self.pending.append(bag)
            self.writer = BagWriter(bag.tmp, file_name=f"{bag.target.name}_0.mcap",
                                    custom_data={"replayed_from": str(self.input_path.name)}, metadata=metadata)
            self.writer.add_topic(self.output_topic, STIFFNESS)
            if copy_input:
                self.copier = Copier(self.writer, reader, self.output_topic, problems)
        if self.csv_path is not None:
            csv_out = prepare_output(self.csv_path, inputs=self.protected, overwrite=self.overwrite,
                                     label="--csv")
            self.pending.append(csv_out)
            self.csv_file = open(csv_out.tmp, "w", newline="")
            self.csv_out = EstimateCsv(self.csv_file)

    def emit(self, estimates: list[StiffnessEstimate]) -> None:
        if self.writer is not None:
            datas = [serialize(e)[1] for e in estimates]
            self.writer.write_many(self.output_topic, [max(int(e.stamp_ns), 0) for e in estimates], datas)
        if self.csv_out is not None:
            self.csv_out.write(estimates)

    def commit(self) -> None:
        if self.writer is not None:
            self.writer.close()
        if self.csv_file is not None:
            self.csv_file.close()
        for p in self.pending:
            p.commit()

    def discard(self) -> None:
        """Nothing half-written stays: the targets are as they were."""
        if self.csv_file is not None:
            self.csv_file.close()
        if self.writer is not None:
            try:
                self.writer.close()
            except Exception:  # noqa: BLE001 - discarded anyway
                pass
        for p in self.pending:
            p.discard()


def replay_metadata(reader: BagReader, estimator, adapter: AdapterConfig | None = None,
                    window: tuple[int | None, int | None] | None = None, made_by: str = "roller-twin replay"
                    ) -> BagMetadata:
    """The ``roller_twin`` record of a replay's output bag: the input's recorded parameters with
    the estimator's (and the Imu/JointState adapter's) that made the estimates,
    ``estimator_parameters`` and ``input`` (:mod:`.metadata`)."""
    try:
        recorded = read_bag_metadata(reader)
        nodes = recorded.nodes() if recorded is not None else {}
    except ValueError:
        nodes = {}
    values = estimator_values(estimator)
    nodes = {k: v for k, v in nodes.items() if k.split("/")[-1] not in ("estimator", "imu_adapter")}
    nodes["estimator"] = values
    if adapter is not None:
        nodes["imu_adapter"] = record_values(adapter)
    size = sum(f.stat().st_size for f in reader.files if f.exists())
    return BagMetadata(parameters=parameters_yaml(nodes), made_by=made_by,
                       estimator_parameters=parameters_yaml({"estimator": values}) if values else "",
                       input=input_yaml(reader.path, size, reader.start_ns, reader.end_ns, window))


def _no_messages(reader: BagReader, topic: str, adapter: AdapterConfig | None) -> ValueError:
    where = f" (problems: {reader.problems[0]})" if reader.problems else ""
    return ValueError(f"{reader.path}: no messages on "
                      f"{topic if adapter is None else ', '.join(adapter.topics)}{where}")


def replay(input_path, output_path=None, *, estimator=None, topic: str = DEFAULT_TOPIC,
           output_topic: str = DEFAULT_OUTPUT_TOPIC, copy_input: bool = False, csv_path=None,
           adapter: AdapterConfig | None = None, merge: bool = True, overwrite: bool = False,
           progress: Callable[[float, float, int], None] | None = None,
           progress_period: float = 0.5, time_range: TimeRange | None = None,
           made_by: str = "roller-twin replay") -> ReplayResult:
    """Replay ``input_path`` through ``estimator`` (default: SoilStiffnessEstimator()).

    Writes ``output_path`` (rosbag2 MCAP bag: ``output_topic`` estimates, plus every input
    topic with ``copy_input``, and the ``roller_twin`` metadata record: :func:`replay_metadata`)
    and ``csv_path`` (one row per estimate, CSV_COLUMNS) when given. ``time_range``: only the
    samples (and copied messages) in it (:mod:`.timerange`). ``progress(fraction of input
    bytes, bag seconds done, estimates)`` is called every ``progress_period`` s of wall time.
    Returns a :class:`ReplayResult`.
    """
    t_wall = time.perf_counter()
    est = estimator or _default_estimator()
    result = ReplayResult(input=Path(input_path))
    outputs = _ReplayOutputs(input_path, output_path, csv_path, output_topic, overwrite)
    reader = BagReader(input_path)
    result.problems = reader.problems
    check_topics(reader, topic, adapter)
    window = time_range.resolve(reader.start_ns) if time_range is not None and time_range.active else None
    if window is not None:
        result.notes.append(f"replayed {time_range.describe(reader.start_ns)}")
    check = StreamCheck(topic if adapter is None else "the adapted Imu/JointState stream")
    span = Span()
    ok = False
    try:
        outputs.open(reader, copy_input, result.problems, replay_metadata(reader, est, adapter, window, made_by))
        _replay_stream(reader, est, outputs, result, span, check, topic=topic, adapter=adapter, merge=merge,
                       copy_all=copy_input and output_path is not None, progress=progress,
                       progress_period=progress_period, window=window)
        if result.messages == 0:
            raise _no_messages(reader, topic, adapter)
        if window is not None and result.samples == 0:
            raise ValueError(f"{reader.path}: no samples {time_range.describe(reader.start_ns)}")
        outputs.commit()
        ok = True
    finally:
        if not ok:
            outputs.discard()
    result.problems.extend(check.report())
    if outputs.writer is not None:
        result.output = Path(output_path)
    result.csv = Path(csv_path) if csv_path is not None else None
    result.bag_seconds = span.seconds
    result.wall_seconds = time.perf_counter() - t_wall
    result.stats = dict(getattr(est, "stats", {}))
    return result


def _replay_stream(reader: BagReader, est, outputs: _ReplayOutputs, result: ReplayResult, span: Span,
                   check: StreamCheck, *, topic: str, adapter: AdapterConfig | None, merge: bool,
                   copy_all: bool, progress, progress_period: float,
                   window: tuple[int | None, int | None] | None = None) -> None:
    """Every block of the input (its samples in ``window``) through ``est``, its estimates to
    ``outputs`` as they come (counted in ``result``), the raw messages (log times in ``window``)
    to the copier; progress every period."""
    inputs = {topic} if adapter is None else set(adapter.topics)
    lo, hi = window if window is not None else (None, None)
    last_progress = time.perf_counter()

    def emit(estimates):
        """Count and write a batch of estimates (bag, CSV)."""
        estimates = list(estimates)
        if not estimates:
            return
        outputs.emit(estimates)
        result.estimates += len(estimates)
        result.valid += sum(1 for e in estimates if e.valid)

    for raw, blocks in vibration_blocks(reader, topic, adapter, merge, all_topics=copy_all, notes=result.notes):
        if outputs.copier is not None:
            outputs.copier.write(raw if window is None else [m for m in raw if TimeRange.contains(m.log_time, lo, hi)])
        result.messages += sum(1 for m in raw if m.topic in inputs) if copy_all else len(raw)
        for b in blocks if window is None else filter(None, (cut_block(b, lo, hi) for b in blocks)):
            result.samples += len(b)
            check(b)
            span.add(b)
            emit(est.process(b))
        now = time.perf_counter()
        if progress is not None and now - last_progress >= progress_period:
            last_progress = now
            frac = reader.bytes_done / reader.bytes_total if reader.bytes_total else 0.0
            progress(frac, span.seconds, result.estimates)
    emit(est.flush())
