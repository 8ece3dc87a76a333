"""Publish step: from one interval's result to the SoilStiffness fields that go out.

Published ks/cs of a valid loop-regression interval are pooled with the latest consistent
valid intervals (:mod:`.pooling`); any other interval empties the pool and is published as
analysed. ``ks_uncertainty`` of a pooled estimate combines the pooled noise with the part of
the interval's uncertainty that does not average out (the soil-mass prior).
"""
from __future__ import annotations

import math

from .pooling import StiffnessPooler

__all__ = ["publish", "failed_interval"]


def failed_interval(status: int, reason: str) -> dict:
    """Fields of an invalid record without an analysis (gap, bad samples, failed analysis)."""
    return dict(valid=False, status=status, reason=reason)


def publish(res, pool: StiffnessPooler) -> dict:
    """The SoilStiffness fields of an analysed interval ``res`` (:class:`.interval.IntervalResult`)
    after pooling (``pool`` keeps the recent valid intervals)."""
    out = dict(res.fields)
    noise = res.diagnostics.ks_noise_std
    if not (out["valid"] and out.get("method") == "regression"):
        pool.clear()
        out["pooled_cycles"] = 1 if math.isfinite(out.get("ks", math.nan)) else 0
        return out
    ks, cs, sd, n = pool.add(out["ks"], out["cs"], noise, out["soil_mass"])
    if n == 1 and sd == noise:   # this interval alone, as analysed
        out["pooled_cycles"] = 1
        return out
    unc = out["ks_uncertainty"]
    prior2 = max(unc * unc - noise * noise, 0.0)   # the ms-prior part (does not average out)
    out.update(ks=ks, cs=cs, ks_uncertainty=math.sqrt(sd * sd + prior2), pooled_cycles=n)
    return out
