"""Planning a problem whatever its timing, until the solvers optimise flight timing.

A ``cruise`` problem is solved as it is. A ``flight`` problem is solved under ``cruise``
timing (the solver kernels time legs with ``l / V``) and the plan found is judged again,
same order and speeds, under the problem's flight timing by :func:`uavplan.schedule.evaluate`:
its times, energy, misses and feasibility are those of the flight, it is never labelled
optimal, and its ``stats`` say ``"optimised_under": "cruise"``.
"""

from __future__ import annotations

from typing import Any

from uavplan.problem import Problem
from uavplan.schedule import Plan, evaluate


def solve_judged(problem: Problem, method: str = "auto", **options: Any) -> Plan:
    """:func:`uavplan.solve`, judged under the problem's own timing (see the module)."""
    from uavplan.solvers import solve

    if problem.timing == "cruise":
        return solve(problem, method, **options)
    found = solve(problem.replace(timing="cruise"), method, **options)
    stats = {**found.stats, "optimised_under": "cruise"}
    return evaluate(
        problem, found.order, found.speeds_ms, method=found.method, optimal=False, stats=stats
    )
