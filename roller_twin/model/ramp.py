"""Rate-limited linear ramps of the excitation actuator, sample by sample (compiled).

One quantity (frequency f in Hz, or eccentric moment m0e0 in kg*m) moves from ``actual`` toward
``target`` at most ``rate`` per second (rate 0: it jumps to the target)::

    end  = actual + sign(target - actual) * rate * dt            if |target - actual| >= rate*dt
    mean = (actual + end) / 2                                     (linear over the step)

and when the target is reached after t_r = |target - actual| / rate < dt, it holds there::

    end  = target,   mean = ((actual + target)/2 * t_r + target * (dt - t_r)) / dt

``mean`` is the exact mean of the piecewise-linear value over the step (theta advances by
2 pi * mean_f * dt). :func:`ramp_steps` applies this ``n`` times in a row, as ``n`` calls of
:meth:`~roller_twin.model.actuator.ExcitationActuator.update` do, with the same floating-point
operations in the same order (so the results are bit-identical).
"""
from __future__ import annotations

from ._jit import njit

__all__ = ["approach", "ramp_steps", "ramp_pair"]


@njit
def approach(actual, target, rate, dt):
    """Move ``actual`` toward ``target`` at most ``rate*dt``; return (end value, mean over dt)."""
    if actual == target:
        return actual, actual
    if rate == 0.0 or dt == 0.0:
        if rate == 0.0:
            return target, target
        return actual, actual
    gap = target - actual
    t_reach = abs(gap) / rate
    sign = 1.0 if gap > 0 else -1.0
    if t_reach >= dt:
        end = actual + sign * rate * dt
        return end, 0.5 * (actual + end)
    # reaches the target within the step: ramp for t_reach, then hold
    mean = (0.5 * (actual + target) * t_reach + target * (dt - t_reach)) / dt
    return target, mean


@njit
def ramp_steps(actual, target, rate, dt, start, mean):
    """``len(start)`` steps of dt (s) from ``actual``: fills ``start[k]`` (value at the start of
    step k) and ``mean[k]`` (its mean over step k); returns the value after the last step."""
    for k in range(start.shape[0]):
        start[k] = actual
        actual, mean[k] = approach(actual, target, rate, dt)
    return actual


@njit
def ramp_pair(f, f_target, f_rate, m, m_target, m_rate, dt, f_start, f_mean, m_start, m_mean):
    """Both channels of the actuator over n = len(f_start) steps: :func:`ramp_steps` of the
    frequency into f_start, f_mean, then of m0e0 into m_start, m_mean; returns the end values
    (f, m)."""
    f_end = ramp_steps(f, f_target, f_rate, dt, f_start, f_mean)
    m_end = ramp_steps(m, m_target, m_rate, dt, m_start, m_mean)
    return f_end, m_end
