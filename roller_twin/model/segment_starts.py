"""Where the piecewise-constant inputs of a chunk change (compiled).

The simulator holds Ω, Ω̇ (rad/s, rad/s²), m0e0 (kg·m), ks (N/m) and cs (N·s/m) constant on
each sample interval [t_k, t_{k+1}); consecutive intervals with all five equal form one
integrator segment. Interval k starts a segment when::

    k = 0   or   (Ω, Ω̇, m0e0, ks, cs)_k != (Ω, Ω̇, m0e0, ks, cs)_{k-1}   (exact comparison)

so the integrator restarts its step only where an input really changes.
"""
from __future__ import annotations

import numpy as np

from ._jit import njit

__all__ = ["segment_starts"]


@njit
def _mark_starts(om, dom, me, ks, cs, out):
    """Write the indices of the segment starts into ``out``; return how many there are."""
    n = om.shape[0]
    m = 0
    for k in range(n):
        if k == 0 or (om[k] != om[k - 1] or dom[k] != dom[k - 1] or me[k] != me[k - 1] or
                      ks[k] != ks[k - 1] or cs[k] != cs[k - 1]):
            out[m] = k
            m += 1
    return m


def segment_starts(om, dom, me, ks, cs) -> np.ndarray:
    """Indices (int64, ascending, first 0 when n > 0) of the intervals that start a segment;
    arguments: float64 arrays of one length n."""
    out = np.empty(om.shape[0], dtype=np.int64)
    return out[:_mark_starts(om, dom, me, ks, cs, out)]
