"""Step 1b, the declared sensor chain compensated: the window's channels as the true drum and
frame motion would give them (``sensor_chain.*``, :mod:`roller_twin.model.sensor_chain`).

A channel with filter H and delay d, against the angle channel's delay d_a, measures a harmonic
Re(X e^{i k theta}) of the true acceleration as Re(X G_k e^{i k theta_m}),
G_k = H(i k Omega) e^{-i k Omega (d - d_a)}. Two corrections, for the drum first:

1. re-timing: each sample is paired with the angle at the instant it represents,

       theta_e,i = theta_i - 2 pi f_i tau,   tau = d - d_a + tau_g,   tau_g = -sum_j 1/p_j

   (tau_g: the filter's group delay at 0 Hz, the centroid of its impulse response; 0 without a
   filter). The eccentric force, the harmonic fit and the impact handling all use theta_e, so
   the analysis describes the true motion tau later on the angle's time line: ks, cs, the phase
   lag, CMV/RMV and the contact state are those of the true motion (a shift in time is none of
   theirs);
2. each harmonic (orders k = s, 2 s, ... <= k_max; s = 1/2 over >= 2 revolutions) of a
   least-squares fit of the samples on [1, cos k theta_e, sin k theta_e] is divided by what is
   left of G_k after the re-timing, R_k = H(i k Omega) e^{i k Omega tau_g}; the samples become
   samples + sum_k Re((X_k / R_k - X_k) e^{i k theta_e}) (their residual - noise, content above
   k_max - stays as measured).

The frame (its own filter and delay d_f) is re-timed with the drum's theta_e, so its harmonics
are divided by R^f_k = H_f(i k Omega) e^{-i k Omega (d_f - d_a - tau)}.

Threshold: a harmonic with |H(i k Omega)| < ``compensation.min_gain`` (default 0.2, noise
amplified at most 5x) is not divided back: the analysis then uses the drum harmonics up to
the last order before the first such one (k_max lowered), the frame harmonics likewise;
CMV/RMV/CCV of an order above it are NaN; an interval whose drum or frame fundamental is below
it is invalid, with the reason. A re-contact impact through a drum filter is handled in
:mod:`.impact` (which needs every harmonic of ``harmonics``).
"""
from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple

import numpy as np

from ..model._jit import njit
from ..model.sensor_chain import ChannelChain, SensorChain
from . import numerics
from .buffer import Window
from .numerics import TWO_PI, base_angles, basis_from, lstsq

__all__ = ["ChainModel", "Compensated", "chain_model", "retimed", "compensate"]
numerics.uses(__file__, numerics)


class ChainModel(NamedTuple):
    """The declared chain as the compensation uses it: drum and frame chains, the angle delay
    (s), the drum filter's group delay tau_g (s) and the drum's re-timing tau (s)."""

    drum: ChannelChain
    frame: ChannelChain
    angle_delay: float
    lag: float
    tau: float


class Compensated(NamedTuple):
    """The window's channels after the compensation (``window``), the re-timed unwrapped angle
    theta_e (rad), the drum and frame harmonics the analysis may use (k_max, frame orders) and
    the reason the interval cannot be compensated ('' when it can)."""

    window: Window
    theta: np.ndarray
    k_max: int
    frame_orders: int
    reason: str


@lru_cache(maxsize=16)
def chain_model(chain: SensorChain) -> ChainModel | None:
    """The :class:`ChainModel` of a declared chain; None for the ideal chain (no compensation)."""
    if chain.ideal:
        return None
    d = chain.drum
    lag = 0.0
    if d.filtered:
        p, _, w = d.modes()
        lag = float(np.sum(w * (-1.0 / p).real))
    return ChainModel(d, chain.frame, chain.angle_delay, lag, d.delay - chain.angle_delay + lag)


def retimed(theta: np.ndarray, freq: np.ndarray, model: ChainModel) -> np.ndarray:
    """theta_e = theta - 2 pi f tau per sample (rad, unwrapped)."""
    return theta - TWO_PI * model.tau * freq


