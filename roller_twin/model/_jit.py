"""numba ``njit`` with a pure-Python fallback.

The compiled kernels are cached on disk (``cache=True``): the first call in a fresh checkout
compiles (a few seconds), later processes load the cache. Without numba (or with
``NUMBA_DISABLE_JIT=1``) the same functions run as plain Python — correct but ~100× slower.

numba keys a cached function on its own source file only: a kernel that calls a jitted function
from another file (the integrator calls :func:`roller_twin.model.soil.soil_force`) would keep
running the old callee after that file changes. :func:`drop_stale_cache` (called by
:mod:`.kernel` at import) deletes a module's cache index when a dependency is newer than it,
so numba recompiles instead of silently using stale physics.
"""
from __future__ import annotations

import os
from pathlib import Path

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


def drop_stale_cache(module_file: str, dependencies) -> int:
    """Delete ``__pycache__/<module>.*.nbi`` cache indexes older than any dependency source
    file; return how many were deleted (errors, e.g. a concurrent delete, are ignored)."""
    module = Path(module_file)
    try:
        newest = max(os.stat(d).st_mtime for d in dependencies)
    except OSError:
        return 0
    dropped = 0
    for idx in (module.parent / "__pycache__").glob(module.stem + ".*.nbi"):
        try:
            if idx.stat().st_mtime < newest:
                idx.unlink()
                dropped += 1
        except OSError:
            pass
    return dropped
