"""Offline replay: stream a bag's vibration through the soil stiffness estimator (no rclpy).

The input (rosbag2 directory or bare .mcap, see :mod:`roller_twin.bag.reader`) is read one
chunk at a time; RollerVibration messages are decoded with numpy and runs of consecutive
messages merged into large blocks (the estimator is block-split independent, and only blocks
it would judge identically are merged, see :func:`roller_twin.bag.convert.merge_vibrations`),
so a bag with one message per sample replays as fast as one with blocks. Estimates are written
as the estimator hands them over within a block (``process(block, sink=)``), while its helper
thread computes the compiled part of the next intervals. sensor_msgs/Imu +
JointState input goes through :class:`roller_twin.bag.adapters.ImuJointAdapter`. Estimates
are written as they come (output bag, CSV): memory stays flat however long the bag. The
output side is cheap per estimate (~20 us: direct CDR encoding, :meth:`BagWriter.write_many`,
:class:`EstimateCsv`), with the same bytes as the straightforward path (rosbags serializer,
csv.writer of :func:`estimate_row`); most of what remains is float repr for the CSV.

Bad input: undecodable messages are skipped (the estimator then sees the lost samples and
flags GAP); damage found by the reader is collected in :attr:`ReplayResult.problems`; what
cannot be replayed at all (no such topic, wrong message type, not a bag) raises
``ValueError``/``OSError`` with a one-line message.
"""
from __future__ import annotations

import csv
import inspect
import math
import operator
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator

from ..streams import StiffnessEstimate, VibrationBlock, status_text
from .adapters import AdapterConfig, ImuJointAdapter, decode_imu_accels
from .convert import CdrError, decode_vibration, decode_vibrations, serialize
from .reader import BagReader, RawMessage
from .typestore import IMU, JOINT_STATE, STIFFNESS, VIBRATION, type_hash, typestore
from .writer import BagWriter

__all__ = ["replay", "ReplayResult", "vibration_blocks", "estimate_bag", "CSV_COLUMNS",
           "estimate_row", "estimate_rows", "CsvRowWriter", "EstimateCsv", "DEFAULT_TOPIC", "DEFAULT_OUTPUT_TOPIC"]

DEFAULT_TOPIC = "/roller/vibration"
DEFAULT_OUTPUT_TOPIC = "/roller/soil_stiffness"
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
    stats: dict = field(default_factory=dict)

    @property
    def realtime_factor(self) -> float:
        return self.bag_seconds / self.wall_seconds if self.wall_seconds > 0 else math.inf

    def summary(self) -> str:
        return (f"{self.messages} messages, {self.samples} samples ({self.bag_seconds:.1f} s of data) -> "
                f"{self.estimates} estimates ({self.valid} valid) in {self.wall_seconds:.2f} s "
                f"({self.realtime_factor:.0f}x real time)")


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


def estimate_rows(estimates) -> list[list]:
    """CSV rows of many estimates: the same values as :func:`estimate_row` (bools as 0/1,
    floats left to the csv module's repr: they read back exactly), ~4x cheaper."""
    rows = []
    texts = _STATUS_TEXTS
    for e in estimates:
        v = _row_values(e)
        stamp = v[0]
        sec, nsec = divmod(int(stamp), 1_000_000_000)
        status = v[-2]
        text = texts.get(status) if type(status) is int else None
        if text is None:
            text = status_text(status)
            if type(status) is int and len(texts) < 4096:
                texts[status] = text
        row = [stamp, f"{sec}.{nsec:09d}"]
        row += [int(x) if x.__class__ is bool else x for x in v[1:-2]]
        row.append(text)
        row.append(v[-1])
        rows.append(row)
    return rows


