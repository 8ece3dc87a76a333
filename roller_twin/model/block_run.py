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

__all__ = ["integrate_block", "run_block"]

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
def integrate_block(y, mode, dt, om, dom, th, me, ks, cs, la, lc, p, atol, rtol, yout, aout, fout, mout,
                    evt, evk, max_steps, gapbuf):
    """Integrate the n = len(om) intervals from state y (updated in place) with the outputs at
    the sample instants into yout, aout, fout, mout (see the module docstring). Returns what
    :func:`.kernel.integrate` returns."""
    n = om.shape[0]
    starts = np.empty(n, dtype=np.int64)
    m = _mark_starts(om, dom, me, ks, cs, starts)
    tout = np.empty(n)
    for k in range(n):
        tout[k] = k * dt
    tseg = np.empty(m + 1)
    for j in range(m):
        tseg[j] = tout[starts[j]]
    tseg[m] = n * dt
    if m < n:
        om, dom, th, me = _gather(om, starts, m), _gather(dom, starts, m), _gather(th, starts, m), _gather(me, starts, m)
        ks, cs, la, lc = _gather(ks, starts, m), _gather(cs, starts, m), _gather(la, starts, m), _gather(lc, starts, m)
    om_max = om[0]
    for j in range(1, m):
        om_max = max(om_max, om[j])
    h0 = min(TWO_PI / max(om_max, 1.0) / 64.0, 1e-3)
    return integrate(y, mode, tseg, om, dom, th, me, ks, cs, la, lc, p, atol, rtol, h0, tout, yout, aout, fout,
                     mout, evt, evk, max_steps, gapbuf)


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
