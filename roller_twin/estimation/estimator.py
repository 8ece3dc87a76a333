"""Streaming soil stiffness estimator: RollerVibration records in, SoilStiffness records out.

:class:`SoilStiffnessEstimator` consumes :class:`~roller_twin.streams.VibrationBlock` records of
any size (one sample per message live, thousands per message in a bag) through one code path
and returns one :class:`~roller_twin.streams.StiffnessEstimate` per completed analysis
interval: ``window.cycles`` excitation cycles (segmented where the eccentric angle wraps,
:mod:`.segmentation`), or a fixed ``window.duration``. Every decision is taken at a sample
index, never at a block boundary, so the estimates are bit-identical however the samples are
split into blocks.

Per block: check it (:mod:`.blocks`), check continuity, split it into runs of good samples,
append each run to the :class:`~.buffer.SampleBuffer` and walk through the run's events in
index order (cycle starts, the excitation-off guard); every completed window goes through the
interval pipeline (:func:`.interval.analyse_interval`) and the publish step (:mod:`.publish`).

After a step of the soil into loss of contact the drum reaches its new limit cycle within a
few cycles while its mean height still settles, so consecutive cycles differ and the two-cycle
windows are not periodic (invalid) for several cycles more. Such an interval is analysed again
alone and published when it agrees with its context cycle analysed alone
(``window.single_cycle_agreement``, :meth:`SoilStiffnessEstimator._single_cycles`). The
transient seen in the intervals before is carried, decaying, into the uncertainty of the next
ones (:class:`.uncertainty.TransientMemory`).

Continuity and bad data (the estimator never raises on data):

- lost samples (``first_index`` jump), ``first_index`` going back, a stamp off the
  ``first_index / sample_rate`` time line by more than ``stamp_tolerance``, or a changed sample
  rate *break* the stream: the unfinished interval is reported invalid (GAP, with the reason) and
  segmentation restarts after the break (no estimate spans a gap).
- non-finite samples (NaN/inf) break the stream the same way (BAD_SAMPLES); a run of them gives
  one invalid record.
- a malformed block (channel length mismatch, non-positive sample rate, ...) is rejected whole,
  counted in :attr:`stats`, and reported in an invalid record (BAD_SAMPLES) with the reason.
- an empty or all-NaN frame channel means "no frame sensor": see ``frame.missing``.
- no revolution of the eccentric within ``1 / min_frequency`` (excitation off): an invalid
  LOW_AMPLITUDE record per such stretch.

The mount model of the frame term (``frame.use: fused``, :mod:`.mount`) is renewed before every
analysed interval from the calibration of all intervals before it: the mounts' rubber changes
with temperature and wear over minutes, the calibration's memory (``frame.mount_memory``
intervals) sets how fast the estimate follows, and renewing it every interval keeps it causal
and independent of how the samples arrive.

Units: SI; input accelerations positive up (REP 103); ks N/m, cs N*s/m.
"""
from __future__ import annotations

import math
import statistics
from collections import deque

import numpy as np

from ..model.machine import DD138, MachineParams
from ..params import Param
from ..streams import STATUS, StiffnessEstimate, VibrationBlock
from .blocks import block_columns, block_problem
from .buffer import SampleBuffer
from .config import ESTIMATOR_PARAMS, EstimatorConfig, split_params
from .impact import ImpactMemory
from .interval import IntervalPrior, analyse_interval, warm_up
from .mount import MountCalibrator
from .pooling import StiffnessPooler
from .publish import failed_interval, publish, regression_published
from .segmentation import wrap_starts
from .uncertainty import TransientMemory

__all__ = ["ESTIMATOR_PARAMS", "EstimatorConfig", "SoilStiffnessEstimator", "split_params", "Param"]

_STAT_NAMES = ("blocks_in", "samples_in", "empty_blocks", "rejected_blocks", "rejected_samples",
               "bad_samples", "gaps", "lost_samples", "timestamp_jumps", "index_restarts",
               "rate_changes", "saturated_samples", "no_frame_samples", "excitation_off",
               "estimates_out", "valid_out", "invalid_out")


