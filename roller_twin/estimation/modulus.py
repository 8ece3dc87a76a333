"""Evib-like soil modulus from a stiffness through the Lundberg (1939) cylinder relation.

ks = pi E L / (2 (1 - nu^2) (1.8864 + ln(L / b))), b = sqrt(16 R (1 - nu^2) F / (pi E L))
(Kroeber et al. 2001; van Susante & Mooney 2008 Eq. 10). SI: E in Pa, L and R in m, F in N.
The relation is implicit in E; :func:`lundberg_modulus` solves it by safeguarded Newton on
ln E. Writing the law as z = a P (1.8864 + ln(L/b)), a = 2 (1 - nu^2) / (pi E L), its tangent
stiffness is 1/kt = 1/ks - a/2 (:func:`lundberg_tangent_stiffness`);
:func:`lundberg_modulus_from_tangent` inverts that: the estimator's ks is a dynamic (tangent)
stiffness about the static load, so this is the consistent Evib-like inverse.
:func:`loading_branch_stiffness` is the slope of Fc over z_d on the loading branch.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["lundberg_stiffness", "lundberg_modulus", "lundberg_tangent_stiffness",
           "lundberg_modulus_from_tangent", "loading_branch_stiffness"]


def lundberg_stiffness(E: float, F: float, L: float, R: float, nu: float = 0.25) -> float:
    """Drum-soil stiffness (N/m) for modulus E (Pa) under force F (N, > 0)."""
    b = math.sqrt(16.0 * R * (1.0 - nu**2) * F / (math.pi * E * L))
    return math.pi * E * L / (2.0 * (1.0 - nu**2) * (1.8864 + math.log(L / b)))


def lundberg_modulus(ks: float, F: float, L: float, R: float, nu: float = 0.25) -> float:
    """Inverse of :func:`lundberg_stiffness` in E (Pa); NaN when not defined (ks or F <= 0 or
    the contact half-width b would exceed L)."""
    if not (ks > 0.0 and F > 0.0 and math.isfinite(ks) and math.isfinite(F)):
        return math.nan
    c = 2.0 * (1.0 - nu**2) / (math.pi * L)
    beta = 1.8864 + math.log(L) - 0.5 * math.log(16.0 * R * (1.0 - nu**2) * F / (math.pi * L))
    kc = ks * c
    # E = kc (beta + 0.5 ln E): g(u) = exp(u) - kc (beta + u/2), u = ln E, the larger root
    u = math.log(max(kc * max(beta, 1.0), 1.0))
    for _ in range(60):
        e = math.exp(u)
        g = e - kc * (beta + 0.5 * u)
        dg = e - 0.5 * kc
        if dg <= 0.0:
            u += 1.0
            continue
        step = g / dg
        u -= max(min(step, 5.0), -5.0)
        if abs(step) < 1e-13:
            break
    E = math.exp(u)
    if not math.isfinite(E) or E <= 0.5 * kc:
        return math.nan
    b = math.sqrt(16.0 * R * (1.0 - nu**2) * F / (math.pi * E * L))
    if b >= L or abs(lundberg_stiffness(E, F, L, R, nu) - ks) > 1e-8 * ks:
        return math.nan
    return E


def lundberg_tangent_stiffness(E: float, F: float, L: float, R: float, nu: float = 0.25) -> float:
    """Tangent stiffness dP/dz (N/m) of the Lundberg law at force F (N) for modulus E (Pa)."""
    a = 2.0 * (1.0 - nu**2) / (math.pi * E * L)
    inv = 1.0 / lundberg_stiffness(E, F, L, R, nu) - 0.5 * a
    return 1.0 / inv if inv > 0.0 else math.inf


def lundberg_modulus_from_tangent(kt: float, F: float, L: float, R: float, nu: float = 0.25) -> float:
    """E (Pa) whose Lundberg tangent stiffness at force F equals ``kt`` (N/m); NaN if none.

    Newton on ln E (ln kt is smooth and increasing in ln E), started from the secant inverse.
    """
    e0 = lundberg_modulus(kt, F, L, R, nu)
    if not math.isfinite(e0):
        return math.nan
    u = math.log(e0) - 0.1  # the tangent exceeds the secant: the root lies below e0
    target = math.log(kt)
    for _ in range(30):
        try:
            g0 = math.log(lundberg_tangent_stiffness(math.exp(u), F, L, R, nu))
            g1 = math.log(lundberg_tangent_stiffness(math.exp(u + 1e-6), F, L, R, nu))
        except (ValueError, OverflowError, ZeroDivisionError):
            return math.nan
        slope = (g1 - g0) / 1e-6
        if not (slope > 0.0 and math.isfinite(g0)):
            return math.nan
        step = (g0 - target) / slope
        u -= max(min(step, 2.0), -2.0)
        if abs(step) < 1e-12:
            break
    E = math.exp(u)
    ok = abs(lundberg_tangent_stiffness(E, F, L, R, nu) / kt - 1.0) < 1e-8
    return E if ok else math.nan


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
