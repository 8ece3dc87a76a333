"""Step 1, segmentation: cycles of the eccentric and the summary of one analysis window.

A cycle starts at the sample where the eccentric angle theta (rad, in [0, 2 pi)) wraps, i.e.
drops by more than pi from the previous finite sample; the eccentric is then at theta ~ 0
(horizontal, moving down). Non-finite angles are skipped (the front end flags them). A window
is ``window.context_cycles`` cycles of context followed by the analysed interval
(``window.cycles`` cycles, or a fixed duration in time mode); :func:`summarise_window` gives
what decides whether and how it can be analysed.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..model._jit import njit
from . import numerics
from .numerics import TWO_PI, unwrap

__all__ = ["WindowSummary", "wrap_starts", "summarise_window"]
numerics.uses(__file__, numerics)


class WindowSummary(NamedTuple):
    """Excitation over one window: the unwrapped angle (rad), mean frequency (Hz) and mean
    eccentric moment (kg*m) over the interval, their extremes over the whole window, the
    revolutions covered, whether a sample of the interval is saturated and whether every
    sample of the window has a frame sample."""

    theta: np.ndarray
    f_mean: float
    m_mean: float
    f_min: float
    f_max: float
    m_min: float
    m_max: float
    turns: float
    saturated: bool
    has_frame: bool


@njit(error_model="numpy")
def _wrap_starts(theta, previous):
    n = theta.size
    out = np.empty(n, dtype=np.int64)
    m = 0
    prev = previous
    for i in range(n):
        t = theta[i]
        if not math.isfinite(t):
            continue
        if t < prev - math.pi:
            out[m] = i
            m += 1
        prev = t
    return out[:m].copy()


def wrap_starts(theta: np.ndarray, previous: float = math.nan) -> np.ndarray:
    """Indices i (into ``theta``) where a new revolution starts: theta[i] < prev - pi, prev being
    the last finite angle before i (``previous`` for i = 0; NaN: no wrap there)."""
    return _wrap_starts(np.ascontiguousarray(theta, dtype=float), float(previous))


def summarise_window(theta, freq, m0e0, sat, frame_ok, context: int) -> WindowSummary:
    """:class:`WindowSummary` of a window (see :func:`_summary`)."""
    return WindowSummary(*_summary(theta, freq, m0e0, sat, frame_ok, context))


@njit(error_model="numpy")
def _summary(theta, freq, m0e0, sat, frame_ok, context):
    """:class:`WindowSummary` of a window (``context`` lead-in samples): means over the
    interval [context:], f_mean = sum f_i / m, extremes over the window, turns =
    (theta_last - theta_first) / 2 pi of the unwrapped angle."""
    n = freq.size
    f_sum = 0.0
    m_sum = 0.0
    for i in range(context, n):
        f_sum += freq[i]
        m_sum += m0e0[i]
    k = n - context
    f_min = f_max = freq[0]
    m_min = m_max = m0e0[0]
    for i in range(n):
        f_min = min(f_min, freq[i])
        f_max = max(f_max, freq[i])
        m_min = min(m_min, m0e0[i])
        m_max = max(m_max, m0e0[i])
    th = unwrap(theta)
    saturated = False
    for i in range(context, n):
        saturated = saturated or sat[i]
    has_frame = True
    for i in range(n):
        has_frame = has_frame and frame_ok[i]
    return (th, f_sum / k, m_sum / k, f_min, f_max, m_min, m_max, (th[-1] - th[0]) / TWO_PI,
            saturated, has_frame)   # a tuple: crosses into Python faster than a NamedTuple
