"""Excitation strategies: what to aim for, given the latest soil-stiffness estimate.

A strategy never commands the actuator directly: it returns a *target* (frequency Hz,
eccentric moment kg*m) and per-channel rate scales in [0, 1]; the controller moves the
command toward it through the :class:`~roller_twin.control.envelope.Envelope` and tells the
strategy what was applied (``commit``) so integrators cannot wind up.

- ``fixed``: the nominal excitation, whatever the soil.
- ``resonance_tracking``: PI on the phase lag (rad, drum lowest point behind eccentric
  lowest point; it rises with frequency, ~100 deg at the drum-soil resonance): a lag below
  the set point raises the frequency. Integrator clamped to the frequency bounds and kept
  within what the rate limit can reach in ``max_estimate_interval`` (anti-windup).
- ``decoupling_guard``: keeps q = max(contact_loss_fraction / contact_loss_max,
  rmv / rmv_max) at or below 1 by lowering the eccentric moment (or the frequency), at a
  rate growing with the excess; raises back toward nominal, slowly, once q < recover_ratio.

``usable(estimate)`` says why an estimate cannot drive the strategy (None if it can); the
safety supervisor holds the command on such estimates. No rclpy import here.
"""
from __future__ import annotations

import math

from ..streams import STATUS
from .config import ControllerConfig
from .envelope import Envelope

__all__ = ["Strategy", "FixedStrategy", "ResonanceTracking", "DecouplingGuard", "make_strategy",
           "number"]

# status bits that make the sampled data itself untrustworthy
_BAD_DATA = STATUS["GAP"] | STATUS["BAD_SAMPLES"] | STATUS["SATURATED"]


def number(obj, name: str) -> float:
    """``float(obj.name)``, or NaN when missing or not a number (never raises)."""
    try:
        value = float(getattr(obj, name))
    except (AttributeError, TypeError, ValueError, OverflowError):
        return math.nan
    return value


def _status(obj) -> int:
    try:
        return int(getattr(obj, "status", 0) or 0)
    except (TypeError, ValueError, OverflowError):
        return _BAD_DATA


