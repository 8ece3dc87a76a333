"""Method 1: least-squares regression of the contact-force loop over the contact part of a cycle.

While drum and soil touch (z positive down), Fc = ms z''_d + ks z_d + cs z'_d + c0, the constant
c0 absorbing the static deflection, -ms g and the unknown mean of the integrated displacement.
With a loss of contact the motion in contact is not harmonic, so z_d and z''_d are not
proportional and ms is identifiable; in steady contact they are (only ks - ms Omega^2 is seen) and
ms is fixed to the configured prior. Units: N, m, m/s, m/s^2 -> N/m, N*s/m, kg.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import kernels

__all__ = ["LoopFit", "loop_regression"]


@dataclass
class LoopFit:
    """Result of :func:`loop_regression` (NaN where not computable)."""

    ks: float = math.nan
    cs: float = math.nan
    ms: float = math.nan
    ms_identified: bool = False
    ks_std: float = math.nan
    cs_std: float = math.nan
    ms_std: float = math.nan
    r2: float = math.nan
    n: int = 0
    reason: str = ""


def loop_regression(fc, z, v, acc, mask, ms_prior: float, identify_ms: bool = True,
                    ms_max_std: float = math.inf, ms_bounds: tuple[float, float] = (0.0, math.inf),
                    min_samples: int = 8) -> LoopFit:
    """Fit ks, cs (and ms when identifiable) on the samples where ``mask`` is True.

    ``fc`` contact force (N, compression +), ``z``, ``v``, ``acc``: drum displacement, velocity,
    acceleration (positive down). ms is kept when ``identify_ms`` and its standard error is below
    ``ms_max_std`` (kg) and it lies in ``ms_bounds``; otherwise ``ms_prior`` is used.
    Regressors are column-scaled by their standard deviations; least squares by the normal
    equations (Cholesky, with the covariance), SVD when singular (:func:`.kernels.loop_regression`).
    """
    r = kernels.loop_regression(np.ascontiguousarray(fc, dtype=float),
                                np.ascontiguousarray(z, dtype=float),
                                np.ascontiguousarray(v, dtype=float),
                                np.ascontiguousarray(acc, dtype=float),
                                np.ascontiguousarray(mask, dtype=bool), float(ms_prior),
                                bool(identify_ms), float(ms_max_std), float(ms_bounds[0]),
                                float(ms_bounds[1]), int(min_samples))
    ks, cs, ms, ident, ks_std, cs_std, ms_std, r2, n, code = r
    if code:
        return LoopFit(n=int(n), reason=f"only {n} samples in contact")
    return LoopFit(ks=float(ks), cs=float(cs), ms=float(ms), ms_identified=bool(ident),
                   ks_std=float(ks_std), cs_std=float(cs_std), ms_std=float(ms_std),
                   r2=float(r2), n=int(n))
