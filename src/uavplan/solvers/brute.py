"""Brute force: every visiting sequence, each with its best per-leg speeds. For n <= 9.

Enumerates every permutation of every subset of waypoints depth-first, carrying the Pareto
labels (misses, time, energy) of each prefix so that each sequence is judged with its best
speed levels; only sequences that exceed the energy budget are cut. The reference the
exact solver is tested against, under either timing: under ``flight`` timing the legs,
stops, take-off and landing are timed and costed by the flight model in the evaluator's
order (:mod:`uavplan.solvers._kernels.legs`), each prefix closed at the way home of least
energy.
"""

from __future__ import annotations

import time
from typing import TypedDict

from uavplan.problem import Problem
from uavplan.schedule import Plan
from uavplan.solvers._kernels.brute import brute_kernel
from uavplan.solvers.base import Guarantee, arrays, plan_from_levels, status_of

name = "brute"
guarantee: Guarantee = "optimal"
reference = True
MAX_N = 9


class BruteStats(TypedDict):
    """``plan.stats`` of brute: status, wall time (ms), sequences closed, whether every
    sequence was tried."""

    status: str
    wall_ms: float
    sequences: int
    completed: bool


def supports(problem: Problem) -> bool:
    """Brute force only for n <= 9 (about e * 9! = 1e6 sequences)."""
    return problem.n <= MAX_N


def solve(problem: Problem, *, time_limit_s: float = 60.0, seed: int = 0) -> Plan:
    """Optimum by enumeration; ``optimal`` is False if the time limit cut it short."""
    if not supports(problem):
        raise ValueError(f"brute: supports n <= {MAX_N} waypoints, got {problem.n}")
    t0 = time.perf_counter()
    a = arrays(problem)
    remaining = max(time_limit_s - (time.perf_counter() - t0), 1e-3)
    done, order, nv, lvl, m, s, e, closed = brute_kernel(a, remaining)
    wall = (time.perf_counter() - t0) * 1e3
    stats: BruteStats = {
        "status": "optimal" if done else status_of(cut=True),
        "wall_ms": wall,
        "sequences": int(closed),
        "completed": bool(done),
    }
    return plan_from_levels(
        problem,
        a,
        order,
        nv,
        lvl,
        method=name,
        optimal=bool(done),
        stats=stats,
        claimed=(int(m), int(s), float(e)),
    )
