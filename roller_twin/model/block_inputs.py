"""The per-sample inputs of one block of the stepping simulator, in one compiled pass.

The simulator holds the inputs constant on each sample interval [t_k, t_{k+1}), k = 0 .. n-1,
dt = 1/sample_rate (s). From the eccentric frequency at the interval start f_k (Hz) and its
mean over the interval f̄_k (Hz; f̄_k = f_k without an actuator), the start angle θ0 (rad) and
the start position x0 (m) at travel speed v (m/s)::

    Ω_k    = 2π f_k                         eccentric speed at the interval start, rad/s
    Ω̇_k    = 2 (2π f̄_k − Ω_k) / dt          its linear ramp over the interval (exact mean), rad/s²
    Δθ_k   = 2π f̄_k · dt                    angle advanced over the interval, rad
    θ_k    = θ0 + (Δθ_0 + … + Δθ_{k-1})     angle at the interval start (running sum), rad
    x_k    = x0 + (v·dt)·k                  position along the path, m

and the block's totals Σ Δθ_k (the angle it advances, rad: the running sum after its last
interval) and Σ m0e_k (of the m0e0 at the interval starts, kg·m; its mean is the block's
eccentric moment), both summed in sample order.

Every per-sample value is computed with the same floating-point operations, in the same
order, as the array expressions ``om = TWO_PI * f``, ``2.0 * (TWO_PI * f_mean - om) / dt``,
``TWO_PI * f_mean * dt``, ``th[1:] = cumsum(steps[:-1]); th += θ0`` and
``x0 + v * dt * arange(n)`` (so the results are bit-identical to them).
"""
from __future__ import annotations

import math

import numpy as np

from ._jit import njit

__all__ = ["BlockInputs", "block_inputs", "fill_inputs"]

TWO_PI = 2.0 * math.pi


@njit
def fill_inputs(f_start, f_mean, me_start, dt, theta0, x0, v, om, dom, step, theta, x):
    """Fill Ω, Ω̇, Δθ, θ and x (arrays of len(f_start)) from the module docstring's equations;
    returns (Σ Δθ, Σ m0e0) of ``step`` and ``me_start``."""
    vdt = v * dt
    run = 0.0
    me_sum = 0.0
    for k in range(f_start.shape[0]):
        om[k] = TWO_PI * f_start[k]
        om_mean = TWO_PI * f_mean[k]
        dom[k] = 2.0 * (om_mean - om[k]) / dt
        step[k] = om_mean * dt
        theta[k] = run + theta0
        run = run + step[k]
        x[k] = x0 + vdt * k
        me_sum += me_start[k]
    return run, me_sum


class BlockInputs:
    """Per-sample inputs of a block (arrays of length n): ``om`` Ω (rad/s), ``dom`` Ω̇
    (rad/s²), ``step`` Δθ (rad), ``theta`` θ (rad) at the interval starts and ``x`` (m); the
    totals ``step_sum`` Σ Δθ (rad) and ``me_sum`` Σ m0e0 (kg·m)."""

    __slots__ = ("om", "dom", "step", "theta", "x", "step_sum", "me_sum")

    def __init__(self, n: int):
        self.om, self.dom, self.step, self.theta, self.x = (np.empty(n), np.empty(n), np.empty(n), np.empty(n),
                                                           np.empty(n))


def block_inputs(f_start: np.ndarray, f_mean: np.ndarray, me_start: np.ndarray, dt: float, theta0: float,
                 x0: float, v: float) -> BlockInputs:
    """The :class:`BlockInputs` of len(f_start) intervals (see the module docstring)."""
    out = BlockInputs(f_start.shape[0])
    out.step_sum, out.me_sum = fill_inputs(f_start, f_mean, me_start, float(dt), float(theta0), float(x0),
                                           float(v), out.om, out.dom, out.step, out.theta, out.x)
    return out
