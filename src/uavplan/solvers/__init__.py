"""Solvers, grouped by guarantee, all with one call shape.

Which to pick:

- ``exact``: proven optimum over the speed levels (label-setting DP); the default when it
  finishes in the time limit. Up to n = 20.
- ``brute``: every visiting sequence; the slow reference for n <= 9.
- ``anneal``: simulated annealing seeded by greedy; any size, good plans, no proof.
- ``greedy``: the paper's nearest-first heuristic per speed level; instant, any size.
- ``auto`` (default): exact when it proves optimality within the time limit, otherwise the
  best plan found by annealing; past exact's size limit, annealing gets as many iterations
  as fit in the time limit.

``solve(problem, method="auto", time_limit_s=1.0, seed=0) -> Plan``. Every plan returned is
evaluated by :func:`uavplan.schedule.evaluate` and feasible.
"""

from __future__ import annotations

import inspect
import time
from collections.abc import Callable
from types import ModuleType
from typing import Any

from uavplan.problem import Problem
from uavplan.schedule import Plan
from uavplan.solvers import anneal, brute, exact, greedy
from uavplan.solvers.base import SolverError
from uavplan.solvers.speeds import best_speeds

SOLVERS: dict[str, ModuleType] = {m.name: m for m in (greedy, anneal, brute, exact)}
"""The registry: name -> module with ``solve(problem, *, time_limit_s, seed, ...)`` and
``supports(problem)``."""

METHODS: tuple[str, ...] = ("auto", *SOLVERS)


def _anneal_within(problem: Problem, *, time_limit_s: float, seed: int, iterations: int) -> Plan:
    """Anneal with as many iterations as fit in the time limit (at least ``iterations``).

    A first run of ``iterations`` measures the cost of one iteration on this problem; a
    second run, seeded with the first's plan, gets 80 % of the time left, so that its
    cooling schedule completes within the limit.
    """
    t0 = time.perf_counter()
    first = anneal.solve(problem, seed=seed, iterations=iterations, time_limit_s=time_limit_s)
    per_iteration_s = max(first.stats["wall_ms"] / 1e3 / max(first.stats["iterations"], 1), 1e-9)
    remaining = time_limit_s - (time.perf_counter() - t0)
    more = int(0.8 * remaining / per_iteration_s)
    if more <= iterations:
        return first
    second = anneal.solve(
        problem, seed=seed + 1, iterations=more, time_limit_s=remaining, seed_plan=first
    )
    return second if second.objective < first.objective else first


def _auto(problem: Problem, *, time_limit_s: float, seed: int, **options: Any) -> Plan:
    t0 = time.perf_counter()
    iterations = int(options.get("iterations", 5000))
    status = None
    if exact.supports(problem):
        inc = anneal.solve(problem, seed=seed, iterations=iterations, time_limit_s=time_limit_s / 4)
        remaining = max(time_limit_s - (time.perf_counter() - t0), 1e-3)
        plan = exact.solve(problem, time_limit_s=remaining, seed=seed, incumbent=inc)
        status = plan.stats["status"]
        if not plan.optimal and inc.objective <= plan.objective:
            plan = inc
    else:
        plan = _anneal_within(problem, time_limit_s=time_limit_s, seed=seed, iterations=iterations)
    stats = dict(plan.stats)
    if status is not None:
        stats["status"] = status
    stats["wall_ms"] = (time.perf_counter() - t0) * 1e3
    stats["auto_chose"] = plan.method
    return plan.with_meta(f"auto/{plan.method}", plan.optimal, stats)


def solve(
    problem: Problem,
    method: str = "auto",
    *,
    time_limit_s: float = 1.0,
    seed: int = 0,
    **options: Any,
) -> Plan:
    """Plan ``problem`` with ``method`` (one of :data:`METHODS`) within ``time_limit_s``.

    Options pass through to the solver (e.g. ``iterations`` for anneal).
    """
    if time_limit_s <= 0:
        raise ValueError("time_limit_s: must be > 0")
    if method == "auto":
        return _auto(problem, time_limit_s=time_limit_s, seed=seed, **options)
    if method not in SOLVERS:
        raise ValueError(f"method: unknown {method!r} (known: {', '.join(METHODS)})")
    mod = SOLVERS[method]
    if not mod.supports(problem):
        raise ValueError(f"method: {method} does not support n = {problem.n} waypoints")
    fn: Callable[..., Plan] = mod.solve
    accepted = inspect.signature(fn).parameters
    for key in options:
        if key not in accepted:
            raise ValueError(f"{method}: unknown option {key!r}")
    return fn(problem, time_limit_s=time_limit_s, seed=seed, **options)


__all__ = ["METHODS", "SOLVERS", "SolverError", "best_speeds", "solve"]
