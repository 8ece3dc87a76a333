"""Fixes and estimates of an IC map from recorded bags (rosbag2 directories or bare .mcap).

:func:`read_job` collects ``sensor_msgs/NavSatFix`` (header stamps) and
``roller_twin_msgs/SoilStiffness`` messages from one or more bags. Problems are collected as
one line each (no fix topic, a topic of another type, undecodable messages, damaged bag parts)
and the input concerned is skipped (or only its bad messages); :class:`~..bag.reader.BagError`
on an unreadable path is one such line too.

An input is read once: a bag given twice, or a bag directory and its own .mcap file, is the
same set of files (compared as resolved files: device and inode, so symlinks and hard links
count), noted in ``JobInput.notes`` and skipped; an input sharing only some files with another
(one file of a split bag and the bag) is a problem line and skipped.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import os
from pathlib import Path
from typing import Sequence

from ..bag.convert import decode_fix
from ..bag.reader import BagError, BagReader
from ..bag.records import read_topics
from ..bag.typestore import FIX, STIFFNESS
from ..streams import GnssFix, StiffnessEstimate
from ..topics import TOPICS

__all__ = ["JobInput", "read_job"]


@dataclass
class JobInput:
    fixes: list[GnssFix] = field(default_factory=list)
    estimates: list[StiffnessEstimate] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    used: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)   # not damage: an input given twice


def _file_ids(reader: BagReader) -> frozenset:
    out = set()
    for f in reader.files:
        try:
            st = os.stat(f)
            out.add((st.st_dev, st.st_ino))
        except OSError:
            out.add(os.path.realpath(f))
    return frozenset(out)


def _seen_before(path, ids: frozenset, seen: dict, job: JobInput) -> bool:
    """Note or report an input whose files were read already (module docstring)."""
    for other, other_ids in seen.items():
        if ids and ids <= other_ids:
            job.notes.append(f"{path}: the same bag as {other}: read once")
            return True
        if ids & other_ids:
            job.problems.append(f"{path}: shares files with {other} but is not the same bag: skipped "
                                "(give the bag directory or its files, not both)")
            return True
    seen[str(path)] = ids
    return False


def read_job(paths: Sequence[str | Path], fix_topic: str = TOPICS["fix"],
             estimate_topic: str = TOPICS["estimate"]) -> JobInput:
    job = JobInput()
    seen: dict[str, frozenset] = {}
    for path in paths:
        try:
            reader = BagReader(path)
        except BagError as exc:
            job.problems.append(f"{exc}: skipped")
            continue
        with reader:
            if _seen_before(path, _file_ids(reader), seen, job):
                continue
            info = reader.topics.get(fix_topic)
            if info is None:
                job.problems.append(f"{path}: no fix topic {fix_topic} (topics: "
                                    f"{', '.join(sorted(reader.topics)) or 'none'}): skipped")
                continue
            if info.msgtype != FIX:
                job.problems.append(f"{path}: {fix_topic} is {info.msgtype}, not {FIX}: skipped")
                continue
            est = reader.topics.get(estimate_topic)
            want, with_estimates = [fix_topic], False
            if est is None:
                job.problems.append(f"{path}: no estimate topic {estimate_topic}: passes only")
            elif est.msgtype != STIFFNESS:
                job.problems.append(f"{path}: {estimate_topic} is {est.msgtype}, not {STIFFNESS}: "
                                    "passes only")
            else:
                want.append(estimate_topic)
                with_estimates = True
            got = read_topics(reader, want, {fix_topic: lambda m: decode_fix(m.data)})
            job.fixes.extend(got.records[fix_topic])
            if with_estimates:
                job.estimates.extend(got.records.get(estimate_topic, []))
            for topic, n in got.undecodable.items():
                if n:
                    job.problems.append(f"{path}: {n} undecodable messages on {topic}: skipped")
            job.problems.extend(reader.problems)
            job.used.append(str(path))
    return job
