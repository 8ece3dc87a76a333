"""Compiled numeric kernels of the estimator (numba ``njit(cache=True)``, pure-Python fallback).

One implementation of every per-interval computation: the public functions of
:mod:`.preprocess`, :mod:`.regression`, :mod:`.contact_force`, :mod:`.icmv` and :mod:`.modulus`
call these, and :func:`interval_core` fuses them for :func:`.analysis.analyse_interval` (one
compiled call per analysed interval instead of ~200 small numpy calls). All kernels live in
this one file so numba's on-disk cache (keyed on the source file) never runs a stale callee.

Numerics (documented choices, same results as the former numpy code up to rounding):

- cos/sin(k * step * theta) by the angle-addition recurrence from one cos/sin per sample
  (error grows ~k eps: < 1e-14 for the <= 40 orders supported);
- least squares by the normal equations solved with a Cholesky factorisation (the designs are
  well conditioned, cond(X) < 10 for the supported choices); a pivot below 1e-10 of its
  diagonal (rank deficient or cond(X) >~ 1e5) falls back to SVD least squares
  (lstsq, cutoff eps * max(n, p) as numpy);
- sums are sequential (numpy sums pairwise): differences at the 1e-16 relative level.

Units and signs are those of the calling modules (SI; z positive down inside the physics).
Kernels never raise on finite input; invalid scalar input gives NaN (error_model numpy).
"""
from __future__ import annotations

import math

import numpy as np

from ..model._jit import njit

TWO_PI = 2.0 * math.pi
_EPS = 2.220446049250313e-16   # float64 machine epsilon (numpy's lstsq rcond=None: eps*max(n,p))

# layout of the float vector returned by interval_core
R_CMV, R_RMV, R_CCV, R_SUB, R_SIGMA_FC, R_IMPACT, R_WINDOW_LOSS, R_LOSS_FRACTION = range(8)
R_AMPLITUDE, R_AD1_RE, R_AD1_IM, R_AF1_RE, R_AF1_IM, R_FC_MAX, R_FC_MIN, R_FC_STD = range(8, 16)
R_KS, R_CS, R_MS, R_MS_IDENT, R_KS_STD, R_CS_STD, R_MS_STD, R_R2, R_REG_N, R_REG_CODE = range(16, 26)
R_RESID_RMS, R_DRUM_RMS, R_STEP, R_N_TREND, R_N_ORDERS, R_AIRBORNE = range(26, 32)
R_AF1M_RE, R_AF1M_IM, R_FRAME_RMS = range(32, 35)   # the measured frame (NaN without one)
R_SIZE = 35


# ----------------------------------------------------------------------------- small helpers
@njit(error_model="numpy")
def _mean(x):
    s = 0.0
    for v in x:
        s += v
    return s / x.size


@njit(error_model="numpy")
def _std(x):
    """Population standard deviation (numpy's np.std, ddof 0)."""
    m = _mean(x)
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
def window_summary(theta, freq, m0e0, context):
    """(unwrapped theta, mean frequency and mean m0e0 over [context:], frequency min/max and
    m0e0 min/max over the whole window)."""
    n = freq.size
    f_sum = 0.0
    m_sum = 0.0
    for i in range(context, n):
        f_sum += freq[i]
        m_sum += m0e0[i]
    k = n - context
    f_min = f_max = freq[0]
    m_min = m_max = m0e0[0]
    for i in range(n):
        f_min = min(f_min, freq[i])
        f_max = max(f_max, freq[i])
        m_min = min(m_min, m0e0[i])
        m_max = max(m_max, m0e0[i])
    return unwrap(theta), f_sum / k, m_sum / k, f_min, f_max, m_min, m_max


# ----------------------------------------------------------------------------- least squares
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
def harmonic_basis(th, n_orders, step, n_trend):
    """Design matrix (n, n_trend + 2 n_orders): [1, tau, tau^2, ..., cos(s th), sin(s th),
    cos(2 s th), sin(2 s th), ...], s = ``step``, tau = linspace(-1, 1, n)."""
    c, sn = base_angles(th, step)
    return basis_from(c, sn, n_orders, n_trend)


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
def harmonic_fit(th, S, n_orders, step, n_trend):
    """(design X, coef (p, m), residual RMS per signal with n - p degrees of freedom)."""
    X = harmonic_basis(th, n_orders, step, n_trend)
    coef, rms = fit_design(X, S)
    return X, coef, rms


@njit(error_model="numpy")
def harmonic_amplitude(coef, n_trend, step, n_orders, order, col):
    """Amplitude of harmonic ``order`` (multiple of Omega) of signal ``col``; NaN if not fitted."""
    k = int(round(order / step)) - 1
    if k < 0 or k >= n_orders or abs((k + 1) * step - order) > 1e-9:
        return math.nan
    return math.hypot(coef[n_trend + 2 * k, col], coef[n_trend + 2 * k + 1, col])


# ----------------------------------------------------------------------------- ICMV
@njit(error_model="numpy")
def icmv_values(a05, a1, a15, a2, a25, a3):
    """(cmv, rmv, ccv) from the amplitudes at orders 0.5, 1, 1.5, 2, 2.5, 3 (see :mod:`.icmv`)."""
    if not (a1 > 0.0):
        return math.nan, math.nan, math.nan
    cmv = 300.0 * a2 / a1
    rmv = a05 / a1
    ccv = 100.0 * (a05 + a15 + a2 + a25 + a3) / (a05 + a1)
    return cmv, rmv, ccv


