"""Time ranges of a bag: the ``--start`` / ``--end`` of ``replay``, ``replay-many``, ``map``,
``info`` (and the future ``calibrate``): the one place they are parsed, resolved and applied.

A bound is either seconds from the bag's start (``10``, ``90.5``: the bag's first log time, as
``roller-twin info`` shows it) or an ISO 8601 UTC date and time (``2026-05-12T08:00:00Z``, see
:mod:`roller_twin.utc`). The range is ``[start, end)``; either bound may be left out.
Samples are selected by their own time stamps (sample k of a block at ``stamp + k / rate``),
messages (``info``) by their log times. Pure (no ROS, no numpy import at load time).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from ..utc import NS, format_utc, parse_utc

__all__ = ["TimeBound", "TimeRange", "parse_bound", "cut_block"]


@dataclass(frozen=True)
class TimeBound:
    """Seconds from the bag's start (``seconds``) or an absolute time (``utc_ns``)."""

    text: str
    seconds: float | None = None
    utc_ns: int | None = None

    def resolve(self, bag_start_ns: int | None) -> int:
        """Absolute ns; a relative bound needs the bag's start (ValueError when unknown)."""
        if self.utc_ns is not None:
            return self.utc_ns
        if bag_start_ns is None:
            raise ValueError(f"{self.text!r} is seconds from the bag's start, which is unknown here "
                             "(an unfinished bag): give an ISO 8601 time instead")
        return int(bag_start_ns) + int(round(self.seconds * NS))


def parse_bound(text: str) -> TimeBound:
    """A ``--start`` / ``--end`` value: a number of seconds >= 0 or an ISO 8601 time (ValueError)."""
    text = str(text).strip()
    try:
        seconds = float(text)
    except ValueError:
        return TimeBound(text, utc_ns=parse_utc(text))
    if not (math.isfinite(seconds) and seconds >= 0):
        raise ValueError(f"{text!r}: seconds from the bag's start must be a finite number >= 0")
    return TimeBound(text, seconds=seconds)


@dataclass(frozen=True)
class TimeRange:
    """``[start, end)``; None bounds are open. :meth:`resolve` gives absolute ns for one bag."""

    start: TimeBound | None = None
    end: TimeBound | None = None

    @classmethod
    def parse(cls, start: str | None = None, end: str | None = None) -> "TimeRange":
        return cls(parse_bound(start) if start not in (None, "") else None,
                   parse_bound(end) if end not in (None, "") else None)

    @property
    def active(self) -> bool:
        return self.start is not None or self.end is not None

    def resolve(self, bag_start_ns: int | None) -> tuple[int | None, int | None]:
        """(start ns or None, end ns or None) for a bag starting at ``bag_start_ns``; ValueError
        when the range is empty."""
        lo = self.start.resolve(bag_start_ns) if self.start is not None else None
        hi = self.end.resolve(bag_start_ns) if self.end is not None else None
        if lo is not None and hi is not None and hi <= lo:
            raise ValueError(f"--end {self.end.text} is not after --start {self.start.text} "
                             f"({format_utc(hi)} <= {format_utc(lo)})")
        return lo, hi

    def describe(self, bag_start_ns: int | None) -> str:
        """``from ... to ...`` in UTC (and seconds from the bag's start when known)."""
        lo, hi = self.resolve(bag_start_ns)

        def one(ns):
            rel = f" ({(ns - bag_start_ns) / NS:g} s)" if bag_start_ns is not None else ""
            return format_utc(ns) + rel
        return " ".join(p for p in (f"from {one(lo)}" if lo is not None else "",
                                    f"to {one(hi)}" if hi is not None else "") if p)

    @staticmethod
    def contains(ns: int, lo: int | None, hi: int | None) -> bool:
        return (lo is None or ns >= lo) and (hi is None or ns < hi)


def cut_block(block, lo: int | None, hi: int | None):
    """The samples of a VibrationBlock whose times lie in ``[lo, hi)`` (ns; None: open) as a
    block (first_index and stamp of its first kept sample), the block itself when all are in,
    None when none is. Sample k is at ``stamp + round(k * 1e9 / sample_rate)``."""
    import numpy as np

    n = len(block)
    rate = block.sample_rate
    if n == 0 or not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0):
        return block if TimeRange.contains(block.stamp_ns, lo, hi) else None
    t = block.stamp_ns + np.round(np.arange(n) * (NS / rate)).astype(np.int64)
    keep = np.ones(n, dtype=bool)
    if lo is not None:
        keep &= t >= lo
    if hi is not None:
        keep &= t < hi
    if keep.all():
        return block
    if not keep.any():
        return None
    a, b = int(np.argmax(keep)), n - int(np.argmax(keep[::-1]))
    arrays = {name: getattr(block, name)[a:b] for name in ("drum_acceleration", "frame_acceleration",
                                                             "eccentric_angle", "excitation_frequency",
                                                             "contact_force")
              if len(getattr(block, name)) == n}
    return replace(block, stamp_ns=int(t[a]), first_index=block.first_index + a, **arrays)
