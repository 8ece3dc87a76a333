"""Roller intelligent-compaction measurement values from drum acceleration harmonics.

Inputs are amplitudes A(order) of the drum acceleration at multiples of Omega (any unit):
CMV = 300 A(2)/A(1) (Geodynamik), RMV = A(0.5)/A(1) (jump / bouncing indicator),
CCV = 100 (A(0.5) + A(1.5) + A(2) + A(2.5) + A(3)) / (A(0.5) + A(1)) (Sakai).
NaN when an order was not resolved (e.g. Omega/2 needs a window of >= 2 revolutions).
"""
from __future__ import annotations

import math
from typing import Callable

from .kernels import icmv_values

__all__ = ["icmv", "icmv_values"]


def icmv(amplitude: Callable[[float], float]) -> tuple[float, float, float]:
    """(cmv, rmv, ccv) from ``amplitude(order)``."""
    a1 = amplitude(1.0)
    if not (a1 > 0.0):
        return math.nan, math.nan, math.nan
    return icmv_values(amplitude(0.5), a1, amplitude(1.5), amplitude(2.0), amplitude(2.5),
                       amplitude(3.0))
