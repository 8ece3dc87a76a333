"""Step 7 (optional), method 3: inverse fit of the 3DOF roller model (paper Eqs. 1-9) to one analysis window.

The measured drum acceleration harmonics (orders 1..n_harmonics of Omega, phase-referenced to
the eccentric angle) and the frame's first harmonic are matched by the periodic steady state of
the project's physics core (:func:`roller_twin.model.steady_state.periodic_orbit`, exact contact
switching) sampled like the sensors (instantaneous accelerations, no impact impulse).
Unknowns: ln ks, ln cs and - when the window shows loss of contact, where the soil's free flight
and the impact make it observable - the apparent soil mass ratio ms/md. Bounded trust-region
least squares (scipy), started from the loop regression. Costs ~10-40 periodic-orbit solves
(~50-200 ms): the estimator runs it every ``model_fit.every`` intervals only. Linear soil law.
Units SI; harmonics of accelerations positive up (message convention) on both sides.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.machine import MachineParams
from .harmonic_fit import complex_amplitude
from .records import MethodResult

__all__ = ["ModelFit", "fit_3dof", "model_harmonics", "model_fit_method"]


@dataclass
class ModelFit:
    """Result of :func:`fit_3dof` (NaN where not computed)."""

    ks: float = math.nan
    cs: float = math.nan
    ms: float = math.nan
    ms_identified: bool = False
    ms_std: float = math.nan
    rms_misfit: float = math.nan     # residual RMS relative to the first drum harmonic
    evaluations: int = 0
    reason: str = ""


def model_harmonics(machine: MachineParams, ks: float, cs: float, ms_ratio: float, frequency: float,
                    m0e0: float, n_harmonics: int, points: int = 256):
    """Complex harmonics (orders 1..n, positive up) of the drum acceleration and the first
    harmonic of the frame acceleration on the model's periodic orbit; x = Re(X e^{i k theta})."""
    from ..model.integrate import simulate
    from ..model.soil import SoilParams
    from ..model.steady_state import periodic_orbit

    soil = SoilParams(ks=ks, cs=cs, ms_ratio=ms_ratio)
    orbit = periodic_orbit(machine, soil, frequency=frequency, eccentric_moment=m0e0, ks=ks, cs=cs)
    periods = max(int(orbit.periods), 1)
    t = np.arange(points * periods) / (points * frequency)
    tr = simulate(machine, soil, t_end=periods / frequency, frequency=frequency,
                  eccentric_moment=m0e0, initial=orbit.y_start, theta0=orbit.theta_start, t_eval=t)
    th = orbit.theta_start + 2.0 * math.pi * frequency * t
    E = np.exp(-1j * np.outer(np.arange(1, n_harmonics + 1), th))
    scale = 2.0 / t.size
    return scale * (E @ -tr.ad), scale * (E[0] @ -tr.af)


