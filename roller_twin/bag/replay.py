"""Offline replay: stream a bag's vibration through the soil stiffness estimator (no rclpy).

The input (rosbag2 directory or bare .mcap, see :mod:`roller_twin.bag.reader`) is read one
chunk at a time; RollerVibration messages are decoded with numpy and runs of consecutive
messages merged into large blocks (the estimator is block-split independent, and only blocks
it would judge identically are merged, see :func:`roller_twin.bag.convert.merge_vibrations`),
so a bag with one message per sample replays as fast as one with blocks. sensor_msgs/Imu +
JointState input goes through :class:`roller_twin.bag.adapters.ImuJointAdapter`. Estimates
are written as they come (output bag, CSV): memory stays flat however long the bag. The
output side is cheap per estimate (direct CDR encoding, :meth:`BagWriter.write_many`,
:class:`EstimateCsv`, the one CSV writer of estimates), with the same bytes as the
straightforward path (rosbags serializer, csv.writer of :func:`estimate_row`); most of what
remains is float repr for the CSV.

Outputs go through :mod:`roller_twin.output`: checked before the input is read (never the
input, inside it or containing it; never replacing without ``overwrite``), written under
temporary names and renamed into place only when the replay finished; an exception or Ctrl-C
leaves the targets as they were.

Bad input: undecodable messages are skipped (the estimator then sees the lost samples and
flags GAP); damage found by the reader, and damage of the stream itself (NaN/inf samples,
first_index jumps or steps back, time going backwards, bad sample_rate: :class:`StreamCheck`),
is collected in :attr:`ReplayResult.problems`, one line per kind with counts; what
cannot be replayed at all (no such topic, wrong message type, not a bag) raises
``ValueError``/``OSError`` with a one-line message.
"""
from __future__ import annotations

import csv
import math
import operator
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator

from ..streams import StiffnessEstimate, VibrationBlock, status_text
from ..topics import TOPICS
from .adapters import AdapterConfig, ImuJointAdapter, decode_imu_accels
from .convert import CdrError, decode_vibration, decode_vibrations, serialize
from .reader import BagReader, RawMessage
from .typestore import IMU, JOINT_STATE, STIFFNESS, VIBRATION, type_hash, typestore
from .metadata import BagMetadata, estimator_values, input_yaml, parameters_yaml, read_bag_metadata
from .timerange import TimeRange, cut_block
from .writer import BagWriter
from ..params import record_values
from ..errors import EXIT_DAMAGED   # README: damaged input, everything readable processed and written
from ..output import BAG_FILES, check_outputs, prepare_output

__all__ = ["replay", "ReplayResult", "vibration_blocks", "estimate_bag", "CSV_COLUMNS",
           "estimate_row", "EstimateCsv", "StreamCheck", "protected_inputs", "EXIT_DAMAGED",
           "DEFAULT_TOPIC", "DEFAULT_OUTPUT_TOPIC"]

DEFAULT_TOPIC, DEFAULT_OUTPUT_TOPIC = TOPICS["vibration"], TOPICS["estimate"]
CSV_COLUMNS = ["stamp_ns", "time_s"] + StiffnessEstimate.field_names() + ["status_text", "frame_id"]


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


def estimate_row(e: StiffnessEstimate) -> list:
    """One CSV row (CSV_COLUMNS) of an estimate."""
    sec, nsec = divmod(int(e.stamp_ns), 1_000_000_000)
    row = [e.stamp_ns, f"{sec}.{nsec:09d}"]
    for name in StiffnessEstimate.field_names():
        v = getattr(e, name)
        row.append(int(v) if isinstance(v, bool) else v)
    return row + [status_text(e.status), e.frame_id]


_row_values = operator.attrgetter("stamp_ns", *StiffnessEstimate.field_names(), "status", "frame_id")
_STATUS_TEXTS: dict = {}
_SPECIAL = re.compile(r'[,"\r\n]')