# ----------------------------------------------------------------------------- impacts
@njit(error_model="numpy")
def detect_impact(fc0, sigma, weight, pre, start):
    """Kernel of :func:`.contact_force.detect_impact`: (i, f_off, j) with the flight j:i, or
    i = -1 when there is no clear impact."""
    n = fc0.size
    if n < pre + 3:
        return -1, math.nan, -1
    first = max(pre, start)
    if first >= n - 1:
        return -1, math.nan, -1
    k = first
    jump = fc0[first + 1] - fc0[first]
    for q in range(first + 1, n - 1):
        dq = fc0[q + 1] - fc0[q]
        if dq > jump:
            jump = dq
            k = q
    before = 0.0
    for q in range(k - pre, k):
        before += abs(fc0[q + 1] - fc0[q])
    before /= pre
    if jump < max(8.0 * sigma, 0.1 * weight) or jump < 4.0 * before:
        return -1, math.nan, -1
    i = k + 1
    level = _mean(fc0[i - pre:i])
    if level > fc0.min() + 4.0 * sigma + 0.02 * weight:
        return -1, math.nan, -1
    tol = max(4.0 * sigma, 0.02 * weight)
    j = i - 1
    while j > 0 and abs(fc0[j - 1] - level) < tol:
        j -= 1
    return i, _mean(fc0[j:i]), j


@njit(error_model="numpy")
def impact_shape(theta, theta_impact, omega):
    """Kernel of :func:`.contact_force.impact_shape`: (h, h')."""
    T = TWO_PI / omega
    n = theta.size
    h = np.empty(n)
    hv = np.empty(n)
    for i in range(n):
        s = ((theta[i] - theta_impact) % TWO_PI) / omega
        h[i] = -s * s / (2.0 * T) + 0.5 * s - T / 12.0
        hv[i] = 0.5 - s / T
    return h, hv


# ----------------------------------------------------------------------------- loop regression
@njit(error_model="numpy")
def _regress(X, y):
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
    ym = _mean(y)
    tss = 0.0
    for v in y:
        tss += (v - ym) * (v - ym)
    r2 = 1.0 - rr / tss if tss > 0.0 else math.nan
    return coef, std, r2


@njit(error_model="numpy")
def loop_regression(fc, z, v, acc, mask, ms_prior, identify_ms, ms_max_std, ms_lo, ms_hi,
                    min_samples):
    """Kernel of :func:`.regression.loop_regression`: (ks, cs, ms, ms_identified, ks_std, cs_std,
    ms_std, r2, n, code), code 1 = fewer than ``min_samples`` contact samples (all NaN)."""
    idx = np.nonzero(mask)[0]
    m = idx.size
    nan = math.nan
    if m < min_samples:
        return nan, nan, nan, False, nan, nan, nan, nan, m, 1
    F = fc[idx]
    Z = z[idx]
    V = v[idx]
    A = acc[idx]
    sz = max(_std(Z), 1e-12)
    sv = max(_std(V), 1e-12)
    sa = max(_std(A), 1e-12)
    if identify_ms and m >= min_samples + 1:
        X = np.empty((m, 4))
        for i in range(m):
            X[i, 0] = Z[i] / sz
            X[i, 1] = V[i] / sv
            X[i, 2] = A[i] / sa
            X[i, 3] = 1.0
        coef, std, r2 = _regress(X, F)
        ms = coef[2] / sa
        ms_std = std[2] / sa
        if ms_std < ms_max_std and ms_lo <= ms <= ms_hi:
            return (coef[0] / sz, coef[1] / sv, ms, True, std[0] / sz, std[1] / sv, ms_std, r2,
                    m, 0)
    X = np.empty((m, 3))
    y = np.empty(m)
    for i in range(m):
        X[i, 0] = Z[i] / sz
        X[i, 1] = V[i] / sv
        X[i, 2] = 1.0
        y[i] = F[i] - ms_prior * A[i]
    coef, std, r2 = _regress(X, y)
    return coef[0] / sz, coef[1] / sv, ms_prior, False, std[0] / sz, std[1] / sv, nan, r2, m, 0


# ----------------------------------------------------------------------------- Lundberg modulus
@njit(error_model="numpy")
def lundberg_stiffness(E, F, L, R, nu=0.25):
    """Drum-soil stiffness (N/m) for modulus E (Pa) under force F (N, > 0); NaN if undefined."""
    b = math.sqrt(16.0 * R * (1.0 - nu**2) * F / (math.pi * E * L))
    return math.pi * E * L / (2.0 * (1.0 - nu**2) * (1.8864 + math.log(L / b)))


@njit(error_model="numpy")
def lundberg_modulus(ks, F, L, R, nu=0.25):
    """Inverse of :func:`lundberg_stiffness` in E (Pa); NaN when not defined (ks or F <= 0 or
    the contact half-width b would exceed L). Safeguarded Newton on ln E."""
    if not (ks > 0.0 and F > 0.0 and math.isfinite(ks) and math.isfinite(F)):
        return math.nan
    c = 2.0 * (1.0 - nu**2) / (math.pi * L)
    arg = 16.0 * R * (1.0 - nu**2) * F / (math.pi * L)
    if not (arg > 0.0):
        return math.nan
    beta = 1.8864 + math.log(L) - 0.5 * math.log(arg)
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
    if b >= L or not (abs(lundberg_stiffness(E, F, L, R, nu) - ks) <= 1e-8 * ks):
        return math.nan
    return E


