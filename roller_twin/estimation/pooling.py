"""Adaptive pooling of the per-interval loop regressions into the published ks and cs.

One excitation cycle holds little information about ks where the soil spring force is a small
part of the drum's inertia force (soft soil far above resonance: 20 MN/m at 40 Hz, the spring
force is ~12 % of md Omega^2 z), so the per-cycle regression scatters by a few % with 2 %
accelerometer noise. :class:`StiffnessPooler` publishes the inverse-variance weighted mean of
the latest valid intervals, newest first, adding older intervals only

- while the pooled relative 1-sigma noise of ks is above ``target`` (stiff soil, where one
  cycle is precise enough, is never pooled: no lag where none is needed),
- up to ``max_cycles`` intervals,
- and while each older interval agrees with the newer pooled ones within ``sigma`` combined
  standard deviations: a change of the soil (a step, an edge) ends the pool at once, and the
  older intervals are forgotten, so a step is followed as fast as by single cycles.

Any invalid interval or break of the stream empties the pool (:meth:`StiffnessPooler.clear`), and
so does a change of the soil mass behind the regressions (``soil_mass`` of :meth:`add`: ks values
found with different ms are not comparable).
The standard errors in are each interval's random 1-sigma of ks (:func:`.uncertainty.random_uncertainty`:
the calibrated noise and, with loss of contact, the cycle-to-cycle model error); the weights are
their inverse squares and the pooled random 1-sigma out is 1 / sqrt(sum of weights) (intervals
taken as independent: see :mod:`.uncertainty`). Units: N/m (ks), N*s/m (cs).
"""
from __future__ import annotations

import math

__all__ = ["StiffnessPooler"]


class StiffnessPooler:
    """State: the latest ``max_cycles`` valid (ks, cs, std) triples of the current run."""

    def __init__(self, target: float = 0.006, max_cycles: int = 12, sigma: float = 4.0):
        self.target = float(target)
        self.max_cycles = int(max_cycles)
        self.sigma = float(sigma)
        self._hist: list[tuple[float, float, float]] = []
        self._soil_mass = math.nan

    def clear(self) -> None:
        """Forget the pooled intervals (an invalid interval or a break of the stream)."""
        self._hist.clear()

    def add(self, ks: float, cs: float, ks_std: float, soil_mass: float = 0.0
            ) -> tuple[float, float, float, int]:
        """Add the newest interval's (ks, cs, random 1-sigma of ks, soil mass used in its
        regression); returns the published (ks, cs, random 1-sigma of ks, intervals pooled)."""
        sd = ks_std
        h = self._hist
        if soil_mass != self._soil_mass:
            h.clear()
            self._soil_mass = soil_mass
        if not (math.isfinite(ks) and math.isfinite(cs) and math.isfinite(sd) and sd > 0.0):
            h.clear()
            return ks, cs, sd, 1
        if self.target <= 0.0 or self.max_cycles <= 1:
            return ks, cs, sd, 1
        h.append((ks, cs, sd))
        if len(h) > self.max_cycles:
            del h[0]
        w = 1.0 / (sd * sd)
        sw, sk, sc, n = w, w * ks, w * cs, 1
        target, sigma = self.target, self.sigma
        for j in range(len(h) - 2, -1, -1):
            k_acc = sk / sw
            var_acc = 1.0 / sw
            if var_acc <= (target * k_acc) ** 2:
                break
            kj, cj, sdj = h[j]
            if (kj - k_acc) ** 2 > sigma * sigma * (sdj * sdj + var_acc):
                del h[:j + 1]   # older intervals belong to another soil
                break
            wj = 1.0 / (sdj * sdj)
            sw += wj
            sk += wj * kj
            sc += wj * cj
            n += 1
        if n == 1:
            return ks, cs, sd, 1   # exactly this interval's values
        return sk / sw, sc / sw, 1.0 / math.sqrt(sw), n
