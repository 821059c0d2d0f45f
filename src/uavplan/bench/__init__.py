"""Benchmarks: the paper's suite and a scaling suite (``generate``), a parallel runner that
re-checks every result with the schedule evaluator (``run``), routing-library baselines
(``baselines``) and a report of figures and headline numbers (``report``).

The optional dependencies live in the ``bench`` extra (``pip install -e ".[bench]"``); the
Dask scale-out needs the ``dask`` extra.
"""

from __future__ import annotations

from uavplan.errors import BenchError, require

__all__ = ["BenchError", "require"]
