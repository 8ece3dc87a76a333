"""Segmentation of the sample stream into excitation cycles by the eccentric angle.

A cycle starts at the sample where the eccentric angle theta (rad, in [0, 2 pi)) wraps, i.e.
drops by more than pi from the previous finite sample; the eccentric is then at theta ~ 0
(horizontal, moving down). Non-finite angles are skipped (the caller flags them).
"""
from __future__ import annotations

import math

import numpy as np

from . import kernels

__all__ = ["wrap_starts"]


def wrap_starts(theta: np.ndarray, previous: float = math.nan) -> np.ndarray:
    """Indices i (into ``theta``) where a new revolution starts: theta[i] < prev - pi, prev being
    the last finite angle before i (``previous`` for i = 0)."""
    return kernels.wrap_starts(np.ascontiguousarray(theta, dtype=float), float(previous))
