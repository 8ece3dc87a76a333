"""What ``ks_uncertainty`` (a 1-sigma, N/m) includes, and how.

For one interval's loop regression (method 1):

    sigma^2 = sigma_noise^2 + sigma_model^2 + sigma_prior^2 + (1e-8 ks)^2

- ``sigma_noise``: the regression's standard error of ks (covariance of the least squares,
  scaled by the residual variance): the accelerometer noise carried through Fc, z, z', z''.
  On the simulated accuracy map (2 % noise, offset, drift) the errors of steady-contact
  estimates divided by it have an RMS of 1.0-1.1, so it is used as it is.
- ``sigma_model``: the model error that noise statistics do not see. In contact the 3DOF
  contact law is what the regression fits (no term). With loss of contact the samples miss
  the re-contact impact and its restoration (:func:`.contact_force.correct_impact`) is
  approximate: ks is off by ~1.5 % (rms, simulated 25-33 Hz, m0e0 2.32 kg*m, contact-loss
  fraction 0.2-0.4), independently of the noise. sigma_model = ks * e * min(1, loss / 0.2),
  e = ``uncertainty.loss_of_contact_error`` (calibrated on ``bench/bench_accuracy_map.py``).
- ``sigma_prior``: where ms is not identified from this interval's data (or was carried
  over), only ks - ms Omega^2 is observed, so a soil-mass error dms shifts ks by
  Omega^2 dms; dms = ``soil_mass.prior_uncertainty`` * ms_prior. The default 0 publishes ks
  *for the configured apparent soil mass* (the usual convention of roller-integrated
  measurement) and leaves this term out; set it to the relative uncertainty of ms at the
  site to include it (0.25 makes sigma ~8 % of ks at 30 Hz: it then dominates).

- a numerical floor of 1e-8 * ks: on noise-free data sigma_noise is the round-off of the
  least squares (ks reproduces to ~5e-11 there), which differs between BLAS builds; the floor
  (100x the observed round-off) keeps ks_uncertainty reproducible to 1e-9 across machines.

A pooled estimate (:mod:`.pooling`, ``pooled_cycles`` > 1) averages the noise (sigma_noise of
the pool = 1 / sqrt(sum of weights)); the model and prior terms do not average out and are
taken from the newest interval. The bench prints the calibration per regime: the fraction of
estimates with |ks - truth| <= 2 sigma (goal 90-98 %) and median sigma / rms error (goal
0.7-1.5). The harmonic fallback (method 2, published only when the regression has too few
contact samples) has no uncertainty (NaN).
"""
from __future__ import annotations

import math

__all__ = ["regression_uncertainty", "model_error", "pooled_uncertainty", "LOSS_RAMP",
           "NUMERICAL_FLOOR"]

LOSS_RAMP = 0.2   # contact-loss fraction from which the full model error applies
NUMERICAL_FLOOR = 1e-8   # relative: sigma is never below the least squares' resolution


def model_error(ks: float, loss_fraction: float, cfg) -> float:
    """sigma_model (N/m): ks * uncertainty.loss_of_contact_error * min(1, loss / 0.2)."""
    return abs(ks) * cfg.uncertainty_loss_of_contact_error * min(loss_fraction / LOSS_RAMP, 1.0)


def regression_uncertainty(loop, ctx, identified: bool) -> float:
    """ks_uncertainty (N/m) of a loop regression ``loop`` (:class:`.regression.LoopFit`)
    in the context ``ctx`` (:class:`.records.MethodContext`)."""
    var = loop.ks_std * loop.ks_std + (NUMERICAL_FLOOR * loop.ks) ** 2
    if ctx.loss_fraction > 0.0:
        var += model_error(loop.ks, ctx.loss_fraction, ctx.cfg) ** 2
    if not identified or ctx.ms_carried:
        dms = ctx.cfg.soil_mass_prior_uncertainty * ctx.ms_prior
        var += (ctx.omega ** 2 * dms) ** 2
    return math.sqrt(var)


def pooled_uncertainty(interval_sigma: float, interval_noise: float, pooled_noise: float) -> float:
    """ks_uncertainty of a pooled estimate: the pooled noise combined with the part of the
    newest interval's uncertainty that does not average out (model error, soil-mass prior)."""
    rest2 = max(interval_sigma * interval_sigma - interval_noise * interval_noise, 0.0)
    return math.sqrt(pooled_noise * pooled_noise + rest2)