class CsvRowWriter:
    """Write CSV rows exactly as ``csv.writer(file)`` (excel dialect, QUOTE_MINIMAL, \\r\\n)
    would, faster for rows of plain ``int``/``float``/``str`` values: one ``%`` format per row
    (floats as ``repr``, so they read back exactly); any other row goes through csv.writer."""

    _SPECIAL = re.compile(r'[,"\r\n]')

    def __init__(self, file):
        self.file = file
        self.writer = csv.writer(file)
        self._templates: dict[tuple, tuple[str, tuple[int, ...]] | None] = {}

    def _template(self, kinds: tuple):
        spec = {float: "%r", int: "%d", str: "%s"}
        if not kinds or any(k not in spec for k in kinds):
            return None
        return ",".join(spec[k] for k in kinds) + "\r\n", tuple(i for i, k in enumerate(kinds) if k is str)

    def writerows(self, rows) -> None:
        lines = []
        special = self._SPECIAL.search
        templates = self._templates
        for row in rows:
            kinds = tuple(map(type, row))
            t = templates.get(kinds, False)
            if t is False:
                t = self._template(kinds)
                if len(templates) < 256:
                    templates[kinds] = t
            if t is None or (len(row) == 1 and row[0] == ""):
                if lines:
                    self.file.write("".join(lines))
                    lines = []
                self.writer.writerow(row)
                continue
            fmt, text_at = t
            values = tuple(row)
            for i in text_at:
                if special(values[i]):
                    values = tuple('"' + v.replace('"', '""') + '"' if k is str and special(v) else v
                                   for v, k in zip(values, kinds))
                    break
            lines.append(fmt % values)
        if lines:
            self.file.write("".join(lines))


class EstimateCsv:
    """The CSV_COLUMNS rows of estimates on ``file``: the text ``csv.writer`` writes for
    :func:`estimate_row` (tested), in one ``%`` format per estimate of plain values (floats as
    repr: they read back exactly); anything else goes through :class:`CsvRowWriter`."""

    _SPEC = {float: "%r", int: "%d", bool: "%d", str: "%s"}

    def __init__(self, file):
        self.rows = CsvRowWriter(file)
        self.file = file
        self._formats: dict[tuple, str | None] = {}
        self._plain: set = set()
        self.rows.writerows([list(CSV_COLUMNS)])

    _TEXT_AT = tuple(1 + StiffnessEstimate.field_names().index(n) for n in ("method", "reason")) + (-1,)

    def _format(self, kinds: tuple) -> str | None:
        if (kinds[0] is not int or any(k not in self._SPEC for k in kinds)
                or any(kinds[i] is not str for i in self._TEXT_AT)):
            return None
        middle = ",".join(self._SPEC[k] for k in kinds[1:-2])
        return f"%d,%d.%09d,{middle},%s,%s\r\n"

    _METHOD_AT = 1 + StiffnessEstimate.field_names().index("method")
    _REASON_AT = 1 + StiffnessEstimate.field_names().index("reason")

    def write(self, estimates) -> None:
        lines = []
        formats = self._formats
        special = CsvRowWriter._SPECIAL.search
        texts = _STATUS_TEXTS
        plain = self._plain   # method / frame_id strings known to need no quoting
        mi, ri = self._METHOD_AT, self._REASON_AT
        for e in estimates:
            v = _row_values(e)
            kinds = tuple(map(type, v))
            fmt = formats.get(kinds, False)
            if fmt is False:
                fmt = self._format(kinds)
                if len(formats) < 256:
                    formats[kinds] = fmt
            if fmt is not None and not (v[mi] in plain and v[-1] in plain):
                for t in (v[mi], v[-1]):
                    if not special(t) and len(plain) < 256:
                        plain.add(t)
            if (fmt is None or v[mi] not in plain or v[-1] not in plain
                    or (v[ri] and special(v[ri]))):
                if lines:
                    self.file.write("".join(lines))
                    lines = []
                self.rows.writerows(estimate_rows([e]))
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

    def report(self) -> None:
        if self.bad:
            self.problems.append(f"{self.bad} Imu/JointState message(s) did not decode and were skipped")
        if self.missing_joint:
            self.problems.append(f"joint {self.config.joint_name!r} missing from some JointState messages "
                                 "(those were skipped)")


