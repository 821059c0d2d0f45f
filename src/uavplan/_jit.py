"""Optional numba compilation with a pure-Python fallback.

``jit`` compiles a function with ``numba.njit(cache=True)`` when numba is importable and
``UAVPLAN_PURE_PYTHON`` is not set; otherwise it returns the function unchanged, so every
kernel also runs (slowly) as plain Python. ``NUMBA_DISABLE_JIT=1`` has the same effect through
numba itself.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

_njit: Callable[..., Any] | None
try:  # pragma: no cover - depends on the environment
    if os.environ.get("UAVPLAN_PURE_PYTHON"):
        raise ImportError("pure Python requested")
    import numba

    _njit = numba.njit
except ImportError:  # pragma: no cover - depends on the environment
    _njit = None

HAVE_NUMBA: bool = _njit is not None


def jit(func: F) -> F:
    """Compile ``func`` with numba (cached on disk) if available, else return it as is."""
    if _njit is None:
        return func
    compiled: F = _njit(cache=True, error_model="numpy")(func)
    return compiled


def cache_is_cold(*funcs: Any) -> bool:
    """Whether any of the compiled ``funcs`` has no on-disk cache yet, so that its first call
    will compile (the first run after an install). False without numba, or when numba's
    cache layout cannot be read."""
    if _njit is None:
        return False
    for f in funcs:
        try:
            path = f._cache._cache_file._index_path
        except AttributeError:
            return False
        if not os.path.exists(path):
            return True
    return False
