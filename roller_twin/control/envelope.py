"""The excitation envelope: bounds and rate limits every command is forced into.

Frequency in Hz, eccentric moment m0e0 in kg*m, rates per second. ``step`` moves a command
toward a target by at most ``rate * dt`` per channel and clips it to the bounds; a
non-finite target (NaN, inf) or a non-finite / negative ``dt`` holds the previous value, so
no input can produce an out-of-envelope or over-rate command. No rclpy import here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["Envelope"]


def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


@dataclass(frozen=True)
class Envelope:
    """Bounds [frequency_min, frequency_max] Hz, [eccentric_moment_min, _max] kg*m and the
    largest change per second of each (Hz/s, kg*m/s)."""

    frequency_min: float
    frequency_max: float
    eccentric_moment_min: float
    eccentric_moment_max: float
    frequency_rate: float
    eccentric_moment_rate: float

    @classmethod
    def from_config(cls, cfg) -> "Envelope":
        """From a :class:`~roller_twin.control.config.ControllerConfig`."""
        return cls(cfg.frequency_min, cfg.frequency_max, cfg.eccentric_moment_min,
                   cfg.eccentric_moment_max, cfg.frequency_rate, cfg.eccentric_moment_rate)

    def clip(self, frequency: float, eccentric_moment: float) -> tuple[float, float]:
        """Clip into the bounds; a non-finite value becomes the nearest bound to the middle
        (the lower bound), so the result is always inside."""
        f = frequency if math.isfinite(frequency) else self.frequency_min
        m = eccentric_moment if math.isfinite(eccentric_moment) else self.eccentric_moment_min
        return (_clip(f, self.frequency_min, self.frequency_max),
                _clip(m, self.eccentric_moment_min, self.eccentric_moment_max))

    def contains(self, frequency: float, eccentric_moment: float, tol: float = 1e-12) -> bool:
        """True when the excitation is inside the bounds (with a relative tolerance)."""
        tf = tol * max(1.0, abs(self.frequency_max))
        tm = tol * max(1.0, abs(self.eccentric_moment_max))
        return (self.frequency_min - tf <= frequency <= self.frequency_max + tf
                and self.eccentric_moment_min - tm <= eccentric_moment <= self.eccentric_moment_max + tm)

    def step(self, previous: tuple[float, float], target: tuple[float, float], dt: float,
             rate_scale: tuple[float, float] = (1.0, 1.0)) -> tuple[float, float]:
        """Move ``previous`` (inside the envelope) toward ``target`` over ``dt`` seconds.

        Each channel changes by at most ``rate * rate_scale * dt`` (scales clipped to [0, 1]);
        the result is clipped to the bounds. Non-finite targets hold that channel.
        """
        if not (math.isfinite(dt) and dt > 0.0):
            dt = 0.0
        f0, m0 = self.clip(*previous)
        ft, mt = target
        sf = _clip(rate_scale[0], 0.0, 1.0) if math.isfinite(rate_scale[0]) else 0.0
        sm = _clip(rate_scale[1], 0.0, 1.0) if math.isfinite(rate_scale[1]) else 0.0
        df = self.frequency_rate * sf * dt
        dm = self.eccentric_moment_rate * sm * dt
        f = _clip(ft, f0 - df, f0 + df) if math.isfinite(ft) else f0
        m = _clip(mt, m0 - dm, m0 + dm) if math.isfinite(mt) else m0
        return (_clip(f, self.frequency_min, self.frequency_max),
                _clip(m, self.eccentric_moment_min, self.eccentric_moment_max))
