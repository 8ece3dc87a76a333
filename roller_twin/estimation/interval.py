"""The interval analysis: one window of clean samples in, one typed :class:`IntervalResult` out.

The pipeline (each step a module, its equations in its docstring; model notes:
``../shared/reference/model_notes.md``):

1. :mod:`.segmentation` - the window's excitation summary; excitation off, too slow or a
   window of too few revolutions ends the analysis (LOW_AMPLITUDE), a spread frequency or
   eccentric moment flags NOT_STEADY;
1b-c. with a declared sensor chain (``sensor_chain.*``): :mod:`.compensation` - the channels
   as the true motion gives them (re-timed angle, harmonics divided by the filter's response),
   and in loss of contact behind a drum filter :mod:`.impact` - the re-contact impact taken out
   through the filter (:func:`compensated_fit`);
2. :mod:`.harmonic_fit` - harmonic fit of the drum (and frame) acceleration;
3. :mod:`.drum_motion` - drum displacement and velocity;
4. :mod:`.contact_force` - frame term (measured or mount model), contact force, re-contact
   impact, contact state (2-4 are one compiled call, :func:`.interval_fit.fit_interval`);
5-7. the stiffness methods of :mod:`.methods` (loop regression, 3DOF model fit, corrected
   harmonic);
8. :mod:`.icmv` and :mod:`.modulus` - CMV/RMV/CCV and the Lundberg modulus;
9-10. :mod:`.publish` - the publish rule (which method, validity, reasons) here, the pooling
   of consecutive intervals in the stream (:func:`.publish.publish`).

Inputs are message-boundary channels (accelerations positive up, m/s^2); everything inside is
physics convention (z positive down). The window is ``context`` samples followed by the
analysed interval: the harmonic fit uses the whole window, the contact statistics and the
methods only the interval.
"""
from __future__ import annotations

import math

from ..model.machine import MachineParams
from ..streams import STATUS
from .buffer import Window
from .compensation import ChainModel, chain_model, compensate
from .config import EstimatorConfig
from .harmonic import phase_lag
from .harmonic_fit import Spectrum
from .icmv import Icmv, icmv_values
from .impact import (ImpactMemory, filtered_contact_force, fit_impact, impact_reason, impact_sample, onset,
                     rebuilt_drum, warm_up as warm_impact)
from .interval_fit import FitSettings, IntervalFit, fit_interval
from .methods import run_methods
from .modulus import MIN_BRANCH_SAMPLES, branch_modulus
from .mount import interval_impedance
from .numerics import TWO_PI
from .publish import failed_interval, publish_rule
from .records import Diagnostics, IntervalPrior, IntervalResult, MethodContext
from .segmentation import WindowSummary, summarise_window

__all__ = ["IntervalPrior", "IntervalResult", "analyse_interval", "prior_soil_mass", "warm_up"]

_NO_CALIBRATION = (STATUS["NOT_STEADY"] | STATUS["JUMP_MODE"] | STATUS["SATURATED"]
                   | STATUS["FIT_POOR"])   # intervals whose frame response may not be periodic


def prior_soil_mass(cfg: EstimatorConfig, machine: MachineParams, soil_mass: float | None) -> float:
    """The ms (kg) an interval's regression starts from: ``soil_mass`` identified earlier
    from the data, else the configured ratio times the drum mass."""
    if soil_mass is not None and math.isfinite(soil_mass):
        return soil_mass
    return cfg.soil_mass_ratio * machine.drum_mass


