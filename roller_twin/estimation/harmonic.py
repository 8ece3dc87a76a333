"""Step 6, method 2: the harmonic (phase lag / amplitude) method with soil-mass and frame
corrections, and the Anderegg & Kaufmann (2004) one-mass baseline.

Corrected form (published only when the regression has too few contact samples but the drum
never left the soil; else reported as ``ks_harmonic`` and used as a consistency check): with
complex first-harmonic amplitudes (z positive down, x(t) = Re(X e^{i theta})), the dynamic
stiffness seen by the drum is K* = Fc1 / Zd1 with

    Fc1 = Fe1 - md A_d1 - mf A_f1,   Fe1 = -i m0e0 Omega^2,   Zd1 = -A_d1 / Omega^2,

the frame inertia measured or through the mount model (:mod:`.contact_force`), and
K* = ks - ms Omega^2 + i Omega cs gives ks = Re K* + ms Omega^2 (apparent soil mass
correction), cs = Im K* / Omega. Valid in contact only.

Baseline (comparison method, biased, not published; ``bench/bench_estimator.py`` reports it
beside the others): ks = Omega^2 (md + m0e0 cos(phi) / A), cs = m0e0 Omega sin(phi) / A with
the drum amplitude A (m, ``drum_amplitude``) and the lag phi (rad, ``phase_lag``) of the
drum's lowest point behind the eccentric's lowest point.
"""
from __future__ import annotations

import cmath
import math

from .records import MethodResult

__all__ = ["anderegg_kaufmann", "corrected_harmonic", "phase_lag", "harmonic_method"]


def anderegg_kaufmann(omega: float, md: float, m0e0: float, amplitude: float,
                      phase: float) -> tuple[float, float]:
    """(ks N/m, cs N*s/m) by the one-mass harmonic formula (no soil mass, no frame)."""
    if not (amplitude > 0.0 and math.isfinite(amplitude) and math.isfinite(phase)):
        return math.nan, math.nan
    ks = omega**2 * (md + m0e0 * math.cos(phase) / amplitude)
    cs = m0e0 * omega * math.sin(phase) / amplitude
    return ks, cs


def phase_lag(fe1: complex, zd1: complex) -> float:
    """Lag (rad) of the drum's first-harmonic lowest point behind the eccentric's, in
    [-pi/2, 3 pi/2) (so the physical range 0..pi never wraps)."""
    lag = cmath.phase(fe1) - cmath.phase(zd1)
    return (lag + 0.5 * math.pi) % (2.0 * math.pi) - 0.5 * math.pi


def corrected_harmonic(fe1: complex, ad1_down: complex, af1_down: complex, omega: float,
                       md: float, mf: float, ms: float) -> tuple[float, float]:
    """(ks, cs) from first-harmonic complex amplitudes: eccentric force ``fe1`` (N), drum and
    frame accelerations ``ad1_down``, ``af1_down`` (m/s^2, positive down); ms in kg."""
    if not (cmath.isfinite(ad1_down) and cmath.isfinite(af1_down)) or abs(ad1_down) == 0.0:
        return math.nan, math.nan
    w2 = omega**2
    zd1 = -ad1_down / w2
    k = (fe1 - md * ad1_down - mf * af1_down) / zd1
    return float(k.real + ms * w2), float(k.imag / omega)


def harmonic_method(fit, ctx, results: dict) -> MethodResult:
    """Method 2 on an interval fit, with the soil mass of the regression (else the prior)."""
    reg = results.get("regression")
    ms = reg.soil_mass if reg is not None and math.isfinite(reg.soil_mass) else ctx.ms_prior
    fe1 = -1j * ctx.m_mean * ctx.omega**2
    ks, cs = corrected_harmonic(fe1, fit.motion.a1, fit.frame.a1, ctx.omega,
                                ctx.machine.drum_mass, ctx.machine.frame_mass, ms)
    return MethodResult(ks=ks, cs=cs, soil_mass=ms)
