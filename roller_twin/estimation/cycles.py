"""Segmentation of the sample stream into excitation cycles by the eccentric angle.

A cycle starts at the sample where the eccentric angle theta (rad, in [0, 2 pi)) wraps, i.e.
drops by more than pi from the previous finite sample; the eccentric is then at theta ~ 0
(horizontal, moving down). Non-finite angles are skipped (the caller flags them).
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["wrap_starts"]


def wrap_starts(theta: np.ndarray, previous: float = math.nan) -> np.ndarray:
    """Indices i (into ``theta``) where a new revolution starts: theta[i] < prev - pi, prev being
    the last finite angle before i (``previous`` for i = 0)."""
    theta = np.asarray(theta, dtype=float)
    if theta.size == 0:
        return np.zeros(0, dtype=np.int64)
    finite = np.isfinite(theta)
    if finite.all() and math.isfinite(previous):
        prev = np.concatenate(([previous], theta[:-1]))
        return np.nonzero(theta < prev - math.pi)[0]
    # general case: compare every finite sample with the last finite one before it
    idx = np.nonzero(finite)[0]
    vals = theta[idx]
    prev = np.concatenate(([previous], vals[:-1]))
    with np.errstate(invalid="ignore"):
        hit = vals < prev - math.pi
    return idx[hit]
