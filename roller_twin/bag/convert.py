"""roller_twin.streams records <-> CDR bytes and rosbags message objects (no rclpy).

Vertical axis: both sides are REP 103 (z up) — the records already follow the message
convention, so conversion is a field-by-field copy. Time: records carry integer
nanoseconds; messages carry ``builtin_interfaces/Time`` (sec, nanosec), sec = floor(ns / 1e9).

RollerVibration is the hot path of replay: :func:`encode_vibration` / :func:`decode_vibration`
write and read its little-endian CDR directly (checked against rosbags' serializer in the
tests), and :func:`decode_vibrations` decodes many messages at once with numpy — messages of
one layout (one sample each, say) become one 2-D array, and runs of consecutive messages
(contiguous ``first_index``, consistent stamps, same rate/moment/channels) are merged into
one block. SoilStiffness, the hot path of replay's output, is written by
:func:`encode_stiffness` (struct, byte for byte rosbags' output). Everything else goes
through rosbags' generated (de)serializers.
"""
from __future__ import annotations

import math
import operator
import struct
from dataclasses import MISSING, fields
from functools import lru_cache
from typing import Any, Iterable, Sequence

import numpy as np

from ..streams import (VIBRATION_ARRAYS, ExcitationCommand, GnssFix, StiffnessEstimate, TruthBlock,
                       VibrationBlock, join_stamp, split_stamp)
from .typestore import EXCITATION, FIX, STIFFNESS, TRUTH, VIBRATION, store_for, typestore

__all__ = ["split_stamp", "join_stamp", "encode_vibration", "encode_stiffness", "decode_vibration",
           "decode_vibrations", "merge_vibrations", "to_message", "from_message",
           "serialize", "deserialize", "RECORD_TYPES", "CdrError", "encode_fix", "decode_fix"]

_CDR_LE = b"\x00\x01\x00\x00"  # CDR little-endian encapsulation header
_MERGE_FINITE = ("drum_acceleration", "frame_acceleration", "eccentric_angle", "excitation_frequency")

RECORD_TYPES = {VibrationBlock: VIBRATION, StiffnessEstimate: STIFFNESS,
                ExcitationCommand: EXCITATION, TruthBlock: TRUTH}
_TYPE_RECORDS = {v: k for k, v in RECORD_TYPES.items()}


class CdrError(ValueError):
    """A serialized message does not decode (truncated, wrong type, bad encapsulation)."""


# --------------------------------------------------------------------------- RollerVibration
def _f64(values) -> np.ndarray:
    return np.ascontiguousarray(values, dtype="<f8")


def encode_vibration(block: VibrationBlock) -> bytes:
    """CDR bytes of the RollerVibration message for ``block`` (as rclpy would publish it)."""
    sec, nsec = split_stamp(block.stamp_ns)
    frame = block.frame_id.encode() + b"\x00"
    parts = [_CDR_LE, struct.pack("<iiI", sec, nsec, len(frame)), frame]
    pos = 12 + len(frame)
    pad = -pos % 8
    parts.append(b"\x00" * pad + struct.pack("<Qdd", int(block.first_index), float(block.sample_rate),
                                             float(block.eccentric_moment)))
    pos += pad + 24
    for name in VIBRATION_ARRAYS:
        arr = _f64(getattr(block, name))
        pad = -pos % 4
        parts.append(b"\x00" * pad + struct.pack("<I", arr.size))
        pos += pad + 4
        if arr.size:
            pad = -pos % 8
            parts.append(b"\x00" * pad)
            parts.append(arr.tobytes())
            pos += pad + 8 * arr.size
    return b"".join(parts)


def _check_header(data) -> memoryview:
    mv = memoryview(data)
    if len(mv) < 4 or bytes(mv[:2]) != b"\x00\x01":
        raise CdrError("not little-endian CDR (bad encapsulation header)")
    return mv[4:]


