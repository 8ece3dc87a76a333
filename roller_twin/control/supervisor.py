"""Safety supervisor over the estimate stream: normal -> hold -> fallback.

- ``normal``: the latest estimate was usable and the last usable one is at most
  ``stale_timeout`` s old: the strategy drives the command.
- ``hold``: an unusable estimate arrived, or none usable for ``stale_timeout`` s (before the
  first usable one: ``startup_timeout`` s, as nodes start in any order), or the clock went
  backwards: the last command is held.
- ``fallback``: still degraded ``hold_time`` s after it began: ramp to the safe default
  (through the envelope rate limits).
Back to ``normal`` after ``recover_count`` consecutive usable estimates. Times in s, on the
clock passed to ``update`` (ROS time: wall clock or /clock). An estimate whose own stamp is
older than ``stale_timeout`` on arrival counts as unusable. No rclpy import here.
"""
from __future__ import annotations

import math

__all__ = ["SafetySupervisor", "NORMAL", "HOLD", "FALLBACK"]

NORMAL, HOLD, FALLBACK = "normal", "hold", "fallback"


class SafetySupervisor:
    """Tracks estimate freshness/usability; ``mode`` is one of NORMAL, HOLD, FALLBACK."""

    def __init__(self, stale_timeout: float, hold_time: float, recover_count: int, enabled: bool = True,
                 startup_timeout: float | None = None):
        self.stale_timeout = stale_timeout
        self.startup_timeout = stale_timeout if startup_timeout is None else startup_timeout
        self.ever_usable = False
        self.hold_time = hold_time
        self.recover_count = recover_count
        self.enabled = enabled
        self.mode = NORMAL
        self.reason = ""
        self.last_usable: float | None = None  # receipt time of the last usable estimate
        self.degraded_since: float | None = None
        self.good_count = 0
        self.received = 0
        self.rejected = 0
        self._last_now: float | None = None
        self._stale = False   # degraded because no usable estimate came: the reason's age follows now

    def _degrade(self, when: float, reason: str, stale: bool = False) -> None:
        if self.mode == NORMAL:
            self.mode = HOLD
            self.degraded_since = when
        self.reason = reason
        self._stale = stale

    def _stale_reason(self, now: float) -> str:
        """The time since the last usable estimate (or since start), as of ``now``."""
        return (f"no usable estimate for {now - self.last_usable:.3g} s"
                + ("" if self.ever_usable else " since start"))

    def step(self, now: float, reason_unusable: str | None, has_estimate: bool,
             estimate_stamp: float = math.nan) -> bool:
        """Advance to time ``now`` (s) with an optional estimate.

        ``reason_unusable`` is None for a usable estimate. ``estimate_stamp`` (s) is the
        estimate's own time. Returns True when the mode just became NORMAL again (the caller
        restarts its strategy bumplessly).
        """
        if self.last_usable is None:
            self.last_usable = now  # the stream is given stale_timeout to start
        if self._last_now is not None and now < self._last_now:
            # clock went backwards (sim restart?): distrust everything until estimates resume
            self.last_usable = now - self.stale_timeout
            self.good_count = 0
            self._degrade(now, "clock went backwards")
        self._last_now = now
        recovered = False
        if has_estimate:
            self.received += 1
            if reason_unusable is None and math.isfinite(estimate_stamp) \
                    and now - estimate_stamp > self.stale_timeout:
                reason_unusable = f"estimate arrived {now - estimate_stamp:.3g} s old"
            if reason_unusable is None:
                self.last_usable = now
                self.ever_usable = True
                self.good_count += 1
                if self.mode != NORMAL and self.good_count >= self.recover_count:
                    self.mode, self.reason, self.degraded_since = NORMAL, "", None
                    recovered = True
            else:
                self.rejected += 1
                self.good_count = 0
                self._degrade(now, "unusable estimate: " + reason_unusable)
        if not self.enabled:
            if self.mode != NORMAL:
                recovered = True
            self.mode, self.reason, self.degraded_since = NORMAL, "", None
            return recovered
        timeout = self.stale_timeout if self.ever_usable else self.startup_timeout
        if self.mode == NORMAL and now - self.last_usable > timeout:
            self._degrade(self.last_usable + timeout, self._stale_reason(now), stale=True)
        elif self.mode != NORMAL and self._stale:
            self.reason = self._stale_reason(now)   # the age keeps growing while nothing usable comes
        if self.mode == HOLD and now - self.degraded_since >= self.hold_time:
            self.mode = FALLBACK
        return recovered
