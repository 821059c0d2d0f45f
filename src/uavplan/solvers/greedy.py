"""Greedy: the paper's nearest-waypoint heuristic, once per quantized speed level.

For each speed level L the drone flies to the nearest unvisited waypoint at L (or at the
fastest level its current mass allows, if slower), skipping a waypoint when going there would
leave too little energy to get home, and flies home at the level of least energy. The best
of these plans (fewest misses, then skips, then energy) is kept. O(K n^2 log n) for K levels.
When the time limit runs out, the tour being built flies home from where it is and the best
plan so far is returned with ``status: time_limit``. Legs and stops are timed and costed
under the problem's timing (``cruise``: ``l / V``; ``flight``: the flight model, where the
way home also counts the landing), with the evaluator's arithmetic.
"""

from __future__ import annotations

import time
from typing import TypedDict

from uavplan.problem import Problem
from uavplan.schedule import Plan
from uavplan.solvers._kernels.greedy import greedy_kernel
from uavplan.solvers.base import Guarantee, arrays, plan_from_levels, status_of

name = "greedy"
guarantee: Guarantee = "heuristic"
reference = False


class GreedyStats(TypedDict):
    """``plan.stats`` of greedy: status, wall time (ms), the level (m/s) of the best plan and
    how many levels were tried."""

    status: str
    wall_ms: float
    speed_level_ms: float
    levels_tried: int


def supports(problem: Problem) -> bool:
    """Greedy handles any size."""
    return True


def solve(problem: Problem, *, time_limit_s: float = 1.0, seed: int = 0) -> Plan:
    """Best nearest-first plan over all speed levels within ``time_limit_s`` (s; ``seed``
    unused)."""
    t0 = time.perf_counter()
    a = arrays(problem)
    remaining = max(time_limit_s - (time.perf_counter() - t0), 1e-3)
    order, nv, lvl, m, s, e, base, cut = greedy_kernel(a, remaining)
    wall = (time.perf_counter() - t0) * 1e3
    stats: GreedyStats = {
        "status": status_of(cut=bool(cut)),
        "wall_ms": wall,
        "speed_level_ms": float(a.levels_ms[base]),
        "levels_tried": int(a.levels_ms.size),
    }
    return plan_from_levels(
        problem,
        a,
        order,
        nv,
        lvl,
        method=name,
        optimal=False,
        stats=stats,
        claimed=(int(m), int(s), float(e)),
    )
