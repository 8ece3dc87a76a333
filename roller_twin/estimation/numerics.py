"""Shared compiled numerics of the estimator's steps (numba ``njit(cache=True)``, pure-Python
fallback without numba): means, unwrapping, least squares, harmonic design matrices.

Numerics (documented choices):

- cos/sin(k * step * theta) by the angle-addition recurrence from one cos/sin per sample
  (error grows ~k eps: < 1e-14 for the <= 40 orders supported);
- least squares by the normal equations solved with a Cholesky factorisation (the designs are
  well conditioned, cond(X) < 10 for the supported choices); a pivot below 1e-10 of its
  diagonal (rank deficient or cond(X) >~ 1e5) falls back to SVD least squares
  (lstsq, cutoff eps * max(n, p) as numpy);
- sums are sequential (numpy sums pairwise): differences at the 1e-16 relative level.

numba keys a cached kernel on its own source file only; :func:`uses` (called at the import of
every step module whose kernels call kernels of other modules) drops a module's cache when a
module it calls is newer, so a stale callee never runs. Kernels never raise on finite input;
invalid scalar input gives NaN (error_model numpy).
"""
from __future__ import annotations

import math

import numpy as np

from ..model._jit import drop_stale_cache, njit

__all__ = ["TWO_PI", "uses", "mean", "std", "unwrap", "lstsq", "regress", "base_angles",
           "double_angles", "basis_from", "fit_design", "harmonic_amplitude"]

TWO_PI = 2.0 * math.pi
_EPS = 2.220446049250313e-16   # float64 machine epsilon (numpy's lstsq rcond=None: eps*max(n,p))


def uses(module_file: str, *modules) -> None:
    """Drop the numba cache of ``module_file`` when one of ``modules`` (whose kernels it
    calls) changed after it was compiled."""
    drop_stale_cache(module_file, [m.__file__ for m in modules])


@njit(error_model="numpy")
def mean(x):
    s = 0.0
    for v in x:
        s += v
    return s / x.size


@njit(error_model="numpy")
def std(x):
    """Population standard deviation (numpy's np.std, ddof 0)."""
    m = mean(x)
    s = 0.0
    for v in x:
        s += (v - m) * (v - m)
    return math.sqrt(s / x.size)


@njit(error_model="numpy")
def unwrap(p):
    """np.unwrap(p) (period 2 pi), same arithmetic."""
    n = p.size
    out = np.empty(n)
    if n == 0:
        return out
    out[0] = p[0]
    corr = 0.0
    for i in range(1, n):
        dd = p[i] - p[i - 1]
        if abs(dd) < math.pi:   # no correction (pc = 0): the modulo only where it is used
            out[i] = p[i] + corr
            continue
        ddmod = (dd + math.pi) % TWO_PI - math.pi
        if ddmod == -math.pi and dd > 0.0:
            ddmod = math.pi
        corr += ddmod - dd
        out[i] = p[i] + corr
    return out


