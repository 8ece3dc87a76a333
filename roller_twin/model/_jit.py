"""numba ``njit`` with a pure-Python fallback.

The compiled kernels are cached on disk (``cache=True``): the first call in a fresh checkout
compiles (a few seconds), later processes load the cache. Without numba (or with
``NUMBA_DISABLE_JIT=1``) the same functions run as plain Python — correct but ~100× slower.
"""
from __future__ import annotations

try:  # pragma: no cover - exercised implicitly
    from numba import njit as _njit

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    HAVE_NUMBA = False
    _njit = None


def njit(*args, **kwargs):
    """``numba.njit(cache=True, ...)`` when numba is available, else the identity decorator."""
    if HAVE_NUMBA:
        kwargs.setdefault("cache", True)
        return _njit(*args, **kwargs)
    if args and callable(args[0]):
        return args[0]
    return lambda f: f
