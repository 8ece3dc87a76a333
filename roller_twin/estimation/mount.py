"""Frame inertia in the contact force through a self-calibrating drum-frame mount model.

The contact force needs the frame term mf z''_f (Fc = Fe + W - md z''_d - mf z''_f). Above the
mount resonance (~4 Hz for a DD138) the frame hardly moves: its acceleration is ~1 % of the
drum's, about the noise floor of an accelerometer of the same range, yet mf ~ 1.7 md, so the
*measured* frame term carries 1.7 times the drum's accelerometer noise into Fc - the largest
noise source of ks for soft soil far above resonance (20 MN/m at 40 Hz: 4.3 % per cycle with
the measured frame, 2.4 % with the frame predicted from the drum).

The 3DOF model says the frame is driven by the mounts only: mf z''_f = Kc (z_d - z_f), with the
complex mount impedance Kc = kdf (1 + i eta) (hysteretic: frequency independent), i.e. per
harmonic of the drum acceleration a_f = a_d Kc / (Kc - mf w^2) (what the estimator's kernel
does when it predicts the frame). :class:`MountCalibrator` estimates Kc from the *measured*
frame, Kc_i = mf Omega^2 a_f1 / (a_f1 - a_d1) per interval, as an inverse-variance weighted mean
with the configured kdf, eta as prior and exponential forgetting (``memory`` intervals), so the
prediction keeps the configured constants' noise-free form but not their possible error.

Units: N/m for Kc (complex: real part kdf, imaginary part kdf * eta); accelerations and
complex amplitudes positive down (physics convention inside the estimator), m/s^2.
"""
from __future__ import annotations

import math

from ..model.machine import MachineParams

__all__ = ["MountCalibrator", "interval_impedance"]


def interval_impedance(af1: complex, af1_std: float, ad1: complex, omega: float,
                       frame_mass: float) -> tuple[complex, float]:
    """One interval's measurement of the mount impedance, Kc_i = mf Omega^2 a_f1 / (a_f1 - a_d1)
    (N/m, complex), and its per-component standard error (first order in the frame noise,
    which dominates: |a_f1| << |a_d1|)."""
    den = af1 - ad1
    if not (math.isfinite(af1_std) and abs(den) > 0.0):
        return complex(math.nan, math.nan), math.nan
    g = frame_mass * omega * omega
    return g * af1 / den, g * af1_std * abs(ad1) / abs(den) ** 2


class MountCalibrator:
    """Running estimate of the complex mount impedance Kc (N/m) from interval measurements.

    Prior: the configured constants, Kc0 = kdf (1 + i eta), with a relative 1-sigma
    uncertainty ``prior_uncertainty``; each measurement is weighted by its inverse variance;
    the data's weight decays by (1 - 1/memory) per update (the prior's does not), so slow drifts
    of the mounts (temperature, wear) are followed over ~``memory`` intervals.
    """

    def __init__(self, machine: MachineParams, prior_uncertainty: float = 0.1,
                 memory: float = 300.0):
        self.prior = complex(machine.mount_stiffness,
                             machine.mount_stiffness * machine.mount_loss_factor)
        self._w_prior = (1.0 / (prior_uncertainty * abs(self.prior)) ** 2
                         if prior_uncertainty > 0 else math.inf)
        self._keep = 1.0 - 1.0 / max(memory, 1.0)
        self.reset()

    def reset(self) -> None:
        self._w = 0.0
        self._s = 0j
        self.updates = 0

    @property
    def impedance(self) -> complex:
        """Current estimate of Kc (N/m)."""
        if self._w == 0.0 or math.isinf(self._w_prior):
            return self.prior
        return (self._w_prior * self.prior + self._s) / (self._w_prior + self._w)

    @property
    def std(self) -> float:
        """Per-component 1-sigma uncertainty of :attr:`impedance` (N/m)."""
        return 1.0 / math.sqrt(self._w_prior + self._w) if self._w_prior + self._w > 0 else math.inf

    def update(self, k_i: complex, std_i: float) -> bool:
        """Add one interval's measurement; returns False (ignored) when not finite."""
        if not (math.isfinite(std_i) and std_i > 0.0 and math.isfinite(k_i.real)
                and math.isfinite(k_i.imag)):
            return False
        w = 1.0 / (std_i * std_i)
        self._w = self._keep * self._w + w
        self._s = self._keep * self._s + w * k_i
        self.updates += 1
        return True
