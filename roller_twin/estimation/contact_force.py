"""Contact force from measured accelerations (physics convention: z positive down).

Fc = Fe + (md + mf) g - md z''_d - mf z''_f, Fe = m0e0 Omega^2 sin(theta) (eccentric lowest, force
straight down, at theta = pi/2). Inputs here are the message-boundary accelerations (positive
up), so z'' = -a_up: Fc = Fe + (md + mf) g + md a_d,up + mf a_f,up. Fc > 0 is compression, N.
"""
from __future__ import annotations

import numpy as np

from ..model.machine import MachineParams
from . import kernels

__all__ = ["eccentric_force", "contact_force", "frame_transfer", "detect_impact", "impact_shape"]


def eccentric_force(m0e0, omega, theta) -> np.ndarray:
    """Vertical eccentric force, N, positive down: m0e0 [kg*m] * omega^2 [rad/s] * sin(theta)."""
    return np.asarray(m0e0) * np.asarray(omega) ** 2 * np.sin(theta)


def contact_force(fe, drum_acc_up, frame_acc_up, machine: MachineParams) -> np.ndarray:
    """Drum-soil contact force, N, compression positive, from up-positive accelerations (m/s^2)."""
    return (fe + machine.static_weight + machine.drum_mass * np.asarray(drum_acc_up)
            + machine.frame_mass * np.asarray(frame_acc_up))


def frame_transfer(omega_k, omega_exc: float, machine: MachineParams) -> np.ndarray:
    """Frame/drum motion ratio Zf/Zd at circular frequencies ``omega_k`` (rad/s).

    From mf z''_f = kdf (zd - zf) + cdf (z'_d - z'_f) with the hysteretic mount damping
    cdf = kdf eta / Omega of the excitation ``omega_exc``: H = (kdf + i w cdf) / (kdf + i w cdf - mf w^2).
    Used to predict the frame acceleration from the drum when the frame channel is missing.
    """
    w = np.asarray(omega_k, dtype=float)
    kc = machine.mount_stiffness + 1j * w * machine.mount_damping(omega_exc)
    return kc / (kc - machine.frame_mass * w**2)


def detect_impact(fc0: np.ndarray, sigma: float, weight: float, pre: int = 3, start: int = 3
                  ) -> tuple[int, float, np.ndarray] | None:
    """Find a re-contact impact after a flight phase in a sampled contact force.

    At re-contact the drum and soil masses merge: the sampled force jumps from its flight
    value (exactly 0 in truth) to a large compression, while the flight samples before are flat.
    ``fc0`` is the force computed with the drum acceleration's mean removed (N); because the
    sampled acceleration misses the impact impulse, its flight plateau sits at
    F_off = -md dv / T instead of 0 (dv the drum's velocity jump, T the period).
    Returns (index of the first sample after the impact, F_off, flight mask) or None when
    there is no clear impact (jump > max(8 sigma, 0.1 W) and > 4x the mean |step| before it,
    flight level within 4 sigma + 2 % W of the lowest force).
    Only impacts at index >= ``start`` + 1 are searched (flight samples may lie before).
    """
    i, f_off, j = kernels.detect_impact(np.ascontiguousarray(fc0, dtype=float), float(sigma),
                                        float(weight), int(pre), int(start))
    if i < 0:
        return None
    flight = np.zeros(np.size(fc0), dtype=bool)
    flight[j:i] = True
    return int(i), float(f_off), flight


def impact_shape(theta: np.ndarray, theta_impact: float, omega: float) -> tuple[np.ndarray, np.ndarray]:
    """Periodic (h, h') with h'' = delta_T(t - t_impact) - 1/T and zero mean, T = 2 pi / omega:
    h(s) = -s^2/(2T) + s/2 - T/12, s = time since the last impact (s). The displacement and
    velocity missed by integrating samples that skip an impact impulse dv are dv*h, dv*h'."""
    return kernels.impact_shape(np.ascontiguousarray(theta, dtype=float), float(theta_impact),
                                float(omega))
