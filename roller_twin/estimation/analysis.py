"""Analysis of one interval (one or more excitation cycles, or a time window) of clean samples.

Pure function of the samples: the streaming front end (:mod:`.estimator`) cuts the stream and
calls :func:`analyse_interval`; notebooks can call it on arrays directly. Inputs are message-
boundary channels (accelerations positive up, m/s^2); everything inside is physics convention
(z positive down). The window is ``context`` samples followed by the analysed interval: the
harmonic fit (offset/drift removal, integration, ICMVs, harmonic method) uses the whole window,
the loop regression and the contact statistics only the interval.

Published ks/cs: the loop regression (method 1) - it is exact for the 3DOF contact law in
contact *and* in partial loss of contact, while the harmonic method (method 2) assumes
harmonic, permanently coupled motion. The harmonic result is published instead only when the
regression has too few contact samples but the drum never left the soil (not expected).
"""
from __future__ import annotations

import cmath
import math

import numpy as np

from ..model.machine import MachineParams
from ..streams import STATUS
from .config import EstimatorConfig
from .harmonic import phase_lag
from . import kernels as K
from .model_fit import fit_3dof
from .modulus import MIN_BRANCH_SAMPLES
from .mount import interval_impedance
from .regression import loop_regression

__all__ = ["analyse_interval", "prior_soil_mass", "warm_up"]

TWO_PI = 2.0 * math.pi
_NOT_STEADY, _JUMP_MODE, _SATURATED, _NO_FRAME = (STATUS[k] for k in (
    "NOT_STEADY", "JUMP_MODE", "SATURATED", "NO_FRAME"))
_LOW_AMPLITUDE, _FIT_POOR, _CONTACT_LOSS, _SOIL_MASS_IDENTIFIED = (STATUS[k] for k in (
    "LOW_AMPLITUDE", "FIT_POOR", "CONTACT_LOSS", "SOIL_MASS_IDENTIFIED"))
# analyse_interval unpacks the kernel's result vector positionally
assert (K.R_CMV, K.R_WINDOW_LOSS, K.R_AMPLITUDE, K.R_FC_MIN, K.R_KS, K.R_R2, K.R_REG_CODE,
        K.R_RESID_RMS, K.R_N_ORDERS, K.R_AIRBORNE, K.R_AF1M_RE, K.R_FRAME_RMS,
        K.R_SIZE) == (0, 6, 8, 14, 16, 23, 25, 26, 30, 31, 32, 34, 35)
assert (K.R_CODE, K.R_F_MEAN, K.R_M_MAX, K.R_TURNS, K.R_HALF, K.R_SAT, K.R_E_MODULUS,
        K.R_HAS_FRAME, K.R_FULL_SIZE) == (35, 36, 41, 42, 43, 44, 45, 46, 47)
_NO_SAT = np.zeros(0, dtype=bool)
_PARAMS = (None, None, None, None)   # (cfg, machine, mount, parameter vector) of the last call


def _core_params(cfg: EstimatorConfig, machine: MachineParams,
                 mount: complex | None = None) -> np.ndarray:
    """kernels.analyse_core's parameter vector (P_*) for cfg, machine and the mount impedance
    Kc = kdf (1 + i eta) (N/m; None: the machine's constants). Frozen dataclasses: kept for the
    last triple (by identity, mount by value); one tuple, replaced whole: consistent across
    threads."""
    global _PARAMS
    last = _PARAMS
    if last[0] is cfg and last[1] is machine and last[2] == mount:
        return last[3]
    md = machine.drum_mass
    P = np.empty(K.P_SIZE)
    P[K.P_MIN_FREQUENCY] = cfg.min_frequency
    P[K.P_HARMONICS] = cfg.harmonics
    P[K.P_TREND_ORDER] = cfg.trend_order
    P[K.P_SUBHARMONIC_RMV] = cfg.subharmonic_rmv
    P[K.P_FRAME_HARMONICS] = cfg.frame_harmonics
    P[K.P_MD] = md
    P[K.P_MF] = machine.frame_mass
    P[K.P_WEIGHT] = machine.static_weight
    if mount is None:
        P[K.P_KDF] = machine.mount_stiffness   # cdf = kdf * eta / Omega (machine.mount_damping)
        P[K.P_ETA] = machine.mount_loss_factor
    else:
        P[K.P_KDF] = mount.real
        P[K.P_ETA] = mount.imag / mount.real
    P[K.P_FRAME_IN_FC] = 1.0 if cfg.frame_use == "measured" else 0.0
    P[K.P_CONTACT_THRESHOLD] = cfg.contact_threshold
    P[K.P_IDENTIFY] = 1.0 if cfg.soil_mass_identify else 0.0
    P[K.P_MS_MAX_STD] = cfg.soil_mass_max_relative_error * md
    P[K.P_MS_HI] = 2.0 * md
    P[K.P_CONTACT_MIN_FRACTION] = cfg.contact_min_fraction
    P[K.P_GRAVITY] = machine.gravity
    P[K.P_DRUM_LENGTH] = machine.drum_length
    P[K.P_DRUM_RADIUS] = machine.drum_radius
    P[K.P_POISSON] = cfg.modulus_poisson_ratio
    P[K.P_MIN_BRANCH] = MIN_BRANCH_SAMPLES
    _PARAMS = (cfg, machine, mount, P)
    return P


