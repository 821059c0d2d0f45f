"""Best per-leg speed levels for a fixed visiting order.

A label-setting DP along the order: after each stop it keeps the Pareto-optimal labels
(misses so far, time, energy); each leg tries every speed level that is not dominated (a
faster level that costs no more energy per metre makes a slower one useless). The return leg
flies at the level of least energy. The result minimizes (misses, energy) for that order
within the energy budget, exactly over the levels.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from uavplan.problem import Problem
from uavplan.schedule import Plan
from uavplan.solvers._kernels import speeds_kernel
from uavplan.solvers.base import arrays, plan_from_levels

name = "speeds"


def best_speeds(problem: Problem, order: Sequence[int] | Sequence[str]) -> Plan | None:
    """The plan with the best speed levels for ``order`` (indices or ids), or None if no
    choice of levels fits the energy budget."""
    ids = {w.id: i for i, w in enumerate(problem.waypoints)}
    idx = np.array([ids[o] if isinstance(o, str) else int(o) for o in order], dtype=np.int64)
    a = arrays(problem)
    t0 = time.perf_counter()
    found, m, e, lvl, created = speeds_kernel(*a.args(), a.budget, idx, idx.size)
    wall = (time.perf_counter() - t0) * 1e3
    if not found:
        return None
    skipped = problem.n - idx.size
    return plan_from_levels(
        problem,
        a,
        idx,
        idx.size,
        lvl,
        method=name,
        optimal=False,
        stats={"wall_ms": wall, "labels": int(created)},
        claimed=(int(m) + skipped, skipped, float(e)),
    )
