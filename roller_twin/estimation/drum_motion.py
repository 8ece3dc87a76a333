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

__all__ = ["DrumMotion", "integration_weights", "drum_motion", "interval_part"]


class DrumMotion(NamedTuple):
    """Drum motion per sample, positive down: z (m), z' (m/s), z'' (m/s^2); the first
    harmonic of z'' (complex, m/s^2); half the peak-to-peak z (m, the drum amplitude)."""

    z: np.ndarray
    v: np.ndarray
    a: np.ndarray
    a1: complex
    amplitude: float


@njit(error_model="numpy")
def integration_weights(coef, n_trend, n_ord, step, omega):
    """The integration as a linear map of the fitted drum coefficients: W (p, 4) with
    X @ W = [trend, harmonic part (up), z'_d, z_d] per sample for the design X (rows: trend
    terms, then cos/sin of order j s, w_j = j s Omega)."""
    W = np.zeros((n_trend + 2 * n_ord, 4))
    for k in range(n_trend):
        W[k, 0] = coef[k, 0]
    for j in range(n_ord):
        wj = (j + 1) * step * omega
        c, d = coef[n_trend + 2 * j, 0], coef[n_trend + 2 * j + 1, 0]
        rc, rs = n_trend + 2 * j, n_trend + 2 * j + 1
        W[rc, 1], W[rs, 1] = c, d                       # a_up
        W[rc, 2], W[rs, 2] = d / wj, -c / wj            # z' = (d cos - c sin) / w
        W[rc, 3], W[rs, 3] = c / (wj * wj), d / (wj * wj)   # z = (c cos + d sin) / w^2
    return W


@njit(error_model="numpy")
def drum_motion(basis, fit, drum, omega):
    """(:class:`DrumMotion` over the window, the harmonic part of the measured acceleration
    (up, m/s^2)) from the integration fit (see the module docstring); ``drum`` the measured
    acceleration (up, m/s^2), omega = 2 pi f_mean (rad/s)."""
    coef, n_trend, step = fit.coef, fit.n_trend, fit.step
    Y = basis.X @ integration_weights(coef, n_trend, fit.n_orders, step, omega)
    zd = Y[:, 3].copy()
    ad = np.empty(drum.size)
    for i in range(drum.size):
        ad[i] = -(drum[i] - Y[i, 0])
    k1 = int(round(1.0 / step)) - 1          # index of order 1
    a1 = -(coef[n_trend + 2 * k1, 0] - 1j * coef[n_trend + 2 * k1 + 1, 0])
    return (DrumMotion(zd, Y[:, 2].copy(), ad, a1, 0.5 * (zd.max() - zd.min())),
            Y[:, 1].copy())


@njit(error_model="numpy")
def interval_part(motion, context):
    """The motion over the interval [context:] of the window (copies; amplitude of it)."""
    z = motion.z[context:].copy()
    return DrumMotion(z, motion.v[context:].copy(), motion.a[context:].copy(), motion.a1,
                      0.5 * (z.max() - z.min()))
