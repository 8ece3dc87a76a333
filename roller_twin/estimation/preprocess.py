"""Drift-free integration of accelerations.

Drift-free integration: over an analysis window the acceleration is fitted by least squares as a
polynomial trend in time (accelerometer offset, drift, slow frame bounce; order ``trend_order``)
plus a Fourier series in the *measured* eccentric angle theta (harmonics of Omega, and of
Omega/2 when the window spans two revolutions). The trend is removed (the high-pass step); the
harmonic part is integrated term by term (displacement = -a_k / omega_k^2), so there is no
integration constant and no drift. Units: m/s^2 in, m/s and m out; the sign is the sign of the
input (callers convert to z positive down).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import kernels

__all__ = ["HarmonicFit", "fit_harmonics"]


@dataclass
class HarmonicFit:
    """Least-squares fit of one or more signals: trend(t) + sum_k c_k cos(k theta) + d_k sin(k theta).

    ``coef`` has shape (n_trend + 2 * n_terms, n_signals); ``orders`` are the harmonic orders
    (multiples of Omega, 0.5 steps when ``half``), ``omega`` the mean circular frequency (rad/s).
    Evaluations are at the fitted samples (``cos``/``sin`` of order * theta are kept).
    """

    theta: np.ndarray
    tau: np.ndarray
    orders: np.ndarray
    step: float
    omega: float
    n_trend: int
    coef: np.ndarray
    residual_rms: np.ndarray
    cos: np.ndarray
    sin: np.ndarray
    vander: np.ndarray

    def trend(self) -> np.ndarray:
        """Polynomial (offset/drift) part at the samples, shape (n, n_signals)."""
        return self.vander @ self.coef[: self.n_trend]

    def _cs(self):
        return self.coef[self.n_trend::2], self.coef[self.n_trend + 1::2]

    def harmonic(self) -> np.ndarray:
        """Harmonic part of the signals at the samples, shape (n, n_signals)."""
        c, s = self._cs()
        return self.cos @ c + self.sin @ s

    def integrals(self) -> tuple[np.ndarray, np.ndarray]:
        """(velocity, displacement) of the harmonic part, each (n, n_signals), same sign."""
        w = (self.orders * self.omega)[:, None]
        c, s = self._cs()
        vel = self.sin @ (c / w) - self.cos @ (s / w)
        disp = -(self.cos @ (c / w**2) + self.sin @ (s / w**2))
        return vel, disp

    def complex_amplitude(self, order: float) -> np.ndarray:
        """Complex amplitude X (signal = Re(X exp(i order theta))) per signal; NaN if not fitted."""
        k = int(round(order / self.step)) - 1
        if k < 0 or k >= self.orders.size or abs(self.orders[k] - order) > 1e-9:
            return np.full(self.coef.shape[1], complex(math.nan, math.nan))
        c, s = self._cs()
        return c[k] - 1j * s[k]

    def amplitude(self, order: float) -> np.ndarray:
        """Amplitude |X| of a harmonic order per signal (NaN if not fitted)."""
        return np.abs(self.complex_amplitude(order))


def fit_harmonics(theta: np.ndarray, signals: np.ndarray, omega: float, n_harmonics: int,
                  half: bool, trend_order: int) -> HarmonicFit:
    """Fit ``signals`` (n, n_signals) on the unwrapped eccentric angle ``theta`` (rad, n).

    ``half`` adds the Omega/2 family (orders 0.5, 1.5, ...): only when theta spans >= 2 turns.
    Solved by normal equations (the design is well conditioned: cond < 10 for the supported
    choices; callers keep the quadratic trend to windows of >= 2 revolutions) with a Cholesky
    factorisation, SVD least squares when rank deficient (:func:`.kernels.lstsq`).
    """
    theta = np.ascontiguousarray(theta, dtype=float)
    signals = np.ascontiguousarray(signals, dtype=float)
    if signals.ndim == 1:
        signals = signals[:, None]
    n = theta.size
    step = 0.5 if half else 1.0
    n_orders = int(round(n_harmonics / step))
    orders = np.arange(1, n_orders + 1) * step
    n_trend = trend_order + 1
    X, coef, rms = kernels.harmonic_fit(theta, signals, n_orders, step, n_trend)
    tau = X[:, 1].copy() if n_trend > 1 else (np.linspace(-1.0, 1.0, n) if n > 1 else np.zeros(n))
    vander = X[:, :n_trend]
    cos, sin = X[:, n_trend::2], X[:, n_trend + 1::2]
    return HarmonicFit(theta=theta, tau=tau, orders=orders, step=step, omega=omega,
                       n_trend=n_trend, coef=coef, residual_rms=rms, cos=cos, sin=sin,
                       vander=vander)