def analyse_interval(window: Window, context: int, sample_rate: float, cfg: EstimatorConfig,
                     machine: MachineParams, prior: IntervalPrior) -> IntervalResult:
    """Estimate ks, cs, ICMVs and flags for samples ``[context:]`` of ``window`` (finite
    samples; the frame is used where ``frame_ok`` holds on every sample, else predicted
    through the mounts, NO_FRAME)."""
    m_int = window.drum.size - context
    if m_int < 3:
        return _ended(STATUS["BAD_SAMPLES"], f"interval of {m_int} samples is too short")
    s = summarise_window(window.theta, window.freq, window.m0e0, window.sat, window.frame_ok,
                         context)
    has_frame = s.has_frame
    status = (STATUS["SATURATED"] if s.saturated else 0) | (0 if has_frame else STATUS["NO_FRAME"])
    status, k_max, ended = _excitation(s, sample_rate, cfg, status)
    if ended is not None:
        return ended
    omega, half = TWO_PI * s.f_mean, s.turns >= 1.9
    order = min(cfg.trend_order, 1) if s.turns < 1.9 else cfg.trend_order
    settings = _settings(cfg, machine, prior.mount_impedance, omega, order)
    model, why, impact = chain_model(cfg.sensor_chain), "", None
    if model is None:
        fit = fit_interval(window, s.theta, has_frame, context, omega, s.m_mean, k_max, half,
                           settings)
    else:
        fit, k_max, why, impact = compensated_fit(window, s.theta, has_frame, context, omega,
                                                  s.m_mean, k_max, half, settings, model, cfg,
                                                  sample_rate, prior.impact)
        if fit is None:
            return _ended(status | STATUS["FIT_POOR"], why, frequency=s.f_mean,
                          eccentric_moment=s.m_mean)
    icmv = icmv_values(fit.spectrum)
    status, loss = _motion_flags(fit, icmv, half, status, cfg)
    carried = prior.soil_mass is not None and math.isfinite(prior.soil_mass)
    ctx = MethodContext(cfg, machine, omega, s.f_mean, s.m_mean, m_int, has_frame,
                        bool(status & STATUS["JUMP_MODE"]), loss,
                        prior_soil_mass(cfg, machine, prior.soil_mass), carried,
                        cfg.soil_mass_identify, prior.run_model_fit)
    results, ctx = run_methods(fit, ctx)
    fields = _response(s, fit, icmv, ctx, results)
    fields, noise = publish_rule(fields, results, status, s, fit, ctx, prior.residual_reference)
    if why:   # the chain could not be compensated here: the motion's fields stay, ks is invalid
        fields.update(valid=False, status=fields["status"] | STATUS["FIT_POOR"],
                      reason="; ".join(r for r in (fields["reason"], why) if r))
    diag = _diagnostics(fields, fit, ctx, results, noise)
    return IntervalResult(fields, diag if impact is None else diag._replace(impact=impact), fit)


def compensated_fit(window: Window, theta, has_frame: bool, context: int, omega: float,
                    m_mean: float, k_max: int, half: bool, settings: FitSettings,
                    model: ChainModel, cfg: EstimatorConfig, sample_rate: float,
                    memory: ImpactMemory | None):
    """(IntervalFit - None when nothing can be analysed -, drum harmonics used, reason: '' or
    why ks is invalid, the re-contact impulse fitted here or None) of a window through the
    declared sensor chain:
    the compensation (:mod:`.compensation`), and in loss of contact behind a drum filter the
    re-contact impact (:mod:`.impact`): the analysis then runs on the rebuilt samples, its
    spectrum (CMV/RMV/CCV) is the compensated one with the impact's impulse in it (the true
    motion's; ideal samples miss the impulse)."""
    comp = compensate(window, theta, has_frame, omega, k_max, half, model,
                      cfg.compensation_min_gain, cfg.frame_harmonics)
    if comp.reason:
        return None, k_max, comp.reason, None
    if has_frame:
        settings = settings._replace(frame_harmonics=float(min(settings.frame_harmonics,
                                                                comp.frame_orders)))
    fit = fit_interval(comp.window, comp.theta, has_frame, context, omega, m_mean, comp.k_max,
                       half, settings)
    c = fit.contact
    if not (model.drum.filtered and c.window_loss) or c.airborne or fit.fit.subharmonic:
        return _resolved_spectrum(fit, comp.k_max), comp.k_max, "", None
    first = _resolved_spectrum(fit, comp.k_max)   # without the impact: the flags, the motion
    if comp.k_max < k_max:
        why = impact_reason(model, omega, k_max, cfg.compensation_min_gain)
        return first, comp.k_max, why, None
    t = (comp.theta - comp.theta[0]) / omega
    force = filtered_contact_force(window.drum, comp.theta, window.freq, window.m0e0, fit.frame.a1,
                                   model, omega, settings.md, settings.mf, settings.weight)
    t_e = onset(force, t, context, model)
    if not math.isfinite(t_e):
        why = "sensor chain: no re-contact impact found in the filtered drum signal"
        return first, comp.k_max, why, None
    own = fit_impact(window.drum, comp.theta, omega, t_e, model)
    imp = own if memory is None else memory.assess(own)
    drum = rebuilt_drum(window.drum, comp.theta, omega, imp, model)
    guard = int(math.ceil(cfg.compensation_impact_guard * sample_rate - 1e-9))
    settings = settings._replace(impact_at=impact_sample(comp.theta, imp.phase, context),
                                 impact_dv=-imp.dv, impact_theta=imp.phase, impact_guard=guard)
    rebuilt = fit_interval(comp.window._replace(drum=drum), comp.theta, has_frame, context, omega,
                           m_mean, k_max, half, settings)
    return rebuilt._replace(spectrum=fit.spectrum), k_max, "", own   # the ICMVs: impulse included


