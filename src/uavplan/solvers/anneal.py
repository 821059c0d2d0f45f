"""Simulated annealing seeded with the greedy plan (the paper's method, extended).

State: a visiting order, which waypoints are skipped, and a speed level per leg. Moves: swap
two stops, move one stop, reverse a segment (2-opt), skip a stop, bring a skipped one back,
change one leg's level. The cost guides the search (misses, a little per skip, lateness,
energy, a large penalty over budget); the best plan is kept by the true objective among
feasible ones. Geometric cooling from ``t_start`` to ``t_end`` over ``iterations``; the
random stream is a Park-Miller generator seeded by ``seed``, so the same seed gives the same
plan. The best order then gets its exact best speeds (:mod:`.speeds`). Tours are judged
under the problem's timing (``cruise`` or ``flight``) with the evaluator's arithmetic.

Time: the greedy seed gets at most half of ``time_limit_s``, the annealing loop what is left
less a margin for judging the result; a run the limit cut says ``status: time_limit``.
"""

from __future__ import annotations

import time
from typing import TypedDict

import numpy as np

from uavplan.problem import Problem
from uavplan.schedule import Plan
from uavplan.solvers import greedy
from uavplan.solvers._kernels.anneal import anneal_kernel
from uavplan.solvers.base import (
    Guarantee,
    arrays,
    labelled,
    plan_from_levels,
    status_of,
)
from uavplan.solvers.speeds import best_speeds_within

name = "anneal"
guarantee: Guarantee = "heuristic"
reference = False
FINISH_FRACTION = 0.1
"""Share of the time left after seeding that is kept for polishing and judging the result."""


class AnnealStats(TypedDict):
    """``plan.stats`` of anneal: status, iterations run and accepted, seed, wall time (ms)."""

    status: str
    iterations: int
    accepted: int
    seed: int
    wall_ms: float


def supports(problem: Problem) -> bool:
    """Annealing handles any size."""
    return True


def solve(
    problem: Problem,
    *,
    time_limit_s: float = 1.0,
    seed: int = 0,
    iterations: int = 5000,
    t_start: float = 1.0,
    t_end: float = 1e-3,
    seed_plan: Plan | None = None,
) -> Plan:
    """Anneal from the greedy plan (or ``seed_plan``); see the module docstring."""
    if iterations < 0:
        raise ValueError("iterations: must be >= 0")
    if not 0 < t_end <= t_start:
        raise ValueError("t_start, t_end: need 0 < t_end <= t_start")
    t0 = time.perf_counter()
    start = (
        seed_plan if seed_plan is not None else greedy.solve(problem, time_limit_s=time_limit_s / 2)
    )
    a = arrays(problem)
    ids = {w.id: i for i, w in enumerate(problem.waypoints)}
    visited = [ids[o] for o in start.order]
    seen = set(visited)
    rest = [i for i in range(problem.n) if i not in seen]
    perm0 = np.array(visited + rest, dtype=np.int64)
    lvl0 = np.zeros(problem.n + 1, dtype=np.int64)
    for pos, v in enumerate(start.speeds_ms):
        lvl0[pos] = int(np.argmin(np.abs(a.levels_ms - v)))
    remaining = max((time_limit_s - (time.perf_counter() - t0)) * (1 - FINISH_FRACTION), 1e-3)
    perm, nv, lvl, m, s, e, iters, accepted = anneal_kernel(
        a, perm0, len(visited), lvl0, iterations, t_start, t_end, seed, remaining
    )
    cut = int(iters) < iterations or start.stats.get("status") == "time_limit"
    stats: AnnealStats = {
        "status": status_of(cut=cut),
        "iterations": int(iters),
        "accepted": int(accepted),
        "seed": seed,
        "wall_ms": 0.0,
    }
    if np.isfinite(e):
        plan = plan_from_levels(
            problem,
            a,
            perm,
            nv,
            lvl,
            method=name,
            optimal=False,
            stats=stats,
            claimed=(int(m), int(s), float(e)),
        )
        left = max(time_limit_s - (time.perf_counter() - t0), 1e-3)
        polished, polish_cut = best_speeds_within(problem, [int(i) for i in perm[:nv]], left)
        if polish_cut:
            stats["status"] = status_of(cut=True)
        if polished is not None and polished.objective < plan.objective:
            plan = polished
        if start.objective < plan.objective:
            plan = start
    else:
        plan = start
    stats["wall_ms"] = (time.perf_counter() - t0) * 1e3
    return labelled(plan, name, optimal=False, stats=stats)