def fit_3dof(drum_harmonics: np.ndarray, frame_first: complex | None, frequency: float,
             m0e0: float, machine: MachineParams, ks0: float, cs0: float, ms_ratio0: float,
             identify_ms: bool, frame_weight: float = 3.0, max_evaluations: int = 60) -> ModelFit:
    """Fit (ks, cs[, ms]) so the model's harmonics match the measured ones.

    ``drum_harmonics``: measured complex amplitudes of orders 1..n (m/s^2, up), ``frame_first``
    the frame's first harmonic (None: not measured). Never raises on bad data: returns a
    ModelFit with a reason.
    """
    from scipy.optimize import least_squares

    n = int(drum_harmonics.size)
    if n < 1 or not np.all(np.isfinite(drum_harmonics)) or not (abs(drum_harmonics[0]) > 0):
        return ModelFit(reason="no usable drum harmonics")
    if not (ks0 > 0 and cs0 > 0 and math.isfinite(ks0) and math.isfinite(cs0)):
        return ModelFit(reason="no starting point (regression failed)")
    scale = abs(drum_harmonics[0])
    use_frame = frame_first is not None and np.isfinite(frame_first)
    count = [0]

    def residual(x):
        count[0] += 1
        ks, cs = math.exp(x[0]), math.exp(x[1])
        msr = float(x[2]) if identify_ms else ms_ratio0
        try:
            d, f = model_harmonics(machine, ks, cs, msr, frequency, m0e0, n)
        except (ValueError, ArithmeticError, np.linalg.LinAlgError):
            d, f = np.full(n, 10.0 * scale), 10.0 * scale
        r = list((d - drum_harmonics) / scale)
        if use_frame:
            r.append(frame_weight * (f - frame_first) / scale)
        r = np.asarray(r)
        return np.concatenate([r.real, r.imag])

    x0 = [math.log(ks0), math.log(cs0)]
    lb, ub, xs = [math.log(1e5), math.log(1e2)], [math.log(1e10), math.log(1e8)], [0.05, 0.1]
    if identify_ms:
        x0.append(min(max(ms_ratio0, 0.01), 1.4))
        lb.append(0.0)
        ub.append(1.5)
        xs.append(0.05)
    try:
        sol = least_squares(residual, x0, bounds=(lb, ub), x_scale=xs, diff_step=1e-3,
                            xtol=1e-6, max_nfev=max_evaluations)
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        return ModelFit(reason=f"model fit failed: {exc}", evaluations=count[0])
    m = sol.fun.size
    misfit = math.sqrt(2.0 * float(sol.cost) / m)
    out = ModelFit(ks=math.exp(sol.x[0]), cs=math.exp(sol.x[1]), rms_misfit=misfit,
                   evaluations=count[0], ms=(float(sol.x[2]) if identify_ms else ms_ratio0)
                   * machine.drum_mass)
    if identify_ms:
        out.ms_std = _ms_std(sol, machine.drum_mass)
        # at a bound or unresolved: not identified
        at_bound = sol.x[2] <= 1e-6 or sol.x[2] >= 1.5 - 1e-6
        out.ms_identified = bool(sol.success and not at_bound)
    if not sol.success:
        out.reason = f"model fit did not converge ({sol.message})"
    return out


def _ms_std(sol, drum_mass: float) -> float:
    """1-sigma of the identified ms (kg) from the least-squares Jacobian (Gauss-Newton
    covariance scaled by the residual variance)."""
    try:
        J = sol.jac
        dof = max(sol.fun.size - J.shape[1], 1)
        cov = np.linalg.inv(J.T @ J) * (2.0 * float(sol.cost) / dof)
        return math.sqrt(max(cov[2, 2], 0.0)) * drum_mass
    except np.linalg.LinAlgError:
        return math.inf


def model_fit_method(fit, ctx, results: dict) -> MethodResult | None:
    """Method 3 on an interval fit: runs where asked (``model_fit.every``), the regression
    gave a start and the drum is not bouncing; identifies ms/md in loss of contact
    (``model_fit.identify_soil_mass``, from ``model_fit.min_loss_fraction``)."""
    reg = results.get("regression")
    if not (ctx.run_model_fit and reg is not None and math.isfinite(reg.ks)
            and not fit.contact.airborne and not ctx.jump):
        return None
    cfg, md = ctx.cfg, ctx.machine.drum_mass
    hf = fit.fit
    drum_h = np.array([complex_amplitude(hf, float(k), 0)
                       for k in range(1, min(cfg.model_fit_harmonics, hf.n_orders) + 1)])
    frame1 = complex_amplitude(hf, 1.0, 1) if ctx.has_frame else None
    identify = (cfg.model_fit_identify_soil_mass
                and ctx.loss_fraction >= max(cfg.model_fit_min_loss_fraction, 1e-9))
    mfit = fit_3dof(drum_h, frame1, ctx.f_mean, ctx.m_mean, ctx.machine, reg.ks, reg.cs,
                    ctx.ms_prior / md, identify_ms=identify)
    return MethodResult(ks=mfit.ks, cs=mfit.cs, soil_mass=mfit.ms,
                        soil_mass_identified=mfit.ms_identified, reason=mfit.reason,
                        identified_soil_mass=mfit.ms if mfit.ms_identified else math.nan)
