"""The message channels of one simulated block, in one compiled pass.

The integrator works in the physics convention (z positive DOWN, :mod:`.kernel`); the messages
are REP 103 (positive UP). From the states y (n, 6) = [zd, vd, zf, vf, zs, vs] (m, m/s), the
accelerations acc (n, 3) = [z̈d, z̈f, z̈s] (m/s²), the contact force Fc (N) and the eccentric
angle θ (rad, not wrapped) at the sample instants, row by row of one (N_ROWS, n) array::

    DRUM_UP   = −z̈d        FRAME_UP = −z̈f          (m/s², up; what the accelerometers sense)
    ANGLE     = θ mod 2π in [0, 2π)                  (as ``np.mod`` then 2π → 0)
    DRUM_Z    = −zd        SOIL_Z   = −zs           FRAME_Z = −zf     (m, up)
    DRUM_V    = −vd                                                    (m/s, up)
    FC_VIB    = FC_TRUTH = Fc                        (N; one copy per message)
    SOIL_MASS = ms         SPEED = v                 (kg, m/s: constant over the block)

The arrays of the block's records are views of these rows (each row its own memory).
"""
from __future__ import annotations

import math

import numpy as np

from ._jit import njit

__all__ = ["N_ROWS", "DRUM_UP", "FRAME_UP", "ANGLE", "DRUM_Z", "SOIL_Z", "FRAME_Z", "DRUM_V", "FC_VIB",
           "FC_TRUTH", "SOIL_MASS", "SPEED", "block_rows", "fill_rows"]

DRUM_UP, FRAME_UP, ANGLE, DRUM_Z, SOIL_Z, FRAME_Z, DRUM_V, FC_VIB, FC_TRUTH, SOIL_MASS, SPEED = range(11)
N_ROWS = 11
TWO_PI = 2.0 * math.pi


@njit
def fill_rows(y, acc, fc, theta, soil_mass, speed, out):
    """Fill ``out`` (N_ROWS, n) from the module docstring's equations."""
    for k in range(theta.shape[0]):
        out[DRUM_UP, k] = -acc[k, 0]
        out[FRAME_UP, k] = -acc[k, 1]
        a = theta[k] % TWO_PI
        out[ANGLE, k] = 0.0 if a >= TWO_PI else a
        out[DRUM_Z, k] = -y[k, 0]
        out[SOIL_Z, k] = -y[k, 4]
        out[FRAME_Z, k] = -y[k, 2]
        out[DRUM_V, k] = -y[k, 1]
        out[FC_VIB, k] = fc[k]
        out[FC_TRUTH, k] = fc[k]
        out[SOIL_MASS, k] = soil_mass
        out[SPEED, k] = speed


def block_rows(y: np.ndarray, acc: np.ndarray, fc: np.ndarray, theta: np.ndarray, soil_mass: float,
               speed: float) -> np.ndarray:
    """The (N_ROWS, n) channels of a block (see the module docstring)."""
    out = np.empty((N_ROWS, theta.shape[0]))
    fill_rows(y, acc, fc, theta, float(soil_mass), float(speed), out)
    return out