class EstimateCsv:
    """The one CSV writer of estimates (CSV_COLUMNS rows): the text ``csv.writer(file)``
    (excel dialect, QUOTE_MINIMAL, \\r\\n) writes for :func:`estimate_row` of each estimate
    (tested), ~4x cheaper. An estimate of plain values (``int`` stamp, ``float``/``int``/
    ``bool`` fields, ``str`` texts needing no quotes) is one ``%`` format (floats as ``repr``:
    they read back exactly); any other goes through ``csv.writer`` itself."""

    _SPEC = {float: "%r", int: "%d", bool: "%d", str: "%s"}
    _METHOD_AT = 1 + StiffnessEstimate.field_names().index("method")
    _REASON_AT = 1 + StiffnessEstimate.field_names().index("reason")

    def __init__(self, file):
        self.file = file
        self.writer = csv.writer(file)
        self._formats: dict[tuple, str | None] = {}
        self.writer.writerow(CSV_COLUMNS)

    def _format(self, kinds: tuple) -> str | None:
        text_at = (self._METHOD_AT, self._REASON_AT, len(kinds) - 1)
        if (kinds[0] is not int or any(k not in self._SPEC for k in kinds)
                or any(kinds[i] is not str for i in text_at) or kinds[-2] is not int):
            return None
        middle = ",".join(self._SPEC[k] for k in kinds[1:-2])
        return f"%d,%d.%09d,{middle},%s,%s\r\n"

    def write(self, estimates) -> None:
        lines = []
        formats = self._formats
        special = _SPECIAL.search
        texts = _STATUS_TEXTS
        mi, ri = self._METHOD_AT, self._REASON_AT
        for e in estimates:
            v = _row_values(e)
            kinds = tuple(map(type, v))
            fmt = formats.get(kinds, False)
            if fmt is False:
                fmt = self._format(kinds)
                if len(formats) < 256:
                    formats[kinds] = fmt
            if fmt is None or special(v[mi]) or special(v[-1]) or (v[ri] and special(v[ri])):
                if lines:
                    self.file.write("".join(lines))
                    lines = []
                self.writer.writerow(estimate_row(e))
                continue
            status = v[-2]
            text = texts.get(status)
            if text is None:
                text = status_text(status)
                if len(texts) < 4096:
                    texts[status] = text
            lines.append(fmt % ((v[0],) + divmod(v[0], 1_000_000_000) + v[1:-2] + (text, v[-1])))
        if lines:
            self.file.write("".join(lines))


# --------------------------------------------------------------------------- input streams
def _check_topics(reader: BagReader, topic: str, adapter: AdapterConfig | None) -> None:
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


class _Decoder:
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


