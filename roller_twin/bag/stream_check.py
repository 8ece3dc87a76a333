"""Damage of a vibration stream itself (the reader reports damage of the file), counted per kind
and reported as one line each (README: exit status 3), and the time span the stream covers."""
from __future__ import annotations

import math

from ..streams import VibrationBlock

__all__ = ["StreamCheck", "Span"]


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


class Span:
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