@njit(error_model="numpy")
def lundberg_tangent_stiffness(E, F, L, R, nu=0.25):
    """Tangent stiffness dP/dz (N/m) of the Lundberg law at force F (N) for modulus E (Pa)."""
    a = 2.0 * (1.0 - nu**2) / (math.pi * E * L)
    inv = 1.0 / lundberg_stiffness(E, F, L, R, nu) - 0.5 * a
    return 1.0 / inv if inv > 0.0 else math.inf


@njit(error_model="numpy")
def lundberg_modulus_from_tangent(kt, F, L, R, nu=0.25):
    """E (Pa) whose Lundberg tangent stiffness at force F equals ``kt`` (N/m); NaN if none.
    Newton on ln E (ln kt is smooth and increasing in ln E), started from the secant inverse."""
    e0 = lundberg_modulus(kt, F, L, R, nu)
    if not math.isfinite(e0):
        return math.nan
    u = math.log(e0) - 0.1  # the tangent exceeds the secant: the root lies below e0
    target = math.log(kt)
    for _ in range(30):
        t0 = lundberg_tangent_stiffness(math.exp(u), F, L, R, nu)
        t1 = lundberg_tangent_stiffness(math.exp(u + 1e-6), F, L, R, nu)
        if not (t0 > 0.0 and t1 > 0.0):
            return math.nan
        g0 = math.log(t0)
        slope = (math.log(t1) - g0) / 1e-6
        if not (slope > 0.0 and math.isfinite(g0)):
            return math.nan
        step = (g0 - target) / slope
        u -= max(min(step, 2.0), -2.0)
        if abs(step) < 1e-12:
            break
    E = math.exp(u)
    ok = abs(lundberg_tangent_stiffness(E, F, L, R, nu) / kt - 1.0) < 1e-8
    return E if ok else math.nan


@njit(error_model="numpy")
def lundberg_constants(L, R, nu):
    """(kappa, beta0) of the Lundberg law written in x = F / E (dimensionless force):
    z = kappa x (beta0 - ln(x) / 2), kappa = 2 (1 - nu^2) / (pi L) (m),
    beta0 = 1.8864 + ln L - ln(16 R (1 - nu^2) / (pi L)) / 2 (Eq. 10 with b = b(F))."""
    kappa = 2.0 * (1.0 - nu * nu) / (math.pi * L)
    beta0 = 1.8864 + math.log(L) - 0.5 * math.log(16.0 * R * (1.0 - nu * nu) / (math.pi * L))
    return kappa, beta0


@njit(error_model="numpy")
def _lundberg_w(A, w):
    """Root w > 1/2 of phi(w) = w - ln(w) / 2 - A = 0 (Halley steps from ``w``, or from
    A + ln(A) / 2 when ``w`` is not > 0.55); NaN when A < 0.6 - ln(0.6) / 2 (contact
    half-width ~ drum length: outside Eq. 10). phi is increasing and convex for w > 1/2."""
    if not (A > 0.6 - 0.5 * math.log(0.6)):
        return math.nan
    if not (w > 0.55):
        w = A + 0.5 * math.log(max(A, 1.0))
    for _ in range(40):
        phi = w - 0.5 * math.log(w) - A
        d1 = 1.0 - 0.5 / w
        d2 = 0.5 / (w * w)
        dw = phi * d1 / (d1 * d1 - 0.5 * phi * d2)
        w -= dw
        if w <= 0.5:
            w = 0.5 + 1e-9
        if abs(dw) <= 1e-6 * w:     # cubic convergence: the error left is ~ (dw / w)^3
            break
    return w


@njit(error_model="numpy")
def _branch_eval(F, Z, kappa, beta0, E, off, w, x, dx):
    """Sum of squared force residuals F_i - E x_i of the Lundberg law at deflection
    Z_i + off; fills x_i = P_i / E, dx_i = dx/dz and w_i (warm start in, root out). NaN when
    a deflection lies outside Eq. 10."""
    ss = 0.0
    for i in range(F.size):
        y = (Z[i] + off) / kappa
        if y > 0.0:
            wi = _lundberg_w(beta0 - 0.5 * math.log(y), w[i])
            if not math.isfinite(wi):
                return math.nan
            w[i] = wi
            x[i] = y / wi
            dx[i] = 1.0 / (kappa * (wi - 0.5))
        else:
            x[i] = 0.0
            dx[i] = 0.0
        r = F[i] - E * x[i]
        ss += r * r
    return ss