def _wrap(angle: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    a = math.fmod(angle + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


class Strategy:
    """Base: hold whatever is applied. Subclasses override ``target`` and ``usable``."""

    name = "hold"

    def __init__(self, cfg: ControllerConfig, envelope: Envelope):
        self.cfg = cfg
        self.envelope = envelope
        self._target = envelope.clip(cfg.nominal_frequency, cfg.nominal_eccentric_moment)
        self._scale = (1.0, 1.0)

    def usable(self, estimate) -> str | None:
        """Reason why ``estimate`` cannot drive this strategy, or None."""
        return None

    def reset(self, now: float, command: tuple[float, float]) -> None:
        """Bumpless (re)start from the applied ``command`` at time ``now`` (s)."""
        self._target = command
        self._scale = (1.0, 1.0)

    def observe(self, now: float, estimate, command: tuple[float, float]) -> None:
        """Take a usable estimate into account (``command`` is the one in force)."""

    def target(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """(target (Hz, kg*m), rate scales) to move toward until the next estimate."""
        return self._target, self._scale

    def commit(self, command: tuple[float, float]) -> None:
        """The command actually applied after the envelope (for anti-windup)."""

    def state(self) -> dict:
        """Internal state for diagnostics."""
        return {"target_frequency": self._target[0], "target_eccentric_moment": self._target[1]}


class FixedStrategy(Strategy):
    """Nominal frequency and eccentric moment; estimates are only a liveness signal."""

    name = "fixed"

    def reset(self, now, command):
        self._target = self.envelope.clip(self.cfg.nominal_frequency, self.cfg.nominal_eccentric_moment)
        self._scale = (1.0, 1.0)


class ResonanceTracking(Strategy):
    """PI control of the phase lag through the frequency; eccentric moment at nominal."""

    name = "resonance_tracking"

    def __init__(self, cfg, envelope):
        super().__init__(cfg, envelope)
        self._integrator = self._target[0]
        self._last_time: float | None = None
        self.error = math.nan

    def usable(self, estimate):
        status = _status(estimate)
        if status & _BAD_DATA:
            return "estimate flags bad data (gap, bad or saturated samples)"
        if status & STATUS["LOW_AMPLITUDE"]:
            return "vibration too small for a phase lag"
        if status & STATUS["JUMP_MODE"]:
            return "drum in jump mode: phase lag not meaningful"
        phase = number(estimate, "phase_lag")
        if not math.isfinite(phase):
            return "phase lag not available"
        return None

    def reset(self, now, command):
        self._target = (command[0], self.envelope.clip(command[0], self.cfg.nominal_eccentric_moment)[1])
        self._scale = (1.0, 1.0)
        self._integrator = command[0]
        self._last_time = now
        self.error = math.nan

    def observe(self, now, estimate, command):
        cfg = self.cfg
        error = _wrap(cfg.phase_setpoint - number(estimate, "phase_lag"))
        if abs(error) < cfg.phase_deadband:
            error = 0.0
        self.error = error
        dt = 0.0 if self._last_time is None else now - self._last_time
        dt = min(max(dt, 0.0), cfg.max_estimate_interval)
        self._last_time = now
        self._integrator += cfg.ki * error * dt
        self._limit_integrator(command[0])
        f = self._integrator + cfg.kp * error
        self._target = (f, self.envelope.clip(f, cfg.nominal_eccentric_moment)[1])

    def _limit_integrator(self, applied_frequency: float) -> None:
        env = self.envelope
        reach = env.frequency_rate * self.cfg.max_estimate_interval
        lo = max(env.frequency_min, applied_frequency - reach)
        hi = min(env.frequency_max, applied_frequency + reach)
        self._integrator = min(max(self._integrator, lo), hi)

    def commit(self, command):
        self._limit_integrator(command[0])

    def state(self):
        s = super().state()
        s.update(phase_error=self.error, integrator=self._integrator)
        return s


class DecouplingGuard(Strategy):
    """Lower m0e0 (or frequency) while contact loss / RMV exceed their maxima; recover slowly.

    The measure q is averaged exponentially over ``filter_time`` (per-cycle contact-loss values
    are quantised to samples and noisy); lowering starts as soon as the average exceeds 1,
    raising only after it stayed below ``recover_ratio`` for ``recover_delay`` s. In between the
    command is held, so the excitation (and the estimates) stay steady most of the time."""

    name = "decoupling_guard"

    def __init__(self, cfg, envelope):
        super().__init__(cfg, envelope)
        self.level = math.nan      # averaged q
        self.raw_level = math.nan  # q of the last estimate
        self._last_time: float | None = None
        self._low_since: float | None = None

    def measure(self, estimate) -> float:
        """q = max(contact_loss_fraction / contact_loss_max, rmv / rmv_max) over the finite ones;
        0 for a LOW_AMPLITUDE estimate without them; NaN when nothing is known."""
        ratios = []
        clf = number(estimate, "contact_loss_fraction")
        if math.isfinite(clf):
            ratios.append(clf / self.cfg.contact_loss_max)
        rmv = number(estimate, "rmv")
        if math.isfinite(rmv):
            ratios.append(rmv / self.cfg.rmv_max)
        if ratios:
            return max(ratios)
        if _status(estimate) & STATUS["LOW_AMPLITUDE"]:
            return 0.0
        return math.nan

    def usable(self, estimate):
        if _status(estimate) & _BAD_DATA:
            return "estimate flags bad data (gap, bad or saturated samples)"
        if not math.isfinite(self.measure(estimate)):
            return "neither contact-loss fraction nor RMV available"
        return None

    def reset(self, now, command):
        self._target = command
        self._scale = (1.0, 1.0)
        self.level = self.raw_level = math.nan
        self._last_time = now
        self._low_since = None

    def _average(self, now: float, q: float) -> float:
        tau = self.cfg.filter_time
        if not math.isfinite(self.level) or tau <= 0.0:
            return q
        dt = 0.0 if self._last_time is None else min(max(now - self._last_time, 0.0), 10.0 * tau)
        alpha = 1.0 - math.exp(-dt / tau)
        return self.level + alpha * (q - self.level)

    def observe(self, now, estimate, command):
        cfg, env = self.cfg, self.envelope
        q_raw = self.measure(estimate)
        # a jump to a far worse level acts at once (no waiting for the average to catch up)
        q = max(self._average(now, q_raw), q_raw if q_raw > 2.0 else -math.inf)
        self.raw_level, self.level, self._last_time = q_raw, q, now
        f_nom, m_nom = env.clip(cfg.nominal_frequency, cfg.nominal_eccentric_moment)
        lower = cfg.guard_action == "eccentric_moment"
        hold = command[1] if lower else command[0]
        if q > 1.0:
            self._low_since = None
            scale = min(1.0, max(0.25, q - 1.0))  # faster the further above the limit
            goal = env.eccentric_moment_min if lower else env.frequency_min
        elif q < cfg.recover_ratio:
            if self._low_since is None:
                self._low_since = now
            if now - self._low_since >= cfg.recover_delay:
                scale, goal = cfg.recover_rate_ratio, (m_nom if lower else f_nom)
            else:
                scale, goal = 1.0, hold
        else:
            self._low_since = None
            scale, goal = 1.0, hold  # inside the band: hold the channel where it is
        if lower:
            self._target, self._scale = (f_nom, goal), (1.0, scale)
        else:
            self._target, self._scale = (goal, m_nom), (scale, 1.0)

    def state(self):
        s = super().state()
        s.update(guard_level=self.level, guard_raw_level=self.raw_level)
        return s


_STRATEGIES = {cls.name: cls for cls in (FixedStrategy, ResonanceTracking, DecouplingGuard)}


def make_strategy(cfg: ControllerConfig, envelope: Envelope) -> Strategy:
    """The strategy named by ``cfg.strategy``."""
    try:
        return _STRATEGIES[cfg.strategy](cfg, envelope)
    except KeyError:
        raise ValueError(f"strategy = {cfg.strategy!r}: must be one of {', '.join(_STRATEGIES)}") from None