def vibration_blocks(reader: BagReader, topic: str = DEFAULT_TOPIC, adapter: AdapterConfig | None = None,
                     merge: bool = True, problems: list[str] | None = None, all_topics: bool = False
                     ) -> Iterator[tuple[list[RawMessage], list[VibrationBlock]]]:
    """Yield (raw batch, VibrationBlocks decoded from its input messages), chunk by chunk.

    The raw batch holds the input topics only, or every topic with ``all_topics`` (to copy them).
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


def replay(input_path, output_path=None, *, estimator=None, topic: str = DEFAULT_TOPIC,
           output_topic: str = DEFAULT_OUTPUT_TOPIC, copy_input: bool = False, csv_path=None,
           adapter: AdapterConfig | None = None, merge: bool = True, overwrite: bool = False,
           progress: Callable[[float, float, int], None] | None = None,
           progress_period: float = 0.5) -> ReplayResult:
    """Replay ``input_path`` through ``estimator`` (default: SoilStiffnessEstimator()).

    Writes ``output_path`` (rosbag2 MCAP bag: ``output_topic`` estimates, plus every input
    topic with ``copy_input``) and ``csv_path`` (one row per estimate, CSV_COLUMNS) when
    given. ``progress(fraction of input bytes, bag seconds done, estimates)`` is called every
    ``progress_period`` s of wall time. Returns a :class:`ReplayResult`.
    """
    t_wall = time.perf_counter()
    est = estimator or _default_estimator()
    try:   # estimators taking process(block, sink=) hand estimates over within a block
        sink_ok = "sink" in inspect.signature(est.process).parameters
    except (TypeError, ValueError, AttributeError):
        sink_ok = False
    result = ReplayResult(input=Path(input_path))
    reader = BagReader(input_path)
    result.problems = reader.problems
    _check_topics(reader, topic, adapter)
    if output_path is not None and Path(output_path).resolve() == Path(input_path).resolve():
        raise ValueError("output bag must differ from the input")
    writer = copier = None
    csv_file = csv_out = None
    first_stamp = last_stamp = None
    last_progress = time.perf_counter()

    def open_outputs():
        nonlocal writer, copier, csv_file, csv_out
        if output_path is not None and writer is None:
            writer = BagWriter(output_path, overwrite=overwrite,
                               custom_data={"replayed_from": str(Path(input_path).name)})
            writer.add_topic(output_topic, STIFFNESS)
            if copy_input:
                copier = _Copier(writer, reader, output_topic, result.problems)
        if csv_path is not None and csv_file is None:
            csv_file = open(csv_path, "w", newline="")
            csv_out = EstimateCsv(csv_file)

    def emit(estimates):
        """Count and write a batch of estimates (bag, CSV). An estimate that cannot be
        serialized: the ones before it are still written, then the error propagates."""
        estimates = list(estimates)
        if not estimates:
            return
        datas: list[bytes] = []
        try:
            if writer is not None:
                for e in estimates:
                    datas.append(serialize(e)[1])
        finally:
            done = estimates if writer is None or len(datas) == len(estimates) else estimates[:len(datas)]
            if writer is not None:
                writer.write_many(output_topic, [max(int(e.stamp_ns), 0) for e in done], datas)
            result.estimates += len(done)
            result.valid += sum(1 for e in done if e.valid)
            if csv_out is not None:
                csv_out.write(done)

    try:
        if reader.topics:
            open_outputs()
        copy_all = copy_input and output_path is not None
        inputs = {topic} if adapter is None else set(adapter.topics)
        for raw, blocks in vibration_blocks(reader, topic, adapter, merge, all_topics=copy_all):
            if (writer is None and output_path is not None) or (csv_out is None and csv_path is not None):
                if raw or blocks:
                    open_outputs()
            if copier is not None:
                copier.write(raw)
            n_in = sum(1 for m in raw if m.topic in inputs) if copy_all else len(raw)
            result.messages += n_in
            for b in blocks:
                n = len(b)
                result.samples += n
                if n and b.sample_rate > 0 and math.isfinite(b.sample_rate):
                    end = b.stamp_ns + n * 1e9 / b.sample_rate
                    first_stamp = b.stamp_ns if first_stamp is None else min(first_stamp, b.stamp_ns)
                    last_stamp = end if last_stamp is None else max(last_stamp, end)
                if sink_ok:
                    est.process(b, sink=emit)   # output overlaps the block's later analyses
                else:
                    emit(est.process(b))
            now = time.perf_counter()
            if progress is not None and now - last_progress >= progress_period:
                last_progress = now
                frac = reader.bytes_done / reader.bytes_total if reader.bytes_total else 0.0
                progress(frac, (last_stamp - first_stamp) * 1e-9 if first_stamp is not None else 0.0,
                         result.estimates)
        emit(est.flush())
        if result.messages == 0:
            where = f" (problems: {reader.problems[0]})" if reader.problems else ""
            raise ValueError(f"{reader.path}: no messages on "
                             f"{topic if adapter is None else ', '.join(adapter.topics)}{where}")
    except BaseException:
        if writer is not None:
            writer.close()  # keep what was written: a valid bag up to the failure
        raise
    finally:
        if csv_file is not None:
            csv_file.close()
    if writer is not None:
        writer.close()
        result.output = Path(output_path)
    result.csv = Path(csv_path) if csv_path is not None else None
    result.bag_seconds = (last_stamp - first_stamp) * 1e-9 if first_stamp is not None else 0.0
    result.wall_seconds = time.perf_counter() - t_wall
    result.stats = dict(getattr(est, "stats", {}))
    return result
