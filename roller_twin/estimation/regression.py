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


def _solve(X: np.ndarray, y: np.ndarray):
    """Least squares on column-scaled regressors via the normal equations (with the
    covariance); falls back to SVD when singular."""
    n, p = X.shape
    A = X.T @ X
    try:
        inv = np.linalg.inv(A)
        coef = inv @ (X.T @ y)
    except np.linalg.LinAlgError:
        inv = None
        coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    resid = y - X @ coef
    dof = max(n - p, 1)
    s2 = float(resid @ resid) / dof
    if inv is not None:
        std = np.sqrt(np.clip(np.diag(inv) * s2, 0.0, None))
    else:
        std = np.full(p, math.inf)
    yc = y - y.mean()
    tss = float(yc @ yc)
    r2 = 1.0 - float(resid @ resid) / tss if tss > 0 else math.nan
    return coef, std, r2


def loop_regression(fc, z, v, acc, mask, ms_prior: float, identify_ms: bool = True,
                    ms_max_std: float = math.inf, ms_bounds: tuple[float, float] = (0.0, math.inf),
                    min_samples: int = 8) -> LoopFit:
    """Fit ks, cs (and ms when identifiable) on the samples where ``mask`` is True.

    ``fc`` contact force (N, compression +), ``z``, ``v``, ``acc``: drum displacement, velocity,
    acceleration (positive down). ms is kept when ``identify_ms`` and its standard error is below
    ``ms_max_std`` (kg) and it lies in ``ms_bounds``; otherwise ``ms_prior`` is used.
    """
    idx = np.nonzero(mask)[0]
    if idx.size < min_samples:
        return LoopFit(n=int(idx.size), reason=f"only {idx.size} samples in contact")
    F, Z, V, A = fc[idx], z[idx], v[idx], acc[idx]
    scale_z = max(float(np.std(Z)), 1e-12)
    scale_v = max(float(np.std(V)), 1e-12)
    scale_a = max(float(np.std(A)), 1e-12)
    ones = np.ones(idx.size)
    if identify_ms and idx.size >= min_samples + 1:
        X = np.column_stack([Z / scale_z, V / scale_v, A / scale_a, ones])
        coef, std, r2 = _solve(X, F)
        ms, ms_std = coef[2] / scale_a, std[2] / scale_a
        if ms_std < ms_max_std and ms_bounds[0] <= ms <= ms_bounds[1]:
            return LoopFit(ks=coef[0] / scale_z, cs=coef[1] / scale_v, ms=float(ms),
                           ms_identified=True, ks_std=std[0] / scale_z, cs_std=std[1] / scale_v,
                           ms_std=float(ms_std), r2=r2, n=int(idx.size))
    X = np.column_stack([Z / scale_z, V / scale_v, ones])
    coef, std, r2 = _solve(X, F - ms_prior * A)
    return LoopFit(ks=coef[0] / scale_z, cs=coef[1] / scale_v, ms=float(ms_prior),
                   ms_identified=False, ks_std=std[0] / scale_z, cs_std=std[1] / scale_v,
                   ms_std=math.nan, r2=r2, n=int(idx.size))
