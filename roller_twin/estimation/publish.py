"""Steps 9-10: the publish rule of one interval, and pooling into the published ks/cs.

Publish rule (:func:`publish_rule`): the loop regression (method 1) is published - it is exact
for the 3DOF contact law in contact *and* in partial loss of contact, while the harmonic
method (method 2) assumes harmonic, permanently coupled motion; the harmonic result is
published instead only when the regression has too few contact samples but the drum never
left the soil. The interval is invalid (``reason`` says why, joined by "; ") when the
regression R^2 is below ``fit.min_quality`` or regression and harmonic disagree in full
contact by more than ``fit.max_disagreement`` (FIT_POOR), the response is not periodic over
the window (harmonic-fit residual above ``fit.max_residual``, or ``fit.transient_factor``
times the recent median: FIT_POOR), a sample is saturated, the excitation is not steady, the
drum amplitude is below ``min_amplitude`` (LOW_AMPLITUDE), the drum bounces (jump mode, with
``jump.invalidate``), the frame channel is missing with ``frame.missing: invalid``, or ks <= 0.

Pooling (:func:`publish`): ks/cs of a valid loop-regression interval are pooled with the
latest consistent valid intervals (:mod:`.pooling`); any other interval empties the pool and
is published as analysed.
"""
from __future__ import annotations

import math

from ..streams import STATUS
from .pooling import StiffnessPooler
from .uncertainty import (pooled_uncertainty, random_uncertainty, transient_uncertainty,
                          with_transient)

__all__ = ["failed_interval", "publish_rule", "publish", "regression_published"]


def failed_interval(status: int, reason: str) -> dict:
    """Fields of an invalid record without a stiffness (gap, bad samples, failed analysis)."""
    return dict(valid=False, status=status, reason=reason)


def _published_method(results: dict, loss: float, cfg) -> tuple:
    """(method name, its result or None, status bits, reasons) of the published ks."""
    reg, harm = results["regression"], results["harmonic"]
    if math.isfinite(reg.ks):
        if reg.quality < cfg.fit_min_quality:
            return "regression", reg, STATUS["FIT_POOR"], [
                f"loop regression R^2 {reg.quality:.3f} < {cfg.fit_min_quality:g}"]
        return "regression", reg, 0, []
    if loss == 0.0 and math.isfinite(harm.ks):
        return "harmonic", harm, 0, []
    return "", None, 0, [f"no stiffness: {reg.reason or 'regression failed'} "
                         f"(contact-loss fraction {loss:.2f})"]


def _residual_ratio(fit) -> float:
    """Harmonic-fit residual RMS / drum acceleration RMS of the window (rho)."""
    drum_std = fit.drum_std
    return fit.fit.rms[0] / drum_std if drum_std > 0 else 0.0


def _not_periodic(ratio: float, cfg, reference: float | None, transient_rel: float) -> bool:
    """Whether the residual ratio marks a non-periodic response: above ``fit.max_residual``,
    or ``fit.transient_factor`` times the recent median while the transient's 1-sigma error
    of ks (``transient_rel``, relative) exceeds ``fit.max_transient_error``."""
    transient = (reference is not None and ratio > cfg.fit_residual_floor
                 and ratio > cfg.fit_transient_factor * reference
                 and not transient_rel <= cfg.fit_max_transient_error)
    return ratio > cfg.fit_max_residual or transient


def _transient(ratio: float, reference: float | None, ctx, fields: dict) -> float:
    """sigma_transient (N/m) of this interval's ks (:func:`.uncertainty.transient_uncertainty`)."""
    inertia = (ctx.machine.drum_mass + fields["soil_mass"]) * ctx.omega ** 2
    return transient_uncertainty(ratio, reference, inertia, ctx.cfg)


def _flag_reasons(status: int, s, fit, fields: dict, cfg) -> tuple[int, list]:
    """Reasons from the status bits and the response (saturation, unsteady excitation, low
    amplitude, jump mode, missing frame)."""
    reasons = []
    if status & STATUS["SATURATED"]:
        reasons.append("accelerometer saturated")
    if status & STATUS["NOT_STEADY"]:
        m_spread = s.m_max - s.m_min
        reasons.append(f"excitation not steady (frequency spread "
                       f"{100 * (s.f_max - s.f_min) / s.f_mean:.1f} %"
                       + (f", eccentric moment spread {100 * m_spread / s.m_mean:.1f} %"
                          if m_spread > 0 else "") + ")")
    amplitude = fields["drum_amplitude"]
    if amplitude < cfg.min_amplitude:
        status |= STATUS["LOW_AMPLITUDE"]
        reasons.append(f"drum amplitude {amplitude:.3g} m below min_amplitude "
                       f"{cfg.min_amplitude:g} m")
    if fit.contact.airborne:
        reasons.append("contact force does not vary over the interval (std < 5 % of the "
                       "eccentric force): drum airborne, jump mode")
    elif status & STATUS["JUMP_MODE"] and cfg.jump_invalidate:
        reasons.append(f"jump mode (RMV {fields['rmv']:.2f} > {cfg.jump_rmv_threshold:g})")
    if status & STATUS["NO_FRAME"] and cfg.frame_missing == "invalid":
        reasons.append("frame acceleration channel missing")
    return status, reasons


