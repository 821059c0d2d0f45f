"""Baselines: what a user would pick instead of uavplan, judged by the same energy model.

Neither routing library can express load-dependent energy or a speed per leg. Each baseline
therefore plans at one constant speed with an energy budget approximated by distance at the
instance's heaviest mass; its visiting order then goes through our fixed-order speed
optimizer (:func:`uavplan.solvers.best_speeds`) and our evaluator (:func:`plan_for_order`).

:data:`BASELINES` is the registry, by method name:

- ``ortools``: :mod:`uavplan.bench.baselines.ortools_tsp`
- ``pyvrp``: :mod:`uavplan.bench.baselines.pyvrp_pc`

A baseline is a module with a ``name``, a ``library`` and
``solve(problem, *, time_limit_s, seed)``; it
imports its routing library only when it solves (``uavplan.bench.require`` names the extra
to install), so the registry is cheap to import.
"""

from __future__ import annotations

from typing import Protocol

from uavplan.bench.baselines import ortools_tsp, pyvrp_pc
from uavplan.bench.baselines.common import Approximation, approximation, plan_for_order
from uavplan.problem import Problem
from uavplan.schedule import Plan


class Baseline(Protocol):
    """A routing-library baseline (a module): its method name, the library it needs (the
    package to import) and its solver."""

    name: str
    library: str

    def solve(self, problem: Problem, *, time_limit_s: float = 1.0, seed: int = 0) -> Plan:
        """Plan ``problem`` within ``time_limit_s`` seconds; the plan is our evaluator's."""
        ...


BASELINES: dict[str, Baseline] = {b.name: b for b in (ortools_tsp, pyvrp_pc)}
"""Every baseline, by method name, in the order results are written."""

__all__ = ["BASELINES", "Approximation", "Baseline", "approximation", "plan_for_order"]
