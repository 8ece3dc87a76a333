"""Evib-like soil modulus from a stiffness through the Lundberg (1939) cylinder relation.

ks = pi E L / (2 (1 - nu^2) (1.8864 + ln(L / b))), b = sqrt(16 R (1 - nu^2) F / (pi E L))
(Kroeber et al. 2001; van Susante & Mooney 2008 Eq. 10). SI: E in Pa, L and R in m, F in N.
The relation is implicit in E; :func:`lundberg_modulus` solves it by safeguarded Newton on
ln E. Writing the law as z = a P (1.8864 + ln(L/b)), a = 2 (1 - nu^2) / (pi E L), its tangent
stiffness is 1/kt = 1/ks - a/2 (:func:`lundberg_tangent_stiffness`);
:func:`lundberg_modulus_from_tangent` inverts that: the estimator's ks is a dynamic (tangent)
stiffness about the static load, so this is the consistent Evib-like inverse. The four
Lundberg functions are the compiled ones of :mod:`.kernels` (NaN, never an exception, on
invalid input).
:func:`loading_branch_stiffness` is the slope of Fc over z_d on the loading branch.
"""
from __future__ import annotations

import math

import numpy as np

from . import kernels

__all__ = ["lundberg_stiffness", "lundberg_modulus", "lundberg_tangent_stiffness",
           "lundberg_modulus_from_tangent", "loading_branch_stiffness"]


# compiled (numba) implementations, callable from Python with floats; NaN on invalid input
lundberg_stiffness = kernels.lundberg_stiffness
lundberg_modulus = kernels.lundberg_modulus
lundberg_tangent_stiffness = kernels.lundberg_tangent_stiffness
lundberg_modulus_from_tangent = kernels.lundberg_modulus_from_tangent


def loading_branch_stiffness(fc: np.ndarray, z: np.ndarray, v: np.ndarray, contact: np.ndarray,
                             min_samples: int = 5) -> float:
    """Slope (N/m) of Fc versus z_d (positive down) over the loading branch: in contact while
    the drum moves down (v > 0). NaN with fewer than ``min_samples`` samples."""
    sel = contact & (v > 0.0)
    if np.count_nonzero(sel) < min_samples:
        return math.nan
    zz, ff = z[sel], fc[sel]
    zc = zz - zz.mean()
    den = float(zc @ zc)
    if den <= 0.0:
        return math.nan
    return float(zc @ (ff - ff.mean())) / den
