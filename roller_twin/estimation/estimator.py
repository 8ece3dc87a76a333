"""Streaming soil stiffness estimator: RollerVibration records in, SoilStiffness records out.

:class:`SoilStiffnessEstimator` consumes :class:`~roller_twin.streams.VibrationBlock` records of
any size (one sample per message live, thousands per message in a bag) and returns one
:class:`~roller_twin.streams.StiffnessEstimate` per completed analysis interval: ``window.cycles``
excitation cycles (segmented where the eccentric angle wraps), or a fixed ``window.duration``.
Every decision is taken at a sample index, never at a block boundary, so the estimates are
bit-identical however the samples are split into blocks.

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

Published ks/cs pool the latest consistent valid intervals where one is not precise enough
(:mod:`.pooling`); the frame term of the contact force comes from a mount model calibrated on
the measured frame (:mod:`.mount`, ``frame.use``).

Units: SI; input accelerations positive up (REP 103); ks N/m, cs N*s/m.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import MISSING, fields

import numpy as np

from ..model.machine import DD138, MachineParams
from ..params import Param
from ..streams import STATUS, StiffnessEstimate, VibrationBlock
from .analysis import analyse_interval, analyse_windows, core_matches, prior_soil_mass, warm_up
from .config import ESTIMATOR_PARAMS, EstimatorConfig, split_params
from .cycles import wrap_starts
from .mount import MountCalibrator
from .pooling import StiffnessPooler
from .preprocess import block_problem

__all__ = ["ESTIMATOR_PARAMS", "EstimatorConfig", "SoilStiffnessEstimator", "split_params", "Param"]

_FLOAT_COLS = ("drum", "frame", "theta", "freq", "m0e0")
_BOOL_COLS = ("frame_ok", "sat")
# every StiffnessEstimate field with its default (stamp_ns has none: set by _record)
_FIELD_DEFAULTS = {f.name: (None if f.default is MISSING else f.default)
                   for f in fields(StiffnessEstimate)}
_N_FIELDS = len(_FIELD_DEFAULTS)
assert all(f.default_factory is MISSING for f in fields(StiffnessEstimate))


def _new_estimate(values: dict) -> StiffnessEstimate:
    """StiffnessEstimate(**values) for a dict holding every field in field order (same object
    state as the dataclass __init__, which only assigns them; ~2 us less per record)."""
    est = object.__new__(StiffnessEstimate)
    est.__dict__.update(values)
    return est


class _Buffer:
    """Growable column store of the samples of the current segment (absolute sample indices).

    Rows ``off .. off + n`` of the column arrays hold absolute samples ``base .. base + n``;
    dropping old samples only moves ``off`` (the rows are compacted to 0 when room runs out),
    so the per-cycle cost does not grow with the columns' length.
    """

    def __init__(self):
        self.cap = 4096
        self.cols = {c: np.empty(self.cap) for c in _FLOAT_COLS}
        self.cols.update({c: np.empty(self.cap, dtype=bool) for c in _BOOL_COLS})
        self._seq = tuple(self.cols[c] for c in _FLOAT_COLS + _BOOL_COLS)
        self.n = 0
        self.off = 0   # row of absolute index base
        self.base = 0  # absolute index of row off

    def clear(self, base: int) -> None:
        self.n = 0
        self.off = 0
        self.base = base

    @property
    def end(self) -> int:
        """Absolute index one past the last stored sample."""
        return self.base + self.n

    def _room(self, m: int) -> None:
        """Make room for m more rows after the stored ones (compact, grow when needed)."""
        if self.off + self.n + m <= self.cap:
            return
        o, n = self.off, self.n
        if n + m > self.cap:
            while n + m > self.cap:
                self.cap *= 2
            for c, arr in self.cols.items():
                new = np.empty(self.cap, dtype=arr.dtype)
                new[:n] = arr[o:o + n]
                self.cols[c] = new
            self._seq = tuple(self.cols[c] for c in _FLOAT_COLS + _BOOL_COLS)
        else:
            for arr in self._seq:
                arr[:n] = arr[o:o + n]
        self.off = 0

    def append(self, data: dict, a: int, b: int) -> None:
        m = b - a
        self._room(m)
        k = self.off + self.n
        for c, arr in self.cols.items():
            arr[k: k + m] = data[c][a:b]
        self.n += m

    def append_one(self, values: tuple) -> None:
        """Append one sample: values in the order of _FLOAT_COLS then _BOOL_COLS."""
        self._room(1)
        k = self.off + self.n
        for arr, v in zip(self._seq, values):
            arr[k] = v
        self.n += 1

    def drop_before(self, index: int) -> None:
        k = index - self.base
        if k <= 0:
            return
        k = min(k, self.n)
        self.off += k
        self.n -= k
        self.base += k

    def view(self, a: int, b: int) -> dict:
        i, j = a - self.base + self.off, b - self.base + self.off
        return {c: arr[i:j] for c, arr in self.cols.items()}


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
        """Forget the stream (buffers, time line, counters)."""
        self._buf = _Buffer()
        self._fs: float | None = None
        self._anchor_stamp = 0
        self._anchor_index = 0
        self._next_index: int | None = None
        self._last_theta = math.nan
        self._bounds: list[int] = []
        self._next_est = 0
        self._unreported = 0      # absolute index of the first sample not yet in any record
        self._win_start = 0
        self._pending: dict | None = None
        self._cycle_index = 0
        self._analysed = 0        # analysed intervals (model fit schedule)
        self._soil_mass: float | None = None   # ms identified by the model fit (kg)
        self._residuals: deque = deque(maxlen=16)  # recent harmonic-fit residual ratios
        cfg = self.config
        self._mount = MountCalibrator(self.machine, cfg.frame_mount_prior_uncertainty,
                                      cfg.frame_mount_memory)
        self._mount_k: complex | None = None   # Kc in force (fused: refreshed every epoch)
        self._epoch_start = 0   # analysed-interval count at which the next epoch starts
        self._pool = StiffnessPooler(cfg.pooling_target_uncertainty, cfg.pooling_max_cycles,
                                     cfg.pooling_consistency_sigma, cfg.pooling_noise_factor)
        self._sink = None    # process(sink=): where completed estimates go during a block
        self._cores = None   # .get((w0, i0, i1)): the precomputed kernel part (_precompute)
        self._cores_until = 0   # analysed-interval count up to which _cores holds windows
        self._stats = dict(blocks_in=0, samples_in=0, empty_blocks=0, rejected_blocks=0,
                           rejected_samples=0, bad_samples=0, gaps=0, lost_samples=0,
                           timestamp_jumps=0, index_restarts=0, rate_changes=0,
                           saturated_samples=0, no_frame_samples=0, excitation_off=0,
                           estimates_out=0, valid_out=0, invalid_out=0)

    @property
    def stats(self) -> dict:
        """Counters: blocks/samples in, empty/rejected blocks, rejected (bad or in rejected
        blocks) samples, gaps and lost samples, timestamp jumps, index restarts, sample-rate
        changes, saturated and frame-less samples, excitation-off stretches, estimates out
        (valid/invalid)."""
        return dict(self._stats)

    def process(self, block: VibrationBlock, sink=None) -> list[StiffnessEstimate]:
        """Consume one record; return the estimates of every interval it completes.

        ``sink``: a callable taking a list of estimates. Given, the estimates go to it as they
        complete (in order, a few dozen at a time) instead of into the returned list (empty
        then), so that the caller's output work on a long block overlaps the compiled analyses
        of the block's later intervals, which the helper thread computes meanwhile. What the
        sink raises propagates (the block is then left part-processed)."""
        out: list[StiffnessEstimate] = []
        self._sink = sink
        try:
            self._process(block, out)
        except _SinkError as exc:
            raise exc.error from None
        except Exception as exc:  # noqa: BLE001 - the contract: never raise on data
            n = _safe_len(getattr(block, "drum_acceleration", None))
            self._stats["rejected_blocks"] += 1
            self._stats["rejected_samples"] += n
            what = ("block rejected: unreadable data" if isinstance(exc, (TypeError, ValueError))
                    else "internal error on block")
            before = len(out)
            self._break(STATUS["BAD_SAMPLES"], f"{what}: {exc!r}", out, extra=n,
                        stamp_hint=_safe_int(getattr(block, "stamp_ns", 0)))
            self._emit_pending(out)
            if len(out) == before:   # nothing pending to attach it to: report it on its own
                out.append(self._record(self._unreported, 0,
                                        dict(valid=False, status=STATUS["BAD_SAMPLES"],
                                             reason=f"{what}: {exc!r}"),
                                        stamp=_safe_int(getattr(block, "stamp_ns", 0))))
            self._fs = None
        finally:
            self._sink = None
        if sink is not None and out:
            sink(out)
            return []
        return out

    def _to_sink(self, out: list) -> None:
        """Hand the estimates gathered so far to the caller's sink (see :meth:`process`)."""
        batch = out[:]
        out.clear()
        try:
            self._sink(batch)
        except BaseException as exc:  # noqa: BLE001 - not the data's fault: the caller's
            raise _SinkError(exc) from exc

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

    # ------------------------------------------------------------------ internals
    def _time_ns(self, index: int) -> int:
        return self._anchor_stamp + int(round((index - self._anchor_index) * 1e9 / self._fs))

    def _record(self, first: int, count: int, fields_: dict, stamp: int | None = None
                ) -> StiffnessEstimate:
        fs = self._fs
        if stamp is None:
            stamp = self._time_ns(first + count) if fs else 0
        d = _FIELD_DEFAULTS.copy()   # field order, as StiffnessEstimate.__init__ assigns them
        d["stamp_ns"] = int(stamp)
        d["cycle_index"] = self._cycle_index
        d["duration"] = (count / fs) if fs else math.nan
        d["first_sample_index"] = max(int(first), 0)
        d["sample_count"] = int(count)
        d.update(fields_)
        if len(d) != _N_FIELDS:   # private keys of the analysis (``_residual``, ...)
            d.pop("_residual", None)
            d.pop("_ks_noise_std", None)
            if len(d) != _N_FIELDS:
                for k in [k for k in fields_ if k not in _FIELD_DEFAULTS]:
                    d.pop(k, None)
        est = _new_estimate(d)
        self._cycle_index += 1
        st = self._stats
        st["estimates_out"] += 1
        st["valid_out" if est.valid else "invalid_out"] += 1
        return est

    def _emit_pending(self, out: list) -> None:
        p = self._pending
        if p is None:
            return
        self._pending = None
        reasons = list(dict.fromkeys(p["reasons"]))
        if p["bad"]:
            reasons.append(f"{p['bad']} non-finite sample(s) (NaN/inf)")
        out.append(self._record(p["first"], p["count"],
                                dict(valid=False, status=p["status"], reason="; ".join(reasons)),
                                stamp=p["stamp"]))

    def _break(self, status: int, reason: str, out: list, extra: int = 0, bad: int = 0,
               stamp_hint: int | None = None) -> None:
        """End the segment: the unreported samples (plus ``extra`` unusable ones) become one
        invalid record (merged with a pending one when no good sample came in between)."""
        buf = self._buf
        count = buf.end - self._unreported
        if self._pending is not None and count == 0:
            p = self._pending
            p["count"] += extra
            p["status"] |= status
            p["bad"] += bad
            if reason:
                p["reasons"].append(reason)
            if self._fs:
                p["stamp"] = self._time_ns(p["first"] + p["count"])
        else:
            self._emit_pending(out)
            if count + extra > 0 or status & STATUS["GAP"]:
                first = self._unreported
                stamp = (self._time_ns(first + count + extra) if self._fs
                         else (stamp_hint or 0))
                self._pending = dict(first=first, count=count + extra, status=status, bad=bad,
                                     reasons=[reason] if reason else [], stamp=stamp)
        self._pool.clear()
        end = buf.end + extra
        buf.clear(end)
        self._unreported = end
        self._win_start = end
        self._bounds = []
        self._next_est = 0
        self._last_theta = math.nan

    def _new_anchor(self, block: VibrationBlock, fs: float, first: int) -> None:
        self._fs = fs
        self._anchor_stamp = int(block.stamp_ns)
        self._anchor_index = first
        self._buf.clear(first)
        self._unreported = first
        self._win_start = first
        self._bounds = []
        self._next_est = 0
        self._last_theta = math.nan

    def _process_one(self, block: VibrationBlock, out: list) -> bool:
        """Fast path for the live case: one good, contiguous sample. Returns False (without
        touching any state) when the block needs the general path; same results bit for bit."""
        if self._fs is None:
            return False
        d, th, fq, fr = (block.drum_acceleration, block.eccentric_angle,
                         block.excitation_frequency, block.frame_acceleration)
        nd = np.ndarray
        if not (type(d) is nd and d.shape == (1,) and type(th) is nd and th.shape == (1,)
                and type(fq) is nd and fq.shape == (1,)):
            return False
        if fr is None:
            nf = 0
        elif type(fr) is nd and fr.ndim == 1 and fr.shape[0] <= 1:
            nf = fr.shape[0]
        else:
            return False
        try:
            fs = float(block.sample_rate)
            m0e0 = float(block.eccentric_moment)
            first = int(block.first_index)
            stamp = int(block.stamp_ns)
            x, t, f = float(d[0]), float(th[0]), float(fq[0])
            y = float(fr[0]) if nf else math.nan
        except (TypeError, ValueError, OverflowError):
            return False
        if (fs != self._fs or first != self._next_index or not math.isfinite(m0e0)
                or m0e0 < 0.0 or not (math.isfinite(x) and math.isfinite(t) and math.isfinite(f))):
            return False
        cfg = self.config
        if abs(stamp - self._time_ns(first)) > cfg.stamp_tolerance * 1e9:
            return False
        st = self._stats
        st["blocks_in"] += 1
        st["samples_in"] += 1
        has_frame = math.isfinite(y)
        if not has_frame:
            y = 0.0
            st["no_frame_samples"] += 1
        sat = False
        if cfg.saturation_level > 0:
            lim = 0.999 * cfg.saturation_level
            sat = abs(x) >= lim or (has_frame and abs(y) >= lim)
            st["saturated_samples"] += int(sat)
        self._next_index = first + 1
        self._emit_pending(out)
        buf = self._buf
        values = (x, y, t, f, m0e0, has_frame, sat)
        if cfg.window_mode == "time":
            length = max(int(round(cfg.window_duration * fs)), 3)
            buf.append_one(values)
            if buf.end - self._win_start >= length:
                self._analyse(self._win_start, self._win_start, self._win_start + length, out)
                self._win_start += length
                buf.drop_before(self._win_start)
            self._last_theta = t
            return True
        max_len = int(math.ceil(fs / cfg.min_frequency))
        prev = self._last_theta
        if math.isfinite(prev) and t < prev - math.pi:
            self._boundary(buf.end, out)
            buf.append_one(values)
            self._last_theta = t
            return True
        start = self._bounds[-1] if self._bounds else self._unreported
        buf.append_one(values)
        if start + max_len - (buf.end - 1) <= 0:
            self._stats["excitation_off"] += 1
            self._break(STATUS["LOW_AMPLITUDE"],
                        f"no eccentric revolution within {max_len / fs:.3g} s "
                        f"(excitation off or below min_frequency {cfg.min_frequency:g} Hz)", out)
            self._emit_pending(out)
            self._last_theta = math.nan
            return True
        self._last_theta = t
        return True

    def _process(self, block: VibrationBlock, out: list) -> None:
        if self._process_one(block, out):
            return
        st = self._stats
        st["blocks_in"] += 1
        problem = block_problem(block)
        if problem is not None:
            n = _safe_len(block.drum_acceleration)
            st["rejected_blocks"] += 1
            st["rejected_samples"] += n
            st["samples_in"] += n
            if self._fs is None:
                self._emit_pending(out)
                self._pending_reject(block, problem, n, out)
                return
            self._break(STATUS["BAD_SAMPLES"], f"block rejected: {problem}", out, extra=n,
                        stamp_hint=_safe_int(block.stamp_ns))
            try:
                first = int(block.first_index)
                if self._next_index is not None and first == self._next_index:
                    self._next_index = first + n
                else:
                    self._fs = None  # unusable time line: re-anchor on the next good block
            except (TypeError, ValueError):
                self._fs = None
            return
        drum = np.asarray(block.drum_acceleration, dtype=float).reshape(-1)
        n = drum.size
        st["samples_in"] += n
        if n == 0:
            st["empty_blocks"] += 1
            return
        fs = float(block.sample_rate)
        first = int(block.first_index)
        stamp = int(block.stamp_ns)
        cfg = self.config
        if self._fs is None:
            self._new_anchor(block, fs, first)
        else:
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
                expected = self._time_ns(first)
                if abs(stamp - expected) > cfg.stamp_tolerance * 1e9:
                    st["timestamp_jumps"] += 1
                    why = f"timestamp jump of {(stamp - expected) * 1e-6:.3f} ms at index {first}"
            if why is not None:
                self._break(STATUS["GAP"], why, out)
                self._emit_pending(out)
                self._new_anchor(block, fs, first)
        self._next_index = first + n

        frame = block.frame_acceleration
        frame = (np.zeros(0) if frame is None else np.asarray(frame, dtype=float).reshape(-1))
        theta = np.asarray(block.eccentric_angle, dtype=float).reshape(-1)
        freq = np.asarray(block.excitation_frequency, dtype=float).reshape(-1)
        has_frame = frame.size == n and bool(np.any(np.isfinite(frame)))
        if not has_frame:
            frame = np.zeros(n)
            st["no_frame_samples"] += n
        good = np.isfinite(drum) & np.isfinite(theta) & np.isfinite(freq)
        if has_frame:
            good &= np.isfinite(frame)
        sat = np.zeros(n, dtype=bool)
        if cfg.saturation_level > 0:
            lim = 0.999 * cfg.saturation_level
            with np.errstate(invalid="ignore"):
                sat = np.abs(drum) >= lim
                if has_frame:
                    sat |= np.abs(frame) >= lim
            st["saturated_samples"] += int(np.count_nonzero(sat))
        data = dict(drum=drum, frame=frame, theta=theta, freq=freq,
                    m0e0=np.full(n, float(block.eccentric_moment)),
                    frame_ok=np.full(n, has_frame), sat=sat)
        if good.all():
            self._good_run(data, 0, n, first, out)
            return
        # split into runs of good and bad samples
        edges = np.nonzero(np.diff(good.astype(np.int8)))[0] + 1
        starts = np.concatenate(([0], edges))
        ends = np.concatenate((edges, [n]))
        for a, b in zip(starts, ends):
            a, b = int(a), int(b)
            if good[a]:
                self._good_run(data, a, b, first, out)
            else:
                st["bad_samples"] += b - a
                st["rejected_samples"] += b - a
                self._break(STATUS["BAD_SAMPLES"], "", out, extra=b - a, bad=b - a)

    def _pending_reject(self, block, problem: str, n: int, out: list) -> None:
        """A rejected block with no time line yet: report it on its own."""
        out.append(self._record(_safe_int(block.first_index), n,
                                dict(valid=False, status=STATUS["BAD_SAMPLES"],
                                     reason=f"block rejected: {problem}"),
                                stamp=_safe_int(block.stamp_ns)))

    def _good_run(self, data: dict, a: int, b: int, first: int, out: list) -> None:
        """Append samples a:b of the block (absolute first + a ...) and analyse what completes."""
        self._emit_pending(out)
        buf = self._buf
        if self.config.window_mode == "time":
            length = max(int(round(self.config.window_duration * self._fs)), 3)
            while a < b:
                take = min(b - a, self._win_start + length - buf.end)
                buf.append(data, a, a + take)
                a += take
                if buf.end - self._win_start >= length:
                    self._analyse(self._win_start, self._win_start, self._win_start + length, out)
                    self._win_start += length
                    buf.drop_before(self._win_start)
            self._last_theta = float(data["theta"][b - 1])
            return
        max_len = int(math.ceil(self._fs / self.config.min_frequency))
        theta = data["theta"]
        seg_a, prev0 = a, self._last_theta   # wrap detection restarts after a break
        wraps = wrap_starts(theta[a:b], prev0) + a
        # common case: a revolution within 1/min_frequency everywhere: store the whole run at
        # once, then take the boundaries in order (same buffer rows at every analysis)
        e0 = buf.end - a   # absolute index of block position 0
        start = self._bounds[-1] if self._bounds else self._unreported
        bounds = (wraps + e0).tolist()
        ok = True
        for w in bounds:
            if start + max_len < w:
                ok = False
                break
            start = w
        if ok and start + max_len >= e0 + b:
            buf.append(data, a, b)
            self._precompute(bounds)
            try:
                sink = self._sink
                for k, w in enumerate(bounds):
                    self._boundary(w, out)
                    if sink is not None and len(out) >= _SINK_BATCH:
                        self._to_sink(out)
                    if self._cores is not None and self._analysed >= self._cores_until:
                        self._cores.close()   # a new mount-calibration epoch starts
                        self._cores = None
                        self._precompute(bounds[k + 1:])
            finally:
                if self._cores is not None:
                    self._cores.close()
                    self._cores = None
            self._last_theta = _last_finite(theta[seg_a:b], prev0)
            return
        k = 0  # next wrap to handle
        while a < b:
            start = self._bounds[-1] if self._bounds else self._unreported
            limit = start + max_len - buf.end + a   # block position where the guard triggers
            nxt = int(wraps[k]) if k < wraps.size else b
            if limit < nxt and limit < b:
                # no revolution within 1/min_frequency: excitation off or far too slow
                buf.append(data, a, limit + 1)
                a = limit + 1
                self._stats["excitation_off"] += 1
                self._break(STATUS["LOW_AMPLITUDE"],
                            f"no eccentric revolution within {max_len / self._fs:.3g} s "
                            f"(excitation off or below min_frequency "
                            f"{self.config.min_frequency:g} Hz)", out)
                self._emit_pending(out)
                seg_a, prev0 = a, math.nan
                wraps = wrap_starts(theta[a:b], prev0) + a
                k = 0
                continue
            buf.append(data, a, nxt)
            a = nxt
            if k < wraps.size:
                self._boundary(buf.end, out)
                k += 1
        self._last_theta = _last_finite(theta[seg_a:b], prev0)

    def _boundary(self, index: int, out: list) -> None:
        """A revolution starts at absolute ``index`` (not yet stored)."""
        B = self._bounds
        if not B:
            self._unreported = index  # lead-in (partial revolution) is not analysed
            self._buf.drop_before(index)
        B.append(index)
        cfg = self.config
        C, N = cfg.window_context_cycles, cfg.window_cycles
        if self._next_est < C:
            self._next_est = C
        j = self._next_est
        if len(B) > j + N:
            self._analyse(B[j - C], B[j], B[j + N], out)
            self._next_est = j + N
            keep = self._next_est - C
            self._buf.drop_before(B[keep])
            del B[:keep]
            self._next_est -= keep

    def _precompute(self, bounds: list) -> None:
        """The compiled part of the analyses that the boundaries ``bounds`` (stored, in order)
        will trigger, computed in bulk on two threads while they run (same results:
        analysis.analyse_windows)."""
        cfg = self.config
        C, N = cfg.window_context_cycles, cfg.window_cycles
        B = list(self._bounds)
        j = max(self._next_est, C)
        wins = []
        for w in bounds:   # the schedule of _boundary (without its deletions)
            B.append(w)
            if len(B) > j + N:
                wins.append((B[j - C], B[j], B[j + N]))
                j += N
        if cfg.frame_use == "fused":   # one mount impedance per batch: up to the epoch's end
            del wins[_epoch_end(self._analysed, cfg.frame_mount_update_every) - self._analysed:]
        if len(wins) < 2:
            return
        buf = self._buf
        drum, frame, theta, freq, m0e0, frame_ok, sat = buf._seq
        rows = np.array(wins, dtype=np.int64) - (buf.base - buf.off)
        self._cores = analyse_windows(drum, frame, frame_ok, theta, freq, m0e0, sat, rows,
                                      self._fs, cfg, self.machine, self._soil_mass, keys=wins,
                                      mount_impedance=self._mount_in_force())
        self._cores_until = self._analysed + len(wins)

    def _mount_in_force(self) -> complex | None:
        """Mount impedance Kc for the next analysed interval: with ``frame.use: fused`` the
        calibration's estimate, taken at the start of each epoch (see :func:`_epoch_end`:
        counted in analysed intervals from the stream's start, so the same for any block split,
        and the windows of one epoch can be computed together); None: the configured
        constants."""
        if self.config.frame_use != "fused":
            return None
        i = self._analysed
        if self._mount_k is None or i == self._epoch_start:
            self._mount_k = self._mount.impedance
            self._epoch_start = _epoch_end(i, self.config.frame_mount_update_every)
        return self._mount_k

    def _analyse(self, w0: int, i0: int, i1: int, out: list) -> None:
        cfg = self.config
        try:
            every = cfg.model_fit_every
            fit = every > 0 and self._analysed % every == 0
            core = self._cores.get((w0, i0, i1)) if self._cores else None
            mount = self._mount_in_force()
            if core_matches(core, fit, prior_soil_mass(cfg, self.machine, self._soil_mass),
                            mount):
                arrays = (None,) * 6   # the kernel part is done: no samples needed
            else:
                buf = self._buf
                i, j = w0 - buf.base + buf.off, i1 - buf.base + buf.off   # rows of w0 .. i1
                drum, frame, theta, freq, m0e0, frame_ok, sat = buf._seq
                arrays = (drum[i:j], frame[i:j] if frame_ok[i:j].all() else None, theta[i:j],
                          freq[i:j], m0e0[i:j], sat[i + i0 - w0:j])
            res = analyse_interval(*arrays[:5], self._fs, i0 - w0, cfg, self.machine,
                                   saturated=arrays[5], run_model_fit=fit,
                                   soil_mass=self._soil_mass,
                                   residual_reference=(_median(self._residuals)
                                                       if len(self._residuals) >= 2 else None),
                                   core=core, mount_impedance=mount, window_length=i1 - w0)
            self._analysed += 1
            r = res.get("_residual")
            if r is not None and math.isfinite(r):
                self._residuals.append(r)
            mk = res.pop("_mount_k", None)
            if mk is not None:
                mk_std = res.pop("_mount_k_std")
                if not res["status"] & _NO_CALIBRATION:
                    self._mount.update(mk, mk_std)
            self._publish(res)
            ms = res.get("_identified_soil_mass")
            if ms is not None and cfg.model_fit_carry_soil_mass:
                self._soil_mass = float(ms)
        except (ValueError, FloatingPointError, np.linalg.LinAlgError) as exc:
            res = dict(valid=False, status=STATUS["FIT_POOR"], reason=f"analysis failed: {exc}")
            self._pool.clear()
        out.append(self._record(i0, i1 - i0, res))
        self._unreported = i1

    def _publish(self, res: dict) -> None:
        """Pooled ks/cs/ks_uncertainty of a valid regression interval (see :mod:`.pooling`);
        an invalid interval empties the pool."""
        noise = res.get("_ks_noise_std", math.nan)
        if not (res["valid"] and res.get("method") == "regression"):
            self._pool.clear()
            res["pooled_cycles"] = 1 if math.isfinite(res.get("ks", math.nan)) else 0
            return
        ks, cs, sd, n = self._pool.add(res["ks"], res["cs"], noise, res["soil_mass"])
        if n == 1 and sd == noise:   # this interval alone, as analysed
            res["pooled_cycles"] = 1
            return
        unc = res["ks_uncertainty"]
        prior2 = max(unc * unc - noise * noise, 0.0)   # the ms-prior part (does not average out)
        res.update(ks=ks, cs=cs, ks_uncertainty=math.sqrt(sd * sd + prior2), pooled_cycles=n)