def _passing(chain: ChannelChain, omega: float, k_max: int, min_gain: float) -> int:
    """The highest order K <= k_max with |H(i k Omega)| >= min_gain for k = 1 .. K."""
    gain = np.abs(chain.response(omega * np.arange(1, k_max + 1)))
    low = np.flatnonzero(gain < min_gain)
    return int(low[0]) if low.size else k_max


def _inverse_gains(model: ChainModel, omega: float, orders: np.ndarray, k_drum: int, k_frame: int):
    """1/R_k for the drum and 1/R^f_k for the frame at ``orders`` (1 beyond their passing
    orders: not divided back)."""
    w = omega * orders
    rd = model.drum.response(w) * np.exp(1j * w * model.lag)
    rf = model.frame.response(w) * np.exp(-1j * w * (model.frame.delay - model.angle_delay - model.tau))
    inv_d = np.where(orders <= k_drum + 1e-9, 1.0 / rd, 1.0)
    inv_f = np.where(orders <= k_frame + 1e-9, 1.0 / rf, 1.0)
    return inv_d, inv_f


@njit(error_model="numpy")
def _corrected(X, S, inv, n_trend):
    """S (n, m) with the harmonic part of each column c multiplied by inv[:, c] (complex per
    order): S + X (coef' - coef), coef the least-squares fit of S on X."""
    coef = lstsq(X, S)
    delta = np.zeros(coef.shape)
    for c in range(S.shape[1]):
        for j in range(inv.shape[0]):
            x = complex(coef[n_trend + 2 * j, c], -coef[n_trend + 2 * j + 1, c])
            dx = x * inv[j, c] - x
            delta[n_trend + 2 * j, c] = dx.real
            delta[n_trend + 2 * j + 1, c] = -dx.imag
    return S + X @ delta


def _reason(model: ChainModel, omega: float, k_drum: int, k_frame: int, has_frame: bool,
            min_gain: float) -> str:
    """Why the interval cannot be compensated ('' when it can)."""
    f = omega / TWO_PI
    for name, chain, k in (("drum", model.drum, k_drum), ("frame", model.frame, k_frame)):
        if k < 1 and (name == "drum" or has_frame):
            g = abs(chain.response(np.array([omega]))[0])
            return (f"sensor chain: the declared {name} filter attenuates the fundamental "
                    f"({f:.3g} Hz) to |H| = {g:.2g} < compensation.min_gain {min_gain:g}")
    return ""


def compensate(window: Window, theta: np.ndarray, has_frame: bool, omega: float, k_max: int,
               half: bool, model: ChainModel, min_gain: float, frame_harmonics: int) -> Compensated:
    """:class:`Compensated` of a window (unwrapped angle ``theta``, rad; omega = 2 pi f_mean,
    rad/s; k_max drum harmonics; ``half``: >= 2 revolutions, the Omega/2 family corrected)."""
    k_drum = _passing(model.drum, omega, k_max, min_gain)
    k_frame = _passing(model.frame, omega, min(frame_harmonics, k_max), min_gain) if has_frame else 0
    th = retimed(theta, window.freq, model)
    reason = _reason(model, omega, k_drum, k_frame, has_frame, min_gain)
    if reason:
        return Compensated(window, th, k_drum, k_frame, reason)
    step = 0.5 if half else 1.0
    n_ord = int(round(k_max / step))
    orders = step * np.arange(1, n_ord + 1)
    inv_d, inv_f = _inverse_gains(model, omega, orders, k_drum, k_frame)
    cb, sb = base_angles(th, step)
    X = basis_from(cb, sb, n_ord, 1)
    if has_frame:
        S = _corrected(X, np.column_stack((window.drum, window.frame)), np.column_stack((inv_d, inv_f)), 1)
        win = window._replace(drum=S[:, 0].copy(), frame=S[:, 1].copy())
    else:
        S = _corrected(X, window.drum.reshape(-1, 1), inv_d.reshape(-1, 1), 1)
        win = window._replace(drum=S[:, 0].copy())
    return Compensated(win, th, k_drum, k_frame, "")