@njit(error_model="numpy")
def cholesky(G):
    """Lower Cholesky factor of the symmetric matrix G and whether G is (numerically) positive
    definite: every pivot must exceed 1e-10 of its diagonal entry."""
    p = G.shape[0]
    L = np.zeros((p, p))
    for j in range(p):
        s = G[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not (s > 1e-10 * G[j, j]) or not (G[j, j] > 0.0):
            return L, False
        d = math.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, p):
            t = G[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / d
    return L, True


@njit(error_model="numpy")
def cholesky_solve(L, B):
    """Solve (L L^T) X = B for X (B: p x m)."""
    p, m = B.shape
    X = np.empty((p, m))
    for c in range(m):
        for i in range(p):      # forward: L y = b
            t = B[i, c]
            for k in range(i):
                t -= L[i, k] * X[k, c]
            X[i, c] = t / L[i, i]
        for i in range(p - 1, -1, -1):   # backward: L^T x = y
            t = X[i, c]
            for k in range(i + 1, p):
                t -= L[k, i] * X[k, c]
            X[i, c] = t / L[i, i]
    return X


@njit(error_model="numpy")
def lstsq(X, S):
    """Least-squares coefficients (p x m) of X (n x p) for S (n x m): Cholesky-solved normal
    equations, SVD least squares when X^T X is not numerically positive definite."""
    G = X.T @ X
    B = X.T @ S
    L, ok = cholesky(G)
    if ok:
        return cholesky_solve(L, B)
    return np.linalg.lstsq(X, S, _EPS * max(X.shape[0], X.shape[1]))[0]


@njit(error_model="numpy")
def regress(X, y):
    """(coef, std, r2): least squares with covariance via the Cholesky inverse of X^T X; SVD
    least squares (std inf) when that is not positive definite."""
    n, p = X.shape
    G = X.T @ X
    L, ok = cholesky(G)
    if ok:
        inv = cholesky_solve(L, np.eye(p))
        coef = inv @ (X.T @ y)
    else:
        inv = np.empty((0, 0))
        coef = np.linalg.lstsq(X, y, _EPS * max(n, p))[0]
    resid = y - X @ coef
    rr = 0.0
    for v in resid:
        rr += v * v
    dof = max(n - p, 1)
    s2 = rr / dof
    std = np.empty(p)
    for k in range(p):
        std[k] = math.sqrt(max(inv[k, k] * s2, 0.0)) if ok else math.inf
    ym = mean(y)
    tss = 0.0
    for v in y:
        tss += (v - ym) * (v - ym)
    r2 = 1.0 - rr / tss if tss > 0.0 else math.nan
    return coef, std, r2


@njit(error_model="numpy")
def base_angles(th, step):
    """(cos, sin) of ``step * th`` per sample (one cos and one sin call each)."""
    n = th.size
    c = np.empty(n)
    sn = np.empty(n)
    for i in range(n):
        a = step * th[i]
        c[i] = math.cos(a)
        sn[i] = math.sin(a)
    return c, sn


@njit(error_model="numpy")
def double_angles(c, sn):
    """(cos 2a, sin 2a) from (cos a, sin a)."""
    n = c.size
    c2 = np.empty(n)
    s2 = np.empty(n)
    for i in range(n):
        c2[i] = (c[i] - sn[i]) * (c[i] + sn[i])
        s2[i] = 2.0 * sn[i] * c[i]
    return c2, s2


@njit(error_model="numpy")
def basis_from(c1, s1, n_orders, n_trend):
    """Design matrix (n, n_trend + 2 n_orders): [1, tau, tau^2, ..., cos a, sin a, cos 2a,
    sin 2a, ...] from (cos a, sin a) per sample by the angle-addition recurrence,
    tau = linspace(-1, 1, n)."""
    n = c1.size
    X = np.empty((n, n_trend + 2 * n_orders))
    d = 2.0 / (n - 1) if n > 1 else 0.0
    for i in range(n):
        tau = 0.0
        if n > 1:
            tau = -1.0 + i * d if i < n - 1 else 1.0
        v = 1.0
        for k in range(n_trend):
            X[i, k] = v
            v *= tau
        cb = c1[i]
        sb = s1[i]
        c = cb
        s = sb
        for j in range(n_orders):
            X[i, n_trend + 2 * j] = c
            X[i, n_trend + 2 * j + 1] = s
            c, s = c * cb - s * sb, s * cb + c * sb
    return X


@njit(error_model="numpy")
def fit_design(X, S):
    """(coef (p, m), residual RMS per signal with n - p degrees of freedom) of S on X."""
    coef = lstsq(X, S)
    R = S - X @ coef
    n, p = X.shape
    m = S.shape[1]
    dof = max(n - p, 1)
    rms = np.empty(m)
    for c in range(m):
        acc = 0.0
        for i in range(n):
            acc += R[i, c] * R[i, c]
        rms[c] = math.sqrt(acc / dof)
    return coef, rms


@njit(error_model="numpy")
def harmonic_amplitude(coef, n_trend, step, n_orders, order, col):
    """Amplitude of harmonic ``order`` (multiple of Omega) of signal ``col``; NaN if not fitted."""
    k = int(round(order / step)) - 1
    if k < 0 or k >= n_orders or abs((k + 1) * step - order) > 1e-9:
        return math.nan
    return math.hypot(coef[n_trend + 2 * k, col], coef[n_trend + 2 * k + 1, col])
