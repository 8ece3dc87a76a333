"""The measurement chain of a roller's DAQ: an analog anti-alias low-pass and a pure delay per
channel (drum and frame accelerometers), a pure delay of the eccentric angle (pulse) channel.

Parameters (``sensor_chain.*``, declared once here, read by the simulator *and* the estimator):
``drum.filter`` / ``frame.filter`` ``none`` | ``butterworth`` | ``bessel``, ``*.order`` (1-8),
``*.cutoff`` (Hz, the -3 dB frequency of both families), ``*.delay`` (s, after the filter:
latency, time-stamp skew) and ``angle.delay`` (s). Defaults ``none`` and 0: the ideal sensors.

Filter: the analog prototype of ``scipy.signal.butter(order, 2 pi fc, analog=True)`` or
``scipy.signal.bessel(order, 2 pi fc, analog=True, norm="mag")`` - all poles, no zeros::

    H(s) = k / prod_i (s - p_i) = sum_i r_i / (s - p_i),   r_i = k / prod_{j != i} (p_i - p_j)

(distinct poles p_i, rad/s; H(0) = 1). The channel reports y(t - d) with y = h * u, u the true
acceleration (m/s^2); its frequency response is G(w) = H(i w) e^{-i w d}. A harmonic
Re(X e^{i k theta}) of the true signal is measured, against the measured angle (itself
``angle.delay`` d_a late), as Re(X G_k e^{i k theta_m}) with G_k = H(i k Omega)
e^{-i k Omega (d - d_a)} (what the estimator compensates: :mod:`roller_twin.estimation.compensation`).

State space in modal form (what the simulator integrates): xi_i' = p_i xi_i + r_i u,
y = sum_i Re xi_i (conjugate poles carry conjugate states: only Im p_i >= 0 is kept, weight 2
for a complex pole). Exact propagation over a piece of length tau (s) on which u goes
linearly from u0 to u1 (first-order hold)::

    xi(tau) = e^{z} xi(0) + r tau [u0 phi1(z) + (u1 - u0) phi2(z)],   z = p tau,
    phi1(z) = (e^z - 1) / z,   phi2(z) = (e^z - 1 - z) / z^2        (series for |z| < 1/2)

and a velocity jump dv of the momentum merge at re-contact (an acceleration impulse
dv delta(t - t_e)) adds r dv to xi: the filter's response dv h(t - t_e), which the samples of a
real DAQ show. :func:`.sensor_kernel.propagate` (compiled) runs a grid of such pieces with
events (jumps of u, impulses) inside them; :class:`.daq.ChannelStream` keeps a channel's state
from block to block and :class:`DelayLine` the delay (a sample at t_k reports the channel at
t_k - d: whole samples from a first-in-first-out line, the fraction as an output instant d_f inside an interval,
:func:`delay_split`), so that the samples do not depend on how a stream is split into blocks.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Mapping, NamedTuple

import numpy as np

from ..params import param, record_from_params, record_params, record_values

__all__ = ["FILTERS", "SENSOR_CHAIN_PREFIX", "SENSOR_CHAIN_PARAMS", "SensorChain", "ChannelChain",
           "filter_modes", "delay_split", "DelayLine"]

FILTERS = ("none", "butterworth", "bessel")
SENSOR_CHAIN_PREFIX = "sensor_chain."
_MAX_DELAY = 0.1   # s


def _filter_param(channel: str):
    return param("none", f"{channel} accelerometer: analog low-pass before the ADC (none, or the "
                 "prototype of scipy.signal.butter / bessel(norm='mag'), analog)",
                 name=f"{channel}.filter", choices=FILTERS)


def _order_param(channel: str):
    return param(2, f"{channel} accelerometer: order of the low-pass", "", name=f"{channel}.order",
                 min=1, max=8)


def _cutoff_param(channel: str):
    return param(250.0, f"{channel} accelerometer: -3 dB frequency of the low-pass", "Hz",
                 name=f"{channel}.cutoff", min=0.0, min_exclusive=True, max=1.0e6)


def _delay_param(channel: str, what: str):
    return param(0.0, f"{channel} channel: pure delay {what}(latency, time-stamp skew)", "s",
                 name=f"{channel}.delay", min=0.0, max=_MAX_DELAY)


class ChannelChain(NamedTuple):
    """One accelerometer's chain: filter family, order, cutoff (Hz), delay (s)."""

    filter: str
    order: int
    cutoff: float
    delay: float

    @property
    def filtered(self) -> bool:
        return self.filter != "none"

    def modes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(poles, residues, weights) of the modal form (see the module docstring)."""
        return filter_modes(self.filter, self.order, self.cutoff)

    def response(self, omega) -> np.ndarray:
        """H(i w) (complex, no delay) at the angular frequencies ``omega`` (rad/s); 1 unfiltered."""
        w = np.asarray(omega, float)
        if not self.filtered:
            return np.ones(w.shape, complex)
        p, k = _zpk(self.filter, self.order, self.cutoff)
        s = 1j * w[..., None]
        return k / np.prod(s - p, axis=-1)


@dataclass(frozen=True)
class SensorChain:
    """The DAQ chain of the drum and frame accelerometers and the angle channel (parameters
    ``sensor_chain.*``; see the module docstring)."""

    drum_filter: str = _filter_param("drum")
    drum_order: int = _order_param("drum")
    drum_cutoff: float = _cutoff_param("drum")
    drum_delay: float = _delay_param("drum", "after the filter ")
    frame_filter: str = _filter_param("frame")
    frame_order: int = _order_param("frame")
    frame_cutoff: float = _cutoff_param("frame")
    frame_delay: float = _delay_param("frame", "after the filter ")
    angle_delay: float = _delay_param("angle", "of the eccentric angle / pulse ")

    @classmethod
    def from_params(cls, values: Mapping[str, Any] | None = None, prefix: str = SENSOR_CHAIN_PREFIX,
                    source: str = "sensor_chain parameters") -> "SensorChain":
        """From flat dotted names ``prefix + name`` (other keys ignored; unknown ones under the
        prefix rejected with a :class:`~roller_twin.params.ParamError`)."""
        mine = {k: v for k, v in (values or {}).items() if k.startswith(prefix)}
        return record_from_params(cls, mine, source=source, prefix=prefix)

    def to_params(self, prefix: str = SENSOR_CHAIN_PREFIX) -> dict[str, Any]:
        return {prefix + k: v for k, v in record_values(self).items()}

    @property
    def drum(self) -> ChannelChain:
        return ChannelChain(self.drum_filter, self.drum_order, self.drum_cutoff, self.drum_delay)

    @property
    def frame(self) -> ChannelChain:
        return ChannelChain(self.frame_filter, self.frame_order, self.frame_cutoff, self.frame_delay)

    @property
    def ideal(self) -> bool:
        """No filter and no delay anywhere: the chain changes nothing."""
        return not (self.drum.filtered or self.frame.filtered or self.drum_delay or self.frame_delay
                    or self.angle_delay)


SENSOR_CHAIN_PARAMS = record_params(SensorChain, SENSOR_CHAIN_PREFIX)


@lru_cache(maxsize=64)
def _zpk(kind: str, order: int, cutoff: float) -> tuple[np.ndarray, float]:
    """Poles (rad/s) and gain of the analog prototype (no zeros)."""
    from scipy import signal
    wc = 2.0 * math.pi * cutoff
    if kind == "butterworth":
        z, p, k = signal.butter(order, wc, analog=True, output="zpk")
    elif kind == "bessel":
        z, p, k = signal.bessel(order, wc, analog=True, norm="mag", output="zpk")
    else:
        raise ValueError(f"filter {kind!r}: must be one of butterworth, bessel")
    if len(z):   # pragma: no cover - both families are all-pole
        raise ValueError(f"{kind} prototype has zeros")
    return np.asarray(p, complex), float(np.real(k))


@lru_cache(maxsize=64)
def filter_modes(kind: str, order: int, cutoff: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(poles p_i, residues r_i, weights w_i) of the modal form, poles with Im p >= 0 only
    (w 2 for a complex pole, 1 for a real one): y = sum w_i Re xi_i."""
    p, k = _zpk(kind, order, cutoff)
    r = np.array([k / np.prod(p[i] - np.delete(p, i)) for i in range(p.size)])
    tol = 1e-9 * abs(p).max()
    keep = p.imag > tol
    real = abs(p.imag) <= tol
    poles = np.concatenate((p[keep], p[real].real + 0j))
    res = np.concatenate((r[keep], r[real].real + 0j))
    weights = np.concatenate((np.full(keep.sum(), 2.0), np.ones(real.sum())))
    if 2 * keep.sum() + real.sum() != p.size:   # pragma: no cover - conjugate pairs
        raise ValueError("poles do not come in conjugate pairs")
    for a in (poles, res, weights):
        a.setflags(write=False)
    return poles, res, weights


def delay_split(delay: float, dt: float) -> tuple[int, float]:
    """(m, d_f): sample k reports the channel at t_{k-m} + d_f, 0 <= d_f < dt (s); a delay
    within 1e-9 samples of a whole number is that number (d_f = 0)."""
    q = delay / dt
    if abs(q - round(q)) < 1e-9:
        return int(round(q)), 0.0
    m = int(math.ceil(q))
    return m, (m - q) * dt


class DelayLine:
    """First-in-first-out line of ``m`` samples: what a channel reported m samples ago."""

    def __init__(self, m: int, history=None):
        self.m = int(m)
        self.fifo = np.zeros(self.m) if history is None else np.asarray(history, float).copy()
        if self.fifo.shape != (self.m,):
            raise ValueError(f"delay line of {self.m} samples needs {self.m} history values")

    def push(self, values: np.ndarray) -> np.ndarray:
        """The delayed samples for ``values`` (one per sample): the m held ones first."""
        if self.m == 0:
            return values
        both = np.concatenate((self.fifo, values))
        self.fifo = both[values.shape[0]:].copy()
        return both[:values.shape[0]]