def _sigmas(method: str, res, ks: float, transient: float, ctx) -> tuple[float, float]:
    """(ks_uncertainty, its random part) of the published method: the method's own, with
    the transient term of :mod:`.uncertainty` added for the loop regression."""
    if method != "regression":
        return (res.ks_uncertainty if res is not None else math.nan), math.nan
    rnd = random_uncertainty(ks, res.ks_std, ctx.loss_fraction, ctx.cfg)
    return with_transient(res.ks_uncertainty, transient), with_transient(rnd, transient)


def publish_rule(fields: dict, results: dict, status: int, s, fit, ctx,
                 residual_reference: float | None) -> tuple[dict, tuple]:
    """The interval's SoilStiffness fields (before pooling) and (residual ratio, random 1-sigma
    of ks: the pooling weight, :func:`.uncertainty.random_uncertainty`, its transient part
    sigma_transient, whether the response is not periodic over the window)."""
    cfg, loss = ctx.cfg, ctx.loss_fraction
    if fields["soil_mass_identified"]:
        status |= STATUS["SOIL_MASS_IDENTIFIED"]
    method, res, bits, reasons = _published_method(results, loss, cfg)
    status |= bits
    ks = res.ks if res is not None else math.nan
    ks_h = results["harmonic"].ks
    if (method == "regression" and loss == 0.0 and math.isfinite(ks_h)
            and abs(ks - ks_h) > cfg.fit_max_disagreement * abs(ks)):
        status |= STATUS["FIT_POOR"]
        reasons.append(f"regression ({ks:.4g} N/m) and harmonic ({ks_h:.4g} N/m) methods "
                       f"disagree in contact")
    ratio = _residual_ratio(fit)
    reg = method == "regression"
    tr = _transient(ratio, residual_reference, ctx, fields) if reg else 0.0
    not_periodic = _not_periodic(ratio, cfg, residual_reference,
                                 tr / abs(ks) if reg and ks else math.inf)
    if not_periodic:
        status |= STATUS["FIT_POOR"]
        reasons.append(f"response not periodic over the window (harmonic-fit residual "
                       f"{100 * ratio:.0f} % of the drum acceleration): transient, "
                       f"jump or chaotic motion")
    status, more = _flag_reasons(status, s, fit, fields, cfg)
    reasons += more
    if math.isfinite(ks) and ks <= 0.0:
        reasons.append(f"non-physical ks {ks:.3g} N/m")
    sigma, rnd = _sigmas(method, res, ks, tr, ctx)
    fields.update(ks=ks, cs=res.cs if res is not None else math.nan, ks_uncertainty=sigma,
                  quality=res.quality if res is not None else math.nan, method=method,
                  status=status, valid=not reasons, reason="; ".join(reasons))
    return fields, (ratio, rnd, tr, not_periodic)


def regression_published(fields: dict) -> bool:
    """Whether an interval's fields are valid with the loop regression's ks (what pools)."""
    return bool(fields["valid"]) and fields.get("method") == "regression"


def publish(res, pool: StiffnessPooler, carried: float = 0.0) -> dict:
    """The SoilStiffness fields of an analysed interval ``res`` (:class:`.records.IntervalResult`)
    after pooling (``pool`` keeps the recent valid intervals); ``carried``: sigma_carried
    (N/m) of the transients before (:class:`.uncertainty.TransientMemory`): the loop
    regression's transient term becomes max(sigma_transient, sigma_carried)."""
    out = dict(res.fields)
    if not regression_published(out):
        pool.clear()
        out["pooled_cycles"] = 1 if math.isfinite(out.get("ks", math.nan)) else 0
        return out
    d = res.diagnostics
    extra = math.sqrt(max(carried * carried - d.ks_transient_std ** 2, 0.0))
    rnd = with_transient(d.ks_noise_std, extra)   # random part of ks_uncertainty
    out["ks_uncertainty"] = with_transient(out["ks_uncertainty"], extra)
    ks, cs, sd, n = pool.add(out["ks"], out["cs"], rnd, out["soil_mass"], out["ks_uncertainty"])
    if n == 1:   # this interval alone, as analysed
        out["pooled_cycles"] = 1
        return out
    out.update(ks=ks, cs=cs, ks_uncertainty=pooled_uncertainty(out["ks_uncertainty"], rnd, sd),
               pooled_cycles=n)
    return out
