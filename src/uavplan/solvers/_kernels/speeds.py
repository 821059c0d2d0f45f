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
    power_kind = problem.power_kind
    power_params = problem.power_params
    dist_m = problem.dist_m
    payload_kg = problem.payload_kg
    deadline_s = problem.deadline_s
    service_s = problem.service_s
    levels_ms = problem.levels_ms
    max_takeoff_kg = problem.max_takeoff_kg
    takeoff_kg = problem.takeoff_kg
    budget_wh = problem.budget_wh
    n = dist_m.shape[0] - 1
    nlev = levels_ms.size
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
    nm = mass_begin(acc, takeoff_kg)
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
            power_kind,
            power_params,
            mass,
            levels_ms,
            max_takeoff_kg,
            row,
            True,
        )
        ph = power_at(power_kind, power_params, mass, 0.0)
        nm = mass_add(acc, nm, -payload_kg[node])
        m_next = mass_value(acc, nm)
        # the rest of the flight may drop more parcels: the lightest mass ahead
        nl = mass_copy(acc, nm, scratch)
        for q in range(s + 1, nv):
            if payload_kg[order[q] + 1] > 0:
                nl = mass_add(scratch, nl, -payload_kg[order[q] + 1])
        m_lb = mass_value(scratch, nl)
        lb_home, bound_level = home_bound_wh(
            power_kind,
            power_params,
            m_lb,
            levels_ms,
            max_takeoff_kg,
            dist_m[node, 0],
            scratch,
        )
        if bound_level < 0:
            lb_home, bound_level = home_bound_wh(
                power_kind,
                power_params,
                m_next,
                levels_ms,
                max_takeoff_kg,
                dist_m[node, 0],
                scratch,
            )
        cand = grow(cand, 0, (off[s + 1] - off[s]) * nlev)
        nc = extend(
            pool,
            off[s],
            off[s + 1],
            row,
            levels_ms,
            dist_m[prev, node],
            deadline_s[node],
            service_s[node],
            ph,
            lb_home,
            budget_wh,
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
        power_kind,
        power_params,
        mass,
        levels_ms,
        max_takeoff_kg,
        dist_m[prev, 0],
        row,
    )
    best = -1
    bm = n + 1
    be = INF
    for a in range(off[nv], off[nv + 1]):
        e_tot = pool[a, E] + e_home
        m = int(pool[a, M])
        if e_tot <= budget_wh + ENERGY_TOL_WH and (m < bm or (m == bm and e_tot < be)):
            best = a
            bm = m
            be = e_tot
    if best < 0:
        return False, 0, INF, out, created, False
    trace_back(pool, best, np.empty(nv, dtype=np.int64), out)
    out[nv] = home_level
    return True, bm, be, out, created, False