class _AdapterFeed:
    """Imu/JointState batches -> blocks through ImuJointAdapter."""

    def __init__(self, config: AdapterConfig, problems: list[str]):
        self.config = config
        self.adapter = ImuJointAdapter(config)
        self.problems = problems
        self.bad = 0
        self.missing_joint = False

    def __call__(self, batch: list[RawMessage]) -> list[VibrationBlock]:
        c = self.config
        by_topic: dict[str, list[RawMessage]] = {}
        for m in batch:
            by_topic.setdefault(m.topic, []).append(m)
        for topic, msgs in by_topic.items():
            if topic in (c.drum_topic, c.frame_topic):
                try:
                    stamps, acc = decode_imu_accels([m.data for m in msgs])
                except ValueError:
                    stamps, acc = self._imu_slow(msgs)
                (self.adapter.add_drum if topic == c.drum_topic else self.adapter.add_frame)(stamps, acc)
            elif topic == c.joint_topic:
                self._joints(msgs)
        return self.adapter.pop_blocks()

    def _imu_slow(self, msgs):
        import numpy as np
        ts = typestore()
        stamps, acc = [], []
        for m in msgs:
            try:
                msg = ts.deserialize_cdr(m.data, IMU)
            except Exception:  # rosbags raises assorted errors on bad bytes
                self.bad += 1
                continue
            stamps.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
            a = msg.linear_acceleration
            acc.append((a.x, a.y, a.z))
        return np.asarray(stamps, dtype=np.int64), np.asarray(acc, dtype=float).reshape(-1, 3)

    def _joints(self, msgs):
        import numpy as np
        ts = typestore()
        stamps, pos, vel = [], [], []
        for m in msgs:
            try:
                msg = ts.deserialize_cdr(m.data, JOINT_STATE)
            except Exception:  # rosbags raises assorted errors on bad bytes
                self.bad += 1
                continue
            names = list(msg.name)
            if self.config.joint_name:
                if self.config.joint_name not in names:
                    self.missing_joint = True
                    continue
                k = names.index(self.config.joint_name)
            else:
                k = 0
            if len(msg.position) <= k:
                self.bad += 1
                continue
            stamps.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
            pos.append(msg.position[k])
            vel.append(msg.velocity[k] if len(msg.velocity) > k else math.nan)
        if stamps:
            v = np.asarray(vel)
            self.adapter.add_joint(np.asarray(stamps, dtype=np.int64), np.asarray(pos),
                                   None if np.all(np.isnan(v)) else v)

    def finish(self) -> list[VibrationBlock]:
        return self.adapter.flush()

    def notes(self) -> list[str]:
        """The drum samples left out as outside the streams' common span (not damage)."""
        a = self.adapter
        fs = a.sample_rate or 0.0
        parts = [f"{n} drum sample(s){f' ({1e3 * n / fs:.1f} ms)' if fs else ''} {where}"
                 for n, where in ((a.trimmed_start, "before"), (a.trimmed_end, "after")) if n]
        return [f"trimmed {' and '.join(parts)} the streams' common span"] if parts else []

    def report(self) -> None:
        if self.bad:
            self.problems.append(f"{self.bad} Imu/JointState message(s) did not decode and were skipped")
        if self.missing_joint:
            self.problems.append(f"joint {self.config.joint_name!r} missing from some JointState messages "
                                 "(those were skipped)")


def vibration_blocks(reader: BagReader, topic: str = DEFAULT_TOPIC, adapter: AdapterConfig | None = None,
                     merge: bool = True, problems: list[str] | None = None, all_topics: bool = False,
                     notes: list[str] | None = None
                     ) -> Iterator[tuple[list[RawMessage], list[VibrationBlock]]]:
    """Yield (raw batch, VibrationBlocks decoded from its input messages), chunk by chunk.

    The raw batch holds the input topics only, or every topic with ``all_topics`` (to copy them).
    Damage goes to ``problems`` (default: the reader's), what was trimmed on purpose (the
    Imu/JointState streams' ends outside their common span) to ``notes``.
    """
    problems = reader.problems if problems is None else problems
    _check_topics(reader, topic, adapter)
    feed = _Decoder(topic, merge, problems) if adapter is None else _AdapterFeed(adapter, problems)
    inputs = [topic] if adapter is None else adapter.topics
    for batch in reader.batches(None if all_topics else inputs):
        mine = [m for m in batch if m.topic in inputs] if all_topics else batch
        yield batch, (feed(mine) if mine else [])
    if adapter is not None:
        yield [], feed.finish()
        if notes is not None:
            notes.extend(feed.notes())
    feed.report()


class _Copier:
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


# --------------------------------------------------------------------------- replay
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


