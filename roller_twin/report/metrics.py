"""Accuracy and operating metrics of a run: soil-stiffness estimates against the twin's truth.

Pure numpy. Truth comes from the sample-aligned TwinTruth stream, estimates from SoilStiffness
(both as :mod:`roller_twin.streams` records). Each estimate is compared with the mean true ks over
exactly the samples it analysed (``first_sample_index`` … ``+ sample_count``), so a step in the
soil inside a cycle is compared fairly. Relative errors are (estimate − truth) / truth.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np

from ..streams import STATUS, ExcitationCommand, StiffnessEstimate, TruthBlock, VibrationBlock

__all__ = ["TruthSeries", "MethodError", "RunMetrics", "truth_series", "method_errors", "run_metrics",
           "METHODS", "pct"]

# published ks first, then every method's own result
METHODS = ("ks", "ks_regression", "ks_harmonic", "ks_model_fit")


@dataclass
class TruthSeries:
    """Truth on a contiguous sample grid starting at ``first_index`` (NaN where no truth was seen)."""

    first_index: int
    sample_rate: float
    ks: np.ndarray
    cs: np.ndarray
    travel_distance: np.ndarray
    in_contact: np.ndarray      # float: 1 in contact, 0 separated, NaN unknown
    stamp0_ns: int = 0          # stamp of sample ``first_index``

    def index_of(self, stamp_ns: int) -> int:
        """Sample index at a time stamp (ns) of the run."""
        return self.first_index + int(round((stamp_ns - self.stamp0_ns) * self.sample_rate / 1e9))

    def window(self, start: int, count: int) -> slice:
        a = max(0, start - self.first_index)
        b = max(a, min(len(self.ks), start + count - self.first_index))
        return slice(a, b)

    def mean_ks(self, start: int, count: int) -> float:
        w = self.ks[self.window(start, count)]
        w = w[np.isfinite(w)]
        return float(w.mean()) if len(w) else math.nan

    def distance_at(self, index: int) -> float:
        i = index - self.first_index
        if 0 <= i < len(self.travel_distance):
            return float(self.travel_distance[i])
        return math.nan


def truth_series(blocks: Iterable[TruthBlock]) -> TruthSeries:
    """Assemble TwinTruth blocks (any order, gaps allowed) into one sample-indexed series."""
    blocks = sorted((b for b in blocks if len(b)), key=lambda b: b.first_index)
    if not blocks:
        empty = np.zeros(0)
        return TruthSeries(0, math.nan, empty, empty, empty, empty)
    first = blocks[0].first_index
    end = max(b.first_index + len(b) for b in blocks)
    n = end - first
    out = {k: np.full(n, np.nan) for k in ("ks", "cs", "travel_distance", "in_contact")}
    for b in blocks:
        s = slice(b.first_index - first, b.first_index - first + len(b))
        out["ks"][s] = b.ks
        out["cs"][s] = b.cs
        if len(b.travel_distance) == len(b):
            out["travel_distance"][s] = b.travel_distance
        if len(b.in_contact) == len(b):
            out["in_contact"][s] = np.asarray(b.in_contact, dtype=float)
    return TruthSeries(first, blocks[0].sample_rate, **out, stamp0_ns=blocks[0].stamp_ns)


@dataclass
class MethodError:
    """Relative-error statistics of one ks method over a run (valid, finite estimates only)."""

    method: str
    count: int
    mape_pct: float          # mean |relative error|, %
    worst_pct: float         # largest |relative error|, %
    bias_pct: float          # mean relative error, %
    p95_pct: float           # 95th percentile of |relative error|, %
    reason: str = ""         # why there are no statistics (count 0, NaN): one line


def _no_stats_reason(estimates, ok: np.ndarray, est: np.ndarray, true: np.ndarray) -> str:
    """Why a method has no estimate to compare with the truth."""
    if not len(estimates):
        return "no estimates"
    if not ok.any():
        return f"no valid estimate ({len(estimates)} estimates, none valid)"
    if not (ok & np.isfinite(est)).any():
        return f"no finite value among the {int(ok.sum())} valid estimates"
    return "no truth ks > 0 over the samples the valid estimates analysed"


def method_errors(estimates: Sequence[StiffnessEstimate], truth: TruthSeries,
                  methods: Sequence[str] = METHODS, valid_only: bool = True) -> list[MethodError]:
    """Per-method ks error statistics against the truth averaged over each analysed interval.
    A method without a comparable estimate, or whose relative errors overflow (a truth ks so
    small, e.g. 1e-300 N/m, that no relative error means anything), has NaN statistics and
    the reason."""
    true = np.array([truth.mean_ks(e.first_sample_index, e.sample_count) for e in estimates], dtype=float)
    ok = np.array([bool(e.valid) or not valid_only for e in estimates], dtype=bool)
    result = []
    for m in methods:
        est = np.array([getattr(e, m) for e in estimates], dtype=float)
        sel = ok & np.isfinite(est) & np.isfinite(true) & (true > 0)
        if not sel.any():
            result.append(MethodError(m, 0, math.nan, math.nan, math.nan, math.nan,
                                      _no_stats_reason(estimates, ok, est, true)))
            continue
        with np.errstate(over="ignore", invalid="ignore"):
            rel = (est[sel] - true[sel]) / true[sel] * 100.0
        if not np.isfinite(rel).all():
            result.append(MethodError(m, int(sel.sum()), math.nan, math.nan, math.nan, math.nan,
                                      f"relative errors overflow: the truth ks is as low as {true[sel].min():.3g} N/m"))
            continue
        a = np.abs(rel)
        result.append(MethodError(m, int(sel.sum()), float(a.mean()), float(a.max()), float(rel.mean()),
                                  float(np.percentile(a, 95))))
    return result


@dataclass
class RunMetrics:
    """What a roller engineer wants to know about a pass."""

    methods: list[MethodError]
    estimates: int
    valid_estimates: int
    contact_loss_share_cycles: float      # fraction of analysed cycles with any loss of contact
    contact_loss_mean_fraction: float     # mean contact-loss fraction per cycle (estimated)
    contact_loss_share_truth: float       # fraction of samples separated (truth)
    frequency_range_hz: tuple[float, float]          # excitation actually applied (vibration stream)
    commanded_frequency_range_hz: tuple[float, float]
    eccentric_moment_range: tuple[float, float]      # kg*m, commanded
    samples: int
    lost_samples: int
    gaps: int
    distance_m: float
    gap_estimates: int = 0                 # estimates whose status has the GAP bit (lost samples)
    index_restarts: int = 0                # first_index stepping back in recorded order
    extra: dict = field(default_factory=dict)

    def table(self) -> str:
        """Markdown tables: per-method ks accuracy, then the operating summary."""
        lines = ["| method | estimates | MAPE % | worst % | bias % | p95 % |", "|---|---:|---:|---:|---:|---:|"]
        for m in self.methods:
            lines.append(f"| {m.method} | {m.count} | {pct(m.mape_pct)} | {pct(m.worst_pct)} | "
                         f"{pct(m.bias_pct, '+.2f')} | {pct(m.p95_pct)} |")
        fr, cf, em = self.frequency_range_hz, self.commanded_frequency_range_hz, self.eccentric_moment_range
        lines += ["", "| quantity | value |", "|---|---|",
                  f"| distance travelled | {self.distance_m:.1f} m |",
                  f"| estimates (valid) | {self.estimates} ({self.valid_estimates}) |",
                  f"| cycles with loss of contact | {100 * self.contact_loss_share_cycles:.1f} % |",
                  f"| mean contact-loss fraction per cycle | {100 * self.contact_loss_mean_fraction:.2f} % |",
                  f"| time separated (truth) | {100 * self.contact_loss_share_truth:.2f} % |",
                  f"| excitation frequency applied | {fr[0]:.2f} – {fr[1]:.2f} Hz |",
                  f"| excitation frequency commanded | {cf[0]:.2f} – {cf[1]:.2f} Hz |",
                  f"| eccentric moment commanded | {em[0]:.3f} – {em[1]:.3f} kg·m |",
                  f"| samples | {self.samples} |",
                  f"| lost samples (gaps) | {self.lost_samples} ({self.gaps}) |",
                  f"| estimates reporting lost samples (GAP bit) | {self.gap_estimates} |"]
        if self.index_restarts:
            lines.append(f"| sample index restarts (stream restarted or two sources) | {self.index_restarts} |")
        return "\n".join(lines)


def pct(x: float, spec: str = ".2f") -> str:
    """A percentage for a table: ``spec`` up to 1e6, three digits beyond (no 300-digit
    numbers), ``–`` when it is not a number."""
    if x is None or not math.isfinite(x):
        return "–"
    return format(x, spec) if abs(x) < 1e6 else format(x, "+.3g" if spec.startswith("+") else ".3g")


def _range(values) -> tuple[float, float]:
    v = np.asarray([x for x in values if math.isfinite(x)], dtype=float)
    return (float(v.min()), float(v.max())) if len(v) else (math.nan, math.nan)


def stream_gaps(blocks: Sequence[VibrationBlock]) -> tuple[int, int, int]:
    """(samples, lost samples, gaps) of a vibration stream from its first_index sequence, in
    recorded order (as the estimator sees it: not sorted, so two interleaved sources or a
    restart do not hide each other's gaps; see :func:`index_restarts`)."""
    samples = lost = gaps = 0
    expected = None
    for b in blocks:
        if expected is not None and b.first_index > expected:
            lost += b.first_index - expected
            gaps += 1
        samples += len(b)
        expected = b.first_index + len(b)
    return samples, lost, gaps


def index_restarts(blocks: Sequence[VibrationBlock]) -> int:
    """How often first_index steps back in recorded order."""
    n, expected = 0, None
    for b in blocks:
        if expected is not None and b.first_index < expected:
            n += 1
        expected = b.first_index + len(b)
    return n


def run_metrics(estimates: Sequence[StiffnessEstimate], truth: TruthSeries,
                vibration: Sequence[VibrationBlock] = (),
                commands: Sequence[ExcitationCommand] = ()) -> RunMetrics:
    valid = [e for e in estimates if e.valid]
    clf = np.array([e.contact_loss_fraction for e in estimates], dtype=float)
    clf = clf[np.isfinite(clf)]
    sep = truth.in_contact[np.isfinite(truth.in_contact)]
    samples, lost, gaps = stream_gaps(vibration)
    applied = [float(np.min(b.excitation_frequency)) for b in vibration if len(b.excitation_frequency)]
    applied += [float(np.max(b.excitation_frequency)) for b in vibration if len(b.excitation_frequency)]
    dist = truth.travel_distance[np.isfinite(truth.travel_distance)]
    return RunMetrics(
        methods=method_errors(estimates, truth),
        estimates=len(estimates), valid_estimates=len(valid),
        contact_loss_share_cycles=float((clf > 0).mean()) if len(clf) else math.nan,
        contact_loss_mean_fraction=float(clf.mean()) if len(clf) else math.nan,
        contact_loss_share_truth=float(1.0 - sep.mean()) if len(sep) else math.nan,
        frequency_range_hz=_range(applied),
        commanded_frequency_range_hz=_range([c.frequency for c in commands]),
        eccentric_moment_range=_range([c.eccentric_moment for c in commands]),
        samples=samples, lost_samples=lost, gaps=gaps,
        distance_m=float(dist.max() - dist.min()) if len(dist) else math.nan,
        gap_estimates=sum(1 for e in estimates if int(e.status) & STATUS["GAP"]),
        index_restarts=index_restarts(vibration),
    )
