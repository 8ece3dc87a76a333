"""ExcitationController: strategy + safety supervisor + envelope -> ExcitationCommand.

Call ``update(now, estimate)`` with every incoming StiffnessEstimate and ``update(now)``
periodically (so stale estimates are noticed and slews continue). ``now`` is in s on the
same clock as the estimates' ``stamp_ns``. Every returned command is inside the envelope
and differs from the previous one by at most rate * (now - previous now) per channel,
whatever the input (NaN, inf, huge values, wrong types, time going backwards).
No rclpy import here.
"""
from __future__ import annotations

import math
from typing import Any, Mapping

from ..streams import ExcitationCommand
from .config import ControllerConfig
from .envelope import Envelope
from .strategies import make_strategy, number
from .supervisor import FALLBACK, HOLD, NORMAL, SafetySupervisor

__all__ = ["ExcitationController"]


class ExcitationController:
    """Closed-loop excitation controller (frequency Hz, eccentric moment kg*m)."""

    def __init__(self, config: ControllerConfig | Mapping[str, Any] | None = None):
        if not isinstance(config, ControllerConfig):
            config = ControllerConfig.from_params(config or {})
        self.config = config
        self.envelope = Envelope.from_config(config)
        self.strategy = make_strategy(config, self.envelope)
        self.supervisor = SafetySupervisor(config.stale_timeout, config.hold_time, config.recover_count,
                                           enabled=config.safety_enabled,
                                           startup_timeout=config.startup_timeout)
        self._command = self.envelope.clip(config.nominal_frequency, config.nominal_eccentric_moment)
        self._now: float | None = None
        self._stamp_ns = 0
        self.updates = 0

    @property
    def mode(self) -> str:
        """'normal', 'hold' or 'fallback'."""
        return self.supervisor.mode

    @property
    def reason(self) -> str:
        """Why the supervisor is holding / falling back ('' in normal mode)."""
        return self.supervisor.reason

    @property
    def command(self) -> ExcitationCommand:
        """The last command returned (the initial nominal one before any update)."""
        return ExcitationCommand(self._stamp_ns, self._command[0], self._command[1])

    def update(self, now: float, estimate=None) -> ExcitationCommand:
        """Advance to time ``now`` (s), optionally with a new estimate; return the command."""
        try:
            now = float(now)
        except (TypeError, ValueError, OverflowError):
            now = math.nan
        if not math.isfinite(now):
            return self.command  # cannot reason about time: keep the command in force
        self.updates += 1
        first = self._now is None
        dt = 0.0 if first else max(0.0, now - self._now)
        if first:
            self.strategy.reset(now, self._command)
        reason = None
        if estimate is not None:
            reason = self.strategy.usable(estimate)
            stamp = number(estimate, "stamp_ns") * 1e-9
            if not math.isfinite(stamp) and reason is None:
                reason = "estimate has no valid time stamp"
        else:
            stamp = math.nan
        recovered = self.supervisor.step(now, reason, estimate is not None, stamp)
        if recovered:
            self.strategy.reset(now, self._command)
        mode = self.supervisor.mode
        if mode == NORMAL:
            if estimate is not None and reason is None and self.supervisor.mode == NORMAL:
                self.strategy.observe(now, estimate, self._command)
            target, scale = self.strategy.target()
        elif mode == HOLD:
            target, scale = self._command, (0.0, 0.0)
        else:  # FALLBACK
            target, scale = (self.config.safe_frequency, self.config.safe_eccentric_moment), (1.0, 1.0)
        self._command = self.envelope.step(self._command, target, dt, scale)
        self.strategy.commit(self._command)
        self._now = now
        self._stamp_ns = int(round(now * 1e9))
        return self.command

    def reconfigure(self, config: ControllerConfig | Mapping[str, Any]) -> None:
        """Switch to new settings (e.g. a ROS parameter change) without a bump: the command in
        force is kept (clipped into the new envelope if that excludes it), the supervisor keeps
        its state, the new strategy starts from the current command."""
        if not isinstance(config, ControllerConfig):
            config = ControllerConfig.from_params(config or {})
        self.config = config
        self.envelope = Envelope.from_config(config)
        self.strategy = make_strategy(config, self.envelope)
        sup = self.supervisor
        sup.stale_timeout, sup.hold_time = config.stale_timeout, config.hold_time
        sup.startup_timeout = config.startup_timeout
        sup.recover_count, sup.enabled = config.recover_count, config.safety_enabled
        self._command = self.envelope.clip(*self._command)
        if self._now is not None:
            self.strategy.reset(self._now, self._command)

    def diagnostics(self) -> dict:
        """Flat status for /diagnostics: mode, reason, command, counters, strategy state."""
        sup = self.supervisor
        d = {"strategy": self.strategy.name, "mode": sup.mode, "reason": sup.reason,
             "frequency": self._command[0], "eccentric_moment": self._command[1],
             "estimates_received": sup.received, "estimates_rejected": sup.rejected,
             "last_usable_age": (self._now - sup.last_usable) if (self._now is not None and
                                                                  sup.last_usable is not None) else math.nan}
        d.update(self.strategy.state())
        return d


# re-exported names the modes are compared with
MODES = (NORMAL, HOLD, FALLBACK)
