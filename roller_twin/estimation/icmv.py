"""Step 8a, roller intelligent-compaction measurement values from the drum acceleration harmonics.

From the amplitudes A(order) of the drum acceleration at multiples of Omega
(:class:`.harmonic_fit.Spectrum`, any unit):

    CMV = 300 A(2) / A(1)                                        (Geodynamik)
    RMV = A(0.5) / A(1)                                          (jump / bouncing indicator)
    CCV = 100 (A(0.5) + A(1.5) + A(2) + A(2.5) + A(3)) / (A(0.5) + A(1))   (Sakai)

NaN when an order was not resolved (Omega/2 needs a window of >= 2 revolutions).
"""
from __future__ import annotations

import math
from typing import NamedTuple

__all__ = ["Icmv", "icmv_values"]


class Icmv(NamedTuple):
    cmv: float
    rmv: float
    ccv: float


def icmv_values(spec) -> Icmv:
    """:class:`Icmv` of a :class:`.harmonic_fit.Spectrum` (NaN without a first harmonic)."""
    a05, a1 = spec.a05, spec.a1
    if not (a1 > 0.0):
        return Icmv(math.nan, math.nan, math.nan)
    return Icmv(300.0 * spec.a2 / a1, a05 / a1,
                100.0 * (a05 + spec.a15 + spec.a2 + spec.a25 + spec.a3) / (a05 + a1))