class StreamCheck:
    """Damage of the vibration stream itself (the reader reports damage of the file): one
    count per kind, reported as one line each by :meth:`report` (README: exit status 3).

    Per block (after merging, which only joins blocks that continue each other cleanly):
    non-finite samples; a ``sample_rate`` that is not a positive finite number; a
    ``first_index`` jump (samples lost) or step back (stream restarted / overlapping);
    ``header.stamp`` going backwards (before the previous block's last sample)."""

    def __init__(self, topic: str):
        self.topic = topic
        self.nonfinite_samples = self.nonfinite_blocks = 0
        self.bad_rate = 0
        self.jumps = self.lost = 0
        self.restarts = 0
        self.backwards = 0
        self.first: dict[str, float] = {}
        self._next_index: int | None = None
        self._last_end: float | None = None

    def _at(self, kind: str, b: VibrationBlock) -> None:
        self.first.setdefault(kind, b.stamp_ns * 1e-9)

    def __call__(self, b: VibrationBlock) -> None:
        import numpy as np
        n = len(b)
        bad = np.zeros(n, dtype=bool)
        for name in ("drum_acceleration", "frame_acceleration", "eccentric_angle", "excitation_frequency",
                     "contact_force"):
            x = getattr(b, name)
            if len(x) == n and n:
                bad |= ~np.isfinite(x)
        if bad.any():
            self.nonfinite_samples += int(bad.sum())
            self.nonfinite_blocks += 1
            self._at("nan", b)
        rate_ok = isinstance(b.sample_rate, (int, float)) and math.isfinite(b.sample_rate) and b.sample_rate > 0
        if not rate_ok:
            self.bad_rate += 1
            self._at("rate", b)
        if self._next_index is not None:
            if b.first_index > self._next_index:
                self.jumps += 1
                self.lost += b.first_index - self._next_index
                self._at("jump", b)
            elif b.first_index < self._next_index:
                self.restarts += 1
                self._at("restart", b)
        if self._last_end is not None and b.stamp_ns < self._last_end:
            self.backwards += 1
            self._at("back", b)
        self._next_index = b.first_index + n
        # the previous block's last sample, less half a sample period (stamps are rounded)
        self._last_end = (b.stamp_ns + (n - 0.5) * 1e9 / b.sample_rate if rate_ok and n else b.stamp_ns)

    #: (count attribute, its warning line): formatted with the counts and the first times
    _LINES = (
        ("nonfinite_samples", "{nonfinite_samples} NaN/inf sample(s) in {nonfinite_blocks} message(s) on "
                              "{topic} (first at t={nan:.6f} s); their intervals are flagged invalid"),
        ("bad_rate", "{bad_rate} message(s) on {topic} with a sample_rate that is not a positive "
                     "finite number (first at t={rate:.6f} s)"),
        ("jumps", "first_index jumps forward {jumps} time(s) on {topic}: {lost} sample(s) "
                  "missing (first at t={jump:.6f} s)"),
        ("restarts", "first_index steps back {restarts} time(s) on {topic} (stream restarted or "
                     "samples repeated; first at t={restart:.6f} s)"),
        ("backwards", "time goes backwards {backwards} time(s) on {topic} (first at t={back:.6f} s)"),
    )

    def report(self) -> list[str]:
        """One line per kind of damage seen."""
        values = {**vars(self), **self.first}
        return [line.format(**values) for count, line in self._LINES if getattr(self, count)]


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
                self.copier = _Copier(self.writer, reader, self.output_topic, problems)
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


class _Span:
    """First and last time covered by the blocks seen (ns), for bag seconds."""

    def __init__(self):
        self.first = self.last = None

    def add(self, b: VibrationBlock) -> None:
        n = len(b)
        if n and b.sample_rate > 0 and math.isfinite(b.sample_rate):
            end = b.stamp_ns + n * 1e9 / b.sample_rate
            self.first = b.stamp_ns if self.first is None else min(self.first, b.stamp_ns)
            self.last = end if self.last is None else max(self.last, end)

    @property
    def seconds(self) -> float:
        return (self.last - self.first) * 1e-9 if self.first is not None else 0.0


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
    _check_topics(reader, topic, adapter)
    window = time_range.resolve(reader.start_ns) if time_range is not None and time_range.active else None
    if window is not None:
        result.notes.append(f"replayed {time_range.describe(reader.start_ns)}")
    check = StreamCheck(topic if adapter is None else "the adapted Imu/JointState stream")
    span = _Span()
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


def _replay_stream(reader: BagReader, est, outputs: _ReplayOutputs, result: ReplayResult, span: _Span,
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
