"""Column store of the samples of the current stream segment (absolute sample indices).

The front end (:mod:`.estimator`) appends every good run of samples whole, the analysis reads
windows of it by absolute index, and samples no window needs any more are dropped from the
front. Dropping only moves an offset (rows are compacted when room runs out), so the cost per
cycle does not grow with the stream.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["FLOAT_COLUMNS", "BOOL_COLUMNS", "SampleBuffer", "Window"]

FLOAT_COLUMNS = ("drum", "frame", "theta", "freq", "m0e0")   # m/s^2 (up), rad, Hz, kg*m
BOOL_COLUMNS = ("frame_ok", "sat")                          # frame sample present, saturated


class Window(NamedTuple):
    """Views of one analysis window's samples (rows ``w0 .. i1`` of the stream)."""

    drum: np.ndarray
    frame: np.ndarray
    theta: np.ndarray
    freq: np.ndarray
    m0e0: np.ndarray
    frame_ok: np.ndarray
    sat: np.ndarray


class SampleBuffer:
    """Rows ``off .. off + n`` of the column arrays hold absolute samples ``base .. base + n``."""

    def __init__(self, capacity: int = 4096):
        self.cap = capacity
        self.cols = [np.empty(capacity) for _ in FLOAT_COLUMNS]
        self.cols += [np.empty(capacity, dtype=bool) for _ in BOOL_COLUMNS]
        self.n = 0
        self.off = 0
        self.base = 0

    @property
    def end(self) -> int:
        """Absolute index one past the last stored sample."""
        return self.base + self.n

    def clear(self, base: int) -> None:
        """Drop everything; the next sample stored has absolute index ``base``."""
        self.n, self.off, self.base = 0, 0, base

    def _room(self, m: int) -> None:
        """Make room for m more rows after the stored ones (compact, grow when needed)."""
        if self.off + self.n + m <= self.cap:
            return
        o, n = self.off, self.n
        while n + m > self.cap:
            self.cap *= 2
        for k, arr in enumerate(self.cols):
            if arr.size != self.cap:
                new = np.empty(self.cap, dtype=arr.dtype)
                new[:n] = arr[o:o + n]
                self.cols[k] = new
            else:
                arr[:n] = arr[o:o + n]
        self.off = 0

    def append(self, columns: tuple, a: int, b: int) -> None:
        """Append rows a:b of ``columns`` (in the order FLOAT_COLUMNS, BOOL_COLUMNS; an array
        per column, or one value for every row)."""
        m = b - a
        self._room(m)
        k = self.off + self.n
        for arr, src in zip(self.cols, columns):
            arr[k:k + m] = src[a:b] if isinstance(src, np.ndarray) else src
        self.n += m

    def drop_before(self, index: int) -> None:
        """Forget the samples before absolute ``index`` (clears all when index >= end)."""
        if index >= self.end:
            self.clear(index)
            return
        k = index - self.base
        if k > 0:
            self.off += k
            self.n -= k
            self.base += k

    def window(self, a: int, b: int) -> Window:
        """Views of absolute samples a .. b (all stored)."""
        i, j = a - self.base + self.off, b - self.base + self.off
        return Window._make([arr[i:j] for arr in self.cols])