@njit(error_model="numpy")
def _branch_reduced(F, Z, kappa, beta0, off, w, x, dx):
    """Offset-only view of the fit (E eliminated: E*(off) = sum F x / sum x^2): returns
    (E*, G, ss) with G = sum (F - E* x) dx/dz, the objective's slope being -2 E* G."""
    if not math.isfinite(_branch_eval(F, Z, kappa, beta0, 0.0, off, w, x, dx)):
        return math.nan, math.nan, math.nan
    sfx = 0.0
    sxx = 0.0
    for i in range(F.size):
        sfx += F[i] * x[i]
        sxx += x[i] * x[i]
    if not (sxx > 0.0):
        return math.nan, math.nan, math.nan
    E = sfx / sxx
    G = 0.0
    ss = 0.0
    for i in range(F.size):
        r = F[i] - E * x[i]
        G += r * dx[i]
        ss += r * r
    return E, G, ss


@njit(error_model="numpy")
def _branch_offset_root(F, Z, kappa, beta0, off, d, w, x, dx):
    """Fallback of :func:`lundberg_branch_fit` when Gauss-Newton zig-zags (a sample at the
    unloaded edge): the optimal offset as the root of G (:func:`_branch_reduced`), bracketed
    by expanding +-d about ``off`` (G > 0 below the optimum, < 0 above), then Illinois
    false position. Returns (E, offset, ss), NaN without a bracket."""
    nan = math.nan
    a = off - d
    b = off + d
    Ea, Ga, sa = _branch_reduced(F, Z, kappa, beta0, a, w, x, dx)
    Eb, Gb, sb = _branch_reduced(F, Z, kappa, beta0, b, w, x, dx)
    for _ in range(40):
        if Ga > 0.0 and Gb < 0.0:
            break
        d *= 2.0
        if not (Ga > 0.0):
            a = off - d
            Ea, Ga, sa = _branch_reduced(F, Z, kappa, beta0, a, w, x, dx)
        if not (Gb < 0.0):
            b = off + d
            Eb, Gb, sb = _branch_reduced(F, Z, kappa, beta0, b, w, x, dx)
    if not (Ga > 0.0 and Gb < 0.0):
        return nan, nan, nan
    tol = 1e-10 * (abs(a) + abs(b) + d)
    side = 0
    for _ in range(200):
        c = (a * Gb - b * Ga) / (Gb - Ga)
        Ec, Gc, sc = _branch_reduced(F, Z, kappa, beta0, c, w, x, dx)
        if not math.isfinite(Gc):
            return nan, nan, nan
        if Gc > 0.0:
            a, Ga, Ea, sa = c, Gc, Ec, sc
            if side == -1:
                Gb *= 0.5
            side = -1
        else:
            b, Gb, Eb, sb = c, Gc, Ec, sc
            if side == 1:
                Ga *= 0.5
            side = 1
        if b - a < tol or Gc == 0.0:
            break
    return (Ea, a, sa) if sa <= sb else (Eb, b, sb)


