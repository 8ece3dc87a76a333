"""Step 2, harmonic fit of the acceleration channels over one window (drift-free integration).

Over the window the drum (and frame) acceleration a(t) (m/s^2, positive up) is fitted by least
squares as a polynomial trend in tau = linspace(-1, 1, n) (accelerometer offset, drift, slow
frame bounce) plus a Fourier series in the *measured* eccentric angle theta:

    a_i = sum_{k < n_trend} p_k tau_i^k + sum_j c_j cos(j s theta_i) + d_j sin(j s theta_i),

s = 1 (harmonics of Omega) or 1/2 (also the Omega/2 family). Two fits:

- the spectrum fit (:func:`spectrum_fit`, offset only, the Omega/2 family when the window
  spans >= 2 revolutions): amplitudes A(k) = hypot(c, d) of orders 0.5 .. 3 for the ICMVs;
- the integration fit (:func:`fit_channels`): harmonics of Omega and a trend of
  ``trend_order`` (a quadratic trend needs >= 2 revolutions to stay apart from the first
  harmonic; the Omega/2 family next to a polynomial trend over two revolutions is
  ill-conditioned and multiplies displacement noise by ~4). Period-2 motion (A(0.5)/A(1) >
  ``subharmonic_rmv``: jump mode or a decaying transient) is fitted with the Omega/2 family
  and an offset only, the only well-conditioned choice. The harmonic part is integrated term
  by term in :mod:`.drum_motion` (no integration constant, no drift).

Complex amplitude convention: a harmonic is Re(X e^{i k theta}) with X = c - i d.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..model._jit import njit
from . import numerics
from .numerics import base_angles, basis_from, double_angles, fit_design, harmonic_amplitude, lstsq

__all__ = ["Spectrum", "HarmonicFit", "Basis", "spectrum_fit", "fit_channels", "complex_amplitude"]
numerics.uses(__file__, numerics)


class Spectrum(NamedTuple):
    """Drum acceleration amplitudes (m/s^2) at orders 0.5, 1, 1.5, 2, 2.5, 3 of Omega (NaN:
    not resolved, e.g. Omega/2 in a window of < 2 revolutions)."""

    a05: float
    a1: float
    a15: float
    a2: float
    a25: float
    a3: float


class HarmonicFit(NamedTuple):
    """The integration fit: coefficients ``coef`` (n_trend + 2 n_orders, channels: drum, then
    frame when measured), residual RMS per channel (n - p degrees of freedom, m/s^2), order
    step (1 or 0.5), trend terms, orders, whether the Omega/2 family is in it."""

    coef: np.ndarray
    rms: np.ndarray
    step: float
    n_trend: int
    n_orders: int
    subharmonic: bool


class Basis(NamedTuple):
    """Per sample of the window: the integration fit's design ``X`` (n, n_trend + 2
    n_orders) and cos/sin(theta)."""

    X: np.ndarray
    cos1: np.ndarray
    sin1: np.ndarray


@njit(error_model="numpy")
def spectrum_fit(drum, cb, sb, step, k_max):
    """:class:`Spectrum` of the drum acceleration from an offset-only fit of orders ``step``
    .. min(k_max, 3); ``cb``, ``sb``: cos/sin(step * theta) per sample."""
    n = drum.size
    n_spec = int(round(min(k_max, 3) / step))
    S1 = np.empty((n, 1))
    S1[:, 0] = drum
    coef = lstsq(basis_from(cb, sb, n_spec, 1), S1)   # (its residual is not needed)
    return Spectrum(harmonic_amplitude(coef, 1, step, n_spec, 0.5, 0),
                    harmonic_amplitude(coef, 1, step, n_spec, 1.0, 0),
                    harmonic_amplitude(coef, 1, step, n_spec, 1.5, 0),
                    harmonic_amplitude(coef, 1, step, n_spec, 2.0, 0),
                    harmonic_amplitude(coef, 1, step, n_spec, 2.5, 0),
                    harmonic_amplitude(coef, 1, step, n_spec, 3.0, 0))


@njit(error_model="numpy")
def fit_channels(drum, frame, has_frame, th, k_max, half, trend_order, subharmonic_rmv):
    """(:class:`Spectrum`, :class:`Basis`, :class:`HarmonicFit`) of a window: ``th`` the
    unwrapped angle (rad), ``k_max`` harmonics of Omega, ``half``: >= 2 revolutions (Omega/2
    observable)."""
    step_s = 0.5 if half else 1.0
    cb, sb = base_angles(th, step_s)   # one cos/sin per sample, of theta/2 or theta
    if half:
        c1, s1 = double_angles(cb, sb)
    else:
        c1, s1 = cb, sb
    spec = spectrum_fit(drum, cb, sb, step_s, k_max)
    sub = half and spec.a1 > 0.0 and spec.a05 / spec.a1 > subharmonic_rmv
    if sub:
        step, n_trend = 0.5, 1
    else:
        step, n_trend = 1.0, trend_order + 1
    n_ord = int(round(k_max / step))
    n = drum.size
    S = np.empty((n, 2 if has_frame else 1))
    S[:, 0] = drum
    if has_frame:
        S[:, 1] = frame
    X = basis_from(cb, sb, n_ord, n_trend) if sub else basis_from(c1, s1, n_ord, n_trend)
    coef, rms = fit_design(X, S)
    return spec, Basis(X, c1, s1), HarmonicFit(coef, rms, step, n_trend, n_ord, sub)


def complex_amplitude(fit: HarmonicFit, order: float, col: int) -> complex:
    """Complex amplitude X (signal = Re(X exp(i order theta))) of a fitted order of channel
    ``col``; NaN when that order is not in the fit."""
    k = int(round(order / fit.step)) - 1
    if k < 0 or k >= fit.n_orders or abs((k + 1) * fit.step - order) > 1e-9:
        return complex(math.nan, math.nan)
    return complex(fit.coef[fit.n_trend + 2 * k, col], -fit.coef[fit.n_trend + 2 * k + 1, col])
