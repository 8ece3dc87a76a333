"""Soil laws under the drum: linear, power-law hardening/softening, Lundberg curved drum, and
the curved drum combined with power-law hardening/softening.

Deflection z (m) is positive DOWN from the soil's unloaded surface; the soil spring force
P(z) (N) is positive in compression. Every law is extended as an odd function for z < 0 (the
lumped soil mass hangs on its spring, which may be briefly stretched while it rebounds after
lift-off). A viscous dashpot cs (N·s/m) acts in parallel; the apparent soil mass is
ms = ms_ratio · md.

Laws (``law``):

- ``linear``:  P = ks · z.
- ``power`` (Andrei et al. 2004, dimensionally sound form — a documented choice):
  P = W · (z / z0)^k2 with z0 = W / ks the static deflection under the static load
  W = (md + mf + ms) g, so the static point is kept and the tangent stiffness there is k2·ks
  (k2 > 1 hardens, k2 < 1 softens).
- ``lundberg`` (Lundberg 1939, Kröber et al. 2001, paper Eq. 10): rigid cylinder of length L
  and radius R on an elastic half-space (E, ν). Eq. 10 gives the secant stiffness
  ks = P/z = π E L / (2 (1 − ν²) (1.8864 + ln(L/b))), b = sqrt(16 R (1 − ν²) P / (π E L)),
  with P the soil spring force. Written as z = a P w, w = 1.8864 + ln(L/b) = c0 − ½ ln P,
  it is inverted for P(z) by a monotone Newton iteration on w (convex, started right of the
  root, so it cannot overshoot); see :func:`lundberg_force`. ``ks`` is then only the reference
  against which a soil profile's ks(x) scales E (E_eff = E · ks(x) / ks).
- ``lundberg+power`` (the paper's Fig. 9 best model: curved drum + mild stress hardening):
  the Lundberg drum on a soil whose modulus depends on the deflection like the power law,
  E(z) = E · (z / z0)^(k2 − 1), z0 the static deflection of the curved drum alone
  (P_L(z0) = W). Because Eq. 10 has the form ks = E · f(P / E), scaling E by s scales the
  force at a given deflection by s exactly, so
  P = (z / z0)^(k2 − 1) · P_L(z),  dP/dz = (z / z0)^(k2 − 1) · (P_L'(z) + (k2 − 1) P_L(z) / z).
  The static point is kept (P(z0) = W) and the tangent there is P_L'(z0) + (k2 − 1) W / z0.
  With the linear spring in place of P_L the same rule is exactly ``power``
  (P = ks z (z/z0)^(k2−1) = W (z/z0)^k2), so ``power`` is "linear + power" and k2 means the
  same in both.

Scalar kernels (:func:`soil_force`) are numba-compiled and used inside the integrator; the
vectorised :meth:`SoilParams.force` / :meth:`SoilParams.tangent_stiffness` call them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..params import ParamError, param, record_from_params, record_params, validate_record
from ._jit import njit
from .machine import MachineParams

__all__ = ["SOIL_PARAMS", "SOIL_LAWS", "SoilParams", "soil_force", "lundberg_force",
           "lundberg_coefficients", "lundberg_stiffness", "LINEAR", "POWER", "LUNDBERG",
           "LUNDBERG_POWER", "CURVED_DRUM_LAWS", "HARDENING_LAWS"]

LINEAR, POWER, LUNDBERG, LUNDBERG_POWER = 0, 1, 2, 3
SOIL_LAWS = {"linear": LINEAR, "power": POWER, "lundberg": LUNDBERG,
             "lundberg+power": LUNDBERG_POWER}
CURVED_DRUM_LAWS = ("lundberg", "lundberg+power")   # laws that use E, nu, L, R
HARDENING_LAWS = ("power", "lundberg+power")        # laws that use k2
_LUNDBERG_CONST = 1.8864

#: the default apparent soil mass / drum mass (paper), of every model
MS_RATIO = 0.2

@dataclass(frozen=True)
class SoilParams:
    """Soil under the drum (SI units). Validated on construction (clear error naming the bound)."""

    ks: float = param(58e6, "soil stiffness (linear/power law; Lundberg: reference for profile "
                      "scaling)", "N/m", min=0.0, min_exclusive=True)
    cs: float = param(210e3, "soil viscous damping", "N*s/m", min=0.0)
    ms_ratio: float = param(MS_RATIO, "apparent soil mass as a fraction of the drum mass "
                            "(ms = ms_ratio*md)", "", min=0.0, max=5.0)
    law: str = param("linear", "soil spring law", "", choices=tuple(SOIL_LAWS))
    k2: float = param(1.0, "power-law exponent (law=power, lundberg+power): secant stiffness "
                      "scaled by (z/z0)^(k2-1)", "", min=0.0, min_exclusive=True, max=5.0)
    E: float = param(100e6, "soil Young's modulus (law=lundberg, lundberg+power)", "Pa", min=0.0,
                     min_exclusive=True)
    nu: float = param(0.25, "soil Poisson's ratio (law=lundberg, lundberg+power)", "", min=0.0,
                      max=0.5, max_exclusive=True)

    def __post_init__(self):
        validate_record(self, "SoilParams")

    @classmethod
    def from_params(cls, values: dict, prefix: str = "") -> "SoilParams":
        """Build from a flat parameter dict (keys ``prefix + name``); unknown keys rejected."""
        mine = {k[len(prefix):]: v for k, v in values.items() if k.startswith(prefix)}
        return record_from_params(cls, mine, source="soil parameters")

    @property
    def law_code(self) -> int:
        return SOIL_LAWS[self.law]

    @property
    def curved_drum(self) -> bool:
        """True for the laws built on the Lundberg curved drum (they use E, nu, L, R)."""
        return self.law in CURVED_DRUM_LAWS

    def soil_mass(self, machine: MachineParams) -> float:
        """ms = ms_ratio · md in kg."""
        return self.ms_ratio * machine.drum_mass

    def static_load(self, machine: MachineParams) -> float:
        """W = (md + mf + ms) g in N: the soil spring force at static equilibrium."""
        return (machine.drum_mass + machine.frame_mass + self.soil_mass(machine)) * machine.gravity

    def law_coefficients(self, machine: MachineParams, ks=None):
        """Kernel coefficients (ks, W, la, lc) for a (possibly local, array) stiffness ks."""
        ks = self.ks if ks is None else ks
        W = self.static_load(machine)
        if self.curved_drum:
            la, lc = lundberg_coefficients(self.E * np.asarray(ks, float) / self.ks, self.nu,
                                           machine.drum_length, machine.drum_radius)
        else:
            la, lc = np.zeros_like(np.asarray(ks, float)), np.zeros_like(np.asarray(ks, float))
        return ks, W, la, lc

    def force(self, z, machine: MachineParams, ks=None):
        """Soil spring force P(z) in N (z in m, positive down); scalar or array."""
        return self._eval(z, machine, ks)[0]

    def tangent_stiffness(self, z, machine: MachineParams, ks=None):
        """dP/dz in N/m at deflection z; scalar or array."""
        return self._eval(z, machine, ks)[1]

    def static_deflection(self, machine: MachineParams, ks=None) -> float:
        """Soil deflection z0 (m) where P(z0) = W = (md + mf + ms) g."""
        ks = self.ks if ks is None else float(ks)
        W = self.static_load(machine)
        if not self.curved_drum:
            return W / ks
        la, lc = lundberg_coefficients(self.E * ks / self.ks, self.nu, machine.drum_length,
                                       machine.drum_radius)
        return float(la * W * (lc - 0.5 * math.log(W)))

    def _eval(self, z, machine, ks):
        ks_, W, la, lc = self.law_coefficients(machine, ks)
        zz, kk, aa, cc = np.broadcast_arrays(np.asarray(z, float), np.asarray(ks_, float),
                                             np.asarray(la, float), np.asarray(lc, float))
        P = np.empty(zz.shape)
        K = np.empty(zz.shape)
        law = self.law_code
        for i in np.ndindex(zz.shape):
            P[i], K[i] = soil_force(zz[i], law, kk[i], self.k2, W, aa[i], cc[i])
        if P.ndim == 0:
            return float(P), float(K)
        return P, K


SOIL_PARAMS = record_params(SoilParams)


def lundberg_coefficients(E, nu: float, L: float, R: float):
    """(a, c0) of the inverted Eq. 10, z = a·P·(c0 − ½ ln P): a = 2(1−ν²)/(πEL) (m/N),
    c0 = 1.8864 + ln L − ½ ln(16 R (1−ν²)/(πEL)). E may be an array."""
    if not (L > 0):
        raise ParamError([f"drum_length = {L!r} m: must be > 0 for the Lundberg law"])
    if not (R > 0):
        raise ParamError([f"drum_radius = {R!r} m: must be > 0 for the Lundberg law"])
    E = np.asarray(E, float)
    if np.any(~np.isfinite(E)) or np.any(E <= 0):
        raise ParamError(["E (Lundberg modulus, possibly scaled by the soil profile) must be > 0"])
    piEL = math.pi * E * L
    a = 2.0 * (1.0 - nu * nu) / piEL
    c0 = _LUNDBERG_CONST + math.log(L) - 0.5 * np.log(16.0 * R * (1.0 - nu * nu) / piEL)
    if a.ndim == 0:
        return float(a), float(c0)
    return a, c0


@njit(error_model="numpy")
def lundberg_stiffness(E, F, L, R, nu=0.25):
    """Paper Eq. 10, explicit in the force: the secant drum-soil stiffness ks (N/m) of modulus E
    (Pa) under the force F (N, > 0) for a drum of length L and radius R (m), Poisson's ratio nu;
    NaN where undefined. Scalars, compiled (the estimator's kernels call it; its inverse in E is
    :func:`roller_twin.estimation.modulus.lundberg_modulus`)."""
    b = math.sqrt(16.0 * R * (1.0 - nu**2) * F / (math.pi * E * L))
    return math.pi * E * L / (2.0 * (1.0 - nu**2) * (_LUNDBERG_CONST + math.log(L / b)))


@njit
def lundberg_force(z, la, lc):
    """Invert z = la·P·w, w = lc − ½ ln P for P ≥ 0 (z ≥ 0). Returns (P, dP/dz).

    With A = lc − ½ ln(z/la), w solves φ(w) = w − A − ½ ln w = 0. φ is convex and increasing
    for w > ½, so Newton started right of the root converges monotonically. Deflections beyond
    the formula's range (no root with w > ½, contact width ≈ drum length — metres of
    deflection, never reached in practice) continue linearly with the tangent at w = 0.6.
    """
    if z <= 0.0:
        return 0.0, 0.0
    A = lc - 0.5 * math.log(z / la)
    wmin = 0.6
    if wmin - A - 0.5 * math.log(wmin) >= 0.0:
        # beyond the validity of Eq. 10: linear continuation from w = wmin
        P0 = math.exp(2.0 * (lc - wmin))
        z0 = la * P0 * wmin
        k = 1.0 / (la * (wmin - 0.5))
        return P0 + k * (z - z0), k
    w = 2.0 * max(A, 1.0) + 1.0
    for _ in range(60):
        phi = w - A - 0.5 * math.log(w)
        dw = phi / (1.0 - 0.5 / w)
        w -= dw
        if abs(dw) <= 1e-15 * w:
            break
    return z / (la * w), 1.0 / (la * (w - 0.5))


@njit
def soil_force(z, law, ks, k2, W, la, lc):
    """Soil spring force and tangent stiffness (P, dP/dz) at deflection z (odd in z).

    law: 0 linear (P = ks z), 1 power (P = W (ks z / W)^k2), 2 Lundberg (la, lc from
    :func:`lundberg_coefficients`), 3 Lundberg + power (P = (z/z0)^(k2−1) P_L(z) with the
    curved-drum static deflection z0 = la W (lc − ½ ln W)).
    """
    s = 1.0
    if z < 0.0:
        s = -1.0
    az = abs(z)
    if law == 0:
        return ks * z, ks
    elif law == 1:
        if az == 0.0:
            return 0.0, (ks if k2 == 1.0 else (0.0 if k2 > 1.0 else 1e30))
        u = ks * az / W
        p = W * u ** k2
        return s * p, k2 * p / az
    elif law == 2:
        p, k = lundberg_force(az, la, lc)
        return s * p, k
    else:
        p, k = lundberg_force(az, la, lc)
        if az == 0.0 or k2 == 1.0:
            return s * p, k
        z0 = la * W * (lc - 0.5 * math.log(W))
        m = (az / z0) ** (k2 - 1.0)
        return s * m * p, m * (k + (k2 - 1.0) * p / az)
