"""Iterated local search: an anytime heuristic for any size, reproducible from its seed.

Start: the greedy plan (:func:`start_plan`). Local search: a descent that takes any move
making (misses, skipped, energy) strictly better (the order moves first, then insertions),
through

- inserting a skipped waypoint (at its best position) and removing a visited one,
- relocating a segment of one to three waypoints (or-opt) next to one of its nearest
  neighbours, 2-opt reversals and swaps that join a waypoint to a near one,
- exchanging a visited and a skipped waypoint,
- changing one leg's speed level (only levels that are not dominated: a faster level that
  costs no more energy per metre makes a slower one useless).

Candidates are judged from the first leg they change, with power tables over the carried
mass (a cheap repair of the speeds: each waypoint keeps its level, clipped to what the mass
allows); every new best is re-optimised over the speed levels for its order
(:func:`uavplan.solvers.speeds.best_speeds`' dynamic programme) and re-judged with the
exact power formulas. Kick: a few visited waypoints skipped and a segment reversed, then
the descent again; the walk goes on from a local optimum that misses no more than the
walk's, and restarts from the best after 40 kicks without a new best.

Under ``flight`` timing the tables hold each level's flight-timed leg energy (an intercept
and a slope in the leg's length for the legs that reach their flown speed, the flight model
itself for shorter ones), its times, the stop's hold at the mass after the release and the
landing; the speed move tries every level (energy per metre says nothing of a leg with
ramps), and the exact judgement is the evaluator's flight arithmetic, so the plan's figures
are those of the flight.

Budget: ``evaluations`` candidate evaluations, by default :func:`default_evaluations` of n,
so the same seed gives the same plan on any machine, with or without numba. ``time_limit_s``
only guards against a slow machine: a search it stops says ``status: time_limit``. The plan
is a valid incumbent for :func:`uavplan.solvers.exact.solve` (``incumbent=``).
"""

from __future__ import annotations

import time
from typing import TypedDict

import numpy as np
from numpy.typing import NDArray

from uavplan.problem import Problem, direct_return
from uavplan.schedule import Plan, evaluate
from uavplan.solvers import greedy
from uavplan.solvers._kernels.common import KernelProblem
from uavplan.solvers._kernels.ils import ils_kernel
from uavplan.solvers._kernels.ils_tables import timing_mode
from uavplan.solvers.base import Guarantee, arrays, labelled, plan_from_levels

name = "ils"
guarantee: Guarantee = "heuristic"
reference = False
MIN_EVALUATIONS = 20_000
PER_N2 = 5_000
OVER_N = 30_000_000


class IlsStats(TypedDict):
    """``plan.stats`` of ils: status, evaluations made and allowed, kicks, new bests found,
    seed, wall time (ms)."""

    status: str
    evaluations: int
    evaluation_budget: int
    kicks: int
    new_bests: int
    seed: int
    wall_ms: float


def default_evaluations(n: int) -> int:
    """Evaluation budget for ``n`` waypoints: ``max(20,000, min(5,000 n^2, 30,000,000 / n))``.

    Below n = 20 (1,500,000 evaluations) the budget grows with the number of moves, n^2;
    past it, a candidate costs time roughly in proportion to n, so the budget falls as 1 / n
    and the search takes about the same time at every size: 0.15-0.35 s of CPU time per
    scaling-suite instance on the 2-core machine of ``docs/performance.md``.
    """
    return max(MIN_EVALUATIONS, min(PER_N2 * n * n, OVER_N // max(n, 1)))


def supports(problem: Problem) -> bool:
    """The search handles any size."""
    return True


def start_plan(problem: Problem, time_limit_s: float) -> Plan:
    """The search's start: the greedy plan (under the problem's timing)."""
    return greedy.solve(problem, time_limit_s=time_limit_s)


def nothing_plan(problem: Problem) -> Plan:
    """The plan that visits nothing: straight home at the level of least energy per metre."""
    speed, _ = direct_return(problem)
    return evaluate(problem, [], [speed], method=name)


def search_from(
    a: KernelProblem,
    visited: list[int],
    lvl0: NDArray[np.int64],
    *,
    evaluations: int,
    seed: int,
    time_limit_s: float,
) -> tuple[NDArray[np.int64], int, NDArray[np.int64], int, int, float, int, int, int, bool]:
    """The search's kernel run (:func:`~uavplan.solvers._kernels.ils.ils_kernel`, whose
    results it returns) from the start that visits waypoint indices ``visited`` in order,
    the leg into each at level ``lvl0[pos]``, the others skipped."""
    seen = set(visited)
    perm0 = np.array(visited + [i for i in range(a.dist_m.shape[0] - 1) if i not in seen], np.int64)
    return ils_kernel(a, perm0, len(visited), lvl0, evaluations, seed, time_limit_s, timing_mode(a))


def solve(
    problem: Problem,
    *,
    time_limit_s: float = 10.0,
    seed: int = 0,
    evaluations: int | None = None,
    seed_plan: Plan | None = None,
) -> Plan:
    """Search from the greedy plan (or ``seed_plan``) for ``evaluations`` candidate
    evaluations (default :func:`default_evaluations`), stopping early at ``time_limit_s``
    s; see the module docstring."""
    budget = default_evaluations(problem.n) if evaluations is None else int(evaluations)
    if budget < 0:
        raise ValueError("evaluations: must be >= 0")
    t0 = time.perf_counter()
    start = seed_plan if seed_plan is not None else start_plan(problem, time_limit_s / 2)
    a = arrays(problem)
    ids = {w.id: i for i, w in enumerate(problem.waypoints)}
    visited = [ids[o] for o in start.order]
    lvl0 = np.zeros(problem.n + 1, dtype=np.int64)
    for pos, v in enumerate(start.speeds_ms):
        lvl0[pos] = int(np.argmin(np.abs(a.levels_ms - v)))
    remaining = max(time_limit_s - (time.perf_counter() - t0), 1e-3)
    perm, nv, lvl, m, s, e, evals, kicks, bests, stopped = search_from(
        a, visited, lvl0, evaluations=budget, seed=seed, time_limit_s=remaining
    )
    stats: IlsStats = {
        "status": "time_limit" if stopped else "complete",
        "evaluations": int(evals),
        "evaluation_budget": budget,
        "kicks": int(kicks),
        "new_bests": int(bests),
        "seed": seed,
        "wall_ms": 0.0,
    }
    plan = start if start.feasible else nothing_plan(problem)
    if np.isfinite(e):
        found = plan_from_levels(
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
        if found.objective <= plan.objective:
            plan = found
    stats["wall_ms"] = (time.perf_counter() - t0) * 1e3
    return labelled(plan, name, optimal=False, stats=stats)
