"""What ``ks_uncertainty`` (a 1-sigma, N/m) includes, and how.

For one interval's loop regression (method 1) the variance has a *random* part, which differs
from cycle to cycle and averages out when intervals are pooled, and a *systematic* part, which
does not:

    sigma^2 = sigma_random^2 + sigma_systematic^2
    sigma_random^2     = (k_n sigma_ls)^2 + (ks e_scatter r)^2
                         + max(sigma_transient, sigma_carried)^2
    sigma_systematic^2 = (b k_n sigma_ls)^2 + (ks e_bias r)^2 + sigma_prior^2 + (1e-8 ks)^2,
    r = min(1, loss / 0.2)

- ``sigma_ls``: the regression's standard error of ks (the least squares' covariance scaled by
  the residual variance). It assumes exact regressors and white residuals. Neither holds: z and
  z' are the harmonic fit of the same noisy drum acceleration whose samples make Fc, so the
  noise at the excitation harmonics is shared by the regressors and the response (errors in
  variables, partly cancelling in ks), and the residual is the noise minus its harmonic part
  (not white). The actual scatter of ks is ``k_n`` = ``uncertainty.noise_factor`` times
  sigma_ls: 0.66-0.95 over the steady-contact accuracy map (2 % noise, offset, drift; median
  0.82 on noise seeds 0-5 of ``bench/bench_accuracy_map.py``, checked on seeds 6-11).
  Part of the error also varies slowly, over the seconds a pool spans (the accelerometer's
  bias drift and the noise's lowest frequencies carried through the integration), so it does
  not average over pooled cycles: over the map the mean error of each 1 s run is 0.31 of the
  per-cycle noise sigma (rms over the runs of seeds 0-5, after their sampling error; 0.25 on
  seeds 0-2), so the systematic part holds b k_n sigma_ls, b = ``uncertainty.noise_bias``.
  It matters only in a pool (12 cycles: the random part shrinks by sqrt(12), this one does
  not).
- ``e_scatter``, ``e_bias`` (``uncertainty.loss_of_contact_scatter`` / ``_bias``): the model
  error that noise statistics do not see. In steady contact the 3DOF contact law is what the
  regression fits (no term). With loss of contact the samples miss the re-contact impact and its
  restoration (:func:`.contact_force.correct_impact`) is approximate: on simulated passes
  (25-33 Hz, m0e0 2.32 kg*m, contact-loss fraction 0.2-0.5, and the 100 MN/m, 30 Hz map cell,
  ``bench/bench_accuracy_map.py``, seeds 0-5) ks is high by 0.6-1.0 % (the same sign
  everywhere: a bias, e_bias = 0.8 %) and scatters by another 0.4-2.3 % from cycle to cycle
  beyond the noise (largest in the second after a step, where the frame still rings on its
  mounts; e_scatter = 1.2 %, which puts 97.5 % of the loss-of-contact estimates of those
  passes within 2 sigma). Both ramp in over a contact-loss fraction of 0 to 0.2.
- ``sigma_transient``: the part of the drum response that is not periodic over the window (the
  free vibration after a change of the soil decaying, which the steady-state loop regression
  reads as stiffness). Its size is the harmonic-fit residual (RMS / drum RMS, ``rho``) above the
  level of the recent steady intervals (``rho_ref``, the running median of the stream): a
  transient drum acceleration of t = sqrt(max(rho^2 - (m rho_ref)^2, 0)) times the drum RMS
  puts an inertia force (md + ms) Omega^2 t z_rms into Fc, i.e. an error of ks of that order:
  sigma_transient = c_t (md + ms) Omega^2 t (c_t = ``uncertainty.transient_error``, m =
  ``uncertainty.transient_margin`` covers the scatter of rho between steady intervals). In
  steady state it is 0; it matters in the first valid cycles after a step (in soft soil far
  above resonance, where the spring force is ~10 % of the inertia force, a residual 1.9x the
  steady one came with ks errors of 12-17 %), and it keeps them out of the pool's weight.
- ``sigma_carried``: the transient of the intervals before, decayed. Once the free vibration
  has decayed into the accelerometer noise, the residual no longer shows it (a residual
  ratio 1.0-1.1x the steady one), but in soft soil far above resonance it still moves ks by a
  few %: 20 -> 40 MN/m at 40 Hz, 0.98 kg*m, the 4th and 5th cycle after the step were
  +4.8 % and -5.0 % off with a noise sigma of 1.1 %. The free vibration of drum and soil
  decays as exp(-zeta omega_n t), zeta omega_n = cs / (2 (md + ms)) (1/s), so the largest
  sigma_transient seen so far is carried to the interval ending Delta t later as
  sigma_carried = sigma_transient,j exp(-cs Delta t / (2 (md + ms)))
  (:class:`TransientMemory`; ~0.4 per cycle at 40 Hz, gone after ~4 cycles); the interval's
  transient term is the larger of its own sigma_transient and sigma_carried (both measure
  the same free vibration). It keeps the first cycles after a transient out of the pool's
  weight and keeps the pool's consistency test from reading their decaying error as a
  change of soil.
- ``sigma_prior``: where ms is not identified from this interval's data (or was carried
  over), only ks - ms Omega^2 is observed, so a soil-mass error dms shifts ks by
  Omega^2 dms; dms = ``soil_mass.prior_uncertainty`` * ms_prior. The default 0 publishes ks
  *for the configured apparent soil mass* (the usual convention of roller-integrated
  measurement) and leaves this term out; set it to the relative uncertainty of ms at the
  site to include it (0.25 makes sigma ~8 % of ks at 30 Hz: it then dominates).
- a numerical floor of 1e-8 * ks: on noise-free data sigma_ls is the round-off of the
  least squares (ks reproduces to ~5e-11 there), which differs between BLAS builds; the floor
  (100x the observed round-off) keeps ks_uncertainty reproducible to 1e-9 across machines.

A pooled estimate (:mod:`.pooling`, ``pooled_cycles`` > 1) is the mean of the intervals
weighted by 1 / sigma_random^2; its random part is 1 / sqrt(sum of weights) (neighbouring
intervals share the context cycle of their harmonic fit, but the measured correlation of
their errors is small, -0.08 +- 0.02 at lag 1 and below 0.06 at lags 2-3 over the accuracy map,
so they are taken as independent), and the systematic part of the newest interval is added.
The bench prints the calibration per regime: the fraction of estimates with |ks - truth| <= 2
sigma (goal 90-98 %) and median sigma / rms error (goal 0.7-1.5). The harmonic fallback (method
2, published only when the regression has too few contact samples) has no uncertainty (NaN).
"""
from __future__ import annotations