def decode_vibration(data) -> VibrationBlock:
    """Decode one RollerVibration CDR message into a VibrationBlock (arrays are copies)."""
    body = _check_header(data)
    try:
        sec, nsec, flen = struct.unpack_from("<iII", body, 0)
        pos = 12 + flen
        if flen == 0 or pos > len(body):
            raise CdrError("frame_id runs past the end of the message")
        frame_id = bytes(body[12:pos - 1]).decode("utf-8", "replace")
        pos += -pos % 8
        first_index, rate, moment = struct.unpack_from("<Qdd", body, pos)
        pos += 24
        arrays = {}
        for name in VIBRATION_ARRAYS:
            pos += -pos % 4
            (n,) = struct.unpack_from("<I", body, pos)
            pos += 4
            if n:
                pos += -pos % 8
                if pos + 8 * n > len(body):
                    raise CdrError(f"{name} ({n} values) runs past the end of the message")
                arrays[name] = np.frombuffer(body, "<f8", n, pos).astype(float)
                pos += 8 * n
            else:
                arrays[name] = np.zeros(0)
    except struct.error as exc:
        raise CdrError(f"truncated RollerVibration message ({exc})") from None
    return VibrationBlock(stamp_ns=join_stamp(sec, nsec), first_index=first_index, sample_rate=rate,
                          eccentric_moment=moment, frame_id=frame_id, **arrays)


def _layout(body: memoryview):
    """(frame_id length, array counts, array offsets, total length, positions of the counts)
    of one message body."""
    (flen,) = struct.unpack_from("<I", body, 8)
    pos = 12 + flen
    pos += -pos % 8
    pos += 24
    counts, offsets, count_at = [], [], []
    for _ in VIBRATION_ARRAYS:
        pos += -pos % 4
        (n,) = struct.unpack_from("<I", body, pos)
        count_at.append(pos)
        pos += 4
        if n:
            pos += -pos % 8
        counts.append(n)
        offsets.append(pos)
        pos += 8 * n
    return flen, tuple(counts), tuple(offsets), pos, tuple(count_at)


def _decode_uniform(raw: np.ndarray, flen: int, counts, offsets, merge: bool = False,
                    stamp_tolerance_ns: float = 1.0) -> list[VibrationBlock]:
    """Decode messages known to share one layout (``raw``: one message body per row, header
    removed) in one numpy pass."""
    n = raw.shape[0]
    sec = raw[:, 0:4].copy().view("<i4")[:, 0].astype(np.int64)
    nsec = raw[:, 4:8].copy().view("<u4")[:, 0].astype(np.int64)
    stamps = sec * 1_000_000_000 + nsec
    p = 12 + flen
    p += -p % 8
    scal = raw[:, p:p + 24].copy()
    first = scal[:, 0:8].view("<u8")[:, 0]
    rate = scal[:, 8:16].view("<f8")[:, 0]
    moment = scal[:, 16:24].view("<f8")[:, 0]
    names = raw[:, 12:12 + flen - 1]
    one_name = bool(np.all(names == names[0]))
    if one_name:
        frame_ids = [bytes(names[0]).decode("utf-8", "replace")] * n
    else:
        frame_ids = [bytes(r).decode("utf-8", "replace") for r in names]
    empty = np.zeros(0)
    cols = [(name, raw[:, off:off + 8 * c].copy().view("<f8") if c else None)
            for name, c, off in zip(VIBRATION_ARRAYS, counts, offsets)]
    bounds = _run_bounds(stamps, first, rate, moment, one_name, counts, dict(cols),
                         stamp_tolerance_ns) if merge else None
    stamps, first, rate, moment = stamps.tolist(), first.tolist(), rate.tolist(), moment.tolist()
    blocks = []
    if bounds is None:  # one block per message
        rows = [(name, list(col) if col is not None else None) for name, col in cols]
        for i in range(n):
            arrays = {name: (col[i] if col is not None else empty) for name, col in rows}
            blocks.append(VibrationBlock(stamp_ns=stamps[i], first_index=first[i], sample_rate=rate[i],
                                         eccentric_moment=moment[i], frame_id=frame_ids[i], **arrays))
        return blocks
    for a, b in bounds:
        arrays = {name: (col[a:b].reshape(-1) if col is not None else empty) for name, col in cols}
        blocks.append(VibrationBlock(stamp_ns=stamps[a], first_index=first[a], sample_rate=rate[a],
                                     eccentric_moment=moment[a], frame_id=frame_ids[a], **arrays))
    return blocks


