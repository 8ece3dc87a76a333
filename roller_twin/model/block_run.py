"""One block of sample intervals through the event-locating integrator, in one compiled call.

The stepping simulator holds its inputs constant on each sample interval
[t_k, t_{k+1}) with t_k = k·dt (s, on the block's own clock), k = 0 .. n−1. Consecutive
intervals with equal (Ω, Ω̇, m0e0, ks, cs) form one segment (:mod:`.segment_starts`); the
segments go to :func:`.kernel.integrate` with outputs at the sample instants t_0 .. t_{n−1} and
the initial step size::

    h0 = min(2π / max(Ω_max, 1 rad/s) / 64, 1 ms)

This is :func:`.segments.run_segments` with tseg = (t at the segment starts, n·dt) and
tout = (t_0 .. t_{n−1}), the same numbers in the same order (so the results are bit-identical to
it), without its per-call conversions and checks: the caller's arrays are float64, contiguous
and of one length n, and its state is finite (it came out of the integrator).
"""
from __future__ import annotations

import numpy as np

from . import kernel as _kernel, segment_starts as _starts, soil as _soil
from ._jit import drop_stale_cache, njit
from .kernel import integrate
from .segment_starts import _mark_starts
from .segments import TWO_PI, ModelSetup, SegmentResult, check_status

__all__ = ["integrate_block", "integrate_block_grid", "run_block", "run_block_grid"]

# the compiled block calls the integrator and the segment marker: recompile when they change
drop_stale_cache(__file__, [_kernel.__file__, _starts.__file__, _soil.__file__])


@njit
def _gather(a, starts, m):
    """a[starts[:m]] (the per-segment values of per-interval inputs)."""
    out = np.empty(m)
    for j in range(m):
        out[j] = a[starts[j]]
    return out


@njit
def _block_segments(dt, om, dom, th, me, ks, cs, la, lc):
    """The block's segments: (tseg, per-segment om, dom, th, me, ks, cs, la, lc, h0) with
    tseg[j] = (index of the j-th segment start)·dt and tseg[m] = n·dt."""
    n = om.shape[0]
    starts = np.empty(n, dtype=np.int64)
    m = _mark_starts(om, dom, me, ks, cs, starts)
    tseg = np.empty(m + 1)
    for j in range(m):
        tseg[j] = starts[j] * dt
    tseg[m] = n * dt
    if m < n:
        om, dom, th, me = _gather(om, starts, m), _gather(dom, starts, m), _gather(th, starts, m), _gather(me, starts, m)
        ks, cs, la, lc = _gather(ks, starts, m), _gather(cs, starts, m), _gather(la, starts, m), _gather(lc, starts, m)
    om_max = om[0]
    for j in range(1, m):
        om_max = max(om_max, om[j])
    h0 = min(TWO_PI / max(om_max, 1.0) / 64.0, 1e-3)
    return tseg, om, dom, th, me, ks, cs, la, lc, h0


@njit
def integrate_block(y, mode, dt, om, dom, th, me, ks, cs, la, lc, p, atol, rtol, yout, aout, fout, mout,
                    evt, evk, max_steps, gapbuf):
    """Integrate the n = len(om) intervals from state y (updated in place) with the outputs at
    the sample instants into yout, aout, fout, mout (see the module docstring). Returns what
    :func:`.kernel.integrate` returns."""
    n = om.shape[0]
    tout = np.empty(n)
    for k in range(n):
        tout[k] = k * dt
    tseg, om, dom, th, me, ks, cs, la, lc, h0 = _block_segments(dt, om, dom, th, me, ks, cs, la, lc)
    return integrate(y, mode, tseg, om, dom, th, me, ks, cs, la, lc, p, atol, rtol, h0, tout, yout, aout, fout,
                     mout, evt, evk, np.empty((0, 6)), max_steps, gapbuf)


