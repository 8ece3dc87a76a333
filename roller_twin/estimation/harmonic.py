"""Method 2: the harmonic (phase lag / amplitude) method of Anderegg & Kaufmann (2004).

One-mass formula (the baseline, biased): ks = Omega^2 (md + m0e0 cos(phi) / A),
cs = m0e0 Omega sin(phi) / A, with A the drum amplitude (m) and phi the lag (rad) of the drum's
lowest point behind the eccentric's lowest point.

Corrected form used by the estimator: with complex first-harmonic amplitudes (z positive down,
x(t) = Re(X e^{i theta})), the dynamic stiffness seen by the drum K* = Fc1 / Zd1 where
Fc1 = Fe1 - md (-Omega^2 Zd1) - mf (-Omega^2 Zf1) includes the frame inertia (measured, or the
mount transfer when the frame channel is missing), and K* = ks - ms Omega^2 + i Omega cs gives
ks = Re K* + ms Omega^2 (apparent soil mass correction), cs = Im K* / Omega. Valid in contact only.
"""
from __future__ import annotations

import cmath
import math


__all__ = ["anderegg_kaufmann", "corrected_harmonic", "phase_lag"]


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
    ad1_down, af1_down = complex(ad1_down), complex(af1_down)
    if not (cmath.isfinite(ad1_down) and cmath.isfinite(af1_down)) or abs(ad1_down) == 0.0:
        return math.nan, math.nan
    zd1 = -ad1_down / omega**2
    fc1 = fe1 - md * ad1_down - mf * af1_down
    k = fc1 / zd1
    return float(k.real + ms * omega**2), float(k.imag / omega)
