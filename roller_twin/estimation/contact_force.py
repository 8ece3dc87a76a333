"""Contact force from measured accelerations (physics convention: z positive down).

Fc = Fe + (md + mf) g - md z''_d - mf z''_f, Fe = m0e0 Omega^2 sin(theta) (eccentric lowest, force
straight down, at theta = pi/2). Inputs here are the message-boundary accelerations (positive
up), so z'' = -a_up: Fc = Fe + (md + mf) g + md a_d,up + mf a_f,up. Fc > 0 is compression, N.
"""
from __future__ import annotations

import numpy as np

from ..model.machine import MachineParams

__all__ = ["eccentric_force", "contact_force", "frame_transfer"]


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
