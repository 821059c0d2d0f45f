"""Best speed levels for a fixed order: a label-setting DP along the chain."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.carried_mass import (
    TERMS,
    mass_add,
    mass_begin,
    mass_copy,
    mass_value,
)
from uavplan.power.kernel import power_at
from uavplan.solvers._kernels.common import (
    CHECK_EVERY,
    INF,
    KernelProblem,
    now,
    out_of_time,
    power_row,
)
from uavplan.solvers._kernels.labels import (
    NCOL,
    E,
    M,
    extend,
    grow,
    home_bound_wh,
    new_pool,
    pareto_keep,
    store,
    trace_back,
)
from uavplan.tolerances import ENERGY_TOL_WH


@jit
def speeds_kernel(
    problem: KernelProblem,
    order: NDArray[np.int64],
    nv: int,
    time_limit: float,
) -> tuple[bool, int, float, NDArray[np.int64], int, bool]:
    """Levels for the legs of ``order[:nv]`` that minimize (misses, energy) within budget.

    Labels (misses, time, energy) after each stop are kept Pareto-optimal; speeds slower
    than a level that is faster and no more costly per metre are never tried. A label is
    dropped when even flying straight home from it at the least energy per metre of the
    lightest mass still to come breaks the budget. Returns (found, misses among visited,
    energy Wh, levels per leg, labels created, cut by ``time_limit``); a cut run has found
    nothing.
    """
    n = problem.dist_m.shape[0] - 1
    nlev = problem.levels_ms.size
    row = np.empty(nlev)
    scratch = np.empty(nlev)
    pool = new_pool(64)
    cand = np.empty((4 * nlev, NCOL))
    off = np.zeros(nv + 2, dtype=np.int64)  # step s holds labels [off[s], off[s + 1])
    off[1] = 1
    used = 1
    created = 1
    acc = np.zeros(TERMS)
    scratch = np.zeros(TERMS)
    nm = mass_begin(acc, problem.takeoff_kg)
    mass = mass_value(acc, nm)
    prev = 0
    out = np.zeros(nv + 1, dtype=np.int64)
    t0 = now()
    work = 0
    next_check = CHECK_EVERY
    for s in range(nv):
        work += 1 + off[s + 1] - off[s] + nv - s
        if work >= next_check:
            next_check = work + CHECK_EVERY
            if out_of_time(t0, time_limit):
                return False, 0, INF, out, created, True
        node = order[s] + 1
        power_row(
            problem.power_kind,
            problem.power_params,
            mass,
            problem.levels_ms,
            problem.max_takeoff_kg,
            row,
            True,
        )
        ph = power_at(problem.power_kind, problem.power_params, mass, 0.0)
        nm = mass_add(acc, nm, -problem.payload_kg[node])
        m_next = mass_value(acc, nm)
        # the rest of the flight may drop more parcels: the lightest mass ahead
        nl = mass_copy(acc, nm, scratch)
        for q in range(s + 1, nv):
            if problem.payload_kg[order[q] + 1] > 0:
                nl = mass_add(scratch, nl, -problem.payload_kg[order[q] + 1])
        m_lb = mass_value(scratch, nl)
        lb_home, bound_level = home_bound_wh(
            problem.power_kind,
            problem.power_params,
            m_lb,
            problem.levels_ms,
            problem.max_takeoff_kg,
            problem.dist_m[node, 0],
            scratch,
        )
        if bound_level < 0:
            lb_home, bound_level = home_bound_wh(
                problem.power_kind,
                problem.power_params,
                m_next,
                problem.levels_ms,
                problem.max_takeoff_kg,
                problem.dist_m[node, 0],
                scratch,
            )
        cand = grow(cand, 0, (off[s + 1] - off[s]) * nlev)
        nc = extend(
            pool,
            off[s],
            off[s + 1],
            row,
            problem.levels_ms,
            problem.dist_m[prev, node],
            problem.deadline_s[node],
            problem.service_s[node],
            ph,
            lb_home,
            problem.budget_wh,
            cand,
            0,
        )
        created += nc
        keep = pareto_keep(cand, nc, n)
        if keep.size == 0:
            return False, 0, INF, out, created, False
        pool, used = store(pool, used, cand, keep, order[s])
        off[s + 2] = used
        mass = m_next
        prev = node
    e_home, home_level = home_bound_wh(
        problem.power_kind,
        problem.power_params,
        mass,
        problem.levels_ms,
        problem.max_takeoff_kg,
        problem.dist_m[prev, 0],
        row,
    )
    best = -1
    bm = n + 1
    be = INF
    for a in range(off[nv], off[nv + 1]):
        e_tot = pool[a, E] + e_home
        m = int(pool[a, M])
        if e_tot <= problem.budget_wh + ENERGY_TOL_WH and (m < bm or (m == bm and e_tot < be)):
            best = a
            bm = m
            be = e_tot
    if best < 0:
        return False, 0, INF, out, created, False
    trace_back(pool, best, np.empty(nv, dtype=np.int64), out)
    out[nv] = home_level
    return True, bm, be, out, created, False
