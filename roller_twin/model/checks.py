"""Compiled input checks shared by the model's per-block paths (one pass, no temporaries)."""
from __future__ import annotations

import math

from ._jit import njit

__all__ = ["all_finite"]


@njit
def all_finite(values):
    """True when no value of the 1-D float array is NaN or ±inf (``np.isfinite(values).all()``)."""
    for k in range(values.shape[0]):
        if not math.isfinite(values[k]):
            return False
    return True
