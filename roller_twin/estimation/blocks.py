"""Input step: check one RollerVibration block and convert it to the estimator's columns.

A block is unusable as a whole (:func:`block_problem` says why) when its sample rate is not a
positive number, its channels disagree in length, its eccentric moment is not a finite
non-negative number or its index/stamp are not integers. A usable block becomes
:class:`BlockColumns`: float64 columns (drum, frame, theta, freq, m0e0: m/s^2 positive up, rad,
Hz, kg*m), the frame-present and saturation flags per sample, and the mask of good samples
(every used channel finite). An empty or all-NaN frame channel means "no frame sensor": zeros
with ``frame_ok`` False.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..model._jit import njit
from ..streams import VibrationBlock

__all__ = ["BlockColumns", "block_problem", "block_columns"]


class BlockColumns(NamedTuple):
    """One block's samples as estimator columns (see the module docstring)."""

    columns: tuple        # (drum, frame, theta, freq, m0e0, frame_ok, sat): arrays of n
                          # samples; m0e0 and frame_ok one value for every sample
    good: np.ndarray      # bool: all used channels finite
    bad: int              # samples not good
    has_frame: bool
    saturated: int        # samples at the accelerometer range


def _length(x) -> int:
    return x.size if isinstance(x, np.ndarray) else len(np.asarray(x).reshape(-1))


def block_problem(block: VibrationBlock) -> str | None:
    """Why a block cannot be used at all (None if it can), without raising."""
    try:
        fs = float(block.sample_rate)
    except (TypeError, ValueError):
        return f"sample_rate {block.sample_rate!r} is not a number"
    if not math.isfinite(fs) or fs <= 0.0:
        return f"sample_rate {fs!r} Hz is not a positive finite number"
    if block.drum_acceleration is None:
        return "drum_acceleration missing"
    try:
        n = _length(block.drum_acceleration)
    except Exception:  # noqa: BLE001 - any malformed payload is a reason, not a crash
        return "drum_acceleration is not an array"
    for name in ("eccentric_angle", "excitation_frequency"):
        try:
            m = _length(getattr(block, name))
        except Exception:  # noqa: BLE001
            return f"{name} is not an array"
        if m != n:
            return f"{name} has {m} samples, drum_acceleration {n}"
    frame = block.frame_acceleration
    m = 0 if frame is None else _length(frame)
    if m not in (0, n):
        return f"frame_acceleration has {m} samples, drum_acceleration {n}"
    return _scalar_problem(block)


def _scalar_problem(block: VibrationBlock) -> str | None:
    try:
        m0e0 = float(block.eccentric_moment)
    except (TypeError, ValueError):
        return f"eccentric_moment {block.eccentric_moment!r} is not a number"
    if not math.isfinite(m0e0) or m0e0 < 0.0:
        return f"eccentric_moment {m0e0!r} kg*m is not a finite non-negative number"
    try:
        int(block.first_index), int(block.stamp_ns)
    except (TypeError, ValueError, OverflowError):
        return "first_index/stamp_ns are not integers"
    return None


@njit(error_model="numpy")
def _check_samples(drum, frame, theta, freq, lim):
    """(good, saturated, saturated count, bad count, has_frame) per sample: has_frame = the
    frame channel has the drum's length and a finite sample; good = every used channel
    finite; saturated = |a| >= lim on the drum or (with a frame) the frame channel (lim <= 0:
    off)."""
    n = drum.size
    has_frame = False
    if frame.size == n:
        for i in range(n):
            if math.isfinite(frame[i]):
                has_frame = True
                break
    good = np.empty(n, dtype=np.bool_)
    sat = np.zeros(n, dtype=np.bool_)
    count = 0
    bad = 0
    for i in range(n):
        g = math.isfinite(drum[i]) and math.isfinite(theta[i]) and math.isfinite(freq[i])
        good[i] = g and (not has_frame or math.isfinite(frame[i]))
        bad += 0 if good[i] else 1
        if lim > 0.0 and (abs(drum[i]) >= lim or (has_frame and abs(frame[i]) >= lim)):
            sat[i] = True
            count += 1
    return good, sat, count, bad, has_frame


def block_columns(block: VibrationBlock, drum: np.ndarray, saturation_level: float
                  ) -> BlockColumns:
    """Columns of a usable block (``drum``: its drum channel as float64, n > 0 samples);
    |a| >= 0.999 * ``saturation_level`` (m/s^2, 0: off) on either channel is saturated."""
    frame = block.frame_acceleration
    frame = np.zeros(0) if frame is None else np.asarray(frame, dtype=float).reshape(-1)
    theta = np.asarray(block.eccentric_angle, dtype=float).reshape(-1)
    freq = np.asarray(block.excitation_frequency, dtype=float).reshape(-1)
    lim = 0.999 * saturation_level if saturation_level > 0 else 0.0
    good, sat, count, bad, has_frame = _check_samples(drum, frame, theta, freq, lim)
    if not has_frame:
        frame = np.zeros(drum.size)
    columns = (drum, frame, theta, freq, float(block.eccentric_moment), has_frame, sat)
    return BlockColumns(columns, good, bad, has_frame, count)
