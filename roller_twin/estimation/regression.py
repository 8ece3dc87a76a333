"""Step 5, method 1 (published): least-squares regression of the contact-force loop.

While drum and soil touch (z positive down), Eq. 3 of the model notes gives

    Fc = ms z''_d + ks z_d + cs z'_d + c0,

the constant c0 absorbing the static deflection, -ms g and the unknown mean of the integrated
displacement. The regression runs over the contact samples of the interval; it is exact for
the 3DOF contact law in contact *and* in partial loss of contact. With a loss of contact the
motion in contact is not harmonic, so z_d and z''_d are not proportional and ms is
identifiable (``soil_mass.identify``); in steady contact they are (only ks - ms Omega^2 is
seen) and ms is fixed to the prior. Regressors are column-scaled by their standard deviations;
least squares by the normal equations (Cholesky, with the covariance), SVD when singular.
Units: N, m, m/s, m/s^2 -> N/m, N*s/m, kg.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..model._jit import njit
from . import numerics
from .numerics import regress, std
from .records import MethodResult
from .uncertainty import regression_uncertainty

__all__ = ["LoopFit", "loop_regression", "regression_method"]
numerics.uses(__file__, numerics)


class LoopFit(NamedTuple):
    """ks (N/m), cs (N*s/m), ms (kg: identified or the prior), whether ms was identified,
    their standard errors, R^2, contact samples used, code (1: fewer than min_samples)."""

    ks: float
    cs: float
    ms: float
    ms_identified: bool
    ks_std: float
    cs_std: float
    ms_std: float
    r2: float
    n: int
    code: int


@njit(error_model="numpy")
def _scaled(Z, V, A, sz, sv, sa, with_acc):
    m = Z.size
    X = np.empty((m, 4 if with_acc else 3))
    for i in range(m):
        X[i, 0] = Z[i] / sz
        X[i, 1] = V[i] / sv
        if with_acc:
            X[i, 2] = A[i] / sa
        X[i, X.shape[1] - 1] = 1.0
    return X


def loop_regression(fc, z, v, acc, mask, ms_prior: float, identify_ms: bool, ms_max_std: float,
                    ms_lo: float, ms_hi: float, min_samples: int) -> LoopFit:
    """:class:`LoopFit` of Fc on (z, z', [z''], 1) over the samples where ``mask``; ms is
    kept when ``identify_ms`` and its standard error is below ``ms_max_std`` (kg) and it lies
    in [ms_lo, ms_hi], else Fc - ms_prior z'' is regressed on (z, z', 1)."""
    return LoopFit(*_loop_regression(fc, z, v, acc, mask, ms_prior, identify_ms, ms_max_std,
                                     ms_lo, ms_hi, min_samples))


@njit(error_model="numpy")
def _loop_regression(fc, z, v, acc, mask, ms_prior, identify_ms, ms_max_std, ms_lo, ms_hi,
                     min_samples):
    """The compiled :func:`loop_regression` (a plain tuple of the LoopFit fields)."""
    idx = np.nonzero(mask)[0]
    m = idx.size
    nan = math.nan
    if m < min_samples:
        return nan, nan, nan, False, nan, nan, nan, nan, m, 1
    F, Z, V, A = fc[idx], z[idx], v[idx], acc[idx]
    sz = max(std(Z), 1e-12)
    sv = max(std(V), 1e-12)
    sa = max(std(A), 1e-12)
    if identify_ms and m >= min_samples + 1:
        coef, sd, r2 = regress(_scaled(Z, V, A, sz, sv, sa, True), F)
        ms = coef[2] / sa
        ms_std = sd[2] / sa
        if ms_std < ms_max_std and ms_lo <= ms <= ms_hi:
            return coef[0] / sz, coef[1] / sv, ms, True, sd[0] / sz, sd[1] / sv, ms_std, r2, m, 0
    y = np.empty(m)
    for i in range(m):
        y[i] = F[i] - ms_prior * A[i]
    coef, sd, r2 = regress(_scaled(Z, V, A, sz, sv, sa, False), y)
    return coef[0] / sz, coef[1] / sv, ms_prior, False, sd[0] / sz, sd[1] / sv, nan, r2, m, 0


def regression_method(fit, ctx, results: dict) -> MethodResult:
    """Method 1 on an interval fit (:class:`.interval_fit.IntervalFit`): the loop regression
    over the contact samples with the soil mass of ``ctx``."""
    cfg, md = ctx.cfg, ctx.machine.drum_mass
    c, mo = fit.contact, fit.motion
    min_samples = max(8, int(math.ceil(cfg.contact_min_fraction * ctx.m_int)))
    loop = loop_regression(c.fc, mo.z, mo.v, mo.a, c.contact, ctx.ms_prior,
                           ctx.identify_ms and ctx.loss_fraction > 0.0,
                           cfg.soil_mass_max_relative_error * md, 0.0, 2.0 * md, min_samples)
    if loop.code:
        return MethodResult(reason=f"only {loop.n} samples in contact")
    identified = loop.ms_identified or ctx.ms_carried   # carried: identified from earlier data
    quality = float(min(max(loop.r2, 0.0), 1.0)) if math.isfinite(loop.r2) else 0.0
    return MethodResult(loop.ks, loop.cs, loop.ks_std,
                        regression_uncertainty(loop, ctx, identified), quality, loop.ms,
                        identified)