def _run_bounds(st, first, r, m, one_name, counts, cols, tol_ns) -> list[tuple[int, int]] | None:
    """[start, end) index ranges of messages (one layout; numpy arrays of stamps, first
    indices, rates, moments) that continue each other exactly (rules of
    :func:`merge_vibrations`), vectorised. None: no two messages can merge."""
    n = len(st)
    c = counts[0]
    if (not c or counts[2] != c or counts[3] != c or counts[1] not in (0, c) or counts[4] not in (0, c)
            or not one_name):
        return None
    fi = first.astype(np.int64)
    usable = np.isfinite(r) & (r > 0) & np.isfinite(m) & (m >= 0)
    for name in _MERGE_FINITE:
        col = cols[name]
        if col is not None:
            usable &= np.isfinite(col).all(axis=1)
    cont = np.zeros(n, dtype=bool)
    cont[1:] = (fi[1:] - fi[:-1] == c) & (r[1:] == r[:-1]) & (m[1:] == m[:-1]) \
        & usable[1:] & usable[:-1]
    starts = np.flatnonzero(~cont).tolist() + [n]
    bounds = []
    for a, e in zip(starts[:-1], starts[1:]):
        while a < e:
            if e - a == 1:
                bounds.append((a, e))
                break
            err = (st[a:e] - st[a]) - (fi[a:e] - fi[a]) * (1e9 / r[a])
            bad = np.flatnonzero(np.abs(err) > tol_ns)
            b = a + int(bad[0]) if bad.size else e
            bounds.append((a, b))
            a = b
    return bounds


def decode_vibrations(datas: Sequence[bytes], merge: bool = True,
                      stamp_tolerance_ns: float = 1.0) -> list[VibrationBlock]:
    """Decode many RollerVibration messages (in order); optionally merge consecutive ones.

    Runs of messages sharing one byte layout (same length, encapsulation header, frame_id
    length and array counts) are decoded together with numpy. With ``merge``, runs of
    messages that continue each other exactly (see :func:`merge_vibrations`) become one
    block. Raises :class:`CdrError` for the first message that does not decode.
    """
    blocks: list[VibrationBlock] = []
    n = len(datas)
    if n == 0:
        return blocks
    lens = np.fromiter(map(len, datas), dtype=np.int64, count=n)
    ends = (np.flatnonzero(lens[1:] != lens[:-1]) + 1).tolist() + [n]
    i = 0
    for e in ends:  # [i, e): messages of one length
        while i < e:
            d = datas[i]
            key = None
            if e - i > 1:
                try:
                    key = _layout(_check_header(d))
                except (struct.error, CdrError):
                    pass
            if key is None or key[3] != len(d) - 4:
                blocks.append(decode_vibration(d))  # raises a clear CdrError on bad bytes
                i += 1
                continue
            raw = np.frombuffer(b"".join(datas[i:e]), np.uint8).reshape(e - i, len(d))
            pos = _structure_positions(key)
            same = (raw[:, pos] == raw[0, pos]).all(axis=1)
            j = i + (int(np.argmin(same)) if not same.all() else e - i)
            if j - i > 1:
                blocks.extend(_decode_uniform(raw[:j - i, 4:], *key[:3], merge=merge,
                                              stamp_tolerance_ns=stamp_tolerance_ns))
            else:
                j = i + 1
                blocks.append(decode_vibration(d))
            i = j
    return merge_vibrations(blocks, stamp_tolerance_ns) if merge else blocks


def _structure_positions(key) -> np.ndarray:
    """Byte positions (whole message, header included) that fix a layout: the encapsulation
    header, the frame_id length and the five array counts (``key`` from :func:`_layout`)."""
    idx = [0, 1, 2, 3, 12, 13, 14, 15]
    for at in key[4]:
        idx.extend(range(at + 4, at + 8))
    return np.asarray(idx, dtype=np.intp)


def _mergeable(b: VibrationBlock) -> bool:
    """A block the estimator takes whole: drum, angle and frequency channels of one length
    n > 0, frame empty or of length n, every value finite, rate > 0, moment >= 0."""
    n = len(b.drum_acceleration)
    if n == 0 or len(b.eccentric_angle) != n or len(b.excitation_frequency) != n:
        return False
    if len(b.frame_acceleration) not in (0, n) or len(b.contact_force) not in (0, n):
        return False
    if not (math.isfinite(b.sample_rate) and b.sample_rate > 0 and math.isfinite(b.eccentric_moment)
            and b.eccentric_moment >= 0):
        return False
    return all(bool(np.isfinite(getattr(b, name)).all()) for name in _MERGE_FINITE)


