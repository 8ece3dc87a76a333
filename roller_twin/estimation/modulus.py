"""Evib-like soil modulus: the Lundberg (1939) cylinder law fitted to the loading branch.

Lundberg / Kroeber et al. 2001 / van Susante & Mooney 2008 Eq. 10 (SI: E in Pa, L and R in m,
F in N, z in m positive down):
ks = F / z = pi E L / (2 (1 - nu^2) (1.8864 + ln(L / b))), b = sqrt(16 R (1 - nu^2) F / (pi E L)),
i.e. z(F) = 2 F (1 - nu^2) (1.8864 + ln(L / b(F))) / (pi E L). With x = F / E this is
z = kappa x (beta0 - ln(x) / 2) (:func:`~.kernels.lundberg_constants`): at a given deflection
the force scales with E.

Published ``e_modulus`` (:func:`loading_branch_modulus`, compiled, per analysed interval):

- Loading branch: the samples of the interval in contact (the estimator's contact mask,
  Fc > contact.threshold * W) while the drum moves down (z'_d > 0). With loss of contact the
  drum re-contacts moving down, so the branch starts at the impact (the estimator restores
  the impulse the samples miss in Fc, z, z', z'') and runs to the lowest drum position; the
  flight samples are not in it. Several cycles in one interval pool their branches.
- Force: the soil spring force P = Fc + ms g - ms z''_d - cs z'_d (Eq. 3 solved for the
  spring), with the soil mass in use (prior or identified) and the loop regression's cs of
  the same interval. Fitting Fc itself would fit damping and soil inertia as stiffness: on
  Lundberg soil (E 100 MPa, cs 210 kN s/m, 27-30 Hz) its E is 22 % (contact) to 40 % (loss
  of contact) low. The paper's law is for the spring force (model_notes).
- Offset: z_d comes from integrating accelerations and has no absolute zero; the soil
  deflection is z_d + offset, with the offset a second unknown fitted with E. E and offset
  minimise sum (P_i - P_L(z_i + offset; E))^2 (residuals in force: the noise is in P, which
  carries the raw accelerometer samples, while z_d is the smooth harmonic fit). The fitted
  offset is the soil deflection under the drum at the drum's mean position.
- Linear (or any non-Lundberg) soil: the E of the Lundberg law that best matches that
  branch in force, about the E whose tangent stiffness at the branch's mean spring force
  equals the spring's stiffness (a linear 58 MN/m spring in contact at 30 Hz: ~88 MPa).
- NaN when not computable: fewer than :data:`MIN_BRANCH_SAMPLES` branch samples, no positive
  force-deflection slope, no convergence, E outside the range of Eq. 10.

Consistency check kept from the former published value: :func:`lundberg_modulus_from_tangent`
(the E whose Lundberg tangent stiffness at the static load equals the loop regression ks)
agrees with the loading-branch fit within ~1.5 % per cycle in steady contact; in loss of contact the
branch spans larger forces than the static load and the tangent inverse is biased high (+5 %
at E 200 MPa, 35 Hz, m0e0 2.32 kg m; the branch fit +1 %).

The Lundberg functions are the compiled ones of :mod:`.kernels` (NaN, never an exception, on
invalid input). :func:`loading_branch_stiffness` is the linear slope of Fc over z_d on the
loading branch.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.machine import MachineParams
from . import kernels

__all__ = ["lundberg_stiffness", "lundberg_modulus", "lundberg_tangent_stiffness",
           "lundberg_modulus_from_tangent", "loading_branch_stiffness", "BranchFit",
           "fit_lundberg_branch", "loading_branch_modulus", "MIN_BRANCH_SAMPLES"]

MIN_BRANCH_SAMPLES = 6   # loading-branch samples needed for the two-parameter fit

# compiled (numba) implementations, callable from Python with floats; NaN on invalid input
lundberg_stiffness = kernels.lundberg_stiffness
lundberg_modulus = kernels.lundberg_modulus
lundberg_tangent_stiffness = kernels.lundberg_tangent_stiffness
lundberg_modulus_from_tangent = kernels.lundberg_modulus_from_tangent

_REASONS = {1: "fewer than {min} loading-branch samples ({n})",
            2: "loading branch without a positive force-deflection slope",
            3: "Lundberg fit did not converge or E outside the range of Eq. 10"}


@dataclass(frozen=True)
class BranchFit:
    """Lundberg fit of a loading branch: ``e_modulus`` (Pa), ``offset`` (m, soil deflection at
    z = 0, positive down), ``residual_rms`` (N), ``n`` samples used; NaN and a ``reason``
    when not computable."""

    e_modulus: float = math.nan
    offset: float = math.nan
    residual_rms: float = math.nan
    n: int = 0
    reason: str = ""

    @property
    def valid(self) -> bool:
        return not self.reason


def _as_1d(name: str, a, size: int | None = None) -> np.ndarray:
    arr = np.ascontiguousarray(a, dtype=float)
    if arr.ndim != 1:
        raise ValueError(f"{name}: expected a 1-D array, got shape {arr.shape}")
    if size is not None and arr.size != size:
        raise ValueError(f"{name}: {arr.size} samples, expected {size}")
    return arr


def _result(E, off, rms, n, code, min_samples=MIN_BRANCH_SAMPLES) -> BranchFit:
    if code:
        return BranchFit(n=int(n), reason=_REASONS[int(code)].format(min=min_samples, n=int(n)))
    return BranchFit(float(E), float(off), float(rms), int(n))


def fit_lundberg_branch(force, deflection, drum_length: float, drum_radius: float,
                        poisson_ratio: float = 0.25) -> BranchFit:
    """Fit E and the deflection offset of the Lundberg law F = P_L(z + offset; E) to samples
    (force N, compression > 0; deflection m, positive down, arbitrary zero) by least squares
    in force. Any force may be given (e.g. raw Fc for a BOMAG-style value); the estimator
    passes the spring force (:func:`loading_branch_modulus`). Non-finite samples: invalid."""
    F = _as_1d("force", force)
    Z = _as_1d("deflection", deflection, F.size)
    if not (np.isfinite(F).all() and np.isfinite(Z).all()):
        return BranchFit(n=F.size, reason="non-finite force or deflection samples")
    if not (drum_length > 0 and drum_radius > 0 and 0 <= poisson_ratio < 0.5):
        raise ValueError(f"drum_length {drum_length!r} m and drum_radius {drum_radius!r} m must "
                         f"be > 0, poisson_ratio {poisson_ratio!r} in [0, 0.5)")
    E, off, rms, code = kernels.lundberg_branch_fit(F, Z, float(drum_length), float(drum_radius),
                                                    float(poisson_ratio))
    return _result(E, off, rms, F.size, code)


def loading_branch_modulus(fc, z, v, acc, contact, soil_mass: float, soil_damping: float,
                           machine: MachineParams, poisson_ratio: float = 0.25,
                           min_samples: int = MIN_BRANCH_SAMPLES) -> BranchFit:
    """Evib-like modulus of one interval (see the module docstring): Lundberg fit to the
    loading branch (``contact`` and v > 0) of the spring force P = Fc + ms g - ms a - cs v.
    Physics convention: fc (N, compression > 0), z (m), v (m/s), acc (m/s^2) positive down;
    ``soil_mass`` ms (kg), ``soil_damping`` cs (N s/m); L, R, g from ``machine``."""
    F = _as_1d("fc", fc)
    arrays = [_as_1d(nm, a, F.size) for nm, a in (("z", z), ("v", v), ("acc", acc))]
    mask = np.ascontiguousarray(contact, dtype=bool)
    if mask.shape != F.shape:
        raise ValueError(f"contact: shape {mask.shape}, expected {F.shape}")
    if not all(np.isfinite(a).all() for a in [F] + arrays):
        return BranchFit(reason="non-finite samples")
    if not (math.isfinite(soil_mass) and math.isfinite(soil_damping)):
        return BranchFit(reason=f"soil mass {soil_mass!r} kg or damping {soil_damping!r} N*s/m "
                                f"not finite")
    E, off, rms, n, code = kernels.loading_branch_modulus(
        F, arrays[0], arrays[1], arrays[2], mask, float(soil_mass), float(soil_damping),
        machine.gravity, machine.drum_length, machine.drum_radius, float(poisson_ratio),
        int(min_samples))
    return _result(E, off, rms, n, code, min_samples)


def loading_branch_stiffness(fc: np.ndarray, z: np.ndarray, v: np.ndarray, contact: np.ndarray,
                             min_samples: int = 5) -> float:
    """Slope (N/m) of Fc versus z_d (positive down) over the loading branch: in contact while
    the drum moves down (v > 0). NaN with fewer than ``min_samples`` samples."""
    sel = contact & (v > 0.0)
    if np.count_nonzero(sel) < min_samples:
        return math.nan
    zz, ff = z[sel], fc[sel]
    zc = zz - zz.mean()
    den = float(zc @ zc)
    if den <= 0.0:
        return math.nan
    return float(zc @ (ff - ff.mean())) / den
