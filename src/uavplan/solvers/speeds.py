"""Best per-leg speed levels for a fixed visiting order.

A label-setting DP along the order: after each stop it keeps the Pareto-optimal labels
(misses so far, time, energy). Under ``cruise`` timing each leg tries every speed level that
is not dominated (a faster level that costs no more energy per metre makes a slower one
useless); under ``flight`` timing, where a leg's energy is not proportional to its length
(ramps, start delay, settle), every level the mass allows, with the flight model's times and
energies (:mod:`uavplan.solvers._kernels.legs`). The return leg flies at the level of least
energy. The result minimizes (misses, energy) for that order within the energy budget,
exactly over the levels, under either timing.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from uavplan.problem import Problem
from uavplan.schedule import Plan
from uavplan.solvers._kernels.speeds import speeds_kernel
from uavplan.solvers.base import arrays, plan_from_levels, status_of

name = "speeds"


def best_speeds(
    problem: Problem,
    order: Sequence[int] | Sequence[str],
    *,
    time_limit_s: float | None = None,
) -> Plan | None:
    """The plan with the best speed levels for ``order`` (indices or ids), or None if no
    choice of levels fits the energy budget, or if ``time_limit_s`` (s; None: no limit) ran
    out first."""
    return best_speeds_within(problem, order, time_limit_s)[0]


def best_speeds_within(
    problem: Problem, order: Sequence[int] | Sequence[str], time_limit_s: float | None
) -> tuple[Plan | None, bool]:
    """:func:`best_speeds`, and whether ``time_limit_s`` (s; None: no limit) cut it."""
    t0 = time.perf_counter()
    ids = {w.id: i for i, w in enumerate(problem.waypoints)}
    idx = np.array([ids[o] if isinstance(o, str) else int(o) for o in order], dtype=np.int64)
    a = arrays(problem)
    remaining = 0.0
    if time_limit_s is not None:
        remaining = max(time_limit_s - (time.perf_counter() - t0), 1e-3)
    found, m, e, lvl, created, cut = speeds_kernel(a, idx, idx.size, remaining)
    wall = (time.perf_counter() - t0) * 1e3
    if not found:
        return None, bool(cut)
    skipped = problem.n - idx.size
    plan = plan_from_levels(
        problem,
        a,
        idx,
        idx.size,
        lvl,
        method=name,
        optimal=False,
        stats={
            "status": status_of(cut=bool(cut)),
            "wall_ms": wall,
            "labels": int(created),
        },
        claimed=(int(m) + skipped, skipped, float(e)),
    )
    return plan, False