def prior_soil_mass(cfg: EstimatorConfig, machine: MachineParams,
                    soil_mass: float | None) -> float:
    """The ms (kg) an interval's regression starts from: ``soil_mass`` identified earlier
    from the data, else the configured ratio times the drum mass."""
    if soil_mass is not None and math.isfinite(soil_mass):
        return soil_mass
    return cfg.soil_mass_ratio * machine.drum_mass


def _invalid(status: int, reason: str, **extra) -> dict:
    out = dict(valid=False, status=status, reason=reason)
    out.update(extra)
    return out


def _complex_amplitude(coef: np.ndarray, n_trend: int, step: float, n_orders: int, order: float,
                       col: int) -> complex:
    """Complex amplitude X (signal = Re(X exp(i order theta))) of a fitted harmonic order."""
    k = int(round(order / step)) - 1
    if k < 0 or k >= n_orders or abs((k + 1) * step - order) > 1e-9:
        return complex(math.nan, math.nan)
    return complex(coef[n_trend + 2 * k, col], -coef[n_trend + 2 * k + 1, col])


def analyse_interval(drum_up: np.ndarray, frame_up: np.ndarray | None, theta: np.ndarray,
                     frequency: np.ndarray, m0e0: np.ndarray, sample_rate: float, context: int,
                     cfg: EstimatorConfig, machine: MachineParams,
                     saturated: np.ndarray | None = None, run_model_fit: bool = False,
                     soil_mass: float | None = None,
                     residual_reference: float | None = None,
                     mount_impedance: complex | None = None) -> dict:
    """Estimate ks, cs, ICMVs and flags for ``[context:]`` of the window; returns a dict of
    :class:`~roller_twin.streams.StiffnessEstimate` fields (NaN where not computable).

    ``frame_up`` None: the frame acceleration is predicted from the drum through the mounts
    (NO_FRAME). Samples must be finite (the front end flags and cuts non-finite ones).
    ``run_model_fit``: also run method 3 (:mod:`.model_fit`); ``soil_mass`` (kg): an ms
    identified earlier from the data, used instead of the configured prior. The private key
    ``_identified_soil_mass`` carries an ms identified here (for the front end to keep).
    ``residual_reference``: typical harmonic-fit residual ratio of recent intervals (the
    front end's running median); a residual ``fit.transient_factor`` times larger marks a
    transient (``_residual`` returns this interval's ratio).
    ``mount_impedance``: Kc = kdf (1 + i eta) in N/m of the frame prediction (``frame.use``
    'fused'/'model' or no frame channel; None: the configured constants). With 'fused' and a
    frame channel, ``_mount_k`` / ``_mount_k_std`` carry this interval's measurement of Kc
    (:func:`.mount.interval_impedance`) for the front end's calibration.
    ``_ks_noise_std``: the regression's standard error of ks alone (no ms-prior term).
    """
    n = drum_up.size
    status = 0
    if n - context < 3:
        return _invalid(STATUS["BAD_SAMPLES"], f"interval of {n - context} samples is too short")
    # harmonic fit of the accelerations over the whole window (trend = offset/drift):
    # integration fit: harmonics of Omega only (the Omega/2 family next to a polynomial trend
    # over two revolutions is ill-conditioned and multiplies displacement noise by ~4); a
    # quadratic trend needs >= 2 revolutions to stay apart from the first harmonic.
    # ICMVs: separate fit with the Omega/2 family and only an offset (>= 2 revolutions).
    # Period-2 motion (RMV > subharmonic_rmv: jump mode or a decaying transient): integrate
    # with the Omega/2 family too, offset-only trend (the only well-conditioned choice).
    # Frame: mount-filtered (no impacts, response ~1/k^2 with the order), so only its low
    # harmonics (frame_harmonics) are kept (frame noise x mf dominates the noise of Fc); without
    # a frame channel it is predicted from the drum harmonics through the mount transfer.
    # Fc = Fe + W - md z''_d - mf z''_f; a re-contact impact (missed by the samples) is
    # detected and its impulse restored in z, z', z'' and Fc (see contact_force). All of it -
    # window summary (mean frequency and m0e0, spreads), the checks that end the analysis
    # early, kernels.interval_core and the loading-branch modulus - is one compiled call,
    # kernels.analyse_core.
    md = machine.drum_mass
    carried = soil_mass is not None and math.isfinite(soil_mass)
    ms_prior = prior_soil_mass(cfg, machine, soil_mass)
    has_frame = frame_up is not None
    drum_up = np.ascontiguousarray(drum_up, dtype=float)
    theta = np.ascontiguousarray(theta, dtype=float)
    frequency = np.ascontiguousarray(frequency, dtype=float)
    m0e0 = np.ascontiguousarray(m0e0, dtype=float)
    frame = np.ascontiguousarray(frame_up, dtype=float) if has_frame else drum_up
    r, coef, fc, zd, vd, ad_down, contact = K.analyse_core(
        drum_up, frame, has_frame, theta, frequency, m0e0,
        _NO_SAT if saturated is None else np.asarray(saturated, dtype=bool), context,
        float(sample_rate), _core_params(cfg, machine, mount_impedance), float(ms_prior),
        not run_model_fit)
    # the result vector unpacked in one go (R_* are 0 .. R_FULL_SIZE - 1 in order)
    (cmv, rmv, ccv, _sub, _sigma, _impact, window_loss, loss_fraction, amplitude, ad1_re,
     ad1_im, af1_re, af1_im, fc_max, fc_min, _fc_std, reg_ks, reg_cs, reg_ms, reg_ms_ident,
     reg_ks_std, _cs_std, _ms_std, reg_r2, reg_n, reg_code, resid_rms, drum_rms, step, n_trend,
     n_orders, airborne, af1m_re, af1m_im, frame_rms, code, f_mean, m_mean, f_min, f_max, m_min,
     m_max, turns, half, sat, e_modulus, _has_frame) = r.tolist()   # Python floats
    if sat > 0.0:
        status |= _SATURATED
    if not has_frame:
        status |= _NO_FRAME
    if code == 1.0:
        return _invalid(status | _LOW_AMPLITUDE,
                        f"excitation off or too slow: {f_mean:.3g} Hz, m0e0 {m_mean:.3g} kg*m "
                        f"(min_frequency {cfg.min_frequency:g} Hz)",
                        frequency=f_mean, eccentric_moment=m_mean)
    spread = (f_max - f_min) / f_mean
    m_spread = m_max - m_min
    if spread > cfg.steady_frequency_tolerance or m_spread > cfg.steady_eccentric_moment_tolerance * m_mean:
        status |= _NOT_STEADY
    if code == 2.0:
        return _invalid(status | _LOW_AMPLITUDE,
                        f"window covers {turns:.2f} revolutions at {f_mean:.3g} Hz / "
                        f"{sample_rate:g} Hz sampling: not analysable",
                        frequency=f_mean, eccentric_moment=m_mean)
    omega = TWO_PI * f_mean
    half = half > 0.0
    m_int = n - context

    # --- contact, drum response ----------------------------------------------------------
    w2 = omega**2
    ad1_down = complex(ad1_re, ad1_im)
    af1_down = complex(af1_re, af1_im)
    fe1 = -1j * m_mean * w2  # Fe = m0e0 Omega^2 sin(theta) = Re(-i m0e0 Omega^2 e^{i theta})
    zd1 = -ad1_down / w2
    lag = phase_lag(fe1, zd1)
    airborne = airborne > 0.0
    if airborne:
        # a flat "contact force" is a flight: the drum never touched the soil in this interval
        # (its offset is the impact impulse of another cycle), i.e. jump mode
        loss_fraction = 1.0
        status |= _JUMP_MODE
    if loss_fraction > 0.0:
        status |= _CONTACT_LOSS
    if half and rmv > cfg.jump_rmv_threshold and (loss_fraction > 0.0 or window_loss > 0.0):
        status |= _JUMP_MODE

    # --- method 1: loop regression over the contact part (computed in the kernel) -----------
    reg_ms_ident = reg_ms_ident > 0.0
    reg_reason = "" if reg_code == 0.0 else f"only {int(reg_n)} samples in contact"
    if carried and not reg_ms_ident and math.isfinite(reg_ks):
        reg_ms_ident = True   # the ms in use was identified from earlier data
    out = dict(frequency=f_mean, eccentric_moment=m_mean, phase_lag=lag,
               drum_amplitude=amplitude, contact_loss_fraction=loss_fraction,
               contact_force_max=fc_max, contact_force_min=fc_min, cmv=cmv, rmv=rmv, ccv=ccv)
    if has_frame and cfg.frame_use == "fused":
        # the window fit's standard error, counted over the interval only: successive windows
        # share their context samples, so this keeps the calibration's weights honest
        out["_mount_k"], out["_mount_k_std"] = interval_impedance(
            complex(af1m_re, af1m_im), frame_rms * math.sqrt(2.0 / m_int), ad1_down, omega,
            machine.frame_mass)
    # --- method 3: 3DOF model inverse fit (optional, expensive) --------------------------------
    if (run_model_fit and math.isfinite(reg_ks) and not airborne
            and not status & _JUMP_MODE):
        n_trend, n_orders = int(n_trend), int(n_orders)
        h = min(cfg.model_fit_harmonics, n_orders)
        drum_h = np.array([_complex_amplitude(coef, n_trend, step, n_orders, float(k), 0)
                           for k in range(1, h + 1)])
        frame1 = (_complex_amplitude(coef, n_trend, step, n_orders, 1.0, 1) if has_frame
                  else None)
        mfit = fit_3dof(drum_h, frame1, f_mean, m_mean, machine, reg_ks, reg_cs, ms_prior / md,
                        identify_ms=cfg.model_fit_identify_soil_mass
                        and loss_fraction >= max(cfg.model_fit_min_loss_fraction, 1e-9))
        out.update(ks_model_fit=mfit.ks, cs_model_fit=mfit.cs)
        if mfit.ms_identified:
            out["_identified_soil_mass"] = mfit.ms
            min_samples = max(8, int(math.ceil(cfg.contact_min_fraction * m_int)))
            reg2 = loop_regression(fc, zd, vd, ad_down, contact, mfit.ms, identify_ms=False,
                                   min_samples=min_samples)
            if math.isfinite(reg2.ks):
                reg_ks, reg_cs, reg_ms, reg_ms_ident = reg2.ks, reg2.cs, reg2.ms, True
                reg_ks_std, reg_r2, reg_reason = reg2.ks_std, reg2.r2, reg2.reason
                ms_prior = mfit.ms
                carried = True
    ms_used = reg_ms if math.isfinite(reg_ms) else ms_prior
    # --- method 2: harmonic method with soil-mass and frame corrections -----------------------
    # (harmonic.corrected_harmonic, inlined: same arithmetic)
    if not (cmath.isfinite(ad1_down) and cmath.isfinite(af1_down)) or abs(ad1_down) == 0.0:
        ks_h = cs_h = math.nan
    else:
        k_c = (fe1 - md * ad1_down - machine.frame_mass * af1_down) / zd1
        ks_h, cs_h = float(k_c.real + ms_used * w2), float(k_c.imag / omega)
    out.update(ks_regression=reg_ks, cs_regression=reg_cs, ks_harmonic=ks_h, cs_harmonic=cs_h,
               soil_mass=ms_used, soil_mass_identified=reg_ms_ident)
    if reg_ms_ident:
        status |= _SOIL_MASS_IDENTIFIED

    # Evib-like modulus: the Lundberg law fitted to the loading branch (contact, drum moving
    # down) of the spring force Fc + ms g - ms z'' - cs z' against z_d, E and the deflection
    # offset unknown (see .modulus; the tangent inverse of ks is the consistency check there)
    # (computed in the kernel unless the model fit ran, which can change reg_ks/cs and ms)
    if math.isfinite(reg_ks) and reg_ks > 0:
        out["e_modulus"] = e_modulus if not run_model_fit else K.loading_branch_modulus(
            fc, zd, vd, ad_down, contact, ms_used, reg_cs, machine.gravity, machine.drum_length,
            machine.drum_radius, cfg.modulus_poisson_ratio, MIN_BRANCH_SAMPLES)[0]

    # --- publish ---------------------------------------------------------------------------
    reasons = []
    if math.isfinite(reg_ks):
        ks, cs, method = reg_ks, reg_cs, "regression"
        ks_std = reg_ks_std
        if not reg_ms_ident or carried:
            ks_std = math.hypot(ks_std, w2 * cfg.soil_mass_prior_uncertainty * ms_prior)
        quality = float(min(max(reg_r2, 0.0), 1.0)) if math.isfinite(reg_r2) else 0.0
        if quality < cfg.fit_min_quality:
            status |= _FIT_POOR
            reasons.append(f"loop regression R^2 {quality:.3f} < {cfg.fit_min_quality:g}")
    elif loss_fraction == 0.0 and math.isfinite(ks_h):
        ks, cs, method, ks_std, quality = ks_h, cs_h, "harmonic", math.nan, math.nan
    else:
        ks = cs = ks_std = quality = math.nan
        method = ""
        reasons.append(f"no stiffness: {reg_reason or 'regression failed'} "
                       f"(contact-loss fraction {loss_fraction:.2f})")

    if (method == "regression" and loss_fraction == 0.0 and math.isfinite(ks_h)
            and abs(ks - ks_h) > cfg.fit_max_disagreement * abs(ks)):
        status |= _FIT_POOR
        reasons.append(f"regression ({ks:.4g} N/m) and harmonic ({ks_h:.4g} N/m) methods "
                       f"disagree in contact")
    periodic_residual = resid_rms / drum_rms if drum_rms > 0 else 0.0
    transient = (residual_reference is not None and periodic_residual > cfg.fit_residual_floor
                 and periodic_residual > cfg.fit_transient_factor * residual_reference)
    if periodic_residual > cfg.fit_max_residual or transient:
        status |= _FIT_POOR
        reasons.append(f"response not periodic over the window (harmonic-fit residual "
                       f"{100 * periodic_residual:.0f} % of the drum acceleration): transient, "
                       f"jump or chaotic motion")
    if status & _SATURATED:
        reasons.append("accelerometer saturated")
    if status & _NOT_STEADY:
        reasons.append(f"excitation not steady (frequency spread {100 * spread:.1f} %"
                       + (f", eccentric moment spread {100 * m_spread / m_mean:.1f} %" if m_spread > 0 else "")
                       + ")")
    if amplitude < cfg.min_amplitude:
        status |= _LOW_AMPLITUDE
        reasons.append(f"drum amplitude {amplitude:.3g} m below min_amplitude {cfg.min_amplitude:g} m")
    if airborne:
        reasons.append("contact force does not vary over the interval (std < 5 % of the "
                       "eccentric force): drum airborne, jump mode")
    elif status & _JUMP_MODE and cfg.jump_invalidate:
        reasons.append(f"jump mode (RMV {rmv:.2f} > {cfg.jump_rmv_threshold:g})")
    if status & _NO_FRAME and cfg.frame_missing == "invalid":
        reasons.append("frame acceleration channel missing")
    if math.isfinite(ks) and ks <= 0.0:
        reasons.append(f"non-physical ks {ks:.3g} N/m")
    out.update(ks=ks, cs=cs, ks_uncertainty=ks_std, quality=quality, method=method,
               _residual=periodic_residual, _ks_noise_std=reg_ks_std if method == "regression"
               else math.nan, status=status, valid=not reasons,
               reason="; ".join(reasons) if reasons else "")
    return out


_WARM: list = []


def warm_up(cfg: EstimatorConfig | None = None, machine: MachineParams | None = None) -> float:
    """Load the compiled kernels (numba on-disk cache; compiles on the very first run) by
    analysing a synthetic two-revolution window, once per process; returns the seconds spent
    (0 when already done). The estimator calls it at construction, so the first analysed
    interval of a live stream does not pay the load."""
    if _WARM:
        return 0.0
    import time

    from ..model.machine import DD138
    t0 = time.perf_counter()
    fs, f = 2000.0, 30.0
    n = int(2 * fs / f)
    th = 2.0 * math.pi * f * np.arange(n) / fs
    drum = -0.002 * (2.0 * math.pi * f) ** 2 * np.sin(th - 1.0)
    analyse_interval(drum, 0.1 * drum, np.mod(th, 2.0 * math.pi), np.full(n, f), np.full(n, 1.0),
                     fs, n // 2, cfg or EstimatorConfig(), machine or DD138)
    K.wrap_starts(th, math.nan)   # the front end's segmentation kernel
    _WARM.append(True)
    return time.perf_counter() - t0
