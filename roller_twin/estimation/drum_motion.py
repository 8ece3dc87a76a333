"""Step 3, drum displacement and velocity from the harmonic fit (z positive down, SI).

With the drum acceleration fitted as a_up = trend + sum_j c_j cos(j s theta) + d_j sin(j s theta)
(:mod:`.harmonic_fit`), each harmonic of circular frequency w_j = j s Omega integrates term by
term (no integration constant, no drift). With z positive down (z'' = -a_up):

    z_d = sum_j (c_j cos + d_j sin) / w_j^2       (m)
    z'_d = sum_j (d_j cos - c_j sin) / w_j         (m/s)
    z''_d = -(a_up - trend)                        (m/s^2: the measured samples, offset/drift
                                                    removed, so impacts and noise stay in it)

and the first harmonic of the drum acceleration (down) A_d1 = -(c_1 - i d_1). The re-contact
impact that the samples miss is restored afterwards (:func:`.contact_force.correct_impact`).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..model._jit import njit

__all__ = ["DrumMotion", "drum_motion", "interval_part"]


class DrumMotion(NamedTuple):
    """Drum motion per sample, positive down: z (m), z' (m/s), z'' (m/s^2); the first
    harmonic of z'' (complex, m/s^2); half the peak-to-peak z (m, the drum amplitude)."""

    z: np.ndarray
    v: np.ndarray
    a: np.ndarray
    a1: complex
    amplitude: float


@njit(error_model="numpy")
def drum_motion(basis, fit, drum, omega):
    """(:class:`DrumMotion` over the window, the harmonic part of the measured acceleration
    (up, m/s^2)) from the integration fit (see the module docstring); ``drum`` the measured
    acceleration (up, m/s^2), omega = 2 pi f_mean (rad/s)."""
    X, coef, n_trend, n_ord, step = basis.X, fit.coef, fit.n_trend, fit.n_orders, fit.step
    n = drum.size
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
    zd = np.zeros(n)
    vd = np.zeros(n)
    ad = np.empty(n)
    harm = np.zeros(n)
    for i in range(n):
        tr = 0.0
        for k in range(n_trend):
            tr += X[i, k] * coef[k, 0]
        hsum = 0.0
        vsum = 0.0
        dsum = 0.0
        for j in range(n_ord):
            cc = X[i, n_trend + 2 * j]
            ss = X[i, n_trend + 2 * j + 1]
            hsum += cc * cj[j] + ss * sj[j]
            vsum += ss * cv[j] - cc * sv[j]
            dsum += cc * cz[j] + ss * sz[j]
        harm[i] = hsum
        vd[i] = -vsum
        zd[i] = dsum
        ad[i] = -(drum[i] - tr)
    k1 = int(round(1.0 / step)) - 1          # index of order 1
    a1 = -(coef[n_trend + 2 * k1, 0] - 1j * coef[n_trend + 2 * k1 + 1, 0])
    return DrumMotion(zd, vd, ad, a1, 0.5 * (zd.max() - zd.min())), harm


@njit(error_model="numpy")
def interval_part(motion, context):
    """The motion over the interval [context:] of the window (copies; amplitude of it)."""
    z = motion.z[context:].copy()
    return DrumMotion(z, motion.v[context:].copy(), motion.a[context:].copy(), motion.a1,
                      0.5 * (z.max() - z.min()))
