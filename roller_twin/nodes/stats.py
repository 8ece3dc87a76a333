"""Small running statistics for node diagnostics (rates, gaps, latency percentiles) and the
diagnostic_msgs conversion. Times in s. No ROS node logic here."""
from __future__ import annotations

import math
from collections import deque

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

__all__ = ["Window", "IndexTracker", "diagnostic_array", "OK", "WARN", "ERROR"]

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


_EDGES = np.concatenate([[-np.inf], np.logspace(-7, 3, 1001), [np.inf]])  # s, 0.1 us .. 1000 s, 2.3 % bins


class Window:
    """The last ``size`` values of a quantity (exact percentiles), plus a whole-run log
    histogram (percentiles to 2.3 %, exact maximum) for long runs."""

    def __init__(self, size: int = 20000):
        self.values: deque[float] = deque(maxlen=size)
        self.count = 0
        self._hist = np.zeros(len(_EDGES) - 1, dtype=np.int64)
        self.max_all = -math.inf

    def add(self, value: float) -> None:
        if math.isfinite(value):
            self.values.append(value)
            self.count += 1
            self._hist[int(np.searchsorted(_EDGES, value, side="right")) - 1] += 1
            if value > self.max_all:
                self.max_all = value

    def percentile_all(self, q: float) -> float:
        """Whole-run percentile: geometric middle of its histogram bin (within 1.2 %; values
        at or below 0.1 us count as 0), never above the maximum."""
        if not self.count:
            return math.nan
        k = int(np.searchsorted(np.cumsum(self._hist), q / 100.0 * self.count))
        k = min(k, len(self._hist) - 1)
        lo, hi = _EDGES[k], _EDGES[k + 1]
        mid = 0.0 if not np.isfinite(lo) or lo <= 0 else (float(np.sqrt(lo * hi)) if np.isfinite(hi) else lo)
        return float(min(mid, self.max_all))

    def summary_all(self, prefix: str, scale: float = 1.0, unit: str = "") -> dict[str, float]:
        """{prefix_all_p50, prefix_all_p99, prefix_all_max} over the whole run (times ``scale``)."""
        return {f"{prefix}_all_p50{unit}": self.percentile_all(50) * scale,
                f"{prefix}_all_p99{unit}": self.percentile_all(99) * scale,
                f"{prefix}_all_max{unit}": (self.max_all * scale) if self.count else math.nan}

    def percentile(self, q: float) -> float:
        if not self.values:
            return math.nan
        return float(np.percentile(np.fromiter(self.values, float, len(self.values)), q))

    def summary(self, prefix: str, scale: float = 1.0, unit: str = "") -> dict[str, float]:
        """{prefix_p50, prefix_p99, prefix_max} (times ``scale``)."""
        if not self.values:
            return {f"{prefix}_p50{unit}": math.nan, f"{prefix}_p99{unit}": math.nan,
                    f"{prefix}_max{unit}": math.nan}
        arr = np.fromiter(self.values, float, len(self.values)) * scale
        p50, p99 = np.percentile(arr, [50, 99])
        return {f"{prefix}_p50{unit}": float(p50), f"{prefix}_p99{unit}": float(p99),
                f"{prefix}_max{unit}": float(arr.max())}


class IndexTracker:
    """Continuity of a sample-indexed stream: gaps (first_index jumps), lost samples, restarts."""

    def __init__(self):
        self.next: int | None = None
        self.messages = 0
        self.samples = 0
        self.gaps = 0
        self.lost = 0
        self.restarts = 0

    def add(self, first_index: int, count: int) -> int:
        """Record a block; return the number of samples missing before it (0 if contiguous)."""
        missing = 0
        if self.next is not None:
            if first_index > self.next:
                missing = first_index - self.next
                self.gaps += 1
                self.lost += missing
            elif first_index < self.next:
                self.restarts += 1
        self.next = first_index + count
        self.messages += 1
        self.samples += count
        return missing


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def diagnostic_array(stamp, name: str, level: int, message: str, values: dict,
                     hardware_id: str = "roller_twin") -> DiagnosticArray:
    """One DiagnosticStatus in a DiagnosticArray stamped ``stamp`` (builtin_interfaces/Time)."""
    arr = DiagnosticArray()
    arr.header.stamp = stamp
    status = DiagnosticStatus(level=level, name=name, message=message, hardware_id=hardware_id)
    status.values = [KeyValue(key=str(k), value=_fmt(v)) for k, v in values.items()]
    arr.status = [status]
    return arr