import math

__all__ = ["loss_ramp", "random_uncertainty", "transient_uncertainty", "with_transient",
           "TransientMemory",
           "regression_uncertainty", "pooled_uncertainty",
           "LOSS_RAMP", "NUMERICAL_FLOOR"]

LOSS_RAMP = 0.2   # contact-loss fraction from which the full model error applies
NUMERICAL_FLOOR = 1e-8   # relative: sigma is never below the least squares' resolution


def loss_ramp(loss_fraction: float) -> float:
    """r = min(1, loss / 0.2): the share of the loss-of-contact model error that applies."""
    return min(max(loss_fraction, 0.0) / LOSS_RAMP, 1.0)


def random_uncertainty(ks: float, ks_std: float, loss_fraction: float, cfg) -> float:
    """sigma_random (N/m): the calibrated noise k_n sigma_ls and the cycle-to-cycle model
    error ks e_scatter r of a loop regression (what pooling averages)."""
    noise = cfg.uncertainty_noise_factor * ks_std
    model = abs(ks) * cfg.uncertainty_loss_of_contact_scatter * loss_ramp(loss_fraction)
    return math.sqrt(noise * noise + model * model)


def transient_uncertainty(residual: float, reference: float | None, inertia: float, cfg
                          ) -> float:
    """sigma_transient (N/m) = c_t * inertia * sqrt(max(rho^2 - (m rho_ref)^2, 0)) for the
    harmonic-fit residual ratio ``residual`` (rho), the steady reference ``reference``
    (rho_ref; None: no reference yet, 0) and ``inertia`` = (md + ms) Omega^2 (N/m)."""
    if reference is None or not (math.isfinite(residual) and math.isfinite(reference)):
        return 0.0
    excess = residual * residual - (cfg.uncertainty_transient_margin * reference) ** 2
    return cfg.uncertainty_transient_error * inertia * math.sqrt(excess) if excess > 0 else 0.0


def with_transient(sigma: float, transient: float) -> float:
    """A 1-sigma (total or random part) with the transient term added in quadrature."""
    return math.sqrt(sigma * sigma + transient * transient) if transient > 0.0 else sigma


class TransientMemory:
    """The decaying transient of the intervals before (sigma_carried of the module docstring):
    the largest sigma_transient (N/m) so far, decayed to the end of the latest interval."""

    def __init__(self):   # a new segment of the stream starts with a new one
        self.sigma, self.end, self.rate = 0.0, 0, 0.0

    def carried(self, end: int, sample_rate: float, cs: float, mass: float) -> float:
        """sigma_carried (N/m) at sample index ``end``: sigma exp(-lambda Delta t), lambda =
        cs / (2 mass) (1/s) with the interval's cs (N*s/m) and md + ms (kg), the last valid
        one's where this cs is not positive."""
        if math.isfinite(cs) and cs > 0.0 and mass > 0.0:
            self.rate = cs / (2.0 * mass)
        if self.sigma <= 0.0:
            return 0.0
        return self.sigma * math.exp(-self.rate * (end - self.end) / sample_rate)

    def update(self, carried: float, transient: float, end: int) -> None:
        """Keep max(sigma_carried, this interval's sigma_transient) at its end ``end``."""
        self.sigma, self.end = max(carried, transient if math.isfinite(transient) else 0.0), end


def regression_uncertainty(loop, ctx, identified: bool) -> float:
    """ks_uncertainty (N/m) of a loop regression ``loop`` (:class:`.regression.LoopFit`)
    in the context ``ctx`` (:class:`.records.MethodContext`)."""
    cfg = ctx.cfg
    rnd = random_uncertainty(loop.ks, loop.ks_std, ctx.loss_fraction, cfg)
    bias = abs(loop.ks) * cfg.uncertainty_loss_of_contact_bias * loss_ramp(ctx.loss_fraction)
    noise_bias = cfg.uncertainty_noise_bias * cfg.uncertainty_noise_factor * loop.ks_std
    var = (rnd * rnd + bias * bias + noise_bias * noise_bias
           + (NUMERICAL_FLOOR * loop.ks) ** 2)
    if not identified or ctx.ms_carried:
        dms = cfg.soil_mass_prior_uncertainty * ctx.ms_prior
        var += (ctx.omega ** 2 * dms) ** 2
    return math.sqrt(var)


def pooled_uncertainty(interval_sigma: float, interval_random: float, pooled_random: float
                       ) -> float:
    """ks_uncertainty of a pooled estimate: the pooled random part combined with the newest
    interval's systematic part (sigma^2 - sigma_random^2: model bias, soil-mass prior)."""
    rest2 = max(interval_sigma * interval_sigma - interval_random * interval_random, 0.0)
    return math.sqrt(pooled_random * pooled_random + rest2)