@njit
def integrate_block_grid(y, mode, dt, offsets, om, dom, th, me, ks, cs, la, lc, p, atol, rtol, yout, aout,
                         fout, mout, evt, evk, evs, max_steps, gapbuf):
    """:func:`integrate_block` with the outputs on a grid inside every interval: row
    k·L + i at t = k·dt + offsets[i] (L = len(offsets), offsets ascending from 0, < dt),
    row n·L at n·dt (the state the next block starts from, in the last segment's inputs);
    the events' two sides into ``evs``. The trajectory is the same as integrate_block's
    (outputs do not change the steps), rows k·L its outputs bit for bit."""
    n = om.shape[0]
    L = offsets.shape[0]
    tout = np.empty(n * L + 1)
    for k in range(n):
        for i in range(L):
            tout[k * L + i] = k * dt + offsets[i]
    tout[n * L] = n * dt
    tseg, om, dom, th, me, ks, cs, la, lc, h0 = _block_segments(dt, om, dom, th, me, ks, cs, la, lc)
    return integrate(y, mode, tseg, om, dom, th, me, ks, cs, la, lc, p, atol, rtol, h0, tout, yout, aout, fout,
                     mout, evt, evk, evs, max_steps, gapbuf)


def run_block(setup: ModelSetup, y0: np.ndarray, mode0: int, dt: float, om, dom, th, me, ks, cs, *,
              rtol: float, atol: np.ndarray, gap_state: np.ndarray, event_capacity: int = 16,
              max_steps: int = 50_000_000) -> SegmentResult:
    """n >= 1 sample intervals of dt (s) from state y0 (not changed) in mode mode0 with the
    per-interval inputs Ω (rad/s), Ω̇ (rad/s²), θ (rad) at the interval starts, m0e0 (kg·m),
    ks (N/m), cs (N·s/m); ``atol`` the absolute tolerances, ``gap_state`` the re-contact arming
    state (in/out). Outputs at the n sample instants; events kept up to ``event_capacity``."""
    n = om.shape[0]
    la, lc = setup.soil_coefficients(ks)
    y = y0.copy()
    yout, aout = np.empty((n, 6)), np.empty((n, 3))
    fout, mout = np.empty(n), np.empty(n, dtype=np.int64)
    evt, evk = np.empty(event_capacity), np.empty(event_capacity, dtype=np.int64)
    mode, nev, status, h, nsteps, nrej = integrate_block(
        y, int(mode0), float(dt), om, dom, th, me, ks, cs, la, lc, setup.p, atol, float(rtol), yout, aout, fout,
        mout, evt, evk, int(max_steps), gap_state)
    check_status(status)
    kept = min(nev, event_capacity)
    return SegmentResult(yout, aout, fout, mout, y, int(mode), evt[:kept], evk[:kept], int(nsteps), int(nrej),
                         float(h))


def run_block_grid(setup: ModelSetup, y0: np.ndarray, mode0: int, dt: float, offsets: np.ndarray, om, dom, th, me,
                   ks, cs, *, rtol: float, atol: np.ndarray, gap_state: np.ndarray,
                   max_steps: int = 50_000_000) -> tuple[SegmentResult, np.ndarray]:
    """:func:`run_block` with the outputs on the grid of :func:`integrate_block_grid` (n·L + 1
    rows) and every event kept with its two sides: (result, sides (n_events, 6) =
    [vd, z̈d, z̈f] before and after, physics convention). ``gap_state`` is updated only by the
    run that keeps every event (a block with more events than the first guess runs again)."""
    n, L = om.shape[0], offsets.shape[0]
    la, lc = setup.soil_coefficients(ks)
    capacity = max(64, n)
    while True:
        y, gap = y0.copy(), gap_state.copy()
        yout, aout = np.empty((n * L + 1, 6)), np.empty((n * L + 1, 3))
        fout, mout = np.empty(n * L + 1), np.empty(n * L + 1, dtype=np.int64)
        evt, evk, evs = np.empty(capacity), np.empty(capacity, dtype=np.int64), np.empty((capacity, 6))
        mode, nev, status, h, nsteps, nrej = integrate_block_grid(
            y, int(mode0), float(dt), offsets, om, dom, th, me, ks, cs, la, lc, setup.p, atol, float(rtol), yout,
            aout, fout, mout, evt, evk, evs, int(max_steps), gap)
        check_status(status)
        if nev <= capacity:
            break
        capacity = 2 * nev
    gap_state[:] = gap
    res = SegmentResult(yout, aout, fout, mout, y, int(mode), evt[:nev], evk[:nev], int(nsteps), int(nrej), float(h))
    return res, evs[:nev]