@njit(error_model="numpy")
def lundberg_branch_fit(F, Z, L, R, nu):
    """Fit of the Lundberg force-deflection law to (F_i, z_i): kernel of
    :func:`.modulus.fit_lundberg_branch`. Returns (E, offset, rms, code): E (Pa) and offset
    (m) minimise sum (F_i - P(z_i + offset; E))^2, P the Lundberg force at deflection
    z + offset (0 for z + offset <= 0), rms the force residual RMS (N); code 0 ok, 2 fewer
    than 3 samples with F > 0 or no positive force-displacement slope, 3 no convergence or E
    outside the range of Eq. 10 (then E = offset = NaN).

    With x = F / E the law is z = kappa psi(x) (:func:`lundberg_constants`), so at a fixed
    offset the force is linear in E: P = E x((z + offset) / kappa). Start: least squares in z
    (explicit) with the offset eliminated, Gauss-Newton on ln E from the secant inverse of the
    linear slope; then Gauss-Newton in (E, offset) on the force residuals with step halving.
    Converged when the Gauss-Newton step would change E and offset by < 1e-8 (relative to E
    and to the RMS deflection). A sample near the unloaded edge z + offset -> 0 (the law's
    slope drops to 0 there: a kink) can make the steps zig-zag: when no step lowers the
    objective or 12 steps do not converge, the offset is found as a bracketed root of the
    slope of the objective with E eliminated (:func:`_branch_offset_root`). Such a kink can
    also hold a local minimum (a noisy branch reaching ~zero force): then the fit may stop
    there instead of at the global one (synthetic test: 7 of 648 branches with force noise
    > 4 % of the force range starting near zero force; none seen on simulated rolling).
    """
    nan = math.nan
    n = F.size
    kappa, beta0 = lundberg_constants(L, R, nu)
    # --- start: z-residual fit on the samples with F > 0 (ln F defined) ----------------------
    m = 0
    fm = 0.0
    zm = 0.0
    for i in range(n):
        if F[i] > 0.0:
            m += 1
            fm += F[i]
            zm += Z[i]
    if m < 3:
        return nan, nan, nan, 2
    fm /= m
    zm /= m
    sfz = 0.0
    szz = 0.0
    for i in range(n):
        if F[i] > 0.0:
            sfz += (F[i] - fm) * (Z[i] - zm)
            szz += (Z[i] - zm) * (Z[i] - zm)
    if not (sfz > 0.0 and szz > 0.0):
        return nan, nan, nan, 2
    e0 = lundberg_modulus(sfz / szz, fm, L, R, nu)
    if not math.isfinite(e0):
        return nan, nan, nan, 3
    # z_i + off = (kappa / E) F_i (beta0 + (ln E - ln F_i) / 2); centred g = F (beta0 - ln F / 2)
    g = np.empty(m)
    h = np.empty(m)
    zc = np.empty(m)
    lf = np.empty(m)
    k = 0
    for i in range(n):
        if F[i] > 0.0:
            lf[k] = math.log(F[i])
            g[k] = F[i] * (beta0 - 0.5 * lf[k])
            h[k] = F[i]
            zc[k] = Z[i] - zm
            k += 1
    gm = _mean(g)
    for k in range(m):
        g[k] -= gm
        h[k] -= fm
    ell = math.log(e0)
    for _ in range(50):
        s = kappa * math.exp(-ell)
        num = 0.0
        den = 0.0
        for k in range(m):
            mod = s * (g[k] + 0.5 * ell * h[k])
            jac = 0.5 * s * h[k] - mod
            num += (mod - zc[k]) * jac
            den += jac * jac
        if not (den > 0.0):
            return nan, nan, nan, 3
        step = -num / den
        ell += max(min(step, 1.0), -1.0)
        if abs(step) < 1e-9:
            break
    E = math.exp(ell)
    s = kappa / E
    off = 0.0
    k = 0
    for i in range(n):
        if F[i] > 0.0:
            off += s * F[i] * (beta0 + 0.5 * (ell - lf[k])) - Z[i]
            k += 1
    off /= m
    # --- force residuals: Gauss-Newton in (E, offset) ----------------------------------------
    w = np.zeros(n)      # Lundberg w = 1.8864 + ln(L / b) per sample; start: that of F_i
    k = 0
    for i in range(n):
        if F[i] > 0.0:
            w[i] = beta0 + 0.5 * (ell - lf[k])
            k += 1
    x = np.empty(n)
    dx = np.empty(n)   # dx/dz = 1 / (kappa (w - 1/2))
    w1 = np.empty(n)
    x1 = np.empty(n)
    dx1 = np.empty(n)
    ss = _branch_eval(F, Z, kappa, beta0, E, off, w, x, dx)
    if not math.isfinite(ss):
        return nan, nan, nan, 3
    zs = max(math.sqrt(szz / m), 1e-12)
    converged = False
    for _ in range(12):
        a11 = 0.0
        a12 = 0.0
        a22 = 0.0
        b1 = 0.0
        b2 = 0.0
        for i in range(n):
            r = F[i] - E * x[i]
            j2 = E * dx[i]
            a11 += x[i] * x[i]
            a12 += x[i] * j2
            a22 += j2 * j2
            b1 += x[i] * r
            b2 += j2 * r
        det = a11 * a22 - a12 * a12
        if not (det > 1e-12 * a11 * a22):
            return nan, nan, nan, 3
        dE = (a22 * b1 - a12 * b2) / det
        doff = (a11 * b2 - a12 * b1) / det
        if abs(dE) < 1e-8 * E and abs(doff) < 1e-8 * zs:   # the Gauss-Newton step is nil
            converged = True
            break
        t = 1.0
        accepted = False
        for _h in range(30):
            E1 = E + t * dE
            off1 = off + t * doff
            if E1 > 0.0:
                w1[:] = w
                ss1 = _branch_eval(F, Z, kappa, beta0, E1, off1, w1, x1, dx1)
                if math.isfinite(ss1) and ss1 <= ss:
                    accepted = True
                    break
            t *= 0.5
        if not accepted:     # no lower objective along the Gauss-Newton direction
            break
        E, off, ss = E1, off1, ss1
        w, w1 = w1, w
        x, x1 = x1, x
        dx, dx1 = dx1, dx
    if not converged:
        E, off, ss = _branch_offset_root(F, Z, kappa, beta0, off, 4.0 * abs(doff) + 1e-6 * zs,
                                         w, x, dx)
        if not (E > 0.0 and math.isfinite(ss)):
            return nan, nan, nan, 3
    return E, off, math.sqrt(ss / n), 0


@njit(error_model="numpy")
def loading_branch_modulus(fc, z, v, acc, contact, ms, cs, gravity, L, R, nu, min_samples):
    """Kernel of :func:`.modulus.loading_branch_modulus`: Lundberg fit to the loading branch
    (contact and v > 0) of the soil spring force P = Fc + ms g - ms z'' - cs z' against z.
    Returns (E, offset, rms, n, code), code 1 = fewer than ``min_samples`` branch samples,
    else as :func:`lundberg_branch_fit`."""
    n = 0
    for i in range(fc.size):
        if contact[i] and v[i] > 0.0:
            n += 1
    if n < min_samples:
        return math.nan, math.nan, math.nan, n, 1
    F = np.empty(n)
    Z = np.empty(n)
    k = 0
    for i in range(fc.size):
        if contact[i] and v[i] > 0.0:
            F[k] = fc[i] + ms * gravity - ms * acc[i] - cs * v[i]
            Z[k] = z[i]
            k += 1
    E, off, rms, code = lundberg_branch_fit(F, Z, L, R, nu)
    return E, off, rms, n, code