def _continues(a: VibrationBlock, run_len: int, last: VibrationBlock, b: VibrationBlock,
               tol_ns: float) -> bool:
    if not (b.first_index == last.first_index + len(last) and b.sample_rate == a.sample_rate
            and b.eccentric_moment == a.eccentric_moment and b.frame_id == a.frame_id
            and len(b.frame_acceleration) == len(b) * (len(a.frame_acceleration) > 0)
            and len(b.contact_force) == len(b) * (len(a.contact_force) > 0)):
        return False
    # integer difference first: ns stamps near 1e18 do not survive a float64 sum
    return abs((int(b.stamp_ns) - int(a.stamp_ns)) - run_len * 1e9 / a.sample_rate) <= tol_ns


def merge_vibrations(blocks: Iterable[VibrationBlock], stamp_tolerance_ns: float = 1.0
                     ) -> list[VibrationBlock]:
    """Merge runs of blocks that continue each other into single blocks.

    The estimator gives bit-identical results however samples are split into blocks *as long
    as the split does not change how a block is judged*, so only blocks it takes whole are
    merged (:func:`_mergeable`: consistent channel lengths, all values finite), and block b
    continues the run a.. only if b.first_index follows on, rate, moment, frame_id and the set
    of channels are unchanged, and b's stamp is on the run's time line (a.stamp_ns +
    samples / rate) within ``stamp_tolerance_ns`` (1 ns: integer rounding). Gaps, jitter,
    time going backwards, NaNs stay in separate blocks for the estimator to see and flag.
    """
    out: list[VibrationBlock] = []
    run: list[VibrationBlock] = []
    run_len = 0

    def flush():
        if len(run) == 1:
            out.append(run[0])
        elif run:
            a = run[0]
            arrays = {name: (np.concatenate([getattr(b, name) for b in run])
                             if len(getattr(a, name)) else np.zeros(0)) for name in VIBRATION_ARRAYS}
            out.append(VibrationBlock(stamp_ns=a.stamp_ns, first_index=a.first_index,
                                      sample_rate=a.sample_rate, eccentric_moment=a.eccentric_moment,
                                      frame_id=a.frame_id, **arrays))
        run.clear()

    for b in blocks:
        if run and not (_mergeable(b) and _continues(run[0], run_len, run[-1], b, stamp_tolerance_ns)):
            flush()
            run_len = 0
        if not run and not _mergeable(b):
            out.append(b)
            continue
        run.append(b)
        run_len += len(b)
    flush()
    return out


# --------------------------------------------------------------------------- SoilStiffness
# Little-endian CDR of SoilStiffness, laid out from the message definition itself (so a field
# added to SoilStiffness.msg and StiffnessEstimate needs nothing here): after the header (stamp
# sec int32, nanosec uint32, frame_id string), the fields in message order; a primitive is
# aligned to its size, a string is a uint32 length (bytes + NUL, 4-aligned), its bytes and the
# NUL. Offsets count from the end of the 4-byte encapsulation header.
_PRIMITIVES = {"bool": "?", "int8": "b", "uint8": "B", "int16": "h", "uint16": "H", "int32": "i",
               "uint32": "I", "int64": "q", "uint64": "Q", "float32": "f", "float64": "d"}


