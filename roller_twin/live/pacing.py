"""Pacing the simulated clock against the wall clock (no rclpy).

The in-process loop computes far faster than real time. :class:`Pacer` is a
:mod:`roller_twin.closed_loop` ``on_message`` sink that holds each chunk until its time has come:
at every /clock tick (the end of the chunk about to be published) it sleeps until

    wall(t_sim) = wall_0 + (t_sim - t_sim_0) / pace

``pace`` 1 is real time, 10 ten times faster, 0 as fast as possible (no pacer at all). A loop
that cannot keep up runs flat out; once it is more than ``max_lag`` wall seconds late the
origin moves to now, so it does not catch up in a burst afterwards. Pacing only waits: what the
loop computes and records is the same at every pace.
"""
from __future__ import annotations

import time
from typing import Callable

from ..closed_loop.sinks import ClockTick

__all__ = ["Pacer"]


class Pacer:
    """``on_message`` sink pacing the loop at ``pace`` simulated s per wall s (module docstring)."""

    def __init__(self, pace: float, *, max_lag: float = 0.5, clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep):
        if not pace > 0:
            raise ValueError(f"pace {pace!r}: a Pacer needs pace > 0 (0: run without one)")
        self.pace = float(pace)
        self.max_lag = float(max_lag)
        self.clock, self.sleep = clock, sleep
        self.origin: tuple[float, int] | None = None
        self.waited = 0.0          # wall s slept
        self.resets = 0            # times the loop fell more than max_lag behind

    def __call__(self, topic: str, record, receive_ns: int) -> None:
        if isinstance(record, ClockTick):
            self.wait_until(record.stamp_ns)

    def wait_until(self, sim_ns: int) -> None:
        """Sleep until the simulated time ``sim_ns`` is due on the wall clock."""
        now = self.clock()
        if self.origin is None:
            self.origin = (now, int(sim_ns))
            return
        due = self.origin[0] + (int(sim_ns) - self.origin[1]) * 1e-9 / self.pace
        if due > now:
            self.sleep(due - now)
            self.waited += due - now
        elif now - due > self.max_lag:
            self.origin = (now, int(sim_ns))
            self.resets += 1