def _resolved_spectrum(fit: IntervalFit, k_max: int) -> IntervalFit:
    """The fit with the ICMV orders above the compensated harmonics k_max NaN."""
    if k_max >= 3:
        return fit
    orders = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0)
    spec = Spectrum(*[a if o <= k_max else math.nan for o, a in zip(orders, fit.spectrum)])
    return fit._replace(spectrum=spec)


def _ended(status: int, reason: str, **values) -> IntervalResult:
    return IntervalResult({**failed_interval(status, reason), **values}, Diagnostics())


def _excitation(s: WindowSummary, sample_rate: float, cfg: EstimatorConfig, status: int):
    """(status, harmonics to fit, IntervalResult when the window cannot be analysed)."""
    if not (s.f_mean >= cfg.min_frequency) or s.m_mean <= 0.0:
        return status, 0, _ended(
            status | STATUS["LOW_AMPLITUDE"],
            f"excitation off or too slow: {s.f_mean:.3g} Hz, m0e0 {s.m_mean:.3g} kg*m "
            f"(min_frequency {cfg.min_frequency:g} Hz)",
            frequency=s.f_mean, eccentric_moment=s.m_mean)
    if ((s.f_max - s.f_min) / s.f_mean > cfg.steady_frequency_tolerance
            or s.m_max - s.m_min > cfg.steady_eccentric_moment_tolerance * s.m_mean):
        status |= STATUS["NOT_STEADY"]
    k_max = int(min(cfg.harmonics, math.floor(0.8 * (0.5 * sample_rate) / s.f_mean)))
    if k_max < 1 or s.turns < 0.9:
        return status, k_max, _ended(
            status | STATUS["LOW_AMPLITUDE"],
            f"window covers {s.turns:.2f} revolutions at {s.f_mean:.3g} Hz / "
            f"{sample_rate:g} Hz sampling: not analysable",
            frequency=s.f_mean, eccentric_moment=s.m_mean)
    return status, k_max, None


def _settings(cfg: EstimatorConfig, machine: MachineParams, mount: complex | None,
              omega: float, trend_order: int) -> FitSettings:
    """Mount Kc = kdf (1 + i eta) in force (None: the machine's constants), cdf = kdf eta / Omega."""
    if mount is None:
        kdf, eta = machine.mount_stiffness, machine.mount_loss_factor
    else:
        kdf, eta = mount.real, mount.imag / mount.real
    return FitSettings(int(trend_order), float(cfg.subharmonic_rmv), float(cfg.frame_harmonics),
                       cfg.frame_use == "measured", float(machine.drum_mass),
                       float(machine.frame_mass), float(machine.static_weight), float(kdf),
                       float(kdf * eta / omega), float(cfg.contact_threshold))


def _motion_flags(fit: IntervalFit, icmv: Icmv, half: bool, status: int, cfg: EstimatorConfig):
    """(status, contact-loss fraction): CONTACT_LOSS, JUMP_MODE (airborne: a flat "contact
    force" is a flight, the drum never touched the soil in the interval; or a strong Omega/2
    subharmonic, RMV > jump.rmv_threshold, with loss of contact in the window)."""
    c = fit.contact
    loss = c.loss_fraction
    if c.airborne:
        loss = 1.0
        status |= STATUS["JUMP_MODE"]
    if loss > 0.0:
        status |= STATUS["CONTACT_LOSS"]
    if half and icmv.rmv > cfg.jump_rmv_threshold and (loss > 0.0 or c.window_loss):
        status |= STATUS["JUMP_MODE"]
    return status, loss