_SINK_BATCH = 32   # estimates per sink call within a block (process(sink=))


class _SinkError(Exception):
    """What the caller's sink raised, carried out of process() unchanged."""

    def __init__(self, error: BaseException):
        super().__init__(repr(error))
        self.error = error


def _epoch_end(i: int, every: int) -> int:
    """First mount-calibration epoch boundary after analysed interval ``i``: epochs of 8, 16,
    32, ... intervals (the calibration converges early on), then of ``every``."""
    start, length = 0, min(8, every)
    while length < every and start + length <= i:   # the doubling epochs (a few)
        start += length
        length = min(2 * length, every)
    if start + length > i:
        return start + length
    return start + ((i - start) // length + 1) * length   # then fixed epochs of ``every``


_NO_CALIBRATION = (STATUS["NOT_STEADY"] | STATUS["JUMP_MODE"] | STATUS["SATURATED"]
                   | STATUS["FIT_POOR"])   # intervals whose frame response may not be periodic


def _median(values) -> float:
    """Median of a few floats (statistics.median, same arithmetic, less overhead)."""
    s = sorted(values)
    m = len(s) // 2
    return s[m] if len(s) % 2 else (s[m - 1] + s[m]) / 2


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


def _last_finite(theta: np.ndarray, default: float) -> float:
    idx = np.nonzero(np.isfinite(theta))[0]
    return float(theta[idx[-1]]) if idx.size else default
