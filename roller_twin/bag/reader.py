"""Streaming bag reader: a rosbag2 directory (MCAP or sqlite3 storage) or a bare ``.mcap``.

MCAP files are read front to back, one chunk at a time (memory stays flat), without needing
the summary section, so a file left unfinished by a crash (no summary/footer) or cut short
is read up to its last complete chunk. Damage is *reported*, not raised: a chunk that fails
its CRC or does not decompress is skipped and the reader re-synchronises on the next chunk;
a file that ends inside a record stops there. Each problem is one line in
:attr:`BagReader.problems`. What cannot be read at all (no such path, not a bag, a directory
without metadata.yaml, no MCAP magic) raises :class:`BagError` (an ``OSError``: one-line
message naming the path).

Messages come out in file order (the order they were recorded) as :class:`RawMessage`
(topic, msgtype, log_time ns, CDR bytes); :meth:`BagReader.batches` yields them a chunk at
a time for vectorised decoding. sqlite3 (``.db3``) storage is read through rosbags.
"""
from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator, NamedTuple, Sequence

import yaml

# yaml.safe_load's loader, with libyaml's parser when PyYAML has it (same data, faster)
_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

__all__ = ["BagReader", "BagError", "RawMessage", "TopicInfo", "MCAP_MAGIC"]

MCAP_MAGIC = b"\x89MCAP0\r\n"
_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 1, 2, 3, 4, 5, 6
_OP_MESSAGE_INDEX, _OP_CHUNK_INDEX, _OP_STATISTICS, _OP_METADATA, _OP_METADATA_INDEX, _OP_DATA_END = \
    7, 8, 11, 12, 13, 15
_COMPRESSIONS = ("", "zstd", "lz4")
_READ_BLOCK = 1 << 20
_KNOWN = set(range(1, 0x10))


class BagError(OSError):
    """A bag cannot be opened or read at all."""


class RawMessage(NamedTuple):
    topic: str
    msgtype: str
    log_time: int       # ns, receive (record) time
    data: bytes         # CDR, as published


@dataclass
class TopicInfo:
    """A topic of the bag: type, embedded definition (ros2msg text, may be ''), counts."""

    name: str
    msgtype: str
    definition: str = ""
    encoding: str = "ros2msg"
    serialization: str = "cdr"
    count: int | None = None          # from metadata/summary; None when unknown (unfinished bag)
    qos: str = ""                     # offered_qos_profiles YAML text, as stored
    type_hash: str = ""


@dataclass
class _Channel:
    topic: str
    schema_id: int
    encoding: str
    metadata: dict


def _decompress(data: bytes, compression: str, size: int, partial: bool = False) -> bytes:
    """MCAP chunk data decompressed to its ``size`` bytes; ``partial``: data cut short (a file
    that ends inside a chunk), decompressed as far as it goes."""
    if compression == "":
        return data
    if compression == "zstd":
        import zstandard
        if partial:
            return zstandard.ZstdDecompressor().decompressobj().decompress(data)
        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame
        if partial:
            return lz4.frame.LZ4FrameDecompressor().decompress(data)
        return lz4.frame.decompress(data)
    raise ValueError(f"unsupported chunk compression {compression!r}")