# ----------------------------------------------------------------------------- one interval
@njit(error_model="numpy")
def interval_core(drum, frame, has_frame, frame_in_fc, theta, th, freq, m0e0, context, omega, m_mean, k_max, half,
                  trend_order, subharmonic_rmv, frame_harmonics, md, mf, weight, kdf, cdf,
                  contact_threshold, ms_prior, identify_cfg, ms_max_std, ms_hi,
                  contact_min_fraction):
    """Numeric core of :func:`.analysis.analyse_interval` from the harmonic fits to the loop
    regression (see there for the method). Inputs: window samples (accelerations positive up,
    theta wrapped and ``th`` unwrapped), ``context`` lead-in samples, omega = 2 pi f_mean,
    ``m_mean`` the mean eccentric moment over the interval.
    Returns (r, coef, fc, zd, vd, ad_down, contact): r a float vector (``R_*`` indices), coef
    the integration fit's coefficients, the arrays over the interval [context:], z down."""
    n = drum.size
    r = np.full(R_SIZE, math.nan)
    # --- ICMV fit: Omega/2 family when >= 2 revolutions, offset only -------------------------
    # one cos/sin per sample: of theta/2 when the Omega/2 family is fitted, else of theta
    step_s = 0.5 if half else 1.0
    cb, sb = base_angles(th, step_s)
    if half:
        c1, s1 = double_angles(cb, sb)
    else:
        c1, s1 = cb, sb
    n_spec = int(round(min(k_max, 3) / step_s))
    S1 = np.empty((n, 1))
    S1[:, 0] = drum
    coef_s = lstsq(basis_from(cb, sb, n_spec, 1), S1)   # (its residual is not needed)
    a05 = harmonic_amplitude(coef_s, 1, step_s, n_spec, 0.5, 0)
    a1 = harmonic_amplitude(coef_s, 1, step_s, n_spec, 1.0, 0)
    a15 = harmonic_amplitude(coef_s, 1, step_s, n_spec, 1.5, 0)
    a2 = harmonic_amplitude(coef_s, 1, step_s, n_spec, 2.0, 0)
    a25 = harmonic_amplitude(coef_s, 1, step_s, n_spec, 2.5, 0)
    a3 = harmonic_amplitude(coef_s, 1, step_s, n_spec, 3.0, 0)
    cmv, rmv, ccv = icmv_values(a05, a1, a15, a2, a25, a3)
    sub = half and rmv > subharmonic_rmv
    r[R_CMV], r[R_RMV], r[R_CCV], r[R_SUB] = cmv, rmv, ccv, 1.0 if sub else 0.0
    # --- integration fit ---------------------------------------------------------------------
    if sub:
        step, n_trend = 0.5, 1
    else:
        step, n_trend = 1.0, trend_order + 1
    n_ord = int(round(k_max / step))
    m = 2 if has_frame else 1
    S = np.empty((n, m))
    S[:, 0] = drum
    if has_frame:
        S[:, 1] = frame
    if sub:
        X = basis_from(cb, sb, n_ord, n_trend)
    else:
        X = basis_from(c1, s1, n_ord, n_trend)
    coef, rms = fit_design(X, S)
    r[R_STEP], r[R_N_TREND], r[R_N_ORDERS] = step, n_trend, n_ord
    k1 = int(round(1.0 / step)) - 1          # index of order 1
    zd = np.zeros(n)
    vd = np.zeros(n)
    ad_down = np.empty(n)
    harm = np.zeros(n)
    af_down = np.zeros(n)
    # frame in Fc: fitted low harmonics (measured, frame_in_fc) or the drum through the mount
    # transfer (also with a frame channel, whose fit is then only reported: R_AF1M, R_FRAME_RMS)
    fr_c = np.zeros(n_ord)
    fr_s = np.zeros(n_ord)
    af1 = 0j
    measured = has_frame and frame_in_fc
    if has_frame:
        r[R_AF1M_RE] = -coef[n_trend + 2 * k1, 1]
        r[R_AF1M_IM] = coef[n_trend + 2 * k1 + 1, 1]
        r[R_FRAME_RMS] = rms[1]
    for j in range(n_ord):
        order = (j + 1) * step
        wj = order * omega
        if measured:
            if order <= frame_harmonics:
                fr_c[j] = coef[n_trend + 2 * j, 1]
                fr_s[j] = coef[n_trend + 2 * j + 1, 1]
        else:
            kc = kdf + 1j * wj * cdf
            h = kc / (kc - mf * wj * wj)
            xc = (coef[n_trend + 2 * j, 0] - 1j * coef[n_trend + 2 * j + 1, 0]) * h
            fr_c[j] = xc.real
            fr_s[j] = -xc.imag
    if measured:
        af1 = -(coef[n_trend + 2 * k1, 1] - 1j * coef[n_trend + 2 * k1 + 1, 1])
    else:
        jbest = 0
        for j in range(n_ord):
            if abs((j + 1) * step - 1.0) < abs((jbest + 1) * step - 1.0):
                jbest = j
        af1 = -(fr_c[jbest] - 1j * fr_s[jbest])
    cj = np.empty(n_ord)
    sj = np.empty(n_ord)
    cv = np.empty(n_ord)
    sv = np.empty(n_ord)
    cz = np.empty(n_ord)
    sz = np.empty(n_ord)
    for j in range(n_ord):
        wj = (j + 1) * step * omega
        cj[j] = coef[n_trend + 2 * j, 0]
        sj[j] = coef[n_trend + 2 * j + 1, 0]
        cv[j] = cj[j] / wj
        sv[j] = sj[j] / wj
        cz[j] = cj[j] / (wj * wj)
        sz[j] = sj[j] / (wj * wj)
    for i in range(n):
        tr = 0.0
        for k in range(n_trend):
            tr += X[i, k] * coef[k, 0]
        hsum = 0.0
        vsum = 0.0
        dsum = 0.0
        fsum = 0.0
        for j in range(n_ord):
            cc = X[i, n_trend + 2 * j]
            ss = X[i, n_trend + 2 * j + 1]
            hsum += cc * cj[j] + ss * sj[j]
            vsum += ss * cv[j] - cc * sv[j]
            dsum += cc * cz[j] + ss * sz[j]
            fsum += cc * fr_c[j] + ss * fr_s[j]
        harm[i] = hsum
        vd[i] = -vsum
        zd[i] = dsum            # z down = -(-dsum)
        ad_down[i] = -(drum[i] - tr)
        af_down[i] = -fsum
    ad1 = -(coef[n_trend + 2 * k1, 0] - 1j * coef[n_trend + 2 * k1 + 1, 0])
    # --- contact force Fc = Fe + W - md z''_d - mf z''_f ---------------------------------------
    fc = np.empty(n)
    fcs = np.empty(n)
    for i in range(n):
        w2 = TWO_PI * freq[i]
        fe = m0e0[i] * w2 * w2 * s1[i]     # sin(theta)
        fc[i] = fe + weight + md * (-ad_down[i]) + mf * (-af_down[i])
        fcs[i] = fe + weight + md * harm[i] + mf * (-af_down[i])
    sigma = md * rms[0]
    r[R_SIGMA_FC] = sigma
    # --- re-contact impact: the samples miss the impulse (velocity jump dv) ------------------
    i_imp, f_off, _ = detect_impact(fc, sigma, weight, 3, max(context - 1, 3))
    r[R_IMPACT] = 1.0 if i_imp >= 0 else 0.0
    if i_imp >= 0:
        T = TWO_PI / omega
        dv = -f_off * T / md
        th_imp = 0.5 * (th[i_imp - 1] + th[i_imp])
        hz, hv = impact_shape(th, th_imp, omega)
        for i in range(n):
            zd[i] += dv * hz[i]
            vd[i] += dv * hv[i]
            ad_down[i] -= dv / T
            fc[i] -= f_off
            fcs[i] -= f_off
        ad1 = ad1 + dv * (2.0 / T) * np.exp(-1j * th_imp)
    r[R_AD1_RE], r[R_AD1_IM], r[R_AF1_RE], r[R_AF1_IM] = ad1.real, ad1.imag, af1.real, af1.imag
    wl = False
    for i in range(n):
        if fcs[i] <= 0.0 or fc[i] <= 3.0 * sigma:
            wl = True
            break
    r[R_WINDOW_LOSS] = 1.0 if wl else 0.0
    # --- interval only from here on ------------------------------------------------------------
    fc = fc[context:].copy()
    fcs = fcs[context:].copy()
    zd = zd[context:].copy()
    vd = vd[context:].copy()
    ad_down = ad_down[context:].copy()
    m_int = n - context
    threshold = max(contact_threshold * weight, 3.0 * sigma)
    contact = fc > threshold
    cnt = 0
    for i in range(m_int):
        if (fc[i] <= 3.0 * sigma) if i_imp >= 0 else (fcs[i] <= 0.0):
            cnt += 1
    loss = cnt / m_int
    r[R_LOSS_FRACTION] = loss
    r[R_AMPLITUDE] = 0.5 * (zd.max() - zd.min())
    fc_std = _std(fc)
    r[R_FC_MAX], r[R_FC_MIN], r[R_FC_STD] = fc.max(), fc.min(), fc_std
    # a flat "contact force" is a flight (jump mode): counts as loss of contact
    airborne = fc_std < 0.05 * m_mean * omega * omega
    r[R_AIRBORNE] = 1.0 if airborne else 0.0
    if airborne:
        loss = 1.0
    min_samples = max(8, int(math.ceil(contact_min_fraction * m_int)))
    reg = loop_regression(fc, zd, vd, ad_down, contact, ms_prior, identify_cfg and loss > 0.0,
                          ms_max_std, 0.0, ms_hi, min_samples)
    r[R_KS], r[R_CS], r[R_MS] = reg[0], reg[1], reg[2]
    r[R_MS_IDENT] = 1.0 if reg[3] else 0.0
    r[R_KS_STD], r[R_CS_STD], r[R_MS_STD], r[R_R2] = reg[4], reg[5], reg[6], reg[7]
    r[R_REG_N], r[R_REG_CODE] = reg[8], reg[9]
    r[R_RESID_RMS] = rms[0]
    r[R_DRUM_RMS] = _std(drum)
    return r, coef, fc, zd, vd, ad_down, contact


