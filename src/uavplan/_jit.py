"""Optional numba compilation with a pure-Python fallback.

``jit`` compiles a function with numba, cached on disk, when numba is importable and
``UAVPLAN_PURE_PYTHON`` is not set; otherwise it returns the function unchanged, so every
kernel also runs (slowly) as plain Python. ``NUMBA_DISABLE_JIT=1`` has the same effect through
numba itself.

The on-disk cache is keyed by the kernels' sources as a whole, not only by the file that
defines a function: numba keeps a function's cached machine code while its own file is
unchanged, but that code embeds the compiled functions it calls and the module constants it
reads as they were when it was compiled. After an update that changes one kernel module
(a table's size, a callee's arguments), the cached callers in the other modules would run
with the old callee inlined. So each cached function's freshness stamp is its own file's
stamp plus :func:`sources_digest`, a digest of every module of the package that compiles
kernels and of every package module those import (their constants); any change there makes
every cached kernel stale, and the next run compiles them afresh.
"""

from __future__ import annotations

import hashlib
import os
import re
from collections.abc import Callable
from functools import cache
from pathlib import Path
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

PACKAGE_DIR = Path(__file__).resolve().parent
"""The package's source directory (the one :func:`sources_digest` reads)."""
_IMPORT = re.compile(
    rb"^\s*(?:from\s+([\w.]+)\s+import\s+(\([^)]*\)|[^\n]*)|import\s+([\w.]+))", re.MULTILINE
)
_NAME = re.compile(rb"[A-Za-z_]\w*")
_DEFINES = re.compile(rb"^@(?:jit|jit_inline|jit_nogil)\b", re.MULTILINE)


def sources_digest(root: Path = PACKAGE_DIR) -> str:
    """A digest (hex) of the kernel sources of the package at ``root``: every module that
    compiles a kernel (a function decorated ``@jit``, ``@jit_inline`` or ``@jit_nogil``)
    and, transitively, every module of the package that one of those imports (absolute
    imports, as the package writes them). Other modules (the solvers' Python side, the
    command line, the reports) do not enter it, so editing them keeps the compiled
    kernels."""
    package = root.name
    texts: dict[str, bytes] = {}
    for path in sorted(root.rglob("*.py")):
        parts = path.relative_to(root.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        texts[".".join(parts)] = path.read_bytes()
    todo = [m for m, text in texts.items() if _DEFINES.search(text)]
    seen: set[str] = set()
    while todo:
        mod = todo.pop()
        if mod in seen:
            continue
        seen.add(mod)
        for m in _IMPORT.finditer(texts[mod]):
            base = (m.group(1) or m.group(3)).decode()
            if base != package and not base.startswith(package + "."):
                continue
            found = [base] if base in texts else []
            if m.group(2):  # ``from a.b import c``: c may be a module of a.b
                for name in _NAME.findall(m.group(2)):
                    sub = f"{base}.{name.decode()}"
                    if sub in texts:
                        found.append(sub)
            todo.extend(x for x in found if x not in seen)
    h = hashlib.sha256()
    for mod in sorted(seen):
        h.update(mod.encode() + b"\0" + texts[mod] + b"\0")
    return h.hexdigest()[:20]


@cache
def _digest() -> str:
    """:func:`sources_digest` of the installed package, computed once per process."""
    return sources_digest()


def _stamped_cache() -> Any:  # pragma: no cover - depends on the environment
    """numba's function cache with every locator's freshness stamp extended by
    :func:`sources_digest` (None when numba's cache classes are not where this expects)."""
    try:
        from numba.core import caching
    except ImportError:
        return None
    names = ("UserProvidedCacheLocator", "InTreeCacheLocator", "UserWideCacheLocator")
    if not all(hasattr(caching, n) for n in (*names, "FunctionCache", "CompileResultCacheImpl")):
        return None

    def stamped(base: Any) -> Any:
        def get_source_stamp(self: Any) -> Any:
            return (base.get_source_stamp(self), _digest())

        return type("Stamped" + base.__name__, (base,), {"get_source_stamp": get_source_stamp})

    locators = [stamped(getattr(caching, n)) for n in names]
    rest = [c for c in caching.CompileResultCacheImpl._locator_classes if c.__name__ not in names]
    impl = type(
        "StampedCacheImpl", (caching.CompileResultCacheImpl,), {"_locator_classes": locators + rest}
    )
    return type("StampedFunctionCache", (caching.FunctionCache,), {"_impl_class": impl})


_CACHE = _stamped_cache() if HAVE_NUMBA else None


def compiled(func: F, **options: Any) -> F:
    """``func`` compiled by numba with ``options`` (``error_model="numpy"``) and cached on
    disk under the stamp of the kernel sources (see the module docstring); ``func`` itself
    without numba."""
    if _njit is None:
        return func
    if _CACHE is None:  # pragma: no cover - depends on the environment
        plain: F = _njit(cache=True, error_model="numpy", **options)(func)
        return plain
    dispatcher = _njit(error_model="numpy", **options)(func)
    dispatcher._cache = _CACHE(dispatcher.py_func)  # what ``cache=True`` sets, stamped
    out: F = dispatcher
    return out


def jit(func: F) -> F:
    """Compile ``func`` with numba (cached on disk) if available, else return it as is."""
    return compiled(func)


def jit_nogil(func: F) -> F:
    """:func:`jit`, and releasing the interpreter's lock while it runs, so that calls from
    several Python threads run at once (the kernels that the threaded drivers call; any
    object-mode block inside, such as the clock, takes the lock back for its duration)."""
    return compiled(func, nogil=True)


def cache_is_cold(*funcs: Any) -> bool:
    """Whether any of the compiled ``funcs`` has no fresh on-disk cache (none yet, the first
    run after an install, or one made from other sources), so that its first call will
    compile. False without numba, or when numba's cache layout cannot be read."""
    if _njit is None:
        return False
    for f in funcs:
        try:
            index = f._cache._cache_file
            path = index._index_path
        except AttributeError:
            return False
        if not os.path.exists(path):
            return True
        try:
            if not index._load_index():
                return True
        except Exception:  # a cache numba itself could not read: it recompiles
            return True
    return False
