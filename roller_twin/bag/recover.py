"""Recover a bag left unfinished (recorder killed, disk full, file cut short).

A bag whose writer died has an MCAP file without summary/footer and no ``metadata.yaml``
(``ros2 bag info`` refuses it). :func:`recover_bag` reads every readable chunk (see
:mod:`roller_twin.bag.reader`: damaged chunks are skipped and reported), writes a complete
MCAP with the same topics, definitions, QoS and message times, and a fresh
``metadata.yaml``. The original file is kept next to it as ``*.mcap.unfinished`` unless
``keep_original=False``. A recording killed while running is ``DIR.partial``
(:mod:`roller_twin.nodes.recorder`); ``recover DIR`` makes ``DIR`` of it. (``ros2 bag reindex`` rebuilds only metadata.yaml, and only when
the MCAP itself is intact; this works on damaged files too.)
"""
from __future__ import annotations

import shutil
from dataclasses import dataclass, field
from pathlib import Path

from ..output import BAG_FILES, PARTIAL_SUFFIX, prepare_output
from .reader import BagError, BagReader
from .writer import BagWriter

__all__ = ["recover_bag", "RecoveryReport"]


@dataclass
class RecoveryReport:
    bag: Path
    messages: int = 0
    topics: dict[str, int] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)
    original: Path | None = None

    def summary(self) -> str:
        tops = ", ".join(f"{t} ({n})" for t, n in self.topics.items()) or "none"
        return f"recovered {self.messages} messages into {self.bag}: {tops}"


def _sources(path: Path) -> tuple[Path, Path, Path | None]:
    """(unfinished MCAP, bag directory to make, partial directory or None) for ``path``."""
    partial = path.with_name(path.name + PARTIAL_SUFFIX)
    if path.name.endswith(PARTIAL_SUFFIX) and path.is_dir():
        partial, path = path, path.with_name(path.name[:-len(PARTIAL_SUFFIX)])
    elif not path.exists() and partial.is_dir():
        pass
    else:
        partial = None
    if partial is not None:
        if path.exists():
            raise BagError(f"{path} exists already; move it away to recover the recording in {partial}")
        src_dir = partial
    elif path.is_dir():
        src_dir = path
    elif path.is_file():
        bag = path.with_suffix("")
        if bag.exists():
            raise BagError(f"{bag} exists already; move it away to recover {path.name} into it")
        return path, bag, None
    else:
        raise BagError(f"{path}: no such file or directory")
    sources = sorted(src_dir.glob("*.mcap"))
    if not sources:
        raise BagError(f"{src_dir}: no .mcap file to recover")
    if len(sources) > 1:
        raise BagError(f"{src_dir}: {len(sources)} .mcap files; recover them one at a time (pass the file)")
    return sources[0], path, partial


def _recorded_metadata(reader: BagReader):
    """The unfinished file's own ``roller_twin`` record (written early by the recorder), else a
    new one saying only that the bag was recovered."""
    from .metadata import BagMetadata, read_bag_metadata
    md = read_bag_metadata(reader) or BagMetadata()
    md.other = {**md.other, "recovered_by": "roller-twin recover"}
    return md


def recover_bag(path: str | Path, keep_original: bool = True) -> RecoveryReport:
    """Rebuild ``path`` into a complete rosbag2 bag: a bag directory (repaired in place), a
    recording left as ``DIR.partial`` (given as ``DIR`` or ``DIR.partial``: becomes ``DIR``),
    or a bare ``x.mcap`` (becomes the bag directory ``x/`` next to it).

    The new bag is written under a temporary name and renamed into place when complete
    (:mod:`roller_twin.output`); the unfinished file is kept as ``*.mcap.unfinished`` (inside
    the bag directory; beside a bare file) unless ``keep_original=False``. Raises
    :class:`BagError` when nothing at all can be read.
    """
    src, bag, partial = _sources(Path(path))
    reader = BagReader(src)  # raises BagError if not an MCAP at all
    in_place = partial is None and src.parent == bag
    out = prepare_output(bag, overwrite=in_place, kind="dir", replace_only=BAG_FILES)
    report = RecoveryReport(bag=bag)
    new_name = f"{bag.name}_0.mcap"
    writer = BagWriter(out.tmp, flush_period=1e9, file_name=new_name, metadata=_recorded_metadata(reader))
    try:
        for batch in reader.batches():
            for m in batch:
                if m.topic not in writer.topics:
                    info = reader.topics[m.topic]
                    writer.add_topic(m.topic, m.msgtype, qos=info.qos or None,
                                     definition=info.definition or None, rihs01=info.type_hash or None)
                writer.write(m.topic, m.log_time, m.data)
        writer.custom_data["recovered_from"] = src.name
        writer.close()
        report.problems = [p for p in reader.problems if "without a footer" not in p]
        report.messages = writer.message_count
        report.topics = {t: s.count for t, s in writer.topics.items()}
        if report.messages == 0:
            raise BagError(f"{src}: no readable messages" + (f" ({report.problems[0]})" if report.problems else ""))
        if keep_original and src.parent != bag.parent:    # inside the bag (directory or partial)
            kept = out.tmp / (src.name + ".unfinished")
            src.replace(kept)
            report.original = bag / kept.name
        out.commit()
    except BaseException:
        try:
            writer.close()
        except Exception:  # noqa: BLE001 - discarded anyway
            pass
        if report.original is not None and (out.tmp / report.original.name).exists():
            (out.tmp / report.original.name).replace(src)   # put the unfinished file back
            report.original = None
        out.discard()
        raise
    if keep_original and report.original is None:          # a bare file: kept beside the new bag
        report.original = src.with_name(src.name + ".unfinished")
        src.replace(report.original)
    elif not keep_original and src.exists():
        src.unlink()
    if partial is not None:
        shutil.rmtree(partial, ignore_errors=True)
    return report
