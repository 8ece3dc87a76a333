"""Step 4, contact force from the measured accelerations (physics convention: z positive down).

Eq. 3 of the model notes solved for the contact force (drum and frame inertia, eccentric force):

    Fc = Fe + W - md z''_d - mf z''_f,   Fe = m0e0 Omega^2 sin(theta),   W = (md + mf) g,

Fc > 0 compression (N). z''_d is the measured drum acceleration (:mod:`.drum_motion`); the frame
term (:func:`frame_term`) is either the measured frame's low harmonics (``frame.use:
measured``) or the drum's harmonics through the mount model (``fused``/``model``, and without a
frame channel): mf z''_f = Kc (z_d - z_f), Kc = kdf + i w cdf (cdf = kdf eta / Omega), i.e.
per harmonic a_f = a_d Kc / (Kc - mf w^2) (:mod:`.mount` calibrates Kc on the measured frame).

A re-contact impact after a flight is missed by the samples: :func:`detect_impact` finds it
in Fc, :func:`correct_impact` restores its impulse in z, z', z'' and Fc. :func:`contact_state`
gives the interval's contact mask (Fc > max(threshold W, 3 sigma)), contact-loss fraction
and the airborne test (a flat Fc: std < 5 % of the eccentric force, jump mode).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..model._jit import njit
from . import drum_motion, numerics
from .drum_motion import DrumMotion
from .numerics import TWO_PI, mean, std

__all__ = ["FrameTerm", "ContactForce", "ContactState", "frame_term", "contact_force",
           "detect_impact", "impact_shape", "correct_impact", "contact_state"]
numerics.uses(__file__, numerics, drum_motion)


class FrameTerm(NamedTuple):
    """First harmonic (complex, down, m/s^2) of the frame acceleration in Fc; the measured
    frame's first harmonic (down) and fit residual RMS (NaN without a frame)."""

    a1: complex
    measured_a1: complex
    measured_rms: float


class ContactForce(NamedTuple):
    """Fc per sample of the window (N), the same with the drum's harmonic part instead of its
    samples (``smooth``: the loss-of-contact test), the noise sigma of Fc (N)."""

    fc: np.ndarray
    smooth: np.ndarray
    sigma: float


class ContactState(NamedTuple):
    """Over the interval: Fc (N), contact mask, whether an impact was restored, whether the
    window lost contact anywhere, the contact-loss fraction, Fc max/min/std (N), airborne."""

    fc: np.ndarray
    contact: np.ndarray
    impact: bool
    window_loss: bool
    loss_fraction: float
    fc_max: float
    fc_min: float
    fc_std: float
    airborne: bool


@njit(error_model="numpy")
def _mount_transfer(fit, frame_harmonics, measured, omega, kdf, cdf, mf):
    """(c_j, d_j) of the frame acceleration (up) in Fc: measured orders <= frame_harmonics,
    or the drum's through H = Kc / (Kc - mf w^2), Kc = kdf + i w cdf."""
    coef, n_trend, n_ord, step = fit.coef, fit.n_trend, fit.n_orders, fit.step
    fr_c = np.zeros(n_ord)
    fr_s = np.zeros(n_ord)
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
    return fr_c, fr_s


@njit(error_model="numpy")
def frame_term(basis, fit, has_frame, measured, frame_harmonics, omega, kdf, cdf, mf):
    """(:class:`FrameTerm`, frame acceleration in Fc per sample (down, m/s^2)): ``measured``
    takes the frame channel's low harmonics (needs ``has_frame``), else the mount model with
    kdf (N/m), cdf (N*s/m), mf (kg)."""
    coef, n_trend, n_ord, step, X = fit.coef, fit.n_trend, fit.n_orders, fit.step, basis.X
    k1 = int(round(1.0 / step)) - 1          # index of order 1
    m_a1 = complex(math.nan, math.nan)
    m_rms = math.nan
    if has_frame:
        m_a1 = complex(-coef[n_trend + 2 * k1, 1], coef[n_trend + 2 * k1 + 1, 1])
        m_rms = fit.rms[1]
    fr_c, fr_s = _mount_transfer(fit, frame_harmonics, measured, omega, kdf, cdf, mf)
    if measured:
        a1 = -(coef[n_trend + 2 * k1, 1] - 1j * coef[n_trend + 2 * k1 + 1, 1])
    else:
        jbest = 0
        for j in range(n_ord):
            if abs((j + 1) * step - 1.0) < abs((jbest + 1) * step - 1.0):
                jbest = j
        a1 = -(fr_c[jbest] - 1j * fr_s[jbest])
    w = np.zeros(X.shape[1])      # af = -X w: the frame harmonics on the design's columns
    for j in range(n_ord):
        w[n_trend + 2 * j] = -fr_c[j]
        w[n_trend + 2 * j + 1] = -fr_s[j]
    return FrameTerm(a1, m_a1, m_rms), X @ w


@njit(error_model="numpy")
def contact_force(basis, fit, freq, m0e0, motion, harmonic_up, frame_a, md, mf, weight):
    """:class:`ContactForce` over the window: Fc_i = m0e0_i (2 pi f_i)^2 sin(theta_i) + W
    - md z''_d,i - mf z''_f,i (N) with the frame acceleration ``frame_a`` (down); the smooth
    Fc with the drum's ``harmonic_up`` part; sigma = md * residual RMS of the drum fit."""
    n = freq.size
    s1 = basis.sin1
    fc = np.empty(n)
    fcs = np.empty(n)
    for i in range(n):
        w = TWO_PI * freq[i]
        fe = m0e0[i] * w * w * s1[i]     # sin(theta)
        fc[i] = fe + weight + md * (-motion.a[i]) + mf * (-frame_a[i])
        fcs[i] = fe + weight + md * harmonic_up[i] + mf * (-frame_a[i])
    return ContactForce(fc, fcs, md * fit.rms[0])


