"""Benchmarks: the paper's suite and a scaling suite (``generate``), a parallel runner that
re-checks every result with the schedule evaluator (``run``), routing-library baselines
(``baselines``) and a report of figures and headline numbers (``report``).

The optional dependencies live in the ``bench`` extra (``pip install -e ".[bench]"``); the
Dask scale-out needs the ``dask`` extra.
"""

from __future__ import annotations

from importlib import import_module
from types import ModuleType


class BenchError(RuntimeError):
    """A benchmark run or report cannot go on: a result the evaluator does not confirm, a
    missing optional package, a malformed results file. The message is one line."""


def require(module: str, extra: str) -> ModuleType:
    """Import ``module`` or raise :class:`BenchError` naming the extra that installs it."""
    try:
        return import_module(module)
    except ImportError:
        raise BenchError(
            f"{module.split('.', maxsplit=1)[0]} is not installed; install it with"
            f' pip install -e ".[{extra}]"'
        ) from None


__all__ = ["BenchError", "require"]