class _SoilLayout:
    """The message's fields after the header as runs of primitives between its strings:
    ``runs[k]`` (a getter of their values, as a tuple) comes before ``strings[k]``, the last run
    after the last string; ``codes`` the struct code of every field (``s`` for a string)."""

    def __init__(self, fielddefs):
        self.codes: list[tuple[str, str]] = []
        self.strings: list[str] = []
        names: list[list[str]] = [[]]
        for name, (_, (typ, _)) in fielddefs[1:]:   # after the header
            if typ == "string":
                self.strings.append(name)
                names.append([])
                self.codes.append((name, "s"))
            else:
                names[-1].append(name)
                self.codes.append((name, _PRIMITIVES[typ]))
        self.runs = [_tuple_getter(run) for run in names]
        self.fields = [n for run in names for n in run]
        self._structs: dict[tuple[int, ...], struct.Struct] = {}

    def encode(self, e) -> bytes:
        """CDR bytes of the message for the record ``e`` (attributes: stamp_ns, frame_id and
        every field)."""
        sec, nsec = divmod(int(e.stamp_ns), 1_000_000_000)
        frame = e.frame_id.encode()
        texts = [getattr(e, name).encode() for name in self.strings]
        key = (len(frame), *map(len, texts))
        st = self._structs.get(key)
        if st is None:
            st = self.struct_for(key[0], key[1:])
            if len(self._structs) < 1024:
                self._structs[key] = st
        args = [_CDR_LE, sec, nsec, len(frame) + 1, frame]
        for run, text in zip(self.runs, texts):
            args += run(e)
            args += (len(text) + 1, text)
        args += self.runs[-1](e)
        return st.pack(*args)

    def struct_for(self, frame_len: int, string_lens: tuple[int, ...]) -> struct.Struct:
        """The whole message (encapsulation header included) for a frame_id and strings of
        these byte lengths (without NUL)."""
        fmt, pos = ["<4siiI", f"{frame_len}sx"], 13 + frame_len
        lens = iter(string_lens)
        for _, code in self.codes:
            size = 4 if code == "s" else struct.calcsize(code)
            pad = -pos % size
            fmt.append(f"{pad}x" if pad else "")
            pos += pad
            if code == "s":
                n = next(lens)
                fmt.append(f"I{n}sx")
                pos += 5 + n
            else:
                fmt.append(code)
                pos += size
        return struct.Struct("".join(fmt))


def _tuple_getter(names: list[str]):
    """Getter of the attributes ``names`` of an object as a tuple (also for 0 or 1 name)."""
    if len(names) > 1:
        return operator.attrgetter(*names)
    return (lambda e: (getattr(e, names[0]),)) if names else (lambda e: ())


@lru_cache(maxsize=1)
def _soil_layout() -> _SoilLayout:
    """The layout of SoilStiffness (built from its definition on first use)."""
    return _SoilLayout(typestore().fielddefs[STIFFNESS][1])


def _encode_stiffness_fast(e: StiffnessEstimate) -> bytes:
    return _soil_layout().encode(e)


def encode_stiffness(e: StiffnessEstimate) -> bytes:
    """CDR bytes of the SoilStiffness message for ``e``: byte for byte what rosbags'
    ``serialize_cdr(to_message(e))`` gives (tested), packed with struct instead of building the
    message objects. Values rosbags would not take either (out-of-range integers, wrong
    types) raise ``ValueError`` as :func:`serialize`."""
    try:
        return _encode_stiffness_fast(e)
    except (struct.error, TypeError, ValueError, OverflowError, AttributeError):
        pass  # let the generic path produce the same bytes or its own clear error
    return _serialize_generic(e, STIFFNESS)


# --------------------------------------------------------------------------- generic messages
def _header(stamp_ns: int, frame_id: str):
    t = typestore().types
    sec, nsec = split_stamp(stamp_ns)
    return t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
                                    frame_id=frame_id)


def to_message(record) -> Any:
    """A rosbags message object for a streams record (VibrationBlock, StiffnessEstimate, ...)."""
    msgtype = RECORD_TYPES.get(type(record))
    if msgtype is None:
        raise TypeError(f"no message type for {type(record).__name__}")
    cls = typestore().types[msgtype]
    kwargs = {}
    frame_id = getattr(record, "frame_id", "")
    for f in fields(record):
        if f.name in ("stamp_ns", "frame_id"):
            continue
        v = getattr(record, f.name)
        if isinstance(v, np.ndarray):
            v = np.ascontiguousarray(v, dtype=bool if v.dtype == bool else np.float64)
        elif isinstance(v, (bool, np.bool_)):
            v = bool(v)
        elif isinstance(v, (int, np.integer)):
            v = int(v)
        elif isinstance(v, (float, np.floating)):
            v = float(v)
        kwargs[f.name] = v
    return cls(header=_header(record.stamp_ns, frame_id), **kwargs)


