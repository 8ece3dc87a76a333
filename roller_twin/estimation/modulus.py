"""Step 8b, Evib-like soil modulus: the Lundberg (1939) cylinder law fitted to the loading branch.

Lundberg / Kroeber et al. 2001 / van Susante & Mooney 2008 Eq. 10 (SI: E in Pa, L and R in m,
F in N, z in m positive down):
ks = F / z = pi E L / (2 (1 - nu^2) (1.8864 + ln(L / b))), b = sqrt(16 R (1 - nu^2) F / (pi E L)),
i.e. z(F) = 2 F (1 - nu^2) (1.8864 + ln(L / b(F))) / (pi E L). With x = F / E this is
z = kappa x (beta0 - ln(x) / 2) (:func:`lundberg_constants`): at a given deflection
the force scales with E.

Published ``e_modulus`` (:func:`branch_modulus`, compiled, per analysed interval with a
positive regression ks):

- Loading branch: the samples of the interval in contact (the estimator's contact mask,
  Fc > contact.threshold * W) while the drum moves down (z'_d > 0). With loss of contact the
  drum re-contacts moving down, so the branch starts at the impact (the estimator restores
  the impulse the samples miss in Fc, z, z', z'') and runs to the lowest drum position; the
  flight samples are not in it. Several cycles in one interval pool their branches.
- Force: the soil spring force P = Fc + ms g - ms z''_d - cs z'_d (Eq. 3 solved for the
  spring), with the soil mass in use (prior or identified) and the loop regression's cs of
  the same interval. Fitting Fc itself would fit damping and soil inertia as stiffness: on
  Lundberg soil (E 100 MPa, cs 210 kN s/m, 27-30 Hz) its E is 22 % (contact) to 40 % (loss
  of contact) low. The paper's law is for the spring force (model_notes).
- Offset: z_d comes from integrating accelerations and has no absolute zero; the soil
  deflection is z_d + offset, with the offset a second unknown fitted with E. E and offset
  minimise sum (P_i - P_L(z_i + offset; E))^2 (residuals in force: the noise is in P, which
  carries the raw accelerometer samples, while z_d is the smooth harmonic fit). The fitted
  offset is the soil deflection under the drum at the drum's mean position.
- Linear (or any non-Lundberg) soil: the E of the Lundberg law that best matches that
  branch in force, about the E whose tangent stiffness at the branch's mean spring force
  equals the spring's stiffness (a linear 58 MN/m spring in contact at 30 Hz: ~88 MPa).
- NaN when not computable: fewer than :data:`MIN_BRANCH_SAMPLES` branch samples, no positive
  force-deflection slope, no convergence, E outside the range of Eq. 10.

Published ``ks_secant`` (N/m, same fit, NaN exactly where ``e_modulus`` is NaN): the SECANT
stiffness at the drum's lowest point, P / z_soil there - the soil spring force over the total
soil deflection from the unloaded surface, as a plate load test relates load to total
settlement (:func:`lundberg_secant` of the fitted E at the deflection z_peak + offset, z_peak
the deepest loading-branch sample, i.e. Eq. 10 itself at the peak spring force). The published
``ks`` is the other one: the loop regression's slope of the contact force over the contact loop,
a TANGENT (dynamic) stiffness about the operating point; for a linear spring both are its
stiffness, for a hardening soil (Lundberg: tangent = 1 / (1 / ks_sec - kappa / (2 E)) > secant)
ks > ks_secant (E 100 MPa, 30 Hz, 0.98 kg m: ks 65.1, ks_secant 61.9 MN/m).

- Force and deflection from the fit, not from the deepest sample's raw P: the fitted law
  averages the accelerometer noise of the whole branch (simulated Lundberg soil, 2 % noise:
  the raw P_peak / (z_peak + offset) scatters about twice as much, rms 0.9 % against 0.45 %).
- The deflection zero is not measured (z_d has none): the offset is the Lundberg law's, so
  ks_secant is the secant of the Lundberg law that best matches the branch. Against the
  simulated truth (P / z of the soil law at the true soil deflection of the deepest branch
  sample; 7 seeds x ~10 cycles per case, ``measure_like_a_roller``: noise 2 % of the
  drum acceleration RMS, offset and drift): Lundberg soil in contact
  (E 100 MPa, 30 Hz; E 50 MPa, nu 0.4, 25 Hz; 0.98 kg m) per-seed mean error within
  +-0.5 %, rms <= 0.75 %, worst 1.5 %; in loss of contact (E 100 MPa 27 Hz, E 200 MPa 35 Hz,
  2.32 kg m) mean -0.9 to +1.8 % (+0.7 % overall: the fitted deflection ~1 % short), rms
  <= 2.2 %, worst 4.6 %; on the heterogeneous Lundberg pass of ``bench/bench_estimator.py
  --quick`` (E ~100 MPa varying along the pass, 30 Hz, 0.98 kg m) mean |error| 0.44 %, worst
  2.2 %, bias +0.01 %, while ks (tangent) is 8.8 % above the static secant W / z0. A linear
  58 MN/m spring has secant = tangent = 58 MN/m, but the
  Lundberg law's curvature puts its zero ~6 % too deep (the force at the peak is right within
  0.6 %): ks_secant 5.3-5.8 % low in contact (30 Hz, 0.98 kg m), 1.2-1.4 % low in loss of
  contact (27 Hz, 2.32 kg m: a wider force range). Mildly hardening soils (3 seeds x 9
  cycles, 30 Hz, 0.98 kg m): power law k2 1.06 -1.8 % mean (worst 2.8 %; in loss of contact at
  27 Hz, 2.32 kg m: 0.0 %, worst 1.6 %), Lundberg + power k2 1.03 +1.6 % (worst 2.6 %). On a
  soil far from Lundberg's, read ks_secant as "the secant of the best-matching Lundberg law",
  not as a measured settlement.

Consistency check kept from the former published value: :func:`lundberg_modulus_from_tangent`
(the E whose Lundberg tangent stiffness at the static load equals the loop regression ks)
agrees with the loading-branch fit within ~1.5 % per cycle in steady contact; in loss of contact the
branch spans larger forces than the static load and the tangent inverse is biased high (+5 %
at E 200 MPa, 35 Hz, m0e0 2.32 kg m; the branch fit +1 %).

The fit (:func:`lundberg_branch_fit`): with x = F / E the law is z = kappa psi(x), so at a
fixed offset the force is linear in E: P = E x((z + offset) / kappa). Start: least squares in
z (explicit) with the offset eliminated, Gauss-Newton on ln E from the secant inverse of the
linear slope (:func:`_branch_start`); then Gauss-Newton in (E, offset) on the force residuals
with step halving (:func:`_branch_gauss_newton`), converged when the step would change E and
offset by < 1e-8 (relative to E and to the RMS deflection). A sample near the unloaded edge
z + offset -> 0 (the law's slope drops to 0 there: a kink) can make the steps zig-zag: when no
step lowers the objective or 12 steps do not converge, the offset is found as a bracketed root
of the slope of the objective with E eliminated (:func:`_branch_offset_root`). Such a kink
can also hold a local minimum (a noisy branch reaching ~zero force): then the fit may stop
there instead of at the global one (synthetic test: 7 of 648 branches with force noise > 4 %
of the force range starting near zero force; none seen on simulated rolling).

All functions are compiled (numba) and return NaN, never raise, on invalid input.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model import soil
from ..model._jit import njit
from ..model.soil import lundberg_stiffness   # paper Eq. 10 (the soil law's module owns it)
from . import numerics
from .numerics import mean

__all__ = ["lundberg_stiffness", "lundberg_modulus", "lundberg_tangent_stiffness",
           "lundberg_modulus_from_tangent", "lundberg_constants", "lundberg_branch_fit",
           "lundberg_secant", "branch_modulus", "BranchFit", "fit_lundberg_branch",
           "MIN_BRANCH_SAMPLES"]
numerics.uses(__file__, numerics, soil)

MIN_BRANCH_SAMPLES = 6   # loading-branch samples needed for the two-parameter fit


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
def _z_moments(F, Z):
    """(m, mean F, mean z, sum dF dz, sum dz^2) over the samples with F > 0."""
    m = 0
    fm = 0.0
    zm = 0.0
    for i in range(F.size):
        if F[i] > 0.0:
            m += 1
            fm += F[i]
            zm += Z[i]
    if m == 0:
        return 0, math.nan, math.nan, math.nan, math.nan
    fm /= m
    zm /= m
    sfz = 0.0
    szz = 0.0
    for i in range(F.size):
        if F[i] > 0.0:
            sfz += (F[i] - fm) * (Z[i] - zm)
            szz += (Z[i] - zm) * (Z[i] - zm)
    return m, fm, zm, sfz, szz


@njit(error_model="numpy")
def _branch_start(F, Z, kappa, beta0, e0, m, fm, zm):
    """Start of the fit: z_i + off = (kappa / E) F_i (beta0 + (ln E - ln F_i) / 2) fitted in z
    with the offset eliminated (centred g = F (beta0 - ln F / 2)), Gauss-Newton on ln E from
    ``e0``. Returns (E, ln E, ln F_i of the F > 0 samples, offset); E NaN on failure."""
    g = np.empty(m)
    h = np.empty(m)
    zc = np.empty(m)
    lf = np.empty(m)
    k = 0
    for i in range(F.size):
        if F[i] > 0.0:
            lf[k] = math.log(F[i])
            g[k] = F[i] * (beta0 - 0.5 * lf[k])
            h[k] = F[i]
            zc[k] = Z[i] - zm
            k += 1
    gm = mean(g)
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
            return math.nan, math.nan, lf, math.nan
        step = -num / den
        ell += max(min(step, 1.0), -1.0)
        if abs(step) < 1e-9:
            break
    E = math.exp(ell)
    s = kappa / E
    off = 0.0
    k = 0
    for i in range(F.size):
        if F[i] > 0.0:
            off += s * F[i] * (beta0 + 0.5 * (ell - lf[k])) - Z[i]
            k += 1
    return E, ell, lf, off / m


@njit(error_model="numpy")
def _normal_step(F, E, x, dx):
    """Gauss-Newton step (dE, doff) of the force residuals F - E x(z + off); NaN when the
    2x2 normal matrix is singular."""
    a11 = 0.0
    a12 = 0.0
    a22 = 0.0
    b1 = 0.0
    b2 = 0.0
    for i in range(F.size):
        r = F[i] - E * x[i]
        j2 = E * dx[i]
        a11 += x[i] * x[i]
        a12 += x[i] * j2
        a22 += j2 * j2
        b1 += x[i] * r
        b2 += j2 * r
    det = a11 * a22 - a12 * a12
    if not (det > 1e-12 * a11 * a22):
        return math.nan, math.nan
    return (a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det


@njit(error_model="numpy")
def _branch_gauss_newton(F, Z, kappa, beta0, E, off, w, zs):
    """Gauss-Newton in (E, offset) with step halving, at most 12 steps. Returns (E, off, ss,
    state, doff, w, x, dx): state 0 converged, 1 stalled (no lower objective or 12 steps),
    2 failed (singular step or a deflection outside Eq. 10)."""
    n = F.size
    x, dx = np.empty(n), np.empty(n)   # x = P / E, dx/dz = 1 / (kappa (w - 1/2))
    w1, x1, dx1 = np.empty(n), np.empty(n), np.empty(n)
    ss = _branch_eval(F, Z, kappa, beta0, E, off, w, x, dx)
    doff = 0.0
    if not math.isfinite(ss):
        return E, off, ss, 2, doff, w, x, dx
    for _ in range(12):
        dE, doff = _normal_step(F, E, x, dx)
        if not math.isfinite(dE):
            return E, off, ss, 2, doff, w, x, dx
        if abs(dE) < 1e-8 * E and abs(doff) < 1e-8 * zs:   # the Gauss-Newton step is nil
            return E, off, ss, 0, doff, w, x, dx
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
    return E, off, ss, 1, doff, w, x, dx


@njit(error_model="numpy")
def lundberg_branch_fit(F, Z, L, R, nu):
    """Fit of the Lundberg force-deflection law to (F_i, z_i) (see the module docstring).
    Returns (E, offset, rms, code): E (Pa) and offset (m) minimise sum (F_i - P(z_i + offset;
    E))^2, P the Lundberg force at deflection z + offset (0 for z + offset <= 0), rms the
    force residual RMS (N); code 0 ok, 2 fewer than 3 samples with F > 0 or no positive
    force-displacement slope, 3 no convergence or E outside the range of Eq. 10 (then E =
    offset = NaN)."""
    nan = math.nan
    n = F.size
    kappa, beta0 = lundberg_constants(L, R, nu)
    m, fm, zm, sfz, szz = _z_moments(F, Z)
    if m < 3:
        return nan, nan, nan, 2
    if not (sfz > 0.0 and szz > 0.0):
        return nan, nan, nan, 2
    e0 = lundberg_modulus(sfz / szz, fm, L, R, nu)
    if not math.isfinite(e0):
        return nan, nan, nan, 3
    E, ell, lf, off = _branch_start(F, Z, kappa, beta0, e0, m, fm, zm)
    if not math.isfinite(E):
        return nan, nan, nan, 3
    w = np.zeros(n)      # Lundberg w = 1.8864 + ln(L / b) per sample; start: that of F_i
    k = 0
    for i in range(n):
        if F[i] > 0.0:
            w[i] = beta0 + 0.5 * (ell - lf[k])
            k += 1
    zs = max(math.sqrt(szz / m), 1e-12)
    E, off, ss, state, doff, w, x, dx = _branch_gauss_newton(F, Z, kappa, beta0, E, off, w, zs)
    if state == 2:
        return nan, nan, nan, 3
    if state == 1:
        E, off, ss = _branch_offset_root(F, Z, kappa, beta0, off, 4.0 * abs(doff) + 1e-6 * zs,
                                         w, x, dx)
        if not (E > 0.0 and math.isfinite(ss)):
            return nan, nan, nan, 3
    return E, off, math.sqrt(ss / n), 0


@njit(error_model="numpy")
def lundberg_secant(E, deflection, L, R, nu):
    """Secant stiffness P / z (N/m) of the Lundberg law of modulus E (Pa) at the soil
    deflection ``deflection`` (m, from the unloaded surface, > 0): Eq. 10 at the force the law
    gives there, pi E L / (2 (1 - nu^2) w) = E / (kappa w), w = 1.8864 + ln(L / b) the root
    of w - ln(w) / 2 = beta0 - ln(z / kappa) / 2 (:func:`_lundberg_w`, z = kappa x w with
    x = P / E). NaN for E or deflection not > 0 or outside the range of Eq. 10."""
    if not (E > 0.0 and deflection > 0.0 and math.isfinite(E) and math.isfinite(deflection)):
        return math.nan
    kappa, beta0 = lundberg_constants(L, R, nu)
    w = _lundberg_w(beta0 - 0.5 * math.log(deflection / kappa), 0.0)
    return E / (kappa * w)


@njit(error_model="numpy")
def _peak_secant(E, off, Z, L, R, nu):
    """:func:`lundberg_secant` of the fit (E, offset) at its deepest sample max(Z) + offset."""
    zmax = -math.inf
    for i in range(Z.size):
        zmax = max(zmax, Z[i])
    return lundberg_secant(E, zmax + off, L, R, nu)


@njit(error_model="numpy")
def branch_modulus(fc, z, v, acc, contact, ms, cs, gravity, L, R, nu, min_samples):
    """Lundberg fit to the loading branch (contact and z' > 0) of the soil spring force
    P = Fc + ms g - ms z'' - cs z' against z (physics convention, SI). Returns
    (E, offset, rms, n, code, secant), code 1 = fewer than ``min_samples`` branch samples, else
    as :func:`lundberg_branch_fit`; secant (N/m) the fitted law's P / z at the deepest branch
    sample (:func:`_peak_secant`), NaN exactly where E is."""
    nan = math.nan
    n = 0
    for i in range(fc.size):
        if contact[i] and v[i] > 0.0:
            n += 1
    if n < min_samples:
        return nan, nan, nan, n, 1, nan
    F = np.empty(n)
    Z = np.empty(n)
    k = 0
    for i in range(fc.size):
        if contact[i] and v[i] > 0.0:
            F[k] = fc[i] + ms * gravity - ms * acc[i] - cs * v[i]
            Z[k] = z[i]
            k += 1
    E, off, rms, code = lundberg_branch_fit(F, Z, L, R, nu)
    if code:
        return E, off, rms, n, code, nan
    secant = _peak_secant(E, off, Z, L, R, nu)
    if not math.isfinite(secant):    # cannot happen for a converged fit; kept consistent
        return nan, nan, nan, n, 3, nan
    return E, off, rms, n, code, secant


_REASONS = {1: "fewer than {min} loading-branch samples ({n})",
            2: "loading branch without a positive force-deflection slope",
            3: "Lundberg fit did not converge or E outside the range of Eq. 10"}


@dataclass(frozen=True)
class BranchFit:
    """Lundberg fit of a loading branch: ``e_modulus`` (Pa), ``offset`` (m, soil deflection at
    z = 0, positive down), ``residual_rms`` (N), ``n`` samples used, ``ks_secant`` (N/m, the
    fitted law's secant P / z at the deepest sample, :func:`lundberg_secant`); NaN and a
    ``reason`` when not computable."""

    e_modulus: float = math.nan
    offset: float = math.nan
    residual_rms: float = math.nan
    n: int = 0
    reason: str = ""
    ks_secant: float = math.nan

    @property
    def valid(self) -> bool:
        return not self.reason


def _as_1d(name: str, a, size: int | None = None) -> np.ndarray:
    arr = np.ascontiguousarray(a, dtype=float)
    if arr.ndim != 1:
        raise ValueError(f"{name}: expected a 1-D array, got shape {arr.shape}")
    if size is not None and arr.size != size:
        raise ValueError(f"{name}: {arr.size} samples, expected {size}")
    return arr


def _result(E, off, rms, n, code, secant, min_samples=MIN_BRANCH_SAMPLES) -> BranchFit:
    if code:
        return BranchFit(n=int(n), reason=_REASONS[int(code)].format(min=min_samples, n=int(n)))
    return BranchFit(float(E), float(off), float(rms), int(n), ks_secant=float(secant))


def fit_lundberg_branch(force, deflection, drum_length: float, drum_radius: float,
                        poisson_ratio: float = 0.25) -> BranchFit:
    """Fit E and the deflection offset of the Lundberg law F = P_L(z + offset; E) to samples
    (force N, compression > 0; deflection m, positive down, arbitrary zero) by least squares
    in force. Any force may be given (e.g. raw Fc for a BOMAG-style value); the estimator
    passes the spring force (:func:`branch_modulus`). Non-finite samples: invalid."""
    F = _as_1d("force", force)
    Z = _as_1d("deflection", deflection, F.size)
    if not (np.isfinite(F).all() and np.isfinite(Z).all()):
        return BranchFit(n=F.size, reason="non-finite force or deflection samples")
    if not (drum_length > 0 and drum_radius > 0 and 0 <= poisson_ratio < 0.5):
        raise ValueError(f"drum_length {drum_length!r} m and drum_radius {drum_radius!r} m must "
                         f"be > 0, poisson_ratio {poisson_ratio!r} in [0, 0.5)")
    L, R, nu = float(drum_length), float(drum_radius), float(poisson_ratio)
    E, off, rms, code = lundberg_branch_fit(F, Z, L, R, nu)
    return _result(E, off, rms, F.size, code, _peak_secant(E, off, Z, L, R, nu))
