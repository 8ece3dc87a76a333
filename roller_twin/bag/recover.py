"""Recover a bag left unfinished (recorder killed, disk full, file cut short).

A bag whose writer died has an MCAP file without summary/footer and no ``metadata.yaml``
(``ros2 bag info`` refuses it). :func:`recover_bag` reads every readable chunk (see
:mod:`roller_twin.bag.reader`: damaged chunks are skipped and reported), writes a complete
MCAP with the same topics, definitions, QoS and message times, and a fresh
``metadata.yaml``. The original file is kept next to it as ``*.mcap.unfinished`` unless
``keep_original=False``. (``ros2 bag reindex`` rebuilds only metadata.yaml, and only when
the MCAP itself is intact; this works on damaged files too.)
"""
from __future__ import annotations

import shutil
from dataclasses import dataclass, field
from pathlib import Path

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


def recover_bag(path: str | Path, keep_original: bool = True) -> RecoveryReport:
    """Rebuild ``path`` (a bag directory or a bare .mcap) into a complete rosbag2 bag.

    A directory is repaired in place; a bare ``x.mcap`` becomes the bag directory ``x/``
    next to it. Raises :class:`BagError` when nothing at all can be read.
    """
    path = Path(path)
    if path.is_dir():
        sources = sorted(path.glob("*.mcap"))
        if not sources:
            raise BagError(f"{path}: no .mcap file to recover")
        if len(sources) > 1:
            raise BagError(f"{path}: {len(sources)} .mcap files; recover them one at a time "
                           "(pass the file)")
        src, bag = sources[0], path
    elif path.is_file():
        src, bag = path, path.with_suffix("")
        if bag.exists():
            raise BagError(f"{bag} exists already; move it away to recover {path.name} into it")
    else:
        raise BagError(f"{path}: no such file or directory")

    reader = BagReader(src)  # raises BagError if not an MCAP at all
    tmp = bag.parent / f".{bag.name}.recovering"
    if tmp.exists():
        shutil.rmtree(tmp)
    report = RecoveryReport(bag=bag)
    new_name = f"{bag.name}_0.mcap"
    writer = BagWriter(tmp, flush_period=1e9, file_name=new_name)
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
    except BaseException:
        writer._stream.close()
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    report.problems = [p for p in reader.problems if "without a footer" not in p]
    report.messages = writer.message_count
    report.topics = {t: s.count for t, s in writer.topics.items()}
    if report.messages == 0:
        shutil.rmtree(tmp, ignore_errors=True)
        raise BagError(f"{src}: no readable messages" + (f" ({report.problems[0]})" if report.problems else ""))

    bag.mkdir(exist_ok=True)
    if keep_original:
        report.original = src.with_name(src.name + ".unfinished")
        src.replace(report.original)
    else:
        src.unlink()
    (tmp / new_name).replace(bag / new_name)
    (tmp / "metadata.yaml").replace(bag / "metadata.yaml")
    shutil.rmtree(tmp, ignore_errors=True)
    return report