@njit(error_model="numpy")
def detect_impact(fc0, sigma, weight, pre, start):
    """Find a re-contact impact after a flight phase in the sampled contact force ``fc0`` (N).

    At re-contact the drum and soil masses merge: the sampled force jumps from its flight
    value (exactly 0 in truth) to a large compression, while the flight samples before are
    flat. Because the sampled acceleration misses the impact impulse, the flight plateau sits
    at F_off = -md dv / T instead of 0 (dv the drum's velocity jump, T the period). Returns
    (i, F_off, j): i the first sample after the impact, the flight j:i; i = -1 when there is
    no clear impact (jump > max(8 sigma, 0.1 W) and > 4x the mean |step| of the ``pre``
    samples before it, flight level within 4 sigma + 2 % W of the lowest force). Only
    impacts after index ``start`` are searched."""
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
    level = mean(fc0[i - pre:i])
    if level > fc0.min() + 4.0 * sigma + 0.02 * weight:
        return -1, math.nan, -1
    tol = max(4.0 * sigma, 0.02 * weight)
    j = i - 1
    while j > 0 and abs(fc0[j - 1] - level) < tol:
        j -= 1
    return i, mean(fc0[j:i]), j


@njit(error_model="numpy")
def impact_shape(theta, theta_impact, omega):
    """Periodic (h, h') with h'' = delta_T(t - t_impact) - 1/T and zero mean, T = 2 pi / omega:
    h(s) = -s^2/(2T) + s/2 - T/12, s = time since the last impact (s). The displacement and
    velocity missed by integrating samples that skip an impact impulse dv are dv*h, dv*h'."""
    T = TWO_PI / omega
    n = theta.size
    h = np.empty(n)
    hv = np.empty(n)
    for i in range(n):
        s = ((theta[i] - theta_impact) % TWO_PI) / omega
        h[i] = -s * s / (2.0 * T) + 0.5 * s - T / 12.0
        hv[i] = 0.5 - s / T
    return h, hv


@njit(error_model="numpy")
def correct_impact(motion, force, th, omega, md, weight, context, known_at, known_dv, known_theta):
    """Restore a re-contact impulse the samples miss: with the flight plateau F_off of
    :func:`detect_impact`, dv = -F_off T / md; z += dv h, z' += dv h', z'' -= dv / T,
    Fc -= F_off, A_d1 += dv (2 / T) e^{-i theta_impact}. An impulse known to be missing
    (``known_at`` >= 0: the first sample after it, its dv (m/s, down) and angle: what
    :mod:`.impact` took out of the samples) is restored instead, F_off = -md dv / T. Returns
    (motion, force, the first sample after the impact, -1: none)."""
    T = TWO_PI / omega
    if known_at >= 0:
        i_imp, f_off, th_imp = known_at, -md * known_dv / T, known_theta
    else:
        i_imp, f_off, _ = detect_impact(force.fc, force.sigma, weight, 3, max(context - 1, 3))
        if i_imp < 0:
            return motion, force, -1
        th_imp = 0.5 * (th[i_imp - 1] + th[i_imp])
    dv = -f_off * T / md
    hz, hv = impact_shape(th, th_imp, omega)
    zd, vd, ad, fc, fcs = motion.z, motion.v, motion.a, force.fc, force.smooth
    for i in range(zd.size):
        zd[i] += dv * hz[i]
        vd[i] += dv * hv[i]
        ad[i] -= dv / T
        fc[i] -= f_off
        fcs[i] -= f_off
    a1 = motion.a1 + dv * (2.0 / T) * np.exp(-1j * th_imp)
    return DrumMotion(zd, vd, ad, a1, motion.amplitude), force, i_imp


@njit(error_model="numpy")
def contact_state(force, impact_at, context, contact_threshold, weight, m_mean, omega, guard):
    """:class:`ContactState` of the interval [context:] (``impact_at``: the first sample after
    a restored impact, -1: none). Loss of contact: Fc <= 3 sigma after a restored impact, else
    the smooth Fc <= 0 (window: either); airborne: std(Fc) < 5 % of m0e0 Omega^2. The
    ``guard`` samples from a restored impact on are left out of the contact mask (the loop
    regression's samples; 0 with ideal sensors, see :mod:`.impact`)."""
    impact = impact_at >= 0
    sigma = force.sigma
    wl = False
    for i in range(force.fc.size):
        if force.smooth[i] <= 0.0 or force.fc[i] <= 3.0 * sigma:
            wl = True
            break
    fc = force.fc[context:].copy()
    fcs = force.smooth[context:]
    contact = fc > max(contact_threshold * weight, 3.0 * sigma)
    if impact and guard > 0:
        for i in range(max(impact_at - context, 0), min(impact_at - context + guard, fc.size)):
            contact[i] = False
    cnt = 0
    for i in range(fc.size):
        if (fc[i] <= 3.0 * sigma) if impact else (fcs[i] <= 0.0):
            cnt += 1
    fc_std = std(fc)
    airborne = fc_std < 0.05 * m_mean * omega * omega
    return ContactState(fc, contact, impact, wl, cnt / fc.size, fc.max(), fc.min(), fc_std,
                        airborne)