def _response(s: WindowSummary, fit: IntervalFit, icmv: Icmv, ctx: MethodContext,
              results: dict) -> dict:
    """The interval's measured response and every method's ks/cs (SoilStiffness fields)."""
    w2 = ctx.omega**2
    fe1 = -1j * s.m_mean * w2  # Fe = m0e0 Omega^2 sin(theta) = Re(-i m0e0 Omega^2 e^{i theta})
    c, reg = fit.contact, results["regression"]
    ms_used = reg.soil_mass if math.isfinite(reg.soil_mass) else ctx.ms_prior
    out = dict(frequency=s.f_mean, eccentric_moment=s.m_mean,
               phase_lag=phase_lag(fe1, -fit.motion.a1 / w2), drum_amplitude=fit.motion.amplitude,
               contact_loss_fraction=ctx.loss_fraction, contact_force_max=c.fc_max,
               contact_force_min=c.fc_min, cmv=icmv.cmv, rmv=icmv.rmv, ccv=icmv.ccv,
               soil_mass=ms_used, soil_mass_identified=reg.soil_mass_identified)
    for name, res in results.items():
        out[f"ks_{name}"], out[f"cs_{name}"] = res.ks, res.cs
    if math.isfinite(reg.ks) and reg.ks > 0:
        m = ctx.machine
        bm = branch_modulus(
            c.fc, fit.motion.z, fit.motion.v, fit.motion.a, c.contact, ms_used, reg.cs,
            m.gravity, m.drum_length, m.drum_radius, ctx.cfg.modulus_poisson_ratio,
            MIN_BRANCH_SAMPLES)
        out["e_modulus"], out["ks_secant"] = bm[0], bm[5]
    return out


def _diagnostics(fields: dict, fit: IntervalFit, ctx: MethodContext, results: dict,
                 noise: tuple) -> Diagnostics:
    """Residual ratio, ks noise, its transient part and the not-periodic verdict (``noise``),
    the mount measurement (frame.use fused with a frame channel: the window fit's standard
    error counted over the interval only, since successive windows share their context
    samples), an ms identified by a method."""
    residual, ks_noise, transient, not_periodic = noise
    mk, mk_std, calibrates = complex(math.nan, math.nan), math.nan, False
    if ctx.has_frame and ctx.cfg.frame_use == "fused":
        f = fit.frame
        mk, mk_std = interval_impedance(f.measured_a1, f.measured_rms * math.sqrt(2.0 / ctx.m_int),
                                        fit.motion.a1, ctx.omega, ctx.machine.frame_mass)
        calibrates = not fields["status"] & _NO_CALIBRATION
    ident = [r.identified_soil_mass for r in results.values()
             if math.isfinite(r.identified_soil_mass)]
    return Diagnostics(residual, ks_noise, calibrates, mk, mk_std, ident[-1] if ident else None,
                       transient, not_periodic)


_WARM: list = []


def warm_up(cfg: EstimatorConfig | None = None, machine: MachineParams | None = None) -> float:
    """Load the compiled kernels (numba on-disk cache; compiles on the very first run) by
    analysing a synthetic two-revolution window, once per process; returns the seconds spent
    (0 when already done). The estimator calls it at construction, so the first analysed
    interval of a live stream does not pay the load (with a declared drum filter also the
    kernels of :mod:`.impact`, once per process)."""
    model = chain_model((cfg or EstimatorConfig()).sensor_chain)
    if model is not None and model.drum.filtered and "impact" not in _WARM:
        warm_impact(model)
        _WARM.append("impact")
    if True in _WARM:
        return 0.0
    import time

    import numpy as np

    from ..model.machine import DD138
    from .segmentation import wrap_starts
    t0 = time.perf_counter()
    fs, f = 2000.0, 30.0
    n = int(2 * fs / f)
    th = 2.0 * math.pi * f * np.arange(n) / fs
    drum = -0.002 * (2.0 * math.pi * f) ** 2 * np.sin(th - 1.0)
    win = Window(drum, 0.1 * drum, np.mod(th, 2.0 * math.pi), np.full(n, f), np.full(n, 1.0),
                 np.ones(n, dtype=bool), np.zeros(n, dtype=bool))
    cfg = cfg or EstimatorConfig()
    analyse_interval(win, n // 2, fs, cfg, machine or DD138, IntervalPrior())
    wrap_starts(th, math.nan)   # the front end's segmentation kernel
    _WARM.append(True)
    return time.perf_counter() - t0