# ----------------------------------------------------------------------------- fused interval
# layout of the parameter vector of analyse_core (built once per config/machine by
# analysis._core_params) and of the extra entries of its result vector (after R_SIZE)
(P_MIN_FREQUENCY, P_HARMONICS, P_TREND_ORDER, P_SUBHARMONIC_RMV, P_FRAME_HARMONICS, P_MD, P_MF,
 P_WEIGHT, P_KDF, P_ETA, P_CONTACT_THRESHOLD, P_IDENTIFY, P_MS_MAX_STD, P_MS_HI,
 P_CONTACT_MIN_FRACTION, P_GRAVITY, P_DRUM_LENGTH, P_DRUM_RADIUS, P_POISSON,
 P_MIN_BRANCH, P_FRAME_IN_FC) = range(21)
P_SIZE = 21
(R_CODE, R_F_MEAN, R_M_MEAN, R_F_MIN, R_F_MAX, R_M_MIN, R_M_MAX, R_TURNS, R_HALF, R_SAT,
 R_E_MODULUS, R_HAS_FRAME) = range(R_SIZE, R_SIZE + 12)
R_FULL_SIZE = R_SIZE + 12


@njit(error_model="numpy")
def analyse_core(drum, frame, has_frame, theta, freq, m0e0, sat, context, sample_rate, P,
                 ms_prior, do_modulus):
    """One compiled call per analysed interval: :func:`window_summary`, the checks of
    :func:`.analysis.analyse_interval` that end it early, :func:`interval_core` and (with
    ``do_modulus``) :func:`loading_branch_modulus`, the same arithmetic as those calls.
    Returns (r, coef, fc, zd, vd, ad_down, contact) as interval_core, r of R_FULL_SIZE:
    r[R_CODE] 0 = analysed, 1 = excitation off or too slow, 2 = window not analysable (then
    only the window summary entries are set and the arrays are empty); r[R_SAT] 1 when a
    sample of ``sat`` is set; r[R_E_MODULUS] the modulus (NaN unless computed);
    r[R_HAS_FRAME] 1 when the frame channel was used (``has_frame``)."""
    r = np.full(R_FULL_SIZE, math.nan)
    r[R_HAS_FRAME] = 1.0 if has_frame else 0.0
    th, f_mean, m_mean, f_min, f_max, m_min, m_max = window_summary(theta, freq, m0e0, context)
    r[R_F_MEAN], r[R_M_MEAN], r[R_F_MIN], r[R_F_MAX] = f_mean, m_mean, f_min, f_max
    r[R_M_MIN], r[R_M_MAX] = m_min, m_max
    any_sat = False
    for v in sat:
        if v:
            any_sat = True
            break
    r[R_SAT] = 1.0 if any_sat else 0.0
    e2 = np.empty((0, 0))
    e1 = np.empty(0)
    eb = np.zeros(0, dtype=np.bool_)
    if not (f_mean >= P[P_MIN_FREQUENCY]) or m_mean <= 0.0:
        r[R_CODE] = 1.0
        return r, e2, e1, e1, e1, e1, eb
    omega = TWO_PI * f_mean
    turns = (th[-1] - th[0]) / TWO_PI
    r[R_TURNS] = turns
    half = turns >= 1.9
    r[R_HALF] = 1.0 if half else 0.0
    nyq = 0.5 * sample_rate
    k_max = int(min(P[P_HARMONICS], math.floor(0.8 * nyq / f_mean)))
    if k_max < 1 or turns < 0.9:
        r[R_CODE] = 2.0
        return r, e2, e1, e1, e1, e1, eb
    r[R_CODE] = 0.0
    trend_order = int(P[P_TREND_ORDER])
    order = min(trend_order, 1) if turns < 1.9 else trend_order
    md = P[P_MD]
    kdf = P[P_KDF]
    ri, coef, fc, zd, vd, ad_down, contact = interval_core(
        drum, frame, has_frame, P[P_FRAME_IN_FC] > 0.0, theta, th, freq, m0e0, context, omega,
        m_mean, k_max, half,
        order, P[P_SUBHARMONIC_RMV], P[P_FRAME_HARMONICS], md, P[P_MF], P[P_WEIGHT], kdf,
        kdf * P[P_ETA] / omega, P[P_CONTACT_THRESHOLD], ms_prior, P[P_IDENTIFY] > 0.0,
        P[P_MS_MAX_STD], P[P_MS_HI], P[P_CONTACT_MIN_FRACTION])
    r[:R_SIZE] = ri
    reg_ks = ri[R_KS]
    if do_modulus and math.isfinite(reg_ks) and reg_ks > 0:
        ms_used = ri[R_MS] if math.isfinite(ri[R_MS]) else ms_prior
        r[R_E_MODULUS] = loading_branch_modulus(
            fc, zd, vd, ad_down, contact, ms_used, ri[R_CS], P[P_GRAVITY], P[P_DRUM_LENGTH],
            P[P_DRUM_RADIUS], P[P_POISSON], int(P[P_MIN_BRANCH]))[0]
    return r, coef, fc, zd, vd, ad_down, contact


# ----------------------------------------------------------------------------- segmentation
@njit(error_model="numpy")
def wrap_starts(theta, previous):
    """Kernel of :func:`.cycles.wrap_starts`: indices i where theta[i] < prev - pi, prev being
    the last finite angle before i (``previous`` for the first; NaN: no wrap there);
    non-finite angles are skipped."""
    n = theta.size
    out = np.empty(n, dtype=np.int64)
    m = 0
    prev = previous
    for i in range(n):
        t = theta[i]
        if not math.isfinite(t):
            continue
        if t < prev - math.pi:
            out[m] = i
            m += 1
        prev = t
    return out[:m].copy()
