"""Sums of float64 arrays in numpy's order (compiled), so that a compiled pass can total what
``np.sum`` / ``np.add.reduce`` totals, bit for bit.

numpy adds a contiguous float64 array pairwise (``pairwise_sum`` in numpy's loops): a block of
fewer than 8 values one by one; a block of up to 128 values in 8 running partial sums
r_j = a_j + a_{j+8} + a_{j+16} + … combined as ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7)),
then the values left over past the last multiple of 8 one by one; a longer block split in two
at half its length rounded down to a multiple of 8, each half summed so and the two added. The
reduction starts from the identity 0.0::

    np.add.reduce(a) = 0.0 + pairwise(a[0:n])
"""
from __future__ import annotations

import numpy as np

from ._jit import njit

__all__ = ["numpy_sum"]


@njit
def _block(a, lo, n):
    """numpy's sum of the block a[lo:lo+n], n <= 128 (see the module docstring)."""
    if n < 8:
        res = -0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    while i < n - n % 8:
        j = lo + i
        r0 += a[j]
        r1 += a[j + 1]
        r2 += a[j + 2]
        r3 += a[j + 3]
        r4 += a[j + 4]
        r5 += a[j + 5]
        r6 += a[j + 6]
        r7 += a[j + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


_EVAL, _ADD = 0, 1


@njit
def numpy_sum(a):
    """The sum of the 1-D float64 array a as ``np.add.reduce(a)`` computes it: 0.0 + pw(0, n)
    with pw(lo, n) = _block(lo, n) for n <= 128, else pw(lo, h) + pw(lo + h, n − h), h = half
    of n rounded down to a multiple of 8 — the recursion run on explicit stacks (work items
    and the partial sums waiting for their right half)."""
    work_lo, work_n, work_kind = np.empty(192, np.int64), np.empty(192, np.int64), np.empty(192, np.int64)
    values = np.empty(96)
    nw, nv = 1, 0
    work_lo[0], work_n[0], work_kind[0] = 0, a.shape[0], _EVAL
    while nw > 0:
        nw -= 1
        lo, n, kind = work_lo[nw], work_n[nw], work_kind[nw]
        if kind == _ADD:                       # left + right of a split block
            values[nv - 2] = values[nv - 2] + values[nv - 1]
            nv -= 1
        elif n <= 128:
            values[nv] = _block(a, lo, n)
            nv += 1
        else:                                  # then add, after the right half, after the left
            h = n // 2
            h -= h % 8
            work_lo[nw], work_n[nw], work_kind[nw] = 0, 0, _ADD
            work_lo[nw + 1], work_n[nw + 1], work_kind[nw + 1] = lo + h, n - h, _EVAL
            work_lo[nw + 2], work_n[nw + 2], work_kind[nw + 2] = lo, h, _EVAL
            nw += 3
    return 0.0 + values[0]