def from_message(msg, msgtype: str | None = None):
    """The streams record for a rosbags message object of one of the roller_twin_msgs types."""
    msgtype = msgtype or msg.__msgtype__
    cls = _TYPE_RECORDS.get(msgtype)
    if cls is None:
        raise TypeError(f"no streams record for message type {msgtype}")
    stamp = join_stamp(msg.header.stamp.sec, msg.header.stamp.nanosec)
    kwargs = {"stamp_ns": stamp}
    for f in fields(cls):
        if f.name == "stamp_ns":
            continue
        if f.name == "frame_id":
            if "frame_id" in [x.name for x in fields(cls)]:
                kwargs["frame_id"] = msg.header.frame_id
            continue
        if hasattr(msg, f.name):
            v = getattr(msg, f.name)
        else:   # a field newer than the message: its default
            v = f.default_factory() if f.default is MISSING else f.default
        if isinstance(v, np.ndarray):
            v = v.astype(bool) if f.name == "in_contact" else v.astype(float)
        kwargs[f.name] = v
    return cls(**kwargs)


def encode_fix(fix: GnssFix) -> bytes:
    """CDR bytes of the sensor_msgs/NavSatFix message for ``fix``."""
    t = typestore().types
    cov = np.ascontiguousarray(fix.position_covariance, dtype=np.float64).ravel()
    if cov.size != 9:
        raise ValueError(f"position_covariance needs 9 values, got {cov.size}")
    msg = t[FIX](header=_header(fix.stamp_ns, fix.frame_id),
                 status=t["sensor_msgs/msg/NavSatStatus"](status=int(fix.status), service=int(fix.service)),
                 latitude=float(fix.latitude), longitude=float(fix.longitude),
                 altitude=float(fix.altitude), position_covariance=cov,
                 position_covariance_type=int(fix.position_covariance_type))
    return bytes(typestore().serialize_cdr(msg, FIX))


def decode_fix(data) -> GnssFix:
    """GnssFix from CDR bytes of a sensor_msgs/NavSatFix (raises CdrError on bad bytes)."""
    try:
        msg = typestore().deserialize_cdr(data, FIX)
    except Exception as exc:  # rosbags raises assorted errors on bad bytes
        raise CdrError(f"cannot decode {FIX}: {exc}") from None
    return GnssFix(stamp_ns=join_stamp(msg.header.stamp.sec, msg.header.stamp.nanosec),
                   latitude=float(msg.latitude), longitude=float(msg.longitude),
                   altitude=float(msg.altitude), status=int(msg.status.status),
                   service=int(msg.status.service),
                   position_covariance=np.asarray(msg.position_covariance, float).copy(),
                   position_covariance_type=int(msg.position_covariance_type),
                   frame_id=msg.header.frame_id)


def serialize(record) -> tuple[str, bytes]:
    """(message type, CDR bytes) for a streams record."""
    if isinstance(record, GnssFix):
        return FIX, encode_fix(record)
    if isinstance(record, VibrationBlock):
        return VIBRATION, encode_vibration(record)
    if type(record) is StiffnessEstimate:
        return STIFFNESS, encode_stiffness(record)
    msgtype = RECORD_TYPES.get(type(record))
    if msgtype is None:
        raise TypeError(f"no message type for {type(record).__name__}")
    return msgtype, _serialize_generic(record, msgtype)


def _serialize_generic(record, msgtype: str) -> bytes:
    """CDR bytes through rosbags' generated serializer."""
    try:
        return bytes(typestore().serialize_cdr(to_message(record), msgtype))
    except (struct.error, TypeError, ValueError, OverflowError) as exc:
        raise ValueError(f"cannot serialize {type(record).__name__} as {msgtype}: {exc}") from None


def deserialize(msgtype: str, data, definition: str = ""):
    """Streams record from CDR bytes of one of the roller_twin_msgs types.

    ``definition``: the schema text the bag embeds for the topic (``TopicInfo.definition``);
    a bag recorded with another version of the message is decoded with its own schema."""
    if msgtype == VIBRATION:
        return decode_vibration(data)
    if msgtype not in _TYPE_RECORDS:
        raise TypeError(f"no streams record for message type {msgtype}")
    try:
        msg = store_for(msgtype, definition).deserialize_cdr(data, msgtype)
    except Exception as exc:  # noqa: BLE001 - rosbags raises assorted errors on bad bytes
        raise CdrError(f"cannot decode {msgtype}: {exc}") from None
    return from_message(msg, msgtype)