class _Pending:
    """An invalid stretch not yet reported (merged with following breaks until good data)."""

    def __init__(self, first: int, count: int, status: int, bad: int, reason: str, stamp: int):
        self.first, self.count, self.status, self.bad = first, count, status, bad
        self.reasons = [reason] if reason else []
        self.stamp = stamp

    def reason(self) -> str:
        reasons = list(dict.fromkeys(self.reasons))
        if self.bad:
            reasons.append(f"{self.bad} non-finite sample(s) (NaN/inf)")
        return "; ".join(reasons)


class SoilStiffnessEstimator:
    """Streaming estimator (see module docstring). Deterministic, block-split independent."""

    def __init__(self, config: EstimatorConfig | None = None, machine: MachineParams = DD138):
        self.config = config if config is not None else EstimatorConfig()
        self.machine = machine
        warm_up(self.config, machine)   # compiled kernels loaded now, not on the first interval
        self.reset()

    @classmethod
    def from_params(cls, values: dict) -> "SoilStiffnessEstimator":
        """Build from one flat parameter dict (estimator keys and ``machine.*`` keys)."""
        cfg, machine = split_params(values)
        return cls(cfg, machine)

    # ------------------------------------------------------------------ public API
    def reset(self) -> None:
        """Forget the stream (buffers, time line, calibrations, counters)."""
        cfg = self.config
        self._buf = SampleBuffer()
        self._fs: float | None = None
        self._anchor_stamp = self._anchor_index = 0
        self._next_index: int | None = None
        self._new_segment(0)
        self._pending: _Pending | None = None
        self._cycle_index = 0
        self._analysed = 0                       # analysed intervals (model fit schedule)
        self._soil_mass: float | None = None     # ms identified by the model fit (kg)
        self._residuals: deque = deque(maxlen=16)   # recent harmonic-fit residual ratios
        self._mount = MountCalibrator(self.machine, cfg.frame_mount_prior_uncertainty,
                                      cfg.frame_mount_memory)
        self._pool = StiffnessPooler(cfg.pooling_target_uncertainty, cfg.pooling_max_cycles,
                                     cfg.pooling_consistency_sigma)
        self._stats = dict.fromkeys(_STAT_NAMES, 0)

    @property
    def stats(self) -> dict:
        """Counters: blocks/samples in, empty/rejected blocks, rejected (bad or in rejected
        blocks) samples, gaps and lost samples, timestamp jumps, index restarts, sample-rate
        changes, saturated and frame-less samples, excitation-off stretches, estimates out
        (valid/invalid)."""
        return dict(self._stats)

    def process(self, block: VibrationBlock) -> list[StiffnessEstimate]:
        """Consume one record; return the estimates of every interval it completes."""
        out: list[StiffnessEstimate] = []
        try:
            self._process(block, out)
        except Exception as exc:  # noqa: BLE001 - the contract: never raise on data
            self._internal_error(block, exc, out)
        return out

    def flush(self) -> list[StiffnessEstimate]:
        """End of stream: report the unfinished interval (invalid, 'end of stream')."""
        out: list[StiffnessEstimate] = []
        if self._fs is not None and self._buf.end > self._unreported:
            self._break(0, "end of stream: interval incomplete", out)
        self._emit_pending(out)
        self._buf.clear(self._buf.end)
        self._bounds = []
        self._last_theta = math.nan
        return out

    # ------------------------------------------------------------------ blocks
    def _process(self, block: VibrationBlock, out: list) -> None:
        st = self._stats
        st["blocks_in"] += 1
        problem = block_problem(block)
        if problem is not None:
            self._reject(block, problem, out)
            return
        drum = np.asarray(block.drum_acceleration, dtype=float).reshape(-1)
        n = drum.size
        st["samples_in"] += n
        if n == 0:
            st["empty_blocks"] += 1
            return
        fs, first = float(block.sample_rate), int(block.first_index)
        self._continue_time_line(block, fs, first, out)
        self._next_index = first + n
        cols = block_columns(block, drum, self.config.saturation_level)
        st["saturated_samples"] += cols.saturated
        if not cols.has_frame:
            st["no_frame_samples"] += n
        if cols.bad == 0:
            self._good_run(cols.columns, 0, n, out)
            return
        good = cols.good
        edges = np.nonzero(np.diff(good.astype(np.int8)))[0] + 1
        for a, b in zip(np.concatenate(([0], edges)).tolist(), np.concatenate((edges, [n])).tolist()):
            if good[a]:
                self._good_run(cols.columns, a, b, out)
            else:
                st["bad_samples"] += b - a
                st["rejected_samples"] += b - a
                self._break(STATUS["BAD_SAMPLES"], "", out, extra=b - a, bad=b - a)

    def _reject(self, block: VibrationBlock, problem: str, out: list) -> None:
        """A malformed block: one invalid record (or merged into the pending one)."""
        n = _safe_len(block.drum_acceleration)
        st = self._stats
        st["rejected_blocks"] += 1
        st["rejected_samples"] += n
        st["samples_in"] += n
        reason = f"block rejected: {problem}"
        if self._fs is None:
            self._emit_pending(out)
            out.append(self._record(_safe_int(block.first_index), n, failed_interval(
                STATUS["BAD_SAMPLES"], reason), stamp=_safe_int(block.stamp_ns)))
            return
        self._break(STATUS["BAD_SAMPLES"], reason, out, extra=n,
                    stamp_hint=_safe_int(block.stamp_ns))
        try:
            first = int(block.first_index)
        except (TypeError, ValueError):
            first = None
        if self._next_index is not None and first == self._next_index:
            self._next_index = first + n
        else:
            self._fs = None  # unusable time line: re-anchor on the next good block

    def _internal_error(self, block, exc: Exception, out: list) -> None:
        """What raised on a block is reported as an invalid record, never raised."""
        n = _safe_len(getattr(block, "drum_acceleration", None))
        self._stats["rejected_blocks"] += 1
        self._stats["rejected_samples"] += n
        what = ("block rejected: unreadable data" if isinstance(exc, (TypeError, ValueError))
                else "internal error on block")
        before = len(out)
        stamp = _safe_int(getattr(block, "stamp_ns", 0))
        self._break(STATUS["BAD_SAMPLES"], f"{what}: {exc!r}", out, extra=n, stamp_hint=stamp)
        self._emit_pending(out)
        if len(out) == before:   # nothing pending to attach it to: report it on its own
            out.append(self._record(self._unreported, 0, failed_interval(
                STATUS["BAD_SAMPLES"], f"{what}: {exc!r}"), stamp=stamp))
        self._fs = None

    def _continue_time_line(self, block: VibrationBlock, fs: float, first: int, out: list) -> None:
        """Anchor the time line on the first block; break the stream where a block does not
        continue it (rate change, index restart, lost samples, timestamp jump)."""
        if self._fs is None:
            self._new_anchor(block, fs, first)
            return
        st = self._stats
        why = None
        if abs(fs - self._fs) > 1e-9 * self._fs:
            st["rate_changes"] += 1
            why = f"sample rate changed from {self._fs:g} to {fs:g} Hz"
        elif first < self._next_index:
            st["index_restarts"] += 1
            why = (f"first_index went back from {self._next_index} to {first} "
                   "(stream restart or duplicate)")
        elif first > self._next_index:
            lost = first - self._next_index
            st["gaps"] += 1
            st["lost_samples"] += lost
            why = f"{lost} lost sample(s) before index {first}"
        else:
            jump = int(block.stamp_ns) - self._time_ns(first)
            if abs(jump) > self.config.stamp_tolerance * 1e9:
                st["timestamp_jumps"] += 1
                why = f"timestamp jump of {jump * 1e-6:.3f} ms at index {first}"
        if why is not None:
            self._break(STATUS["GAP"], why, out)
            self._emit_pending(out)
            self._new_anchor(block, fs, first)

    def _new_anchor(self, block: VibrationBlock, fs: float, first: int) -> None:
        self._fs = fs
        self._anchor_stamp = int(block.stamp_ns)
        self._anchor_index = first
        self._buf.clear(first)
        self._new_segment(first)

    def _new_segment(self, first: int) -> None:
        """Segmentation restarts at absolute index ``first`` (nothing before it is reported)."""
        self._unreported = first   # first sample not yet in any record
        self._win_start = first    # time mode: start of the current window
        self._bounds: list[int] = []   # cycle starts of the segment still needed
        self._next_est = 0         # index into _bounds of the next interval's first cycle
        self._last_theta = math.nan
        self._transient = TransientMemory()   # transient of the segment, decaying
        self._impact = ImpactMemory(self.config.compensation_impact_memory)  # declared filter (.impact)
        self._not_periodic_before = False   # the last analysed window was not periodic

    # ------------------------------------------------------------------ segmentation
    def _good_run(self, columns: tuple, a: int, b: int, out: list) -> None:
        """Store samples a:b of the block (all finite) and analyse every window they complete."""
        self._emit_pending(out)
        buf = self._buf
        e0 = buf.end - a   # absolute index of block row 0
        buf.append(columns, a, b)
        theta = columns[2]
        if self.config.window_mode == "time":
            length = max(int(round(self.config.window_duration * self._fs)), 3)
            while buf.end - self._win_start >= length:
                self._analyse(self._win_start, self._win_start, self._win_start + length, out)
                self._win_start += length
                buf.drop_before(self._win_start)
            self._last_theta = float(theta[b - 1])
            return
        wraps = (wrap_starts(theta[a:b], self._last_theta) + (e0 + a)).tolist()
        self._last_theta = float(theta[b - 1])
        self._cycles(wraps, e0 + b, out)

    def _cycles(self, wraps: list, end: int, out: list) -> None:
        """Walk the cycle starts ``wraps`` (absolute, stored samples up to ``end``) in order;
        a stretch of 1 / min_frequency without one (excitation off) breaks the segment."""
        max_len = int(math.ceil(self._fs / self.config.min_frequency))
        k = 0
        while True:
            start = self._bounds[-1] if self._bounds else self._unreported
            guard = start + max_len       # no revolution up to this sample: excitation off
            nxt = wraps[k] if k < len(wraps) else end
            if guard < nxt and guard < end:
                self._stats["excitation_off"] += 1
                self._break(STATUS["LOW_AMPLITUDE"],
                            f"no eccentric revolution within {max_len / self._fs:.3g} s "
                            f"(excitation off or below min_frequency "
                            f"{self.config.min_frequency:g} Hz)", out, at=guard + 1)
                self._emit_pending(out)
                while k < len(wraps) and wraps[k] <= guard + 1:
                    k += 1   # wrap detection restarts after the break
                if guard + 1 == end:
                    self._last_theta = math.nan
                continue
            if k >= len(wraps):
                return
            self._boundary(nxt, out)
            k += 1

    def _boundary(self, index: int, out: list) -> None:
        """A revolution starts at absolute ``index``: analyse the interval it completes."""
        B = self._bounds
        if not B:
            self._unreported = index  # lead-in (partial revolution) is not analysed
            self._buf.drop_before(index)
        B.append(index)
        C, N = self.config.window_context_cycles, self.config.window_cycles
        j = self._next_est = max(self._next_est, C)
        if len(B) > j + N:
            self._interval(B[j - C], B[j], B[j + N], out)
            keep = j + N - C
            self._buf.drop_before(B[keep])
            del B[:keep]
            self._next_est = j + N - keep

    # ------------------------------------------------------------------ analysis
    def _interval(self, w0: int, i0: int, i1: int, out: list) -> None:
        """Analyse interval i0 .. i1 with its context from w0 and publish its estimate; where
        that window is not periodic in loss of contact, the interval alone may stand in
        (:meth:`_single_cycles`)."""
        res = self._run(w0, i0, i1)
        not_periodic = _valid_fit(res) and res.diagnostics.not_periodic
        if (self.config.window_single_cycle_agreement > 0.0 and i0 > w0 and not_periodic
                and self._not_periodic_before
                and not res.fields["status"] & STATUS["JUMP_MODE"]):
            res = self._single_cycles(w0, i0, i1, res)
        self._not_periodic_before = not_periodic
        self._emit(res, i0, i1, out)

    def _single_cycles(self, w0: int, i0: int, i1: int, res):
        """The analysis to publish for interval i0 .. i1 whose window w0 .. i1 (``res``) is not
        periodic: after a step into loss of contact the drum reaches its new limit cycle within
        a few cycles while its mean height still settles on the soil, so consecutive cycles,
        each periodic in itself, differ (the re-contact impact shifts) and no fit spans two of
        them. The interval and its context are then analysed alone (one window each, no
        context); the interval's analysis is published when both lose contact, both are
        valid and their ks agree, |ks_1 - ks_0| <= a sqrt(sigma_r1^2 + sigma_r0^2) (random
        1-sigmas; a = ``window.single_cycle_agreement``): a transient within a cycle, which a
        one-cycle window cannot see, changes ks from one cycle to the next, a soil does not.
        Otherwise ``res`` (invalid) stands."""
        one = self._run(i0, i0, i1, learn=False)
        before = self._run(w0, w0, i0, learn=False)
        if not (_valid(one) and _valid(before)):
            return res
        f1, f0 = one.fields, before.fields
        s1, s0 = one.diagnostics.ks_noise_std, before.diagnostics.ks_noise_std
        if (f1["contact_loss_fraction"] > 0.0 and f0["contact_loss_fraction"] > 0.0
                and abs(f1["ks"] - f0["ks"])
                <= self.config.window_single_cycle_agreement * math.hypot(s1, s0)):
            return one
        return res

    def _run(self, w0: int, i0: int, i1: int, learn: bool = True):
        """:class:`.interval.IntervalResult` (a str: the failure's reason) of window w0 .. i1
        (interval i0 .. i1); ``learn``: one of the stream's analyses (the model-fit schedule,
        what later intervals use from it), else a second look at its samples."""
        cfg = self.config
        every = cfg.model_fit_every
        prior = IntervalPrior(
            soil_mass=self._soil_mass,
            residual_reference=(statistics.median(self._residuals)
                                if len(self._residuals) >= 2 else None),
            mount_impedance=self._mount.impedance if cfg.frame_use == "fused" else None,
            run_model_fit=learn and every > 0 and self._analysed % every == 0,
            impact=self._impact)
        try:
            res = analyse_interval(self._buf.window(w0, i1), i0 - w0, self._fs, cfg,
                                   self.machine, prior)
        except (ValueError, FloatingPointError, np.linalg.LinAlgError) as exc:
            return f"analysis failed: {exc}"
        if learn:
            self._learn(res)
        return res

    def _emit(self, res, i0: int, i1: int, out: list) -> None:
        """Publish the analysis ``res`` of interval i0 .. i1 (a str: the analysis failed) with
        the transient carried from the intervals before (:class:`.uncertainty.TransientMemory`)."""
        if isinstance(res, str):
            self._pool.clear()
            values = failed_interval(STATUS["FIT_POOR"], res)
        else:
            f = res.fields   # the decay rate from a valid interval's cs and md + ms
            mass = self.machine.drum_mass + f.get("soil_mass", math.nan)
            cs = f.get("cs", math.nan) if f["valid"] else math.nan
            carried = self._transient.carried(i1, self._fs, cs, mass)
            values = publish(res, self._pool, carried)
            self._transient.update(carried, res.diagnostics.ks_transient_std, i1)
        out.append(self._record(i0, i1 - i0, values))
        self._unreported = i1

    def _analyse(self, w0: int, i0: int, i1: int, out: list) -> None:
        """Analyse window w0 .. i1 (interval i0 .. i1) and publish its estimate (time mode)."""
        self._emit(self._run(w0, i0, i1), i0, i1, out)

    def _learn(self, res) -> None:
        """Keep what later intervals use: residual ratio, mount measurement, identified ms,
        the re-contact impulse behind a declared drum filter."""
        self._analysed += 1
        d = res.diagnostics
        if math.isfinite(d.residual_ratio):
            self._residuals.append(d.residual_ratio)
        if d.mount_calibrates:
            self._mount.update(d.mount_impedance, d.mount_impedance_std)
        if d.identified_soil_mass is not None and self.config.model_fit_carry_soil_mass:
            self._soil_mass = float(d.identified_soil_mass)
        if d.impact is not None:
            self._impact.update(d.impact)

    # ------------------------------------------------------------------ records
    def _time_ns(self, index: int) -> int:
        return self._anchor_stamp + int(round((index - self._anchor_index) * 1e9 / self._fs))

    def _record(self, first: int, count: int, values: dict, stamp: int | None = None
                ) -> StiffnessEstimate:
        fs = self._fs
        if stamp is None:
            stamp = self._time_ns(first + count) if fs else 0
        est = StiffnessEstimate(stamp_ns=int(stamp), cycle_index=self._cycle_index,
                                duration=(count / fs) if fs else math.nan,
                                first_sample_index=max(int(first), 0), sample_count=int(count),
                                **values)
        self._cycle_index += 1
        st = self._stats
        st["estimates_out"] += 1
        st["valid_out" if est.valid else "invalid_out"] += 1
        return est

    def _emit_pending(self, out: list) -> None:
        p = self._pending
        if p is not None:
            self._pending = None
            out.append(self._record(p.first, p.count, failed_interval(p.status, p.reason()),
                                    stamp=p.stamp))

    def _break(self, status: int, reason: str, out: list, extra: int = 0, bad: int = 0,
               stamp_hint: int | None = None, at: int | None = None) -> None:
        """End the segment at absolute ``at`` (default: after the stored samples): the
        unreported samples before it (plus ``extra`` unusable ones after it) become one
        invalid record, merged with a pending one when no good sample came in between."""
        buf = self._buf
        at = buf.end if at is None else at
        count = at - self._unreported
        p = self._pending
        if p is not None and count == 0:
            p.count += extra
            p.status |= status
            p.bad += bad
            if reason:
                p.reasons.append(reason)
            if self._fs:
                p.stamp = self._time_ns(p.first + p.count)
        else:
            self._emit_pending(out)
            if count + extra > 0 or status & STATUS["GAP"]:
                first = self._unreported
                stamp = (self._time_ns(first + count + extra) if self._fs
                         else (stamp_hint or 0))
                self._pending = _Pending(first, count + extra, status, bad, reason, stamp)
        self._pool.clear()
        end = at + extra
        buf.drop_before(end)
        self._new_segment(end)


def _valid_fit(res) -> bool:
    """Whether an analysis (an IntervalResult, or a str: it failed) reached the publish rule."""
    return not isinstance(res, str) and res.fit is not None


def _valid(res) -> bool:
    """Whether an analysis is valid (and its loop regression published)."""
    return _valid_fit(res) and regression_published(res.fields)


def _safe_len(x) -> int:
    if x is None:
        return 0
    try:
        return len(np.asarray(x).reshape(-1))
    except Exception:  # noqa: BLE001
        return 0


def _safe_int(x) -> int:
    try:
        return int(x)
    except (TypeError, ValueError, OverflowError):
        return 0