def _str(buf, pos: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", buf, pos)
    end = pos + 4 + n
    if end > len(buf):
        raise struct.error("string runs past the record")
    return bytes(buf[pos + 4:end]).decode("utf-8", "replace"), end


def _map(buf, pos: int) -> tuple[dict, int]:
    (n,) = struct.unpack_from("<I", buf, pos)
    end = pos + 4 + n
    pos += 4
    out = {}
    while pos < end:
        k, pos = _str(buf, pos)
        v, pos = _str(buf, pos)
        out[k] = v
    return out, end


@dataclass
class _McapFile:
    """Sequential reader of one MCAP file (records, chunks, damage reports)."""

    path: Path
    problems: list[str]
    schemas: dict = field(default_factory=dict)     # id -> (name, encoding, text)
    channels: dict = field(default_factory=dict)    # id -> _Channel
    summary_counts: dict | None = None              # channel id -> count (from statistics)
    time_range: tuple[int, int] | None = None       # (first, last) log time (from statistics)
    metadata_index: list | None = None              # [(name, offset)] of metadata records (summary)

    def __post_init__(self):
        try:
            self.fh = open(self.path, "rb")
        except OSError as exc:
            raise BagError(f"cannot open {self.path}: {exc.strerror}") from None
        self.size = self.path.stat().st_size
        magic = self.fh.read(8)
        if magic != MCAP_MAGIC:
            self.fh.close()
            raise BagError(f"{self.path} is not an MCAP file (bad magic bytes)")
        self.pos = 8
        self.complete = False
        self._read_summary()

    # -- summary (optional: only for topic lists/counts up front; reading never needs it)
    def _read_summary(self) -> None:
        if self.size < 8 + 9 + 20 + 8:
            return
        try:
            self.fh.seek(self.size - 8 - 29)
            tail = self.fh.read(37)
            if tail[-8:] != MCAP_MAGIC or tail[0] != _OP_FOOTER:
                return
            summary_start, _, _ = struct.unpack_from("<QQI", tail, 9)
            if not summary_start or summary_start >= self.size:
                return
            self.fh.seek(summary_start)
            buf = self.fh.read(self.size - 8 - 29 - summary_start)
            counts = {}
            index = []
            pos = 0
            while pos + 9 <= len(buf):
                op, n = struct.unpack_from("<BQ", buf, pos)
                body = memoryview(buf)[pos + 9:pos + 9 + n]
                if op in (_OP_SCHEMA, _OP_CHANNEL):
                    self._record(op, body)
                elif op == _OP_STATISTICS:
                    off = 8 + 2 + 4 + 4 + 4 + 4 + 8 + 8
                    (total,) = struct.unpack_from("<Q", body, 0)
                    if total:
                        self.time_range = struct.unpack_from("<QQ", body, off - 16)
                    (m,) = struct.unpack_from("<I", body, off)
                    for cid, cnt in struct.iter_unpack("<HQ", body[off + 4:off + 4 + m]):
                        counts[cid] = cnt
                elif op == _OP_METADATA_INDEX:
                    (offset, _), name = struct.unpack_from("<QQ", body, 0), _str(body, 16)[0]
                    index.append((name, offset))
                pos += 9 + n
            self.summary_counts = counts
            self.metadata_index = index
        except (struct.error, OSError, ValueError):
            self.summary_counts = None  # a damaged summary is ignored: the data section is read
        finally:
            self.fh.seek(8)

    def _record(self, op: int, body) -> None:
        if op == _OP_SCHEMA:
            (sid,) = struct.unpack_from("<H", body, 0)
            name, p = _str(body, 2)
            enc, p = _str(body, p)
            (n,) = struct.unpack_from("<I", body, p)
            self.schemas[sid] = (name, enc, bytes(body[p + 4:p + 4 + n]).decode("utf-8", "replace"))
        elif op == _OP_CHANNEL:
            cid, sid = struct.unpack_from("<HH", body, 0)
            topic, p = _str(body, 4)
            enc, p = _str(body, p)
            meta, p = _map(body, p)
            self.channels[cid] = _Channel(topic, sid, enc, meta)

    # -- data section
    def _read(self, n: int) -> bytes:
        return self.fh.read(n)

    def _resync(self, start: int) -> int | None:
        """Offset of the next plausible chunk record after ``start`` (None: none found)."""
        self.fh.seek(start)
        base = start
        carry = b""
        while True:
            block = self.fh.read(_READ_BLOCK)
            if not block:
                return None
            buf = carry + block
            i = 0
            while True:
                i = buf.find(b"\x06", i)
                if i < 0 or i + 9 + 44 > len(buf):
                    break
                (n,) = struct.unpack_from("<Q", buf, i + 1)
                at = base - len(carry) + i
                if 40 <= n <= self.size - at - 9:
                    t0, t1, usize, _, clen = struct.unpack_from("<QQQII", buf, i + 9)
                    if clen <= 4 and t0 <= t1 and usize < (1 << 31) and i + 9 + 40 + clen <= len(buf):
                        comp = bytes(buf[i + 9 + 32:i + 9 + 32 + clen])
                        (dlen,) = struct.unpack_from("<Q", buf, i + 9 + 32 + clen)
                        if comp.decode("ascii", "replace") in _COMPRESSIONS and n == 40 + clen + dlen:
                            return at
                i += 1
            carry = buf[-64:]
            base += len(block)

    def chunks(self) -> Iterator[list[tuple[int, int, bytes]]]:
        """Yield lists of (channel id, log_time, data), one list per chunk (or run of loose
        messages), in file order. Damage is appended to ``problems``."""
        loose: list = []
        self.fh.seek(self.pos)
        while True:
            at = self.fh.tell()
            head = self._read(9)
            if len(head) == 0:
                self.problems.append(f"{self.path.name}: ends at byte {at} without a footer "
                                     "(recording was not closed; see `roller-twin recover`)")
                break
            if len(head) < 9:
                self.problems.append(f"{self.path.name}: truncated at byte {at + len(head)} "
                                     "(file cut inside a record header)")
                break
            op, n = struct.unpack("<BQ", head)
            left = self.size - at - 9
            if n > left or op == 0 or 0x10 <= op < 0x80:
                nxt = self._resync(at + 1)
                if nxt is None:
                    if n > left and op == _OP_CHUNK:
                        self.fh.seek(at + 9)
                        msgs = self._partial_chunk(self.fh.read(left), at)
                        if msgs:
                            if loose:
                                yield loose
                                loose = []
                            yield msgs
                    elif n > left and op in _KNOWN:
                        self.problems.append(f"{self.path.name}: truncated at byte {self.size} (the record "
                                             f"at byte {at} needs {n} bytes, {left} left)")
                    else:
                        self.problems.append(f"{self.path.name}: corrupt data at byte {at}; nothing "
                                             "readable after it")
                    break
                self.problems.append(f"{self.path.name}: corrupt data at byte {at}; skipped to the next "
                                     f"chunk at byte {nxt}")
                self.fh.seek(nxt)
                continue
            if op == _OP_CHUNK:
                if loose:
                    yield loose
                    loose = []
                body = self._read(n)
                msgs = self._chunk(body, at)
                if msgs is None:
                    continue
                if msgs:
                    yield msgs
            elif op == _OP_MESSAGE:
                body = self._read(n)
                if len(body) < 22:
                    self.problems.append(f"{self.path.name}: damaged message record at byte {at} skipped")
                    continue
                cid, _, log_time, _ = struct.unpack_from("<HIQQ", body, 0)
                loose.append((cid, log_time, body[22:]))
                if len(loose) >= 4096:
                    yield loose
                    loose = []
            elif op in (_OP_SCHEMA, _OP_CHANNEL):
                body = self._read(n)
                try:
                    self._record(op, memoryview(body))
                except struct.error:
                    self.problems.append(f"{self.path.name}: damaged {'schema' if op == 3 else 'channel'} "
                                         f"record at byte {at} skipped")
            elif op in (_OP_DATA_END, _OP_FOOTER):
                self.complete = True
                break
            else:
                self.fh.seek(n, 1)  # message indexes, attachments, metadata: not needed here
        if loose:
            yield loose

    def _partial_chunk(self, body: bytes, at: int):
        """Messages of a chunk the file ends inside (as far as its data decompresses)."""
        kept = []
        try:
            _, _, usize, _ = struct.unpack_from("<QQQI", body, 0)
            comp, p = _str(body, 28)
            buf = _decompress(body[p + 8:], comp, usize, partial=True)
            kept = self._records(memoryview(buf)[:usize], at, partial=True)
        except Exception as exc:  # noqa: BLE001 - whatever the decompressor says, report it
            self.problems.append(f"{self.path.name}: truncated at byte {self.size} inside the chunk at byte "
                                 f"{at}; its data is unreadable ({exc})")
            return []
        self.problems.append(f"{self.path.name}: truncated at byte {self.size} inside the chunk at byte {at}; "
                             f"kept its first {len(kept)} messages")
        return kept

    def _chunk(self, body: bytes, at: int):
        try:
            _, _, usize, crc = struct.unpack_from("<QQQI", body, 0)
            comp, p = _str(body, 28)
            (clen,) = struct.unpack_from("<Q", body, p)
            data = body[p + 8:p + 8 + clen]
            if len(data) != clen:
                raise ValueError("compressed data shorter than declared")
            buf = _decompress(data, comp, usize)
            if len(buf) != usize:
                raise ValueError(f"decompressed to {len(buf)} bytes, expected {usize}")
            if crc and zlib.crc32(buf) != crc:
                raise ValueError("CRC mismatch")
        except Exception as exc:  # zstd/lz4 raise their own error types on garbage
            self.problems.append(f"{self.path.name}: damaged chunk at byte {at} skipped ({exc})")
            return None
        return self._records(memoryview(buf), at)

    def _records(self, mv: memoryview, at: int, partial: bool = False):
        """(channel, log_time, data) of the message records in decompressed chunk data;
        schema/channel records are registered. A record cut short ends the list."""
        buf = mv
        out = []
        pos, end = 0, len(buf)
        unpack = struct.unpack_from
        try:
            while pos + 9 <= end:
                op, n = unpack("<BQ", buf, pos)
                start = pos + 9
                pos = start + n
                if pos > end:
                    raise ValueError("record runs past the chunk")
                if op == _OP_MESSAGE:
                    cid, _, log_time, _ = unpack("<HIQQ", buf, start)
                    out.append((cid, log_time, bytes(mv[start + 22:pos])))
                elif op in (_OP_SCHEMA, _OP_CHANNEL):
                    self._record(op, mv[start:pos])
        except (struct.error, ValueError) as exc:
            if not partial:
                self.problems.append(f"{self.path.name}: damaged chunk at byte {at} "
                                     f"({exc}); kept its first {len(out)} messages")
        return out

    def metadata_records(self) -> list[tuple[str, dict[str, str]]]:
        """(name, map) of the file's metadata records in file order: through the summary's
        metadata index when there is one, else by walking the top-level records (chunks are
        skipped, not decompressed); a damaged record ends the walk."""
        out = []
        if self.metadata_index:
            for _, offset in self.metadata_index:
                rec = self._metadata_at(offset)
                if rec is not None:
                    out.append(rec)
            return out
        pos = 8
        while pos + 9 <= self.size:
            self.fh.seek(pos)
            op, n = struct.unpack("<BQ", self.fh.read(9))
            if n > self.size - pos - 9 or op in (0, _OP_DATA_END, _OP_FOOTER) or 0x10 <= op < 0x80:
                break
            if op == _OP_METADATA:
                rec = self._metadata_at(pos)
                if rec is not None:
                    out.append(rec)
            pos += 9 + n
        return out

    def _metadata_at(self, offset: int):
        """(name, map) of the metadata record at ``offset``, None if it is not one."""
        try:
            self.fh.seek(offset)
            op, n = struct.unpack("<BQ", self.fh.read(9))
            if op != _OP_METADATA or n > self.size - offset - 9:
                return None
            body = memoryview(self.fh.read(n))
            name, p = _str(body, 0)
            data, _ = _map(body, p)
            return name, data
        except (struct.error, OSError):
            return None

    def close(self) -> None:
        self.fh.close()


def _read_metadata(meta: Path) -> dict:
    """The ``rosbag2_bagfile_information`` mapping of a metadata.yaml (BagError in words)."""
    hint = f"(rebuild it with `roller-twin recover {meta.parent}`)"
    try:
        text = meta.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise BagError(f"{meta}: not a valid rosbag2 metadata file: not UTF-8 text {hint}") from None
    except OSError as exc:
        raise BagError(f"cannot read {meta}: {exc.strerror}") from None
    try:
        doc = yaml.load(text, Loader=_SAFE_LOADER)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise BagError(f"{meta}: not a valid rosbag2 metadata file: not readable as YAML{where} {hint}") from None
    info = doc.get("rosbag2_bagfile_information") if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        raise BagError(f"{meta}: not a valid rosbag2 metadata file: no 'rosbag2_bagfile_information' "
                       f"mapping {hint}")
    return info


class BagReader:
    """Read a bag (rosbag2 directory or bare .mcap) as a stream of raw messages.

    ``topics`` (dict name -> :class:`TopicInfo`) is known up front from metadata.yaml or the
    MCAP summary; for an unfinished bare .mcap it fills in while reading. ``problems``
    collects one-line reports of damage found while reading.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.problems: list[str] = []
        self.topics: dict[str, TopicInfo] = {}
        self.storage = "mcap"
        self.files: list[Path] = []
        self.message_count: int | None = None
        self.start_ns: int | None = None   # earliest / latest log time (metadata or summary; None: unknown)
        self.end_ns: int | None = None
        self.bytes_total = 0
        self.bytes_done = 0
        self.rosbag2_info: dict = {}       # metadata.yaml's rosbag2_bagfile_information ({}: none)
        if not self.path.exists():
            partial = self.path.with_name(self.path.name + ".partial")
            if partial.is_dir():
                raise BagError(f"{self.path}: no such bag, but {partial} holds an unfinished recording: "
                               f"rebuild it with `roller-twin recover {self.path}`")
            raise BagError(f"{self.path}: no such file or directory")
        if self.path.is_dir():
            self._open_directory()
        elif self.path.suffix == ".db3":
            raise BagError(f"{self.path}: a bare .db3 file; pass its bag directory (with metadata.yaml)")
        else:
            self.files = [self.path]
        self.bytes_total = sum(f.stat().st_size for f in self.files if f.exists())
        if self.storage == "mcap" and not self.topics:
            self._topics_from_summary()

    # ------------------------------------------------------------------ opening
    def _open_directory(self) -> None:
        meta = self.path / "metadata.yaml"
        if not meta.exists():
            mcaps = sorted(self.path.glob("*.mcap"))
            hint = (f"; it holds {mcaps[0].name}: read that file directly or rebuild the metadata with "
                    f"`roller-twin recover {self.path}`") if mcaps else ""
            raise BagError(f"{self.path}: no metadata.yaml, not a rosbag2 bag directory{hint}")
        info = _read_metadata(meta)
        self.rosbag2_info = info
        what = "the file list"
        try:
            self.storage = str(info.get("storage_identifier", "mcap"))
            rel = [str(r) for r in (info.get("relative_file_paths") or [])]
            what = "message_count"
            self.message_count = int(info.get("message_count", 0) or 0)
            what = "starting_time / duration"
            start, dur = info.get("starting_time"), info.get("duration")
            if self.message_count and isinstance(start, dict) and isinstance(dur, dict):
                self.start_ns = int(start["nanoseconds_since_epoch"])
                self.end_ns = self.start_ns + int(dur["nanoseconds"])
            for k, t in enumerate(info.get("topics_with_message_count") or []):
                what = f"topic entry {k + 1}"
                tm = t["topic_metadata"]
                qos = tm.get("offered_qos_profiles", "")
                self.topics[str(tm["name"])] = TopicInfo(
                    str(tm["name"]), str(tm["type"]), serialization=tm.get("serialization_format", "cdr"),
                    count=int(t.get("message_count", 0) or 0),
                    qos=qos if isinstance(qos, str) else yaml.safe_dump(qos),
                    type_hash=str(tm.get("type_description_hash", "") or ""))
        except (KeyError, TypeError, ValueError, AttributeError):
            raise BagError(f"{meta}: not a valid rosbag2 metadata file: {what} is missing or malformed "
                           f"(rebuild it with `roller-twin recover {self.path}`)") from None
        if info.get("compression_mode"):
            raise BagError(f"{self.path}: rosbag2 {info['compression_mode']}-compressed bags are not "
                           "supported (decompress with `ros2 bag convert`)")
        if self.storage not in ("mcap", "sqlite3"):
            raise BagError(f"{self.path}: storage {self.storage!r} is not supported (mcap or sqlite3)")
        self.files = [self.path / r for r in rel]
        missing = [f.name for f in self.files if not f.exists()]
        if missing:
            self.problems.append(f"{self.path}: storage file(s) missing: {', '.join(missing)}")
            self.files = [f for f in self.files if f.exists()]
        if not self.files:
            raise BagError(f"{self.path}: none of the bag's storage files exist")

    def _topics_from_summary(self) -> None:
        for f in self.files:
            mf = _McapFile(f, [])
            try:
                self._merge_topics(mf, counts=mf.summary_counts)
                if mf.summary_counts is not None:
                    self.message_count = (self.message_count or 0) + sum(mf.summary_counts.values())
                if mf.time_range is not None:
                    t0, t1 = mf.time_range
                    self.start_ns = t0 if self.start_ns is None else min(self.start_ns, t0)
                    self.end_ns = t1 if self.end_ns is None else max(self.end_ns, t1)
            finally:
                mf.close()

    def _merge_topics(self, mf: _McapFile, counts: dict | None = None) -> None:
        for cid, ch in mf.channels.items():
            name, enc, text = mf.schemas.get(ch.schema_id, ("", "", ""))
            info = self.topics.get(ch.topic)
            if info is None:
                info = self.topics[ch.topic] = TopicInfo(ch.topic, name or "?", count=None,
                                                         qos=ch.metadata.get("offered_qos_profiles", ""),
                                                         type_hash=ch.metadata.get("topic_type_hash", ""))
                if counts is not None:
                    info.count = counts.get(cid, 0)
            if not info.definition and text:
                info.definition, info.encoding = text, enc
            info.serialization = ch.encoding or info.serialization

    # ------------------------------------------------------------------ reading
    def batches(self, topics: Sequence[str] | None = None) -> Iterator[list[RawMessage]]:
        """Yield the bag's messages (only ``topics`` if given) a chunk at a time, file order."""
        wanted = set(topics) if topics is not None else None
        if self.storage == "sqlite3":
            yield from self._sqlite_batches(wanted)
            return
        for f in self.files:
            mf = _McapFile(f, self.problems)
            try:
                done_before = self.bytes_done
                names: dict[int, tuple[str, str] | None] = {}
                for chunk in mf.chunks():
                    self.bytes_done = done_before + mf.fh.tell()
                    out = []
                    for cid, log_time, data in chunk:
                        nm = names.get(cid, False)
                        if nm is False:
                            nm = self._channel_name(mf, cid, names)
                        if nm is None or (wanted is not None and nm[0] not in wanted):
                            continue
                        out.append(RawMessage(nm[0], nm[1], log_time, data))
                    if out:
                        yield out
                self.bytes_done = done_before + mf.size
            finally:
                mf.close()

    def _channel_name(self, mf: _McapFile, cid: int, names: dict):
        ch = mf.channels.get(cid)
        if ch is None:
            self.problems.append(f"{mf.path.name}: messages on channel {cid}, whose definition is in a "
                                 "damaged part of the file, were skipped")
            names[cid] = None
            return None
        self._merge_topics(mf)
        name = mf.schemas.get(ch.schema_id, ("?", "", ""))[0] or self.topics[ch.topic].msgtype
        names[cid] = (ch.topic, name)
        return names[cid]

    def messages(self, topics: Sequence[str] | None = None) -> Iterator[RawMessage]:
        """The bag's messages one by one (see :meth:`batches`)."""
        for batch in self.batches(topics):
            yield from batch

    def _sqlite_batches(self, wanted) -> Iterator[list[RawMessage]]:
        from rosbags.rosbag2 import Reader
        from rosbags.rosbag2.errors import ReaderError

        try:
            with Reader(self.path) as reader:
                conns = [c for c in reader.connections if wanted is None or c.topic in wanted]
                for c in reader.connections:
                    info = self.topics.get(c.topic)
                    if info is not None and not info.definition and c.msgdef.data:
                        info.definition = c.msgdef.data
                batch = []
                for c, t, raw in reader.messages(connections=conns):
                    batch.append(RawMessage(c.topic, c.msgtype, t, bytes(raw)))
                    if len(batch) >= 4096:
                        yield batch
                        batch = []
                if batch:
                    yield batch
        except ReaderError as exc:
            self.problems.append(f"{self.path}: {exc}")

    def metadata_record(self, name: str) -> dict[str, str] | None:
        """The last MCAP metadata record called ``name`` in the bag's files (None: none, or not
        MCAP storage)."""
        if self.storage != "mcap":
            return None
        found = None
        for f in self.files:
            try:
                mf = _McapFile(f, [])
            except BagError:
                continue
            try:
                for rec_name, data in mf.metadata_records():
                    if rec_name == name:
                        found = data
            finally:
                mf.close()
        return found

    def close(self) -> None:
        pass

    def __enter__(self) -> "BagReader":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
