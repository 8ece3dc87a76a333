"""Fixes and estimates of an IC map from recorded bags (rosbag2 directories or bare .mcap).

:func:`read_job` collects ``sensor_msgs/NavSatFix`` (header stamps) and
``roller_twin_msgs/SoilStiffness`` messages from one or more bags. Problems are collected as
one line each (no fix topic, a topic of another type, undecodable messages, damaged bag parts)
and the input concerned is skipped (or only its bad messages); :class:`~..bag.reader.BagError`
on an unreadable path is one such line too.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from ..bag.convert import CdrError, decode_fix, deserialize
from ..bag.reader import BagError, BagReader
from ..bag.typestore import FIX, STIFFNESS
from ..streams import GnssFix, StiffnessEstimate

__all__ = ["JobInput", "read_job", "DEFAULT_FIX_TOPIC", "DEFAULT_ESTIMATE_TOPIC"]

DEFAULT_FIX_TOPIC = "/roller/fix"
DEFAULT_ESTIMATE_TOPIC = "/roller/soil_stiffness"


@dataclass
class JobInput:
    fixes: list[GnssFix] = field(default_factory=list)
    estimates: list[StiffnessEstimate] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    used: list[str] = field(default_factory=list)


def read_job(paths: Sequence[str | Path], fix_topic: str = DEFAULT_FIX_TOPIC,
             estimate_topic: str = DEFAULT_ESTIMATE_TOPIC) -> JobInput:
    job = JobInput()
    for path in paths:
        try:
            reader = BagReader(path)
        except BagError as exc:
            job.problems.append(f"{exc}: skipped")
            continue
        with reader:
            info = reader.topics.get(fix_topic)
            if info is None:
                job.problems.append(f"{path}: no fix topic {fix_topic} (topics: "
                                    f"{', '.join(sorted(reader.topics)) or 'none'}): skipped")
                continue
            if info.msgtype != FIX:
                job.problems.append(f"{path}: {fix_topic} is {info.msgtype}, not {FIX}: skipped")
                continue
            est = reader.topics.get(estimate_topic)
            want = [fix_topic]
            if est is None:
                job.problems.append(f"{path}: no estimate topic {estimate_topic}: passes only")
            elif est.msgtype != STIFFNESS:
                job.problems.append(f"{path}: {estimate_topic} is {est.msgtype}, not {STIFFNESS}: "
                                    "passes only")
            else:
                want.append(estimate_topic)
            bad = {fix_topic: 0, estimate_topic: 0}
            for msg in reader.messages(want):
                try:
                    if msg.topic == fix_topic:
                        job.fixes.append(decode_fix(msg.data))
                    else:   # decoded with the bag's own schema (older message versions read too)
                        job.estimates.append(deserialize(STIFFNESS, msg.data,
                                                         reader.topics[msg.topic].definition))
                except (CdrError, TypeError, ValueError):
                    bad[msg.topic] += 1
            for topic, n in bad.items():
                if n:
                    job.problems.append(f"{path}: {n} undecodable messages on {topic}: skipped")
            job.problems.extend(reader.problems)
            job.used.append(str(path))
    return job
