"""Adaptive pooling of the per-interval loop regressions into the published ks and cs.

One excitation cycle holds little information about ks where the soil spring force is a small
part of the drum's inertia force (soft soil far above resonance: 20 MN/m at 40 Hz, the spring
force is ~12 % of md Omega^2 z), so the per-cycle regression scatters by a few % with 2 %
accelerometer noise. :class:`StiffnessPooler` publishes the inverse-variance weighted mean of
the latest valid intervals, newest first, adding older intervals only

- while the pooled relative random 1-sigma of ks is above ``target`` (stiff soil, where one
  cycle is precise enough, is never pooled: no lag where none is needed),
- up to ``max_cycles`` intervals,
- from the intervals of the current soil: each new interval is compared with the pool of the
  intervals before it (what the previous estimate published); where they differ by more than
  ``sigma`` combined standard deviations (the new interval's full 1-sigma, with its systematic
  part, and the pool's random one) the soil has changed (a step, an edge), the pool ends
  at once and the older intervals are forgotten, so a step is followed as fast as by single
  cycles. Comparing with the pool rather than with the single interval before keeps one noisy
  cycle from ending a consistent pool (two single cycles differ by 4 combined sigmas far more
  often than a cycle and a 12-cycle mean do, as the noise of soft soil is not Gaussian in its
  tails).

Any invalid interval or break of the stream empties the pool (:meth:`StiffnessPooler.clear`), and
so does a change of the soil mass behind the regressions (``soil_mass`` of :meth:`add`: ks values
found with different ms are not comparable).
The standard errors in are each interval's random 1-sigma of ks
(:func:`.uncertainty.random_uncertainty`: the calibrated noise and, with loss of contact, the
cycle-to-cycle model error); the weights are their inverse squares and the pooled random
1-sigma out is 1 / sqrt(sum of weights) (intervals taken as independent: see
:mod:`.uncertainty`). Units: N/m (ks), N*s/m (cs).
"""
from __future__ import annotations

import math

__all__ = ["StiffnessPooler"]


class StiffnessPooler:
    """State: the latest ``max_cycles`` valid (ks, cs, std) triples of the current soil."""

    def __init__(self, target: float = 0.005, max_cycles: int = 12, sigma: float = 4.0):
        self.target = float(target)
        self.max_cycles = int(max_cycles)
        self.sigma = float(sigma)
        self._hist: list[tuple[float, float, float]] = []
        self._soil_mass = math.nan

    def clear(self) -> None:
        """Forget the pooled intervals (an invalid interval or a break of the stream)."""
        self._hist.clear()

    def _pool(self) -> tuple[float, float, float, int]:
        """(sum of weights, weighted sums of ks and cs, intervals) of the history, newest first,
        until the relative 1-sigma of the mean is below the target."""
        sw = sk = sc = 0.0
        n = 0
        for kj, cj, sdj in reversed(self._hist):
            if n and 1.0 / sw <= (self.target * sk / sw) ** 2:
                break
            wj = 1.0 / (sdj * sdj)
            sw += wj
            sk += wj * kj
            sc += wj * cj
            n += 1
        return sw, sk, sc, n

    def add(self, ks: float, cs: float, ks_std: float, soil_mass: float = 0.0,
            ks_sigma: float = 0.0) -> tuple[float, float, float, int]:
        """Add the newest interval's (ks, cs, random 1-sigma of ks, soil mass used in its
        regression, its full 1-sigma ``ks_sigma`` for the consistency test: a systematic model
        error that differs between cycles of different contact loss must not read as a change
        of soil); returns the published (ks, cs, random 1-sigma of ks, intervals pooled)."""
        sd = ks_std
        test_sd = max(sd, ks_sigma) if math.isfinite(ks_sigma) else sd
        h = self._hist
        if soil_mass != self._soil_mass:
            h.clear()
            self._soil_mass = soil_mass
        if not (math.isfinite(ks) and math.isfinite(cs) and math.isfinite(sd) and sd > 0.0):
            h.clear()
            return ks, cs, sd, 1
        if self.target <= 0.0 or self.max_cycles <= 1:
            return ks, cs, sd, 1
        if h:
            sw, sk, _, _ = self._pool()
            if (ks - sk / sw) ** 2 > self.sigma * self.sigma * (test_sd * test_sd + 1.0 / sw):
                h.clear()   # the soil changed: the older intervals belong to another soil
        h.append((ks, cs, sd))
        if len(h) > self.max_cycles:
            del h[0]
        sw, sk, sc, n = self._pool()
        if n == 1:
            return ks, cs, sd, 1   # exactly this interval's values
        return sk / sw, sc / sw, 1.0 / math.sqrt(sw), n
