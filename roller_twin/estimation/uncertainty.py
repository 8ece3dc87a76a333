"""The 1-sigma uncertainty of an interval's ks (``ks_uncertainty``).

sigma^2 = sigma_noise^2 + (Omega^2 dms)^2: the regression's standard error of ks (the noise of
the accelerometers through Fc, z, z', z'') and, when ms is not identified from this interval's
data (or was carried from earlier data), the soil-mass prior's uncertainty
dms = ``soil_mass.prior_uncertainty`` * ms_prior, which shifts ks by Omega^2 dms (only
ks - ms Omega^2 is observed in steady contact).
"""
from __future__ import annotations

import math

__all__ = ["regression_uncertainty", "pooled_uncertainty"]


def regression_uncertainty(loop, ctx, identified: bool) -> float:
    """ks_uncertainty (N/m) of a loop regression ``loop`` (:class:`.regression.LoopFit`)."""
    ks_std = loop.ks_std
    if not identified or ctx.ms_carried:
        w2 = ctx.omega ** 2
        ks_std = math.hypot(ks_std, w2 * ctx.cfg.soil_mass_prior_uncertainty * ctx.ms_prior)
    return ks_std


def pooled_uncertainty(interval_sigma: float, interval_noise: float, pooled_noise: float) -> float:
    """ks_uncertainty of a pooled estimate: the pooled noise combined with the part of the
    interval's uncertainty that does not average out over the pool (the soil-mass prior)."""
    prior2 = max(interval_sigma * interval_sigma - interval_noise * interval_noise, 0.0)
    return math.sqrt(pooled_noise * pooled_noise + prior2)
